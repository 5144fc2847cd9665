#version 460
// Coverage resolve: where the scene's outline crosses an output pixel, its S x S shaded samples
// (the G-buffer's; S = 1 without supersampling) say which share of the pixel the geometry
// covers only in steps of 1 / S^2, and a sliver thinner than a sample spacing not at all. The
// reference is the pixel's area integral (the contract's box filter), so every such pixel is
// off by up to its whole contrast against the background: against a dark background or at the
// horizon, the largest per-pixel errors of the image. This pass takes the geometry's share c
// from the coverage image (COVERAGE_RATE^2 samples per pixel, `coverage.frag`) and writes
//
//     c * G + (1 - c) * B
//
// with G and B the mean radiance of the pixel's geometry and background samples. A pixel that
// has samples of only one kind borrows the other's radiance from the darkest of its eight
// neighbours that has it (a pixel of that kind alone: its value; a mixed one: its mean of that
// kind); with no such neighbour it keeps its box filter. Outlines between two surfaces are
// left to the samples (telling the surfaces apart would need more than a depth per sample).
#include "post.glsl"

layout(set = 0, binding = 0) uniform sampler2D resolved;       // output size: the box filter
layout(set = 0, binding = 1) uniform sampler2D samples;        // S x the output: each sample
layout(set = 0, binding = 2) uniform sampler2D sample_depth;   // S x: G-buffer depth, 1 = none
layout(set = 0, binding = 3) uniform sampler2D coverage;       // rate x: 1 = covered
layout(set = 0, binding = 4) uniform sampler2D albedo_metallic_texture;   // S x: the G-buffer's
layout(set = 0, binding = 5) uniform sampler2D normal_roughness_texture;

layout(constant_id = 2) const bool PAPER_LAYOUT = false;

layout(constant_id = 0) const uint SSAA = 1;            // S
layout(constant_id = 1) const uint COVERAGE_RATE = 4;   // coverage samples per pixel and axis

layout(location = 0) out vec4 out_radiance;

// A metal whose lobe is this sharp or sharper lends no radiance to a sliver of geometry: its
// radiance turns with its normal, which turns fastest at the outline, so its neighbour does
// not stand for the sliver (on the chrome spot, a bright rim beside the background lent its
// 6.3 to a sliver whose reference is 0.03). Measured (relMSE of the chrome spot against its
// reference, 64 lights): 0.0267 without coverage, 0.0378 with every lender, 0.0238 without
// sharp metals'. Of the lenders, the darkest: where they disagree the sliver is more often
// like the darker (with their mean, the chrome spot's relMSE was 3.6 and the bridge's metal
// spot's 0.0066 against 0.0057).
const float SHARPEST_LENDING_ROUGHNESS = 0.3;

// Whether a sample of pixel `pixel` is such a metal.
bool sharp_reflector(ivec2 pixel) {
    int s = int(SSAA);
    bool sharp = false;
    for (int y = 0; y < s; ++y) {
        for (int x = 0; x < s; ++x) {
            ivec2 q = pixel * s + ivec2(x, y);
            float metallic = texelFetch(albedo_metallic_texture, q, 0).a;
            vec4 normal_roughness = texelFetch(normal_roughness_texture, q, 0);
            float roughness = PAPER_LAYOUT ? 1.0 - normal_roughness.w : normal_roughness.z;
            sharp = sharp || (texelFetch(sample_depth, q, 0).r < 1.0 && metallic >= 0.5
                              && roughness < SHARPEST_LENDING_ROUGHNESS);
        }
    }
    return sharp;
}

// The samples of output pixel `pixel`: their number of geometry samples, and the sums of the
// geometry and the background samples' radiance.
struct Kinds {
    uint geometry;
    vec3 geometry_sum;
    vec3 background_sum;
};

Kinds kinds_of(ivec2 pixel) {
    int s = int(SSAA);
    Kinds k = Kinds(0u, vec3(0.0), vec3(0.0));
    for (int y = 0; y < s; ++y) {
        for (int x = 0; x < s; ++x) {
            ivec2 q = pixel * s + ivec2(x, y);
            vec3 radiance = sanitize_hdr(texelFetch(samples, q, 0).rgb);
            if (texelFetch(sample_depth, q, 0).r < 1.0) {
                k.geometry += 1u;
                k.geometry_sum += radiance;
            } else {
                k.background_sum += radiance;
            }
        }
    }
    return k;
}

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec3 box = sanitize_hdr(texelFetch(resolved, pixel, 0).rgb);
    int rate = int(COVERAGE_RATE);
    float covered = 0.0;
    for (int y = 0; y < rate; ++y) {
        for (int x = 0; x < rate; ++x) {
            covered += texelFetch(coverage, pixel * rate + ivec2(x, y), 0).r;
        }
    }
    float c = covered / float(rate * rate);
    uint all_samples = SSAA * SSAA;
    Kinds own = kinds_of(pixel);
    float sampled = float(own.geometry) / float(all_samples);
    // A pixel of one kind is its box filter (a flat pixel of edge-aware supersampling has its
    // shading there, not in `samples`); a mixed one has every sample shaded.
    vec3 geometry = own.geometry == all_samples ? box : own.geometry_sum / float(max(own.geometry, 1u));
    vec3 background = own.geometry == 0u ? box
                                         : own.background_sum / float(max(all_samples - own.geometry, 1u));
    bool need_geometry = own.geometry == 0u && c > 0.0;
    bool need_background = own.geometry == all_samples && c < 1.0;
    // The eight neighbours, only for the few pixels that need them: a loop that no pixel of a
    // group enters is skipped (llvmpipe runs an if's code for every pixel of the group).
    uint neighbours = (need_geometry || need_background) ? 9u : 0u;
    ivec2 size = textureSize(resolved, 0);
    vec3 borrowed = vec3(0.0);
    float darkest = 1e30;
    for (uint i = 0u; i < neighbours; ++i) {
        ivec2 n = pixel + ivec2(int(i % 3u) - 1, int(i / 3u) - 1);
        if (i == 4u || any(lessThan(n, ivec2(0))) || any(greaterThanEqual(n, size))) {
            continue;
        }
        Kinds k = kinds_of(n);
        uint wanted = need_geometry ? k.geometry : all_samples - k.geometry;
        if (wanted == 0u || (need_geometry && sharp_reflector(n))) {
            continue;
        }
        // A neighbour of the one kind: its box filter; a mixed one: its mean of that kind.
        vec3 lent = wanted == all_samples
            ? sanitize_hdr(texelFetch(resolved, n, 0).rgb)
            : (need_geometry ? k.geometry_sum : k.background_sum) / float(wanted);
        float luminance = dot(lent, vec3(0.2126, 0.7152, 0.0722));
        if (luminance < darkest) {
            darkest = luminance;
            borrowed = lent;
        }
    }
    if (darkest < 1e30) {
        if (need_geometry) {
            geometry = borrowed;
        } else {
            background = borrowed;
        }
    } else if (need_geometry || need_background) {
        c = sampled;  // nothing to borrow: the box filter stays
    }
    vec3 radiance = c == sampled ? box : c * geometry + (1.0 - c) * background;
    out_radiance = vec4(radiance, 0.0);
}
