#version 460
// Which shadow maps' lights a light batch must shade in each tile of the G-buffer (tile_side^2
// samples), and which of those maps it must look up: two masks with a bit per map of the
// batch. A map's bit is set in the facing mask where one of its lights faces one of the
// tile's normals (the others add exactly nothing there), and in the lookup mask where, in
// addition, the map can say "shadowed": not where the tile's receivers, grown by the lookup's
// normal offset and seen within its reach, lie in front of every caster of the map's grid
// there (every texel the lookup reads is then farther than the receiver). Both tests
// are conservative, so the light batch's image is the one it makes shading every light and
// looking every map up everywhere (up to the rounding of a sum in another order). On lavapipe,
// which runs a branch's code for every pixel of a group, only a loop over fewer maps saves
// time.
#include "common.glsl"
#include "frame.glsl"
#include "lights.glsl"
#include "gbuffer_read.glsl"

layout(constant_id = 1) const bool PAPER_LAYOUT = false;
// Whether the light batch reads pre-filtered moments (`--shadow-filter moments`).
layout(constant_id = 3) const bool SHADOW_MOMENTS = false;

layout(set = 0, binding = 0) uniform Frame { FrameData frame; };
layout(set = 0, binding = 1) uniform sampler2D depth_texture;
layout(set = 0, binding = 2) uniform sampler2D normal_roughness_texture;
layout(set = 0, binding = 3) uniform sampler2D position_texture;   // paper layout only
layout(set = 0, binding = 4) uniform usamplerBuffer lights;   // GpuLight records
layout(set = 0, binding = 5) uniform usamplerBuffer shadow_data;   // GpuShadowMap records

layout(push_constant) uniform Tiles {
    uint first;       // the batch's lights [first, first + count)
    uint count;
    uint first_map;   // the map of bit 0: the batch's maps [first_map, first_map + map_count)
    uint map_count;   // at most 128, the mask's bits
    uint tile_side;   // G-buffer samples along a tile's side
    uint caster_cells_first;   // the texel of shadow_data where map 0's caster cells start
} tiles;

// Each map's grid of CASTER_CELLS^2 cells over its uv square, the nearest depth of any caster
// whose box touches the cell (2 where none does), then its coarser levels down to one cell,
// each cell the nearest of the four below (`src/shadows/cells.rs`): CASTER_MAP_FLOATS floats,
// four a texel of shadow_data after the records.
const int CASTER_CELLS = 32;
const int CASTER_LEVELS = 6;   // 32, 16, 8, 4, 2, 1 cells a side
const uint CASTER_MAP_FLOATS = 1365u;

float caster_cell(uint map, uint index) {
    uint at = tiles.caster_cells_first + (map * CASTER_MAP_FLOATS + index) / 4u;
    return uintBitsToFloat(texelFetch(shadow_data, int(at))[(map * CASTER_MAP_FLOATS + index) % 4u]);
}

// The nearest caster of map `map` whose box can touch the uv rectangle [lo, hi] (within the
// map's square): four cells of the level whose cells are as large as the rectangle.
float nearest_caster(uint map, vec2 lo, vec2 hi) {
    float extent = max(hi.x - lo.x, hi.y - lo.y) * float(CASTER_CELLS);
    int level = clamp(int(ceil(log2(max(extent, 1.0)))), 0, CASTER_LEVELS - 1);
    int side = CASTER_CELLS >> level;
    // Where level `level` starts: the sum of (CASTER_CELLS >> i)^2 for i < level.
    uint start = uint(CASTER_CELLS * CASTER_CELLS * 4 - side * side * 4) / 3u;
    ivec2 first = min(ivec2(lo * float(side)), ivec2(side - 1));
    ivec2 last = min(ivec2(hi * float(side)), ivec2(side - 1));
    float nearest = 2.0;
    for (int c = 0; c < 4; ++c) {
        ivec2 cell = mix(first, last, bvec2((c & 1) != 0, (c & 2) != 0));
        nearest = min(nearest, caster_cell(map, start + uint(cell.y * side + cell.x)));
    }
    return nearest;
}

layout(location = 0) out uvec4 out_lookups;
layout(location = 1) out uvec4 out_facing;

// How far from the point's own texel a lookup of map m must find no caster nearer than the
// receiver to say "lit", in texels, for receivers no deeper than `deepest`
// (`light_batch.frag`): a map of one light filters `pcf_radius` texels apart; a cluster's map
// returns "lit" as soon as its blocker search, BLOCKER_SEARCH_REACH of a radius that grows
// with the depth, finds no blocker (its PCF taps, spread wider, are not read then); moments
// are a box of their filter's radius. Plus the texel a tap falls into.
float lookup_reach_texels(GpuShadowMap m, float deepest, float pcf_radius) {
    float reach = pcf_radius;
    if (SHADOW_MOMENTS) {
        reach = moment_filter_radius(m) + 1.0;
    } else if (m.params.y > 0.0) {
        float search = clamp(penumbra_texels_per_depth(m) * deepest, 1.0, MAX_PENUMBRA_TEXELS);
        reach = BLOCKER_SEARCH_REACH * search;
    }
    return reach + 2.0;
}

void main() {
    ivec2 size = textureSize(depth_texture, 0);
    ivec2 origin = ivec2(gl_FragCoord.xy) * int(tiles.tile_side);
    // Bounding boxes of the tile's positions and of its normals.
    vec3 lo = vec3(1e30);
    vec3 hi = vec3(-1e30);
    vec3 normal_lo = vec3(1.0);
    vec3 normal_hi = vec3(-1.0);
    for (uint y = 0u; y < tiles.tile_side; ++y) {
        for (uint x = 0u; x < tiles.tile_side; ++x) {
            ivec2 pixel = origin + ivec2(x, y);
            if (any(greaterThanEqual(pixel, size))) {
                continue;
            }
            float depth = texelFetch(depth_texture, pixel, 0).r;
            if (depth >= 1.0) {
                continue;  // background
            }
            vec3 position = PAPER_LAYOUT
                ? texelFetch(position_texture, pixel, 0).xyz
                : world_position(pixel, depth, vec2(size), frame.inv_view_proj);
            vec3 n = decode_normal(texelFetch(normal_roughness_texture, pixel, 0), PAPER_LAYOUT);
            lo = min(lo, position);
            hi = max(hi, position);
            normal_lo = min(normal_lo, n);
            normal_hi = max(normal_hi, n);
        }
    }
    uvec4 mask = uvec4(0u);
    if (lo.x > hi.x) {
        out_lookups = mask;  // no geometry in the tile
        out_facing = mask;
        return;
    }
    // A position that is not finite (a broken G-buffer) would make the box meaningless: the
    // geometric test then keeps every facing map.
    bool finite_box = !any(isinf(lo)) && !any(isinf(hi)) && !any(isnan(lo)) && !any(isnan(hi));
    // The maps with a light that faces some normal of the box. Conservative for every normal
    // the light batch shades with: a sample's is in the box, and an edge-aware pixel's mean
    // normal, normalised, faces a light only where one of its samples' normals does.
    uint end = tiles.first + tiles.count;
    for (uint i = tiles.first; i < end; ++i) {
        GpuLight light = light_record(lights, i);
        vec3 l = light.direction.xyz;
        float largest_n_dot_l = dot(max(normal_lo * l, normal_hi * l), vec3(1.0));
        if (largest_n_dot_l > 0.0) {
            uint k = uint(light.irradiance.w) - tiles.first_map;
            mask[k >> 5] |= 1u << (k & 31u);
        }
    }
    out_facing = mask;
    // Of those, the maps whose casters can be in front of the tile within the lookup's reach.
    float pcf_radius = float(frame.shadow_filter.x);
    for (uint k = 0u; k < tiles.map_count; ++k) {
        uint bit = 1u << (k & 31u);
        if ((mask[k >> 5] & bit) == 0u) {
            continue;
        }
        GpuShadowMap m = shadow_map_record(shadow_data, tiles.first_map + k);
        // The lookup moves the point along its normal by at most 1.5 of these (`map_visibility`).
        vec3 offset = vec3(m.params.x * frame.shadow.x * 1.5);
        vec3 box_lo = lo - offset;
        vec3 box_hi = hi + offset;
        vec2 uv_lo = vec2(1e30);
        vec2 uv_hi = vec2(-1e30);
        float deepest = -1e30;
        for (int c = 0; c < 8; ++c) {
            // A select, not a blend: exactly the box's coordinates.
            vec3 corner = mix(box_lo, box_hi, bvec3((c & 1) != 0, (c & 2) != 0, (c & 4) != 0));
            vec4 clip = m.view_proj * vec4(corner, 1.0);
            vec3 ndc = clip.xyz / clip.w;
            uv_lo = min(uv_lo, ndc.xy * 0.5 + 0.5);
            uv_hi = max(uv_hi, ndc.xy * 0.5 + 0.5);
            deepest = max(deepest, ndc.z);
        }
        float reach = lookup_reach_texels(m, min(deepest, 1.0), pcf_radius)
            / (frame.shadow.y * m.params.w);
        // The nearest caster where the lookups can read (none off the map's square: there the
        // layer is cleared to the far plane).
        vec2 read_lo = finite_box ? uv_lo - reach : vec2(0.0);
        vec2 read_hi = finite_box ? uv_hi + reach : vec2(0.0);
        bool off_map = any(greaterThan(read_lo, vec2(1.0))) || any(lessThan(read_hi, vec2(0.0)));
        float nearest = off_map ? 2.0 : nearest_caster(tiles.first_map + k, clamp(read_lo, 0.0, 1.0),
                                                       clamp(read_hi, 0.0, 1.0));
        // With a margin of two steps of the maps' 16-bit depth: a stored depth may round half
        // a step nearer than the caster's (and the bias can be 0).
        bool in_front = min(deepest, 1.0) < nearest - 2.0 / 65535.0;
        if (finite_box && in_front) {
            mask[k >> 5] &= ~bit;
        }
    }
    out_lookups = mask;
}
