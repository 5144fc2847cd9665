#version 460
// Fills the G-buffer. Lean layout: base colour + metallic (RGBA8), octahedral normal + roughness
// + specular (RGBA16F), depth, the environment's reflection (RGBA16F, the paper's fourth
// target) and the octahedral facet normal (RG16F); the lighting passes reconstruct positions
// from depth. Paper layout (PAPER_LAYOUT):
// colour + reflectivity, normal + glossiness, environment, position + specular, all RGBA16F.
// A negative specular (SHADOW_CATCHER = -1) marks the shadow-catcher ground.
#include "common.glsl"
#include "frame.glsl"
#include "brdf.glsl"

layout(constant_id = 1) const bool PAPER_LAYOUT = false;
// Whether the draw's surface takes part of its specular lobe from the environment reflection
// (`MeshDraw::reflects_environment`); where it does not, the reflection's code is not in the
// pipeline at all (llvmpipe runs a branch's code for every pixel whichever way it goes: it cost
// a diffuse draw a fifth of its G-buffer time).
layout(constant_id = 2) const bool REFLECTS = true;

layout(set = 0, binding = 0) uniform Frame { FrameData frame; };
layout(set = 0, binding = 1) uniform sampler2D base_color_texture;
layout(set = 0, binding = 2) uniform sampler2D reflected_environment;

layout(push_constant) uniform Material {
    vec4 base_color;
    float roughness;
    float metallic;
    float specular;
    float has_texture;
} material;

layout(location = 0) in vec3 in_normal;
layout(location = 1) in vec2 in_texcoord;
layout(location = 2) in vec3 in_position;
layout(location = 3) in vec3 in_color;

layout(location = 0) out vec4 out_albedo_metallic;
layout(location = 1) out vec4 out_normal_roughness;
layout(location = 2) out vec4 out_reflection;
layout(location = 3) out vec4 out_position_or_facet;   // paper: position; lean: facet normal

vec2 octahedral_encode(vec3 n) {
    n /= abs(n.x) + abs(n.y) + abs(n.z);
    vec2 e = n.xy;
    if (n.z < 0.0) {
        e = (1.0 - abs(n.yx)) * vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
    }
    return e;
}

// The normal of the triangle under the fragment, on the camera's side: the derivatives of the
// interpolated position lie in its plane (a quad's helper fragments interpolate the same
// triangle). A smooth normal turns the shading past a coarse mesh's facets; a ray toward a light
// behind the facet enters the surface at once, which a ray tracer finds and the shadow maps'
// bias hides (`light_batch.frag: hidden_by_facet`).
vec3 facet_normal(vec3 p, vec3 v, vec3 n) {
    vec3 f = cross(dFdxFine(p), dFdyFine(p));
    float len = length(f);
    if (!(len > 0.0)) {
        return n;
    }
    f /= len;
    return dot(f, v) < 0.0 ? -f : f;
}

// The environment reflected by the part of the specular lobe the lights cannot carry
// (`reflection_weight`), from the prefiltered chain (`src/env/glossy.rs`): level k stands for
// alpha = pi 2^k / (2 H). Unshadowed here: the light batches take away the share of it that
// the lights around the mirror direction find hidden (`light_batch.frag`). With
// a ground plane the chain was made from the map black under the horizon except the band the
// objects see past the ground's edge, as the ground hides the rest (and a direct-lighting
// renderer does not count light the ground reflects). The band is what some point of the
// objects sees; what the ground hides from this point `p` is taken away here, the share of a
// lobe of width 2 alpha around the mirror direction (`ground_hidden_share`), of the radiance
// from near its centre (the chain's alpha, `src/env/glossy.rs`).
vec3 environment_reflection(vec3 p, vec3 n, vec3 v, vec3 base, float roughness, float metallic,
                            float specular) {
    float weight = frame_reflection_weight(roughness, frame.reflection, frame.jitter.z);
    vec3 r = reflect(-v, n);
    if (!REFLECTS || weight <= 0.0 || specular < 0.0) {
        return vec3(0.0);
    }
    float alpha = roughness * roughness;
    float lod = clamp(log2(max(2.0 * alpha * frame.reflection.z / PI, 1.0)), 0.0, frame.reflection.y - 1.0);
    vec4 radiance = textureLod(reflected_environment, latlong_uv(r), lod);
    float n_dot_v = max(dot(n, v), 1e-4);
    vec3 albedo = mix(specular * environment_brdf(vec3(0.04), roughness, n_dot_v),
                      environment_brdf(base, roughness, n_dot_v), metallic);
    // The ground hides the lobe's centre (alpha: its share of the radiance), not the tails.
    float unhidden = 1.0 - ground_hidden_share(p, r, 2.0 * alpha, frame.ground) * radiance.a;
    return weight * unhidden * radiance.rgb * albedo;
}

void main() {
    vec3 base = material.base_color.rgb * in_color;
    if (material.has_texture > 0.5) {
        base *= texture(base_color_texture, in_texcoord).rgb;
    }
    vec3 n = normalize(in_normal);
    vec3 v = normalize(frame.camera_pos.xyz - in_position);
    out_albedo_metallic = vec4(base, material.metallic);
    if (PAPER_LAYOUT) {
        out_normal_roughness = vec4(n, 1.0 - material.roughness);
        out_position_or_facet = vec4(in_position, material.specular);
    } else {
        out_normal_roughness = vec4(octahedral_encode(n), material.roughness, material.specular);
        out_position_or_facet = vec4(octahedral_encode(facet_normal(in_position, v, n)), 0.0, 0.0);
    }
    vec3 reflection = environment_reflection(in_position, n, v, base, material.roughness, material.metallic, material.specular);
    out_reflection = vec4(min(finite_or_zero(reflection), vec3(HDR_MAX)), 0.0);
}
