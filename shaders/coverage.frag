#version 460
// The coverage pass: 1 in every sample of the coverage image (COVERAGE_RATE x COVERAGE_RATE
// per output pixel) that a triangle of the G-buffer's meshes covers, 0 (the clear) in the
// background. `coverage_resolve.frag` counts them per pixel.

layout(location = 0) out float out_covered;

void main() {
    out_covered = 1.0;
}
