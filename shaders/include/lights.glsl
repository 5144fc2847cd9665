// One extracted light as the light-batch and shadow passes see it (std430).
struct GpuLight {
    vec4 direction;        // xyz: unit vector toward the light; w: 1 if the ground hides it
    vec4 irradiance;       // rgb: E_i, the light's integral of radiance; w: shadow texel size (m)
    mat4 shadow_view_proj; // world -> the light's orthographic shadow clip space, depth in [0,1]
};
