// One extracted light as the light-batch and shadow passes see it (std430).
struct GpuLight {
    vec4 direction;   // xyz: unit vector toward the light; w: 1 if below the horizon of a ground
    vec4 irradiance;  // rgb: E_i, the light's integral of radiance; w: index of its shadow map
};

// One shadow map, shared by a cluster of nearby lights (`src/shadows/`).
struct GpuShadowMap {
    mat4 view_proj;   // world -> the map's orthographic clip space, depth in [0,1]
    vec4 direction;   // xyz: the cluster's mean direction toward its lights
    vec4 params;      // x: texel size (m); y: tan of the cluster's RMS angular spread (0: one
                      // light); z: metres between depth 0 and depth 1; w: the share of its
                      // layer's side the map renders into, [0, w)^2 (`src/shadows/lod.rs`)
};
