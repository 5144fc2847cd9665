#version 460
// Progressive refinement: this frame's HDR image into the running mean of the still frames.
// The pipeline blends `w src + (1 - w) dst` with w = 1 / (frames so far + 1) (blend constants),
// so the fp32 target always holds the mean, and every later pass reads it as the frame's image.
#include "post.glsl"

layout(set = 0, binding = 0) uniform sampler2D frame_hdr;

layout(location = 0) out vec4 out_mean;

void main() {
    out_mean = vec4(sanitize_hdr(texelFetch(frame_hdr, ivec2(gl_FragCoord.xy), 0).rgb), 1.0);
}
