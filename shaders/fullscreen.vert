#version 460
// One triangle that covers the viewport; fullscreen passes draw it with 3 vertices, no buffers.
// z = 1 puts it on the far plane, so a depth test against the G-buffer depth selects either
// geometry pixels (GREATER) or background pixels (LESS_OR_EQUAL).
layout(location = 0) out vec2 out_uv;

void main() {
    vec2 uv = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    out_uv = uv;
    gl_Position = vec4(uv * 2.0 - 1.0, 1.0, 1.0);
}
