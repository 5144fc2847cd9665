#version 460
// The paper's exposure function C = 1 - exp(-E * C0); the sRGB attachment encodes the result.
#include "post.glsl"

layout(set = 0, binding = 0) uniform sampler2D hdr_image;
layout(push_constant) uniform Tonemap { float exposure; } tonemap;

layout(location = 0) out vec4 out_color;

void main() {
    vec3 c = sanitize_hdr(texelFetch(hdr_image, ivec2(gl_FragCoord.xy), 0).rgb);
    out_color = vec4(1.0 - exp(-tonemap.exposure * c), 1.0);
}
