// The input guard of every post-processing pass that reads the scene's HDR image.
#include "common.glsl"

// NaN -> 0 (no value to keep), negative -> 0 (radiance is never negative), and +Inf or anything
// above HDR_MAX -> HDR_MAX: an overflow means "very bright", so clamping keeps a sun white
// instead of punching a black hole into it. A single NaN or Inf would otherwise spread through
// the box filter and the glow blur into a black or white square.
vec3 sanitize_hdr(vec3 c) {
    return clamp(mix(c, vec3(0.0), isnan(c)), vec3(0.0), vec3(HDR_MAX));
}
