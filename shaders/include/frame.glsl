// Per-frame data shared by every pass (set 0, binding 0 of each pipeline).
struct FrameData {
    mat4 view_proj;
    mat4 inv_view_proj;
    vec4 camera_pos;      // xyz
    vec4 ground;          // x = height, y = 1 when the ground is enabled, z = half its side
    uvec4 shadow_filter;  // x = PCF radius in texels, y = 1: pre-filtered moments, z = lights in all
    vec4 shadow;          // x = normal offset in shadow texels, y = shadow map resolution
    vec4 catcher;         // rgb: unshadowed irradiance of an upward surface, sum E_i max(0, l_i.y)
    vec4 reflection;      // x = angular spacing of the lights (rad), y = environment mip levels,
                          // z = environment map height (texels), w = 1 with the environment
                          // reflection on, 0 when the lights carry every specular lobe
};
