#version 460
// Darkens the HDR image toward the corners: C * (1 - strength * r^2), r = 1 at a corner.
// Like every post pass it sanitises what it reads (NaN -> 0, +Inf -> HDR_MAX).
#include "post.glsl"

layout(set = 0, binding = 0) uniform sampler2D hdr_image;
layout(push_constant) uniform Vignette { float strength; } vignette;

layout(location = 0) in vec2 uv;
layout(location = 0) out vec4 out_color;

void main() {
    vec2 centred = uv * 2.0 - 1.0;
    float r2 = 0.5 * dot(centred, centred);
    vec3 c = sanitize_hdr(texelFetch(hdr_image, ivec2(gl_FragCoord.xy), 0).rgb);
    out_color = vec4(c * (1.0 - vignette.strength * r2), 1.0);
}
