#version 460
#include "frame.glsl"

layout(set = 0, binding = 0) uniform Frame { FrameData frame; };

layout(location = 0) in vec3 in_position;   // world space
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_texcoord;
layout(location = 3) in vec3 in_color;      // glTF COLOR_0 (white without one)

layout(location = 0) out vec3 out_normal;
layout(location = 1) out vec2 out_texcoord;
layout(location = 2) out vec3 out_position;
layout(location = 3) out vec3 out_color;

void main() {
    out_normal = in_normal;
    out_texcoord = in_texcoord;
    out_position = in_position;
    out_color = in_color;
    gl_Position = frame.view_proj * vec4(in_position, 1.0);
}
