#version 460
// One direction of the glow's separable Gaussian blur (vertical, then horizontal). The weights
// are divided by their sum, so a constant image stays constant; taps beyond the border repeat
// the edge texel.
layout(set = 0, binding = 0) uniform sampler2D source;
layout(push_constant) uniform Blur {
    ivec2 direction;  // (0, 1) vertical, (1, 0) horizontal
    int radius;       // taps on each side
    float sigma;      // standard deviation in texels
} blur;

layout(location = 0) out vec4 out_radiance;

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    ivec2 last = textureSize(source, 0) - 1;
    vec3 sum = vec3(0.0);
    float weight_sum = 0.0;
    for (int i = -blur.radius; i <= blur.radius; ++i) {
        float w = exp(-0.5 * float(i * i) / (blur.sigma * blur.sigma));
        sum += w * texelFetch(source, clamp(pixel + i * blur.direction, ivec2(0), last), 0).rgb;
        weight_sum += w;
    }
    out_radiance = vec4(sum / weight_sum, 0.0);
}
