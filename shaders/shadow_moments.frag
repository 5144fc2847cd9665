#version 460
// Variance shadow maps (Donnelly and Lauritzen 2006), `--shadow-filter moments`: each map's
// depths d become the moments (d, d^2), box-filtered over the map's penumbra in two passes,
// horizontally from the depth maps (FROM_DEPTH), then vertically from the first pass's result.
// The light batch then looks a map up with one bilinear tap instead of PCF's search and taps.
#include "lights.glsl"

layout(constant_id = 0) const bool FROM_DEPTH = true;

layout(set = 0, binding = 0) uniform sampler2DArray source;  // depths, or horizontal moments
layout(set = 0, binding = 1) uniform usamplerBuffer shadow_data;   // GpuShadowMap records
// The frame's map of layer 0.
layout(push_constant) uniform Maps { uint first_map; } maps;

layout(location = 0) flat in int in_layer;
layout(location = 0) out vec2 out_moments;

void main() {
    GpuShadowMap m = shadow_map_record(shadow_data, maps.first_map + in_layer);
    ivec2 texel = ivec2(gl_FragCoord.xy);
    // The corner [0, side)^2 of the layer that the map was rendered into (the vertex shader
    // draws nothing else; the texels beyond it stay undefined and are never sampled).
    int side = max(int(float(textureSize(source, 0).x) * m.params.w), 1);
    int r = int(moment_filter_radius(m));
    ivec2 direction = FROM_DEPTH ? ivec2(1, 0) : ivec2(0, 1);
    vec2 sum = vec2(0.0);
    for (int i = -r; i <= r; ++i) {
        ivec2 p = clamp(texel + direction * i, ivec2(0), ivec2(side - 1));
        vec4 s = texelFetch(source, ivec3(p, in_layer), 0);
        sum += FROM_DEPTH ? vec2(s.r, s.r * s.r) : s.rg;
    }
    out_moments = sum / float(2 * r + 1);
}
