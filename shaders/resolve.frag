#version 460
// Box filter from the source image down to the attachment's size: each output pixel averages
// the source texels its footprint covers. With an integer ratio (the SSAA resolve: s x s
// samples per pixel) that is exactly the contract's box reconstruction; the glow's 2:1
// downsampling uses it too, where odd sizes make footprints share a border texel.
#include "post.glsl"

layout(set = 0, binding = 0) uniform sampler2D source;
layout(push_constant) uniform Resolve { uvec2 target_size; } resolve;

layout(location = 0) out vec4 out_radiance;

void main() {
    uvec2 pixel = uvec2(gl_FragCoord.xy);
    uvec2 source_size = uvec2(textureSize(source, 0));
    // Footprint [first, end) in source texels: floor(p * ratio) .. ceil((p + 1) * ratio).
    uvec2 first = pixel * source_size / resolve.target_size;
    uvec2 end = ((pixel + 1u) * source_size + resolve.target_size - 1u) / resolve.target_size;
    end = clamp(end, first + 1u, source_size);
    // fp32 sum: up to 16 x 16 taps of values up to HDR_MAX.
    vec3 sum = vec3(0.0);
    for (uint y = first.y; y < end.y; ++y) {
        for (uint x = first.x; x < end.x; ++x) {
            sum += sanitize_hdr(texelFetch(source, ivec2(x, y), 0).rgb);
        }
    }
    uvec2 taps = end - first;
    out_radiance = vec4(sum / float(taps.x * taps.y), 0.0);
}
