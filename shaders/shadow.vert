#version 460
// Depth-only rendering of one light batch's shadow maps at once: instance i draws the scene for
// shadow map first_map + i into layer i of the batch's shadow-map array (gl_Layer from the
// vertex shader, Vulkan 1.2 shaderOutputLayer).
#extension GL_ARB_shader_viewport_layer_array : require
#include "lights.glsl"

layout(set = 0, binding = 0) uniform usamplerBuffer shadow_maps;   // GpuShadowMap records
layout(push_constant) uniform Batch { uint first_map; } batch;

layout(location = 0) in vec3 in_position;   // world space

void main() {
    gl_Layer = gl_InstanceIndex;
    GpuShadowMap map = shadow_map_record(shadow_maps, batch.first_map + uint(gl_InstanceIndex));
    vec4 clip = map.view_proj * vec4(in_position, 1.0);
    // A map of lower resolution renders into the corner [0, scale)^2 of its layer.
    clip.xy = (clip.xy + clip.w) * map.params.w - clip.w;
    gl_Position = clip;
}
