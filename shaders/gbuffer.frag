#version 460
// Fills the lean G-buffer: base colour + metallic (RGBA8), octahedral normal + roughness +
// specular (RGBA16F), and depth. Position is reconstructed from depth by the lighting passes.
// A negative specular (SHADOW_CATCHER = -1) marks the shadow-catcher ground.
#include "common.glsl"

layout(set = 0, binding = 1) uniform sampler2D base_color_texture;

layout(push_constant) uniform Material {
    vec4 base_color;
    float roughness;
    float metallic;
    float specular;
    float has_texture;
} material;

layout(location = 0) in vec3 in_normal;
layout(location = 1) in vec2 in_texcoord;

layout(location = 0) out vec4 out_albedo_metallic;
layout(location = 1) out vec4 out_normal_roughness;

vec2 octahedral_encode(vec3 n) {
    n /= abs(n.x) + abs(n.y) + abs(n.z);
    vec2 e = n.xy;
    if (n.z < 0.0) {
        e = (1.0 - abs(n.yx)) * vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
    }
    return e;
}

void main() {
    vec3 base = material.base_color.rgb;
    if (material.has_texture > 0.5) {
        base *= texture(base_color_texture, in_texcoord).rgb;
    }
    vec3 n = normalize(in_normal);
    out_albedo_metallic = vec4(base, material.metallic);
    out_normal_roughness = vec4(octahedral_encode(n), material.roughness, material.specular);
}
