#version 460
// One direction of the glow's separable Gaussian blur (vertical, then horizontal). The weights
// are divided by their sum, so a constant image stays constant. Taps beyond the border mirror
// back into the image (half-texel symmetric extension): the border reflects the light that
// would scatter out of the frame, which makes the blur's matrix symmetric, so it keeps the
// image's energy too (clamping to the edge texel would lose the energy of the kernel's tails).
layout(set = 0, binding = 0) uniform sampler2D source;
layout(push_constant) uniform Blur {
    ivec2 direction;  // (0, 1) vertical, (1, 0) horizontal
    int radius;       // taps on each side
    float sigma;      // standard deviation in texels
} blur;

layout(location = 0) out vec4 out_radiance;

// x mirrored into [0, n): ... 1 0 | 0 1 ... n-1 | n-1 n-2 ..., for any distance from the image.
// The period is taken off with a float floor, not `%`: llvmpipe divides integers lane by lane,
// and two `%` per tap cost the blur 1.4x its time.
int mirror(int x, int n) {
    float period = float(2 * n);
    int m = x - 2 * n * int(floor(float(x) / period));
    return m < n ? m : 2 * n - 1 - m;
}

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    ivec2 size = textureSize(source, 0);
    int axis = blur.direction.x != 0 ? 0 : 1;
    vec3 sum = vec3(0.0);
    float weight_sum = 0.0;
    // The weights exp(-i^2 / (2 sigma^2)) by their ratios, two products a tap instead of an
    // exp: w(i + 1) = w(i) * step(i), step(i + 1) = step(i) * c.
    float c = exp(-1.0 / (blur.sigma * blur.sigma));
    float w = exp(-0.5 * float(blur.radius * blur.radius) / (blur.sigma * blur.sigma));
    float step = exp((2.0 * float(blur.radius) - 1.0) / (2.0 * blur.sigma * blur.sigma));
    for (int i = -blur.radius; i <= blur.radius; ++i, w *= step, step *= c) {
        ivec2 tap = pixel;
        tap[axis] = mirror(pixel[axis] + i, size[axis]);
        sum += w * texelFetch(source, tap, 0).rgb;
        weight_sum += w;
    }
    out_radiance = vec4(sum / weight_sum, 0.0);
}
