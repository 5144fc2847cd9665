#version 460
// The coverage pass's vertices: the G-buffer's positions under the frame's projection, less an
// accumulated frame's sub-pixel jitter. The jitter moves the samples within their pixels, so
// that their mean converges to the pixel's box filter; the coverage is the share of the pixel
// itself (counted over a footprint moved with the samples, the accumulated mean would be a
// box filter (1 + 1/S) pixels wide at SSAA S).
#include "frame.glsl"

layout(set = 0, binding = 0) uniform Frame { FrameData frame; };

layout(location = 0) in vec3 in_position;   // world space

void main() {
    vec4 clip = frame.view_proj * vec4(in_position, 1.0);
    clip.xy -= frame.jitter.xy * clip.w;
    gl_Position = clip;
}
