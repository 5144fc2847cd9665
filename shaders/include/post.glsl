// Shared code of the post-processing passes (resolve, glow, vignette, tone mapping).
#include "common.glsl"

// The input guard of every pass that reads the scene's HDR image:
// NaN -> 0 (no value to keep), negative -> 0 (radiance is never negative), and +Inf or anything
// above HDR_MAX -> HDR_MAX: an overflow means "very bright", so clamping keeps a sun white
// instead of punching a black hole into it. A single NaN or Inf would otherwise spread through
// the box filter and the glow blur into a black or white square.
vec3 sanitize_hdr(vec3 c) {
    return clamp(mix(c, vec3(0.0), isnan(c)), vec3(0.0), vec3(HDR_MAX));
}

// Darkest luminance automatic exposure sees, so that a black pixel counts as very dark instead
// of pulling the log-average to -inf.
const float LUMINANCE_FLOOR = 1e-4;

// log(Y / LUMINANCE_FLOOR) of a sanitised colour (Rec. 709 luminance Y): never negative, so the
// box filters that average it keep it through their own guard. The log-average luminance is
// LUMINANCE_FLOOR * exp(mean of this).
float log_luminance(vec3 c) {
    return log(max(dot(c, vec3(0.2126, 0.7152, 0.0722)), LUMINANCE_FLOOR) / LUMINANCE_FLOOR);
}
