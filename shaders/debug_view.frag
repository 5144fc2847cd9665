#version 460
// A debug view in place of the tone-mapped image: one G-buffer target (the paper's Figure 3),
// one shadow map, one glow level or the first light batch's shadow lookups, made visible.
// Background pixels (no geometry) are black.
#include "common.glsl"
#include "frame.glsl"
#include "lights.glsl"

const uint DEPTH = 0u;
const uint NORMAL = 1u;
const uint BASE_COLOUR = 2u;
const uint ROUGHNESS_METALLIC = 3u;
const uint REFLECTION = 4u;
const uint SHADOW_MAP = 5u;
const uint GLOW_LEVEL = 6u;
const uint SHADOW_LOOKUPS = 7u;
const uint FACET_NORMAL = 8u;

layout(set = 0, binding = 0) uniform Frame { FrameData frame; };
layout(set = 0, binding = 1) uniform sampler2D depth_texture;
layout(set = 0, binding = 2) uniform sampler2D albedo_metallic_texture;
layout(set = 0, binding = 3) uniform sampler2D normal_roughness_texture;
layout(set = 0, binding = 4) uniform sampler2D reflection_texture;
layout(set = 0, binding = 5) uniform sampler2DArray shadow_depths;
layout(set = 0, binding = 6) uniform sampler2D glow_level;
// SHADOW_LOOKUPS: the first light batch's tile masks (`light_tiles.frag`).
layout(set = 0, binding = 7) uniform usampler2D tile_masks;
// FACET_NORMAL: the lean layout's octahedral facet normal (the paper layout's positions).
layout(set = 0, binding = 8) uniform sampler2D position_or_facet_texture;
// SHADOW_MAP: the maps' records, for the corner of its layer a map renders into.
layout(set = 0, binding = 9) uniform usamplerBuffer shadow_data;

layout(push_constant) uniform View {
    uint mode;
    uint layer;        // SHADOW_MAP: which map
    uint paper_layout; // 1: the paper's G-buffer (normal xyz, glossiness), 0: the lean one
    uint map_count;    // SHADOW_LOOKUPS: the batch's maps (the masks' bits)
    uint tile_side;    // SHADOW_LOOKUPS: G-buffer samples per tile side; 0: every map everywhere
    uint ssaa;         // G-buffer samples per output pixel and axis
} view;

layout(location = 0) in vec2 in_uv;
layout(location = 0) out vec4 out_color;

void main() {
    if (view.mode == SHADOW_MAP) {
        // The raw depths of the whole layer. A dim light's map fills only a corner of it; the
        // rest holds nothing the lookups read (the shadow pass leaves it undefined) and is
        // drawn in blue.
        float share = shadow_map_record(shadow_data, view.layer).params.w;
        if (any(greaterThanEqual(in_uv, vec2(share)))) {
            out_color = vec4(0.1, 0.15, 0.35, 1.0);
            return;
        }
        out_color = vec4(vec3(textureLod(shadow_depths, vec3(in_uv, float(view.layer)), 0.0).r), 1.0);
        return;
    }
    if (view.mode == GLOW_LEVEL) {
        // One blurred level of the glow, stretched over the image and tone-mapped.
        out_color = vec4(1.0 - exp(-finite_or_zero(textureLod(glow_level, in_uv, 0.0).rgb)), 1.0);
        return;
    }
    float depth = textureLod(depth_texture, in_uv, 0.0).r;
    if (depth >= 1.0) {
        out_color = vec4(0.0, 0.0, 0.0, 1.0);
        return;
    }
    vec4 albedo_metallic = textureLod(albedo_metallic_texture, in_uv, 0.0);
    vec4 normal_roughness = textureLod(normal_roughness_texture, in_uv, 0.0);
    vec3 c;
    if (view.mode == DEPTH) {
        // Distance from the camera, d / (d + D) with D the camera's distance from the origin
        // (where the scene is centred): near is bright.
        vec4 world = frame.inv_view_proj * vec4(in_uv * 2.0 - 1.0, depth, 1.0);
        float d = distance(world.xyz / world.w, frame.camera_pos.xyz);
        float scale = max(length(frame.camera_pos.xyz), 1e-3);
        c = vec3(1.0 - d / (d + scale));
    } else if (view.mode == NORMAL || (view.mode == FACET_NORMAL && view.paper_layout == 1u)) {
        vec3 n = view.paper_layout == 1u ? normalize(normal_roughness.xyz)
                                         : octahedral_decode(normal_roughness.xy);
        c = n * 0.5 + 0.5;
    } else if (view.mode == FACET_NORMAL) {
        c = octahedral_decode(textureLod(position_or_facet_texture, in_uv, 0.0).xy) * 0.5 + 0.5;
    } else if (view.mode == BASE_COLOUR) {
        c = albedo_metallic.rgb;
    } else if (view.mode == ROUGHNESS_METALLIC) {
        float roughness = view.paper_layout == 1u ? 1.0 - normal_roughness.w : normal_roughness.z;
        c = vec3(roughness, albedo_metallic.a, 0.0);
    } else if (view.mode == SHADOW_LOOKUPS) {
        // The share of the batch's maps that the pixel's tile looks up: white, every map
        // (also without culling); black, none.
        float looked_up = float(view.map_count);
        if (view.tile_side > 0u) {
            ivec2 tile = ivec2(gl_FragCoord.xy) * int(view.ssaa) / int(view.tile_side);
            uvec4 mask = texelFetch(tile_masks, tile, 0);
            looked_up = float(bitCount(mask.x) + bitCount(mask.y) + bitCount(mask.z) + bitCount(mask.w));
        }
        c = vec3(looked_up / max(float(view.map_count), 1.0));
    } else {
        c = 1.0 - exp(-finite_or_zero(textureLod(reflection_texture, in_uv, 0.0).rgb));
    }
    out_color = vec4(c, 1.0);
}
