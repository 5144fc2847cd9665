// Shared constants and the contract's lat-long mapping.
const float PI = 3.14159265358979323846;

// Unit direction (pointing away from the scene) -> lat-long texture coordinate, row 0 = +Y:
// u = atan2(d.x, -d.z) / (2 pi) wrapped into [0,1), v = acos(d.y) / pi.
vec2 latlong_uv(vec3 d) {
    float u = fract(atan(d.x, -d.z) / (2.0 * PI));
    float v = acos(clamp(d.y, -1.0, 1.0)) / PI;
    return vec2(u, v);
}

// The finest level of a mipmapped texture, filtered: textureLod(t, uv, 0.0) by zero
// gradients. Both pick level 0 with the magnification filter, but llvmpipe (Mesa 22.3) takes an
// explicit level as a value per pixel and samples each pixel of a SIMD group on its own. (A
// texture whose sampler clamps the level to 0, every sampler but `linear` in
// `renderer/mod.rs`, is read with plain texture(), which llvmpipe samples fastest.) Measured
// (`tools/ab_view.sh 3`, the default scene's window): the light batch took 0.95x the time with
// the shadow catcher's environment read this way (it runs for every pixel, as a branch does
// there).
vec4 sample_finest(sampler2D t, vec2 uv) {
    return textureGrad(t, uv, vec2(0.0), vec2(0.0));
}

// Largest finite value the fp16 HDR targets can hold; shading results are clamped to it so an
// extreme light never writes +Inf (which a later blur would spread).
const float HDR_MAX = 65000.0;

vec3 finite_or_zero(vec3 c) {
    bvec3 bad = bvec3(isnan(c.x) || isinf(c.x), isnan(c.y) || isinf(c.y), isnan(c.z) || isinf(c.z));
    return mix(c, vec3(0.0), bad);
}

// The lean G-buffer's normal: the octahedral encoding `gbuffer.frag` writes, back to a unit
// vector.
vec3 octahedral_decode(vec2 e) {
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    float t = max(-n.z, 0.0);
    n.xy += vec2(n.x >= 0.0 ? -t : t, n.y >= 0.0 ? -t : t);
    return normalize(n);
}
