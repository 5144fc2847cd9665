// Per-frame data shared by every pass (set 0, binding 0 of each pipeline).
struct FrameData {
    mat4 view_proj;
    mat4 inv_view_proj;
    vec4 camera_pos;      // xyz
    vec4 ground;          // x = height, y = 1 when the ground is enabled, z = half its side
    uvec4 shadow_filter;  // x = PCF radius in texels, y = 1: pre-filtered moments, z = lights in all
    vec4 shadow;          // x = normal offset in shadow texels, y = shadow map resolution,
                          // z = 1: a light behind the facet under a sample is hidden from it
    vec4 catcher;         // rgb: unshadowed irradiance of an upward surface, sum E_i max(0, l_i.y)
    vec4 reflection;      // x = angular spacing of the lights (rad), y = environment mip levels,
                          // z = environment map height (texels), w = 1 with the environment
                          // reflection on, 0 when the lights carry every specular lobe
    vec4 jitter;          // xy: the translation in NDC that view_proj carries (an accumulated
                          // frame's sub-pixel jitter), z: which frame of the mean it is
};

// The ground's square (`ground`: FrameData.ground) under the azimuth of direction `d` from
// `p`, as elevations (radians, negative): a ray from `p` of that azimuth meets the square
// exactly when its elevation lies in [x, y] (x = y = 0: never, as for a point under the
// ground or an azimuth that misses the square). A direct-lighting renderer counts no light
// the ground reflects, so the ground hides whatever lies there.
vec2 ground_elevations(vec3 p, vec3 d, vec4 ground) {
    float height = p.y - ground.x;
    if (ground.y < 0.5 || height < -1e-4) {
        return vec2(0.0);
    }
    // Straight down, any azimuth gives the same answer.
    float horizontal = length(d.xz);
    vec2 along = horizontal > 1e-6 ? d.xz / horizontal : vec2(1.0, 0.0);
    // Where the ray's horizontal path enters and leaves the square (slab test).
    vec2 inverse = 1.0 / mix(vec2(1e-9), along, greaterThan(abs(along), vec2(1e-9)));
    vec2 t0 = (-vec2(ground.z) - p.xz) * inverse;
    vec2 t1 = (vec2(ground.z) - p.xz) * inverse;
    float enter = max(max(min(t0.x, t1.x), min(t0.y, t1.y)), 0.0);
    float leave = min(max(t0.x, t1.x), max(t0.y, t1.y));
    if (leave <= enter) {
        return vec2(0.0);
    }
    height = max(height, 1e-6);  // atan(0, 0) is undefined
    return vec2(-atan(height, enter), -atan(height, leave));
}

// Whether the ground hides direction `d` from `p`: the ray meets the ground's square (the
// zero-width case of `ground_hidden_share`, as a hit test: the lights ask it per pixel).
bool ground_hides(vec3 p, vec3 d, vec4 ground) {
    if (ground.y < 0.5 || d.y >= 0.0 || p.y < ground.x - 1e-4) {
        return false;
    }
    vec2 hit = p.xz + d.xz * ((p.y - ground.x) / -d.y);
    return all(lessThanEqual(abs(hit), vec2(ground.z)));
}

// The share of a lobe of angular half-width `width` around direction `d` that the ground
// hides from `p`: the elevations of `ground_elevations`, each edge blurred over the lobe.
float ground_hidden_share(vec3 p, vec3 d, float width, vec4 ground) {
    vec2 hidden = ground_elevations(p, d, ground);
    if (hidden.x >= hidden.y) {
        return 0.0;
    }
    float elevation = asin(clamp(d.y, -1.0, 1.0));
    float w = max(width, 1e-3);
    return clamp((elevation - hidden.x) / (2.0 * w) + 0.5, 0.0, 1.0)
         * clamp((hidden.y - elevation) / (2.0 * w) + 0.5, 0.0, 1.0);
}
