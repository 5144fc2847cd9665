#version 460
// The environment, added once and never lit again (the paper's fourth G-buffer target): the
// map itself behind the scene where the G-buffer holds no geometry, and elsewhere the
// environment's reflection in glossy surfaces that the G-buffer pass computed. It is the first
// writer of the HDR target; the light batches add to it.
#include "common.glsl"
#include "frame.glsl"

layout(set = 0, binding = 0) uniform Frame { FrameData frame; };
layout(set = 0, binding = 1) uniform sampler2D environment;
layout(set = 0, binding = 2) uniform sampler2D depth_texture;
layout(set = 0, binding = 3) uniform sampler2D reflection_texture;

layout(location = 0) in vec2 in_uv;
layout(location = 0) out vec4 out_radiance;

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec3 radiance;
    if (texelFetch(depth_texture, pixel, 0).r < 1.0) {
        radiance = texelFetch(reflection_texture, pixel, 0).rgb;
    } else {
        vec4 far_point = frame.inv_view_proj * vec4(in_uv * 2.0 - 1.0, 1.0, 1.0);
        vec3 dir = normalize(far_point.xyz / far_point.w - frame.camera_pos.xyz);
        radiance = sample_finest(environment, latlong_uv(dir)).rgb;
    }
    out_radiance = vec4(min(finite_or_zero(radiance), vec3(HDR_MAX)), 0.0);
}
