#version 460
// Box filter from the source image down to the attachment's size: each output pixel averages
// the source texels its footprint covers. With an integer ratio (the SSAA resolve: s x s
// samples per pixel) that is exactly the contract's box reconstruction; the glow's 2:1
// downsampling uses it too, where odd sizes make footprints share a border texel.
// With LOG_LUMINANCE it averages log_luminance() (post.glsl) instead: the first step of the
// log-average luminance that automatic exposure needs; the further steps average the logs.
#include "post.glsl"

layout(constant_id = 0) const bool LOG_LUMINANCE = false;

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
    // fp32 sum of values up to HDR_MAX.
    vec3 sum = vec3(0.0);
    for (uint y = first.y; y < end.y; ++y) {
        for (uint x = first.x; x < end.x; ++x) {
            vec3 c = sanitize_hdr(texelFetch(source, ivec2(x, y), 0).rgb);
            if (LOG_LUMINANCE) {
                c = vec3(log_luminance(c));
            }
            sum += c;
        }
    }
    uvec2 taps = end - first;
    out_radiance = vec4(sum / float(taps.x * taps.y), 0.0);
}
