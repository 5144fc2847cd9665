#version 460
// The paper's exposure function C = 1 - exp(-E * C0); the sRGB attachment encodes the result.
// With AUTO_EXPOSURE, E is the push constant times E_auto = -ln(0.82) / L_avg, which maps the
// log-average luminance L_avg to 18% grey (display-linear): 1 - exp(-E_auto * L_avg) = 0.18.
#include "post.glsl"

layout(constant_id = 0) const bool AUTO_EXPOSURE = false;

layout(set = 0, binding = 0) uniform sampler2D hdr_image;
// 1x1: the mean of log_luminance() over the image (AUTO_EXPOSURE only; else any image).
layout(set = 0, binding = 1) uniform sampler2D mean_log_luminance;
layout(push_constant) uniform Tonemap { float exposure; } tonemap;

layout(location = 0) out vec4 out_color;

void main() {
    vec3 c = sanitize_hdr(texelFetch(hdr_image, ivec2(gl_FragCoord.xy), 0).rgb);
    float exposure = tonemap.exposure;
    if (AUTO_EXPOSURE) {
        float log_average = LUMINANCE_FLOOR * exp(texelFetch(mean_log_luminance, ivec2(0), 0).r);
        exposure *= -log(0.82) / log_average;
    }
    out_color = vec4(1.0 - exp(-exposure * c), 1.0);
}
