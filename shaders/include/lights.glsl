// One extracted light as the light-batch and shadow passes see it (`GpuLight` in
// `src/passes/mod.rs`, 32 bytes).
struct GpuLight {
    vec4 direction;   // xyz: unit vector toward the light; w: its spread (the RMS angle of the
                      // radiance it stands for), or -1 - spread if below the horizon of a
                      // ground (`light_below_horizon`, `light_spread`)
    vec4 irradiance;  // rgb: E_i, the light's integral of radiance; w: index of its shadow map
};

// One shadow map, shared by a cluster of nearby lights (`src/shadows/`). Its record in the
// texel buffer has one texel more, which only the light batch reads
// (`map_upward_irradiance`).
struct GpuShadowMap {
    mat4 view_proj;   // world -> the map's orthographic clip space, depth in [0,1]
    vec4 direction;   // xyz: the cluster's mean direction toward its lights; w: 0 (unused)
    vec4 params;      // x: texel size (m); y: tan of the cluster's RMS angular spread (0: one
                      // light); z: metres between depth 0 and depth 1; w: the share of its
                      // layer's side the map renders into, [0, w)^2 (`src/shadows/lod.rs`)
    uvec4 lights;     // x: the map's first light, y: its number of lights
};

// The records are read from texel buffers of four 32-bit words per texel (RGBA32UI,
// `src/vk/memory.rs: TexelBuffer`): llvmpipe loads a storage buffer lane by lane and word by
// word, where a texel fetch is one gather.
vec4 record_texel(usamplerBuffer records, uint texel) {
    return uintBitsToFloat(texelFetch(records, int(texel)));
}

// Light i of `records` (two texels each).
GpuLight light_record(usamplerBuffer records, uint i) {
    GpuLight light;
    light.direction = record_texel(records, 2u * i);
    light.irradiance = record_texel(records, 2u * i + 1u);
    return light;
}

// Whether a ground's horizon is above the light (see GpuLight.direction.w).
bool light_below_horizon(GpuLight light) {
    return light.direction.w < 0.0;
}

// The RMS angle of the radiance the light stands for around its direction.
float light_spread(GpuLight light) {
    return light_below_horizon(light) ? -1.0 - light.direction.w : light.direction.w;
}

// Texels of a map's record (`GpuShadowMap` in `src/passes/mod.rs`).
const uint SHADOW_MAP_TEXELS = 7u;

// Shadow map `map` of `records`. The record holds the first three rows of the projection:
// an orthographic one's last row is (0, 0, 0, 1), so clip.w is 1 and the compiler folds it
// away (one texel fewer per lookup: the light batch took 0.97x the time).
GpuShadowMap shadow_map_record(usamplerBuffer records, uint map) {
    uint at = SHADOW_MAP_TEXELS * map;
    GpuShadowMap m;
    m.view_proj = transpose(mat4(record_texel(records, at), record_texel(records, at + 1u),
                                 record_texel(records, at + 2u), vec4(0.0, 0.0, 0.0, 1.0)));
    m.direction = record_texel(records, at + 3u);
    m.params = record_texel(records, at + 4u);
    m.lights = texelFetch(records, int(at + 5u));
    return m;
}

// rgb: what map `map`'s lights give an upward-facing surface unshadowed, sum E_i max(l_i.y, 0)
// over its whole run of lights (the record's last texel).
vec3 map_upward_irradiance(usamplerBuffer records, uint map) {
    return record_texel(records, SHADOW_MAP_TEXELS * map + 6u).rgb;
}

// Widest penumbra filtered, in texels (a bound on the taps' spacing, not on their count).
const float MAX_PENUMBRA_TEXELS = 16.0;
// Where the blocker search of a cluster's map taps, as a share of the search radius.
const float BLOCKER_SEARCH_REACH = 0.7;
// Tap spacing of a shared map per unit of tan(spread) x blocker distance. Measured against the
// references (256 lights on 32 maps, relMSE against 256 maps): 0 (the hard shadow of the mean
// direction) +26% sunrise, +12% forest, +21% lobby; 0.3 +5%, +3%, +13%; 0.5 +8%, +5%, +15%;
// 1.0 +29%, +30%, +30%.
const float PENUMBRA_SCALE = 0.3;

// Texels of penumbra per unit of depth between blocker and receiver, for map m's cluster.
float penumbra_texels_per_depth(GpuShadowMap m) {
    return PENUMBRA_SCALE * m.params.y * m.params.z / m.params.x;
}

// Pre-filtered maps (`--shadow-filter moments`) are filtered once, so they cannot follow each
// pixel's blocker distance: a cluster's map is filtered to its penumbra at this depth between
// blocker and receiver (a share of the map's depth range), a map of one light by one texel.
// Measured (64 lights, relMSE on studio / sunrise / bunny): 0.003 and 0.01 0.0144 / 0.0029 /
// 0.0049, 0.03 0.0145 / 0.0039 / 0.0051, 0.1 0.0155 / 0.0058 / 0.0086 (PCF: 0.0129 / 0.0023
// / 0.0044).
const float MOMENT_BLOCKER_DEPTH = 0.01;

// Half-width in texels of map m's box filter of moments.
float moment_filter_radius(GpuShadowMap m) {
    if (m.params.y <= 0.0) {
        return 1.0;
    }
    return floor(clamp(penumbra_texels_per_depth(m) * MOMENT_BLOCKER_DEPTH, 1.0,
                       MAX_PENUMBRA_TEXELS));
}
