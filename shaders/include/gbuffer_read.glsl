// Reading the G-buffer back (`gbuffer.frag` writes it), shared by the passes that shade from it.

// The world position of the sample at `pixel` of a G-buffer of `size` samples, from its depth.
vec3 world_position(ivec2 pixel, float depth, vec2 size, mat4 inv_view_proj) {
    vec2 ndc_xy = (vec2(pixel) + 0.5) / size * 2.0 - 1.0;
    vec4 world = inv_view_proj * vec4(ndc_xy, depth, 1.0);
    return world.xyz / world.w;
}

// The unit normal of a normal_roughness texel: the lean layout's octahedral encoding, or the
// paper layout's vector.
vec3 decode_normal(vec4 normal_roughness, bool paper_layout) {
    return paper_layout ? normalize(normal_roughness.xyz) : octahedral_decode(normal_roughness.xy);
}
