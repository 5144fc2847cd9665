#version 460
// The environment behind the scene: drawn only where the G-buffer holds no geometry (the pass
// depth-tests its far-plane triangle LESS_OR_EQUAL against the cleared depth) and never lit.
#include "common.glsl"
#include "frame.glsl"

layout(set = 0, binding = 0) uniform Frame { FrameData frame; };
layout(set = 0, binding = 1) uniform sampler2D environment;

layout(location = 0) in vec2 in_uv;
layout(location = 0) out vec4 out_radiance;

void main() {
    vec4 far_point = frame.inv_view_proj * vec4(in_uv * 2.0 - 1.0, 1.0, 1.0);
    vec3 dir = normalize(far_point.xyz / far_point.w - frame.camera_pos.xyz);
    vec3 radiance = textureLod(environment, latlong_uv(dir), 0.0).rgb;
    out_radiance = vec4(min(finite_or_zero(radiance), vec3(HDR_MAX)), 0.0);
}
