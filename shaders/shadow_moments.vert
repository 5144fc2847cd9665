#version 460
// The fullscreen triangle of `fullscreen.vert`, once per layer of a layered target: instance i
// covers layer i (gl_Layer from the vertex shader, Vulkan 1.2 shaderOutputLayer), shrunk to the
// corner [0, scale)^2 that the layer's map was rendered into (`shadow.vert`), so that a map of
// lower resolution costs its own texels only.
#extension GL_ARB_shader_viewport_layer_array : require
#include "lights.glsl"

layout(set = 0, binding = 1) uniform usamplerBuffer shadow_data;   // GpuShadowMap records
layout(push_constant) uniform Maps { uint first_map; } maps;

layout(location = 0) flat out int out_layer;

void main() {
    vec2 uv = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    float scale = shadow_map_record(shadow_data, maps.first_map + gl_InstanceIndex).params.w;
    gl_Layer = gl_InstanceIndex;
    out_layer = gl_InstanceIndex;
    gl_Position = vec4(uv * 2.0 * scale - 1.0, 0.0, 1.0);
}
