#version 460
// One light-batch pass: shades lights [first, first + count) for every geometry pixel of the
// G-buffer and adds the result into the HDR target (additive blending). Background pixels never
// get here: the pass depth-tests its far-plane triangle against the G-buffer depth.
#include "common.glsl"
#include "frame.glsl"
#include "brdf.glsl"
#include "lights.glsl"

layout(constant_id = 0) const bool SHADOWS = true;
layout(constant_id = 1) const bool PAPER_LAYOUT = false;

layout(set = 0, binding = 0) uniform Frame { FrameData frame; };
layout(set = 0, binding = 1) uniform sampler2D depth_texture;
layout(set = 0, binding = 2) uniform sampler2D albedo_metallic_texture;
layout(set = 0, binding = 3) uniform sampler2D normal_roughness_texture;
layout(set = 0, binding = 4) uniform sampler2DArrayShadow shadow_maps;
layout(std430, set = 0, binding = 5) readonly buffer Lights { GpuLight lights[]; };
layout(set = 0, binding = 6) uniform sampler2D environment;
layout(set = 0, binding = 7) uniform sampler2D position_texture;   // paper layout only

layout(push_constant) uniform Batch { uint first; uint count; } batch;

layout(location = 0) out vec4 out_radiance;

vec3 octahedral_decode(vec2 e) {
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    float t = max(-n.z, 0.0);
    n.xy += vec2(n.x >= 0.0 ? -t : t, n.y >= 0.0 ? -t : t);
    return normalize(n);
}

// Fraction of light `index` that reaches `p`: percentage-closer filtering with explicit
// (2r+1)^2 comparison taps (lavapipe cannot linearly filter depth formats).
float visibility(uint index, vec3 p, vec3 n) {
    GpuLight light = lights[index];
    if (light.direction.w > 0.5 && p.y >= frame.ground.x - 1e-4) {
        return 0.0;
    }
    if (!SHADOWS) {
        return 1.0;
    }
    vec3 l = light.direction.xyz;
    // Normal offset grows as the surface turns away from the light (where acne starts).
    float slope = 1.0 - clamp(dot(n, l), 0.0, 1.0);
    vec3 offset_p = p + n * (light.irradiance.w * frame.shadow.x * (0.5 + slope));
    vec4 clip = light.shadow_view_proj * vec4(offset_p, 1.0);
    vec3 ndc = clip.xyz / clip.w;
    vec2 uv = ndc.xy * 0.5 + 0.5;
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) {
        return 1.0;  // outside every caster's footprint
    }
    float reference = min(ndc.z, 1.0);
    int r = int(frame.shadow_filter.x);
    vec2 texel = vec2(1.0 / frame.shadow.y);
    float lit = 0.0;
    for (int y = -r; y <= r; ++y) {
        for (int x = -r; x <= r; ++x) {
            // The batch's shadow-map array starts with its first light.
            lit += texture(shadow_maps, vec4(uv + vec2(x, y) * texel, float(index - batch.first), reference));
        }
    }
    return lit / float((2 * r + 1) * (2 * r + 1));
}

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec2 ndc_xy = gl_FragCoord.xy / vec2(textureSize(depth_texture, 0)) * 2.0 - 1.0;
    float depth = texelFetch(depth_texture, pixel, 0).r;
    vec4 world = frame.inv_view_proj * vec4(ndc_xy, depth, 1.0);

    vec4 albedo_metallic = texelFetch(albedo_metallic_texture, pixel, 0);
    vec4 normal_roughness = texelFetch(normal_roughness_texture, pixel, 0);
    Surface s;
    if (PAPER_LAYOUT) {
        vec4 position = texelFetch(position_texture, pixel, 0);
        s.position = position.xyz;
        s.normal = normalize(normal_roughness.xyz);
        s.roughness = 1.0 - normal_roughness.w;
        s.specular = position.w;
    } else {
        s.position = world.xyz / world.w;
        s.normal = octahedral_decode(normal_roughness.xy);
        s.roughness = normal_roughness.z;
        s.specular = normal_roughness.w;
    }
    s.base_color = albedo_metallic.rgb;
    s.metallic = albedo_metallic.a;
    s.light_specular = 1.0 - reflection_weight(s.roughness, frame.reflection.x) * frame.reflection.w;
    vec3 v = normalize(frame.camera_pos.xyz - s.position);

    vec3 sum = vec3(0.0);
    if (s.specular < 0.0) {
        // Shadow catcher (differential rendering, Debevec 1998): the photographed environment
        // behind the ground, times this batch's share of shadowed over unshadowed irradiance.
        // The batches add up to environment * (shadowed / unshadowed).
        vec3 shadowed = vec3(0.0);
        for (uint i = batch.first; i < batch.first + batch.count; ++i) {
            float cos_l = max(lights[i].direction.y, 0.0);
            if (cos_l > 0.0) {
                shadowed += lights[i].irradiance.rgb * cos_l * visibility(i, s.position, s.normal);
            }
        }
        vec3 behind = textureLod(environment, latlong_uv(-v), 0.0).rgb;
        vec3 unshadowed = frame.catcher.rgb;
        bool first_batch = batch.first == 0u;
        vec3 ratio = mix(shadowed / max(unshadowed, vec3(1e-30)), vec3(first_batch ? 1.0 : 0.0),
                         lessThanEqual(unshadowed, vec3(0.0)));
        sum = behind * ratio;
    } else {
        for (uint i = batch.first; i < batch.first + batch.count; ++i) {
            vec3 l = lights[i].direction.xyz;
            vec3 term = shade_direction(s, v, l);
            if (any(greaterThan(term, vec3(0.0)))) {
                sum += term * lights[i].irradiance.rgb * visibility(i, s.position, s.normal);
            }
        }
    }
    out_radiance = vec4(min(finite_or_zero(sum), vec3(HDR_MAX)), 0.0);
}
