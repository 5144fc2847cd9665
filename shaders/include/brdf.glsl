// The contract's material model: Lambertian diffuse base_color*(1-metallic)/pi plus GGX
// (Trowbridge-Reitz) specular, alpha = roughness^2, Smith height-correlated visibility, Schlick
// Fresnel with F0 = mix(0.04, base_color, metallic). The dielectric layer's Fresnel is scaled
// by `specular` (as in KHR_materials_specular), so specular = 0 is purely Lambertian.

float ggx_distribution(float n_dot_h, float alpha) {
    float a2 = alpha * alpha;
    float d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// Height-correlated Smith visibility V = G / (4 n.l n.v).
float smith_visibility(float n_dot_l, float n_dot_v, float alpha) {
    float a2 = alpha * alpha;
    float gv = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
    float gl = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
    return 0.5 / max(gv + gl, 1e-7);
}

// (1 - v.h)^5 by multiplications: llvmpipe turns pow() into exp2(log2()) polynomials, and the
// light batch evaluates this twice per light and pixel (the light batches took 0.9x the time).
vec3 fresnel_schlick(vec3 f0, float v_dot_h) {
    float m = 1.0 - v_dot_h;
    float m2 = m * m;
    return f0 + (1.0 - f0) * (m2 * m2 * m);
}

struct Surface {
    vec3 position;
    vec3 normal;
    // The plane of the triangle under the sample (the shading normal where the G-buffer keeps
    // none): a light behind it is hidden by the surface itself.
    vec3 facet_normal;
    vec3 base_color;
    float roughness;
    float metallic;
    float specular;
    // Share of the specular lobe the lights carry; the rest is the environment reflection.
    float light_specular;
};

// N lights cannot draw a lobe much narrower than their spacing: a mirror would show N dots.
// The environment reflection takes over the specular lobe while its reflected width (about 4
// alpha radians across) is under half the lights' angular spacing, and hands it back once it
// is the spacing (the lights widen each lobe by their own spread, `LOBE_WIDENING`, which is
// what lets them carry lobes this narrow). Measured against the references, SSAA 2, relMSE
// of chrome (alpha 0.04) at 64 / 256 lights (spacing 0.31 / 0.157): lights only 0.067 /
// 0.0147, the reflection 0.0202 / 0.0195, this hand-over 0.0202 / 0.0143 (at twice these
// widths, the hand-over before the lights had a spread: 0.0202 / 0.0195).
float reflection_weight(float roughness, float light_spacing) {
    float alpha = roughness * roughness;
    return 1.0 - smoothstep(0.125 * light_spacing, 0.25 * light_spacing, alpha);
}

// Light samples in a lobe, over the frames of a mean, at which the lights' noise in it is
// about the reflection's own error (its prefiltered lobe assumes n = v = r and has no
// visibility of its own; the lights' mean converges to the exact answer). Measured on the
// chrome reference (64 lights, a plain render's mean of 64 frames): relMSE 0.0057 / 0.0052 /
// 0.0059 at 8 / 16 / 32, 0.0100 with the reflection's share kept whole.
const float LOBE_SAMPLES_BALANCE = 16.0;

// The share of this frame's specular lobe that the environment reflection carries. A single
// frame (and frame 0 of a mean) hands over as `reflection_weight` says. In a mean, each later
// frame draws its lights anew, so over the K - 1 frames after the first about (K - 1) 4 pi
// alpha^2 / spacing^2 of them fall in a lobe (its reflected width is about 2 alpha), and the
// mean of K frames gives the reflection W(K) = w / (1 + (K - 1) a), a = 4 pi alpha^2 /
// (spacing^2 LOBE_SAMPLES_BALANCE), and the lights, unbiased, the rest: frame k (K = k + 1)
// takes K W(K) - (K - 1) W(K - 1), so that a mean that stops at any frame holds W of its frame
// count. `reflection` and `frame_index`: the frame data's `reflection` and `jitter.z`.
float frame_reflection_weight(float roughness, vec4 reflection, float frame_index) {
    float spacing = reflection.x;
    float w = reflection_weight(roughness, spacing) * reflection.w;
    float k = frame_index;
    if (k < 1.0 || w <= 0.0) {
        return w;
    }
    float alpha = roughness * roughness;
    float a = 4.0 * PI * alpha * alpha / (spacing * spacing * LOBE_SAMPLES_BALANCE);
    return w * (1.0 - a) / ((1.0 + k * a) * (1.0 + (k - 1.0) * a));
}

// Directional albedo of the GGX lobe, F0 * A + B (Karis 2014's fit of the split-sum table).
vec3 environment_brdf(vec3 f0, float roughness, float n_dot_v) {
    const vec4 c0 = vec4(-1.0, -0.0275, -0.572, 0.022);
    const vec4 c1 = vec4(1.0, 0.0425, 1.04, -0.04);
    vec4 r = roughness * c0 + c1;
    float a004 = min(r.x * r.x, exp2(-9.28 * n_dot_v)) * r.x + r.y;
    vec2 ab = vec2(-1.04, 1.04) * a004 + r.zw;
    return f0 * ab.x + ab.y;
}

// A light stands for radiance spread around its direction (`light_spread`, an RMS angle
// sigma); a lobe narrower than that would draw the whole region as one point. Its GGX
// distribution is therefore widened as if convolved with the spread: alpha^2 + LOBE_WIDENING
// sigma^2 (1/4 for Gaussians, as the half vector turns half as far as l). Measured (64
// lights, SSAA 2, relMSE on metal / lobby / bunny; copper within 1%): no widening 0.0092 /
// 0.00163 / 0.00163; 1/4 0.0044 / 0.00155 / 0.00160; 1/2 0.0036 / 0.00152 / 0.00157; 1
// 0.0039 / 0.00156 / 0.00166.
const float LOBE_WIDENING = 0.5;

// f_r(l, v) * (n . l): the contribution of unit irradiance from direction l, spread over an
// RMS angle `spread` around it.
vec3 shade_direction(Surface s, vec3 v, vec3 l, float spread) {
    float n_dot_l = dot(s.normal, l);
    if (n_dot_l <= 0.0) {
        return vec3(0.0);
    }
    vec3 diffuse = s.base_color * (1.0 - s.metallic) / PI;
    float n_dot_v = max(dot(s.normal, v), 1e-4);
    vec3 h = normalize(l + v);
    // alpha is kept above 1e-3 so that a mirror does not turn a directional light into a
    // division by zero; such surfaces get their sharp reflection from the environment instead.
    float alpha = max(s.roughness * s.roughness, 1e-3);
    float v_dot_h = max(dot(v, h), 0.0);
    vec3 fresnel = mix(s.specular * fresnel_schlick(vec3(0.04), v_dot_h),
                       fresnel_schlick(s.base_color, v_dot_h), s.metallic);
    float lobe_alpha = sqrt(alpha * alpha + LOBE_WIDENING * spread * spread);
    vec3 specular = ggx_distribution(max(dot(s.normal, h), 0.0), lobe_alpha)
        * smith_visibility(n_dot_l, n_dot_v, alpha) * fresnel * s.light_specular;
    return (diffuse + specular) * n_dot_l;
}
