#version 460
// out = mix(fine, upsampled coarse, coarse_weight). It folds the blurred glow levels into one
// (a running average, coarsest first) and finally mixes the glow into the HDR image:
// (1 - strength) * image + strength * glow keeps the image's energy (see passes/glow.rs).
#include "post.glsl"

layout(set = 0, binding = 0) uniform sampler2D fine;    // attachment-sized, fetched
layout(set = 0, binding = 1) uniform sampler2D coarse;  // smaller, bilinear and clamped
layout(push_constant) uniform Combine { float coarse_weight; } combine;

layout(location = 0) out vec4 out_radiance;

void main() {
    vec3 f = sanitize_hdr(texelFetch(fine, ivec2(gl_FragCoord.xy), 0).rgb);
    vec2 uv = gl_FragCoord.xy / vec2(textureSize(fine, 0));
    vec3 c = texture(coarse, uv).rgb;  // the sampler clamps the level to 0
    out_radiance = vec4(mix(f, c, combine.coarse_weight), 0.0);
}
