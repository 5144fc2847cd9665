#version 460
// One light-batch pass: shades lights [first, first + count) for every geometry pixel of the
// G-buffer and adds the result into the HDR target (additive blending), and takes away the
// share of the environment reflection that its lights' shadow maps find hidden. Background
// pixels never get here: the pass depth-tests its far-plane triangle against the G-buffer
// depth (the FLAT_PIXELS pass, at output size, finds them in the G-buffer instead).
#include "common.glsl"
#include "frame.glsl"
#include "brdf.glsl"
#include "lights.glsl"
#include "gbuffer_read.glsl"

layout(constant_id = 0) const bool SHADOWS = true;
// With shadows: look the maps up as pre-filtered moments (`--shadow-filter moments`) instead of
// by percentage-closer filtering. A pipeline of its own rather than a branch on the frame's
// setting: llvmpipe runs both sides of a branch, which cost the PCF pipeline 5%.
layout(constant_id = 3) const bool MOMENTS = false;
// With shadows: look a map up only where the pixel's tile needs it (`light_tiles.frag`);
// false (`--no-shadow-culling`) looks every map up at every pixel.
layout(constant_id = 4) const bool CULLED = true;
layout(constant_id = 1) const bool PAPER_LAYOUT = false;
// With shadows: whether a surface of the scene takes part of its specular lobe from the
// environment reflection, which the batch then shadows (`FrameBindings::reflection_shadows`).
// Where none does, the mirror march and the lights' lobes are not in the pipeline at all:
// llvmpipe runs a branch's code for every pixel of a group whichever way it goes, and on the
// default scene they cost the light batch a sixth of its time for nothing.
layout(constant_id = 5) const bool REFLECTION_SHADOWS = true;
// Which fragments shade. Edge-aware supersampling splits a batch into two passes: EDGE_SAMPLES
// at the supersampled size shades the samples of pixels that span a silhouette, crease or
// material edge; FLAT_PIXELS at the output size shades every other pixel once, at the mean of
// its samples' surface. The resolve adds the second to the box-filtered first.
const int EVERY_SAMPLE = 0;
const int EDGE_SAMPLES = 1;
const int FLAT_PIXELS = 2;
layout(constant_id = 2) const int SAMPLES = EVERY_SAMPLE;

layout(set = 0, binding = 0) uniform Frame { FrameData frame; };
layout(set = 0, binding = 1) uniform sampler2D depth_texture;
layout(set = 0, binding = 2) uniform sampler2D albedo_metallic_texture;
layout(set = 0, binding = 3) uniform sampler2D normal_roughness_texture;
layout(set = 0, binding = 4) uniform sampler2DArrayShadow shadow_maps;
layout(set = 0, binding = 5) uniform usamplerBuffer lights;   // GpuLight records
layout(set = 0, binding = 6) uniform sampler2D environment;
// Paper layout: position + specular; lean layout: the octahedral facet normal.
layout(set = 0, binding = 7) uniform sampler2D position_or_facet_texture;
layout(set = 0, binding = 8) uniform usamplerBuffer shadow_data;   // GpuShadowMap records
// The same shadow maps without comparison: blocker depths for the penumbra estimate.
layout(set = 0, binding = 9) uniform sampler2DArray shadow_depths;
// With MOMENTS: the maps' filtered moments (d, d^2) (`shadow_moments.frag`); otherwise never
// read.
layout(set = 0, binding = 10) uniform sampler2DArray shadow_moments;
// The environment's reflection (`gbuffer.frag`), which the batch shadows.
layout(set = 0, binding = 11) uniform sampler2D reflection_texture;
// Per tile of the G-buffer, the maps of this batch to look up and the maps with a light that
// faces the tile (`light_tiles.frag`): bit k of a mask is map batch.mask_first_map + k.
layout(set = 0, binding = 12) uniform usampler2D tile_lookups;
layout(set = 0, binding = 13) uniform usampler2D tile_facing;

// Lights [first, first + count); their shadow maps start at first_map in this batch's array.
// upward_irradiance.rgb: sum E_i max(l_i.y, 0) over those lights (`upward_light`).
// shading_block: the supersampling factor S (S x S G-buffer samples per output pixel).
// CULLED: the tile masks' bit 0 is map mask_first_map; tile_side: G-buffer samples per tile
// side; mask_words: the masks' words that hold the batch's maps.
layout(push_constant) uniform Batch {
    vec4 upward_irradiance;
    uint first;
    uint count;
    uint first_map;
    uint shading_block;
    uint mask_first_map;
    uint tile_side;
    uint mask_words;
} batch;

layout(location = 0) out vec4 out_radiance;


// Share of the filter region of a map of one light or a cluster that is lit at depth
// `reference`: percentage-closer filtering with explicit (2r+1)^2 comparison taps (lavapipe
// cannot linearly filter depth formats), one texel apart for a map of one light. A map shared
// by a cluster of lights spreads its taps over the cluster's penumbra, tan(spread) times the
// distance to the blockers, which a 4-tap search of the raw depths estimates first
// (percentage-closer soft shadows, Fernando 2005).
float filtered_visibility(GpuShadowMap m, vec2 uv, float layer, float reference) {
    vec2 texel = vec2(1.0 / frame.shadow.y);
    float spacing = 1.0;
    if (m.params.y > 0.0) {
        float texels_per_depth = penumbra_texels_per_depth(m);
        float search = clamp(texels_per_depth * reference, 1.0, MAX_PENUMBRA_TEXELS);
        float blockers = 0.0;
        float blocker_depth = 0.0;
        // Four taps at the corners of the search square, 0.7 of the way out: against the 3x3
        // grid the light batches took 0.55-0.8x the time on the references at relMSE
        // +0.2..0.6% (most pixels are lit, and the search is all they pay per map). Plain
        // texture(): the sampler clamps the level to 0, and textureLod(..., 0.0) instead cost
        // the light batch 1.10x the time on llvmpipe (`sample_finest` in common.glsl).
        for (int y = -1; y <= 1; y += 2) {
            for (int x = -1; x <= 1; x += 2) {
                float d = texture(shadow_depths, vec3(uv + vec2(x, y) * BLOCKER_SEARCH_REACH * search * texel, layer)).r;
                if (d < reference) {
                    blockers += 1.0;
                    blocker_depth += d;
                }
            }
        }
        if (blockers == 0.0) {
            return 1.0;
        }
        spacing = clamp(texels_per_depth * (reference - blocker_depth / blockers), 1.0,
                        MAX_PENUMBRA_TEXELS);
    }
    int r = int(frame.shadow_filter.x);
    float lit = 0.0;
    for (int y = -r; y <= r; ++y) {
        for (int x = -r; x <= r; ++x) {
            lit += texture(shadow_maps, vec4(uv + vec2(x, y) * spacing * texel, layer, reference));
        }
    }
    return lit / float((2 * r + 1) * (2 * r + 1));
}

// The same share from pre-filtered moments: Chebyshev's upper bound on the share of depths
// beyond `reference`, one bilinear tap. The bound's tail (light bleeding where two blockers
// overlap) is cut at MOMENT_BLEED_CUT. Measured (64 lights, relMSE on studio / sunrise): 0
// 0.0172 / 0.0039 and 0.2 0.0145 / 0.0039 at a blocker depth of 0.03; 0.2 0.0144 / 0.0030 and
// 0.4 0.0135 / 0.0031 at 0.01.
const float MOMENT_MIN_VARIANCE = 1e-6;
const float MOMENT_BLEED_CUT = 0.4;
float moment_visibility(GpuShadowMap m, vec2 uv, float layer, float reference) {
    // Bilinear taps stay within the corner the moments were filtered in.
    uv = min(uv, vec2(m.params.w - 0.5 / frame.shadow.y));
    vec2 moments = texture(shadow_moments, vec3(uv, layer)).rg;
    if (reference <= moments.x) {
        return 1.0;
    }
    float variance = max(moments.y - moments.x * moments.x, MOMENT_MIN_VARIANCE);
    float d = reference - moments.x;
    float bound = variance / (variance + d * d);
    return clamp((bound - MOMENT_BLEED_CUT) / (1.0 - MOMENT_BLEED_CUT), 0.0, 1.0);
}

// Fraction of shadow map `map`'s lights that reach `p`.
float map_visibility(uint map, vec3 p, vec3 n) {
    GpuShadowMap m = shadow_map_record(shadow_data, map);
    // Normal offset grows as the surface turns away from the light (where acne starts).
    float slope = 1.0 - clamp(dot(n, m.direction.xyz), 0.0, 1.0);
    vec3 offset_p = p + n * (m.params.x * frame.shadow.x * (0.5 + slope));
    vec4 clip = m.view_proj * vec4(offset_p, 1.0);
    vec3 ndc = clip.xyz / clip.w;
    vec2 uv = ndc.xy * 0.5 + 0.5;
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) {
        return 1.0;  // outside every caster's footprint
    }
    uv *= m.params.w;  // the corner of the layer the map was rendered into
    float reference = min(ndc.z, 1.0);
    float layer = float(map - batch.first_map);
    float visible = MOMENTS ? moment_visibility(m, uv, layer, reference)
                            : filtered_visibility(m, uv, layer, reference);
    // Near the terminator of its mean direction a surface shadows itself in the shared map,
    // while the cluster's lights that still face it do not shadow it at all (the white
    // furnace's sphere): the map's verdict fades out within the cluster's spread of it. (Fading over the
    // angle to the cluster's farthest light instead was measured worse on the references.)
    float facing = dot(n, m.direction.xyz);
    return m.params.y > 0.0 ? mix(1.0, visible, clamp(facing / m.params.y, 0.0, 1.0)) : visible;
}

// How much light `l` stands for the part of the map that the environment reflection shows
// around the mirror direction `r` (a Gaussian of `width` radians; nothing under the surface).
// The width is the lobe's (2 alpha) or, for lobes narrower than the lights' spacing, the
// spacing, so that a few lights always take part. Measured (relMSE at 64 / 256 lights, SSAA 2,
// chrome and silver): half the spacing 0.0204 / 0.0236 and 0.0060 / 0.0064; the spacing 0.0202
// / 0.0195 and 0.0075 / 0.0056; twice it 0.0201 / 0.0204 and 0.0125 / 0.0077.
float reflection_lobe(vec3 l, vec3 r, vec3 n, float width) {
    if (dot(n, l) <= 0.0) {
        return 0.0;
    }
    return exp(-(1.0 - dot(l, r)) / (width * width));
}

// Whether the mirror ray from `p` along `r` leaves the screen or the scene without passing
// behind the G-buffer's surface: a march in steps growing by MIRROR_RAY_GROWTH from a share of
// the distance to the camera (so that a scene of any scale marches alike), a hit where the ray
// is behind the surface by more than MIRROR_RAY_BIAS and less than MIRROR_RAY_THICKNESS of that
// distance (the surface's own depth steps are under the first). The shadow maps
// only know the directions of the lights; a mirror needs its own direction, which the
// G-buffer holds for what is on screen. Measured (relMSE, SSAA 2, silver / chrome at 64 and
// 256 lights): without 0.0075 / 0.0202, 0.0056 / 0.0143; with 0.0058 / 0.0206, 0.0046 / 0.0143;
// 12 steps instead of 24 0.0060 / 0.0205 at 64 lights; a thickness of 0.25 m instead of 0.1
// (at 2.3 m from the camera) 0.0060 / 0.0209.
const int MIRROR_RAY_STEPS = 24;
const float MIRROR_RAY_GROWTH = 1.3;
const float MIRROR_RAY_FIRST_STEP = 0.005;
const float MIRROR_RAY_BIAS = 0.0043;
const float MIRROR_RAY_THICKNESS = 0.043;
float mirror_ray_visible(vec3 p, vec3 n, vec3 r) {
    vec2 size = vec2(textureSize(depth_texture, 0));
    vec3 camera = frame.camera_pos.xyz;
    float scale = distance(camera, p);
    // Off the surface by half the bias, so that the first steps do not find the surface itself.
    vec3 origin = p + n * (0.5 * MIRROR_RAY_BIAS * scale);
    float t = MIRROR_RAY_FIRST_STEP * scale;
    for (int i = 0; i < MIRROR_RAY_STEPS; ++i) {
        t *= MIRROR_RAY_GROWTH;
        vec3 q = origin + r * t;
        vec4 clip = frame.view_proj * vec4(q, 1.0);
        if (clip.w <= 0.0) {
            return 1.0;
        }
        vec2 ndc = clip.xy / clip.w;
        if (any(greaterThan(abs(ndc), vec2(1.0)))) {
            return 1.0;
        }
        ivec2 sample_pixel = ivec2((ndc * 0.5 + 0.5) * size);
        float depth = texelFetch(depth_texture, sample_pixel, 0).r;
        if (depth < 1.0) {
            vec3 surface = world_position(sample_pixel, depth, size, frame.inv_view_proj);
            float behind = distance(camera, q) - distance(camera, surface);
            if (behind > MIRROR_RAY_BIAS * scale && behind < MIRROR_RAY_THICKNESS * scale) {
                return 0.0;
            }
        }
    }
    return 1.0;
}

// The environment reflection of the sample at `pixel`, or the mean of a block's samples.
vec3 reflection_at(ivec2 pixel, int block) {
    if (SAMPLES != FLAT_PIXELS) {
        return texelFetch(reflection_texture, pixel, 0).rgb;
    }
    vec3 sum = vec3(0.0);
    for (int y = 0; y < block; ++y) {
        for (int x = 0; x < block; ++x) {
            sum += texelFetch(reflection_texture, pixel * block + ivec2(x, y), 0).rgb;
        }
    }
    return sum / float(block * block);
}

float light_luminance(GpuLight light) {
    return dot(light.irradiance.rgb, vec3(0.2126, 0.7152, 0.0722));
}

// What a light adds to a pixel before shadowing: its BRDF response times its irradiance (a
// shadow catcher's: the irradiance of an upward surface).
vec3 light_response(GpuLight light, Surface s, vec3 v, bool catcher) {
    vec3 l = light.direction.xyz;
    vec3 response = catcher ? vec3(max(l.y, 0.0)) : shade_direction(s, v, l, light_spread(light));
    return response * light.irradiance.rgb;
}

// A light's weight in the shadowed part of the environment reflection (`reflection_lobe`), 0
// where the reflection is not shadowed.
float light_lobe(GpuLight light, Surface s, vec3 r, float width, bool shadow_reflection) {
    vec3 l = light.direction.xyz;
    return shadow_reflection ? reflection_lobe(l, r, s.normal, width) * light_luminance(light)
                             : 0.0;
}

// Whether the ground hides a light from point `p`: a light below the horizon reaches a point
// above the ground only past the ground's edge (the ground is a square of half side
// frame.ground.z centred under the origin, as in the reference renders).
bool hidden_by_ground(GpuLight light, vec3 p) {
    return light_below_horizon(light) && ground_hides(p, light.direction.xyz, frame.ground);
}

// Whether the surface gets the batch's `upward_irradiance` from its lights, unshadowed, so
// that only the lights of maps that can shadow it need shading: a shadow catcher (which sums
// the irradiance of an upward surface whatever its normal) or a Lambertian surface facing
// exactly up (the ground: no specular layer, so no dependence on the view or the lights'
// spread, and max(n.l, 0) = max(l.y, 0); a light under the horizon adds nothing to it either
// way). `scale` is what the irradiance is multiplied by.
bool upward_light(Surface s, bool catcher, bool shadow_reflection, out vec3 scale) {
    scale = catcher ? vec3(1.0) : s.base_color / PI;
    return catcher || (s.specular == 0.0 && s.metallic == 0.0 && !shadow_reflection &&
                       s.normal == vec3(0.0, 1.0, 0.0));
}

// Map `map`'s lights within this batch, [x, y) (a map's run may straddle two batches), and
// whether that is the map's whole run.
uvec2 run_in_batch(uint map, uint end, out bool whole) {
    uvec2 run = shadow_map_record(shadow_data, map).lights.xy;
    uvec2 in_batch = uvec2(max(run.x, batch.first), min(run.x + run.y, end));
    whole = in_batch == uvec2(run.x, run.x + run.y);
    return in_batch;
}

// Whether the surface hides a light from itself: with shadows (and `render.facet_shadows`), a
// light behind the plane of the triangle under the sample, whatever the smooth normal says (a
// ray toward it enters the mesh at once; the shadow maps' bias, a few texels, lets it
// through). Measured (relMSE on the studio's coarse spot, 64 lights at SSAA 1 and 2, 256 at
// SSAA 2): 0.01292 -> 0.01270, 0.00751 -> 0.00689, 0.00660 -> 0.00591; the other references
// within 0.6% or better. A cut softened over the light's spread measured the same.
bool hidden_by_facet(GpuLight light, Surface s) {
    return SHADOWS && frame.shadow.z > 0.5 && dot(s.facet_normal, light.direction.xyz) <= 0.0;
}

// Shades the batch's lights [start, stop), which share one shadow map: adds their unshadowed
// light to `unshadowed` and their weight in the shadowed part of the environment reflection
// to `lobe` and to `lobe_of_batch`. A light the ground or the surface's own facet hides adds
// neither: its light does not reach the surface, and its part of the reflection is not in the
// G-buffer's (which leaves out what the ground hides, `environment_reflection` in
// `gbuffer.frag`).
void shade_run(uint start, uint stop, Surface s, vec3 v, vec3 r, float width, bool catcher,
               bool shadow_reflection, inout vec3 unshadowed, inout float lobe,
               inout float lobe_of_batch) {
    for (uint i = start; i < stop; ++i) {
        GpuLight light = light_record(lights, i);
        if (hidden_by_ground(light, s.position) || hidden_by_facet(light, s)) {
            continue;
        }
        float reflected = light_lobe(light, s, r, width, shadow_reflection);
        lobe_of_batch += reflected;
        unshadowed += light_response(light, s, v, catcher);
        lobe += reflected;
    }
}

// The G-buffer's surface at one sample.
Surface surface_at(ivec2 pixel) {
    vec4 albedo_metallic = texelFetch(albedo_metallic_texture, pixel, 0);
    vec4 normal_roughness = texelFetch(normal_roughness_texture, pixel, 0);
    Surface s;
    s.normal = decode_normal(normal_roughness, PAPER_LAYOUT);
    vec4 position_or_facet = texelFetch(position_or_facet_texture, pixel, 0);
    if (PAPER_LAYOUT) {
        s.position = position_or_facet.xyz;
        s.facet_normal = s.normal;
        s.roughness = 1.0 - normal_roughness.w;
        s.specular = position_or_facet.w;
    } else {
        s.facet_normal = octahedral_decode(position_or_facet.xy);
        float depth = texelFetch(depth_texture, pixel, 0).r;
        vec2 size = vec2(textureSize(depth_texture, 0));
        s.position = world_position(pixel, depth, size, frame.inv_view_proj);
        s.roughness = normal_roughness.z;
        s.specular = normal_roughness.w;
    }
    s.base_color = albedo_metallic.rgb;
    s.metallic = albedo_metallic.a;
    return s;
}

// Edge-aware supersampling: whether the samples of the block at `origin` (`size` x `size`
// samples, one output pixel) all lie on one smooth surface of one material, and if so their
// mean surface. Such a block is shaded once instead of once per sample.
bool block_is_flat(ivec2 origin, int size, out Surface mean) {
    mean = surface_at(origin);
    vec3 n0 = mean.normal;
    vec3 p0 = mean.position;
    // A sample off the first one's tangent plane by more than this is across a silhouette.
    float tolerance = 0.01 * distance(p0, frame.camera_pos.xyz);
    vec3 position_sum = vec3(0.0);
    vec3 normal_sum = vec3(0.0);
    vec3 facet_sum = vec3(0.0);
    for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
            ivec2 sample_pixel = origin + ivec2(x, y);
            if (texelFetch(depth_texture, sample_pixel, 0).r >= 1.0) {
                return false;  // background in the block
            }
            Surface s = surface_at(sample_pixel);
            if (abs(dot(s.position - p0, n0)) > tolerance || dot(s.normal, n0) < 0.98 ||
                any(greaterThan(abs(s.base_color - mean.base_color), vec3(2.0 / 255.0))) ||
                abs(s.metallic - mean.metallic) > 2.0 / 255.0 ||
                abs(s.roughness - mean.roughness) > 0.01 || s.specular != mean.specular) {
                return false;
            }
            position_sum += s.position;
            normal_sum += s.normal;
            facet_sum += s.facet_normal;
        }
    }
    mean.position = position_sum / float(size * size);
    mean.normal = normalize(normal_sum);
    mean.facet_normal = normalize(facet_sum);
    return true;
}

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    Surface s;
    int block = int(batch.shading_block);
    if (SAMPLES == EDGE_SAMPLES) {
        // At supersampled size: only the samples of pixels that span an edge.
        ivec2 origin = (pixel / block) * block;
        if (block_is_flat(origin, block, s)) {
            discard;
            return;
        }
        s = surface_at(pixel);
    } else if (SAMPLES == FLAT_PIXELS) {
        // At output size: one shading of each flat pixel, at its mean surface.
        if (!block_is_flat(pixel * block, block, s)) {
            discard;
            return;
        }
    } else {
        s = surface_at(pixel);
    }
    s.light_specular = 1.0 - frame_reflection_weight(s.roughness, frame.reflection, frame.jitter.z);
    vec3 v = normalize(frame.camera_pos.xyz - s.position);

    // CULLED: the pixel's tile says which maps have a light that faces it and which of those
    // can find it in shadow (`light_tiles.frag`). The lights of the first add their light
    // unshadowed, each map of the second is looked up once for the run of lights that share
    // it, and the lights of every other map add nothing and are not shaded at all. On lavapipe
    // the lookups and the shading are the batch's time, and a loop over fewer maps is what
    // saves it (a branch per pixel would not: llvmpipe runs a branch's code for every pixel of
    // a group).
    //
    // A shadow catcher (differential rendering, Debevec 1998) sums the irradiance from the
    // ground's side instead of shading: it shows the photographed environment behind the
    // ground, times this batch's share of shadowed over unshadowed irradiance, so that the
    // batches add up to environment * (shadowed / unshadowed).
    bool catcher = s.specular < 0.0;
    // The environment reflection is unshadowed: the mirror ray marched through the G-buffer
    // says whether what is on screen hides it (`mirror_ray_visible`), and the lights around
    // its mirror direction which share of it the scene hides (their shadow maps); each batch
    // takes its lights' part of that share away again. Normalised over all lights, so the
    // batches add up.
    bool shadow_reflection = REFLECTION_SHADOWS && SHADOWS && !catcher && s.light_specular < 1.0;
    vec3 r = reflect(-v, s.normal);
    float width = max(2.0 * s.roughness * s.roughness, frame.reflection.x);
    float lobe_total = 0.0;
    float lobe_hidden = 0.0;
    float lobe_of_batch = 0.0;
    // A batch of every light (the default) sums the total in its own loop below.
    bool whole_set = batch.first == 0u && batch.count == frame.shadow_filter.z;
    if (shadow_reflection && !whole_set) {
        for (uint j = 0u; j < frame.shadow_filter.z; ++j) {
            GpuLight light = light_record(lights, j);
            if (!hidden_by_ground(light, s.position) && !hidden_by_facet(light, s)) {
                lobe_total += reflection_lobe(light.direction.xyz, r, s.normal, width)
                    * light_luminance(light);
            }
        }
    }
    uint end = batch.first + batch.count;
    vec3 sum = vec3(0.0);
    // An upward-lit surface (the ground, a catcher) starts from all of the batch's light,
    // unshadowed; the looked-up maps then take away what they find hidden (on the default
    // scene the ground is about half of the batch's pixels, and most of its tiles look few
    // maps up). Not where every map is looked up at every pixel (`--no-shadow-culling`), the
    // sum the culled one is tested against.
    vec3 upward_scale;
    bool upward = (CULLED || !SHADOWS) && upward_light(s, catcher, shadow_reflection,
                                                       upward_scale);
    if (upward) {
        sum = upward_scale * batch.upward_irradiance.rgb;
    }
    if (SHADOWS && CULLED) {
        ivec2 tile = (SAMPLES == FLAT_PIXELS ? pixel * block : pixel) / int(batch.tile_side);
        uvec4 lookups = texelFetch(tile_lookups, tile, 0);
        uvec4 facing = texelFetch(tile_facing, tile, 0);
        // Only the words that hold a map: a loop over a word's bits costs one pass of its body
        // even where no bit is set (llvmpipe runs it with every pixel masked off), and on the
        // default scene (32 maps) the three empty words cost the light batch 1/7 of its time.
        for (uint word = 0u; word < batch.mask_words; ++word) {
            // The facing maps that cannot find the tile in shadow: their lights unshadowed
            // (already in an upward-lit surface's sum).
            uint bits = upward ? 0u : facing[word] & ~lookups[word];
            while (bits != 0u) {
                uint map = batch.mask_first_map + 32u * word + uint(findLSB(bits));
                bits &= bits - 1u;
                bool whole;
                uvec2 run = run_in_batch(map, end, whole);
                float lobe = 0.0;
                shade_run(run.x, run.y, s, v, r, width, catcher, shadow_reflection, sum, lobe,
                          lobe_of_batch);
            }
            // The maps the tile needs, each looked up once for its run of lights. An upward-lit
            // surface takes a whole run's light from the map's record instead of shading it:
            // its shade_run trips no times (on the default scene the light batch took 0.93x the
            // time; llvmpipe still runs the loop's body once, masked, where no pixel enters).
            bits = lookups[word];
            while (bits != 0u) {
                uint map = batch.mask_first_map + 32u * word + uint(findLSB(bits));
                bits &= bits - 1u;
                bool whole;
                uvec2 run = run_in_batch(map, end, whole);
                // The map's own sum (`upward_light`'s scale times it) where it is all of the run.
                bool from_record = upward && whole;
                vec3 unshadowed = from_record
                    ? upward_scale * map_upward_irradiance(shadow_data, map) : vec3(0.0);
                float lobe = 0.0;
                shade_run(run.x, from_record ? run.x : run.y, s, v, r, width, catcher,
                          shadow_reflection, unshadowed, lobe, lobe_of_batch);
                float visible = map_visibility(map, s.position, s.normal);
                sum += unshadowed * (upward ? visible - 1.0 : visible);
                lobe_hidden += lobe * (1.0 - visible);
            }
        }
    } else if (!upward) {
        // Every map at every pixel: the runs of lights that share a map, each run's map
        // looked up once (with shadows off, an upward-lit surface's sum is complete).
        for (uint i = batch.first; i < end;) {
            uint map = uint(light_record(lights, i).irradiance.w);
            uint stop = i + 1u;
            while (stop < end && uint(light_record(lights, stop).irradiance.w) == map) {
                ++stop;
            }
            vec3 unshadowed = vec3(0.0);
            float lobe = 0.0;
            shade_run(i, stop, s, v, r, width, catcher, shadow_reflection, unshadowed, lobe,
                      lobe_of_batch);
            i = stop;
            if (SHADOWS && (any(greaterThan(unshadowed, vec3(0.0))) || lobe > 0.0)) {
                float visible = map_visibility(map, s.position, s.normal);
                unshadowed *= visible;
                lobe_hidden += lobe * (1.0 - visible);
            }
            sum += unshadowed;
        }
    }
    if (whole_set) {
        lobe_total = lobe_of_batch;
    }
    if (shadow_reflection) {
        // The share of the reflection hidden: where the mirror ray is blocked on screen, all
        // of it (taken by the first batch); elsewhere this batch's share of what its lights
        // find hidden. The batches add up to 1 - visible x (1 - hidden / total).
        float visible = mirror_ray_visible(s.position, s.normal, r);
        float hidden = lobe_total > 0.0 ? lobe_hidden / lobe_total : 0.0;
        float taken = visible * hidden + (batch.first == 0u ? 1.0 - visible : 0.0);
        sum -= reflection_at(pixel, block) * taken;
    }
    if (catcher) {
        vec3 behind = sample_finest(environment, latlong_uv(-v)).rgb;
        vec3 unshadowed = frame.catcher.rgb;
        bool first_batch = batch.first == 0u;
        vec3 ratio = mix(sum / max(unshadowed, vec3(1e-30)), vec3(first_batch ? 1.0 : 0.0),
                         lessThanEqual(unshadowed, vec3(0.0)));
        sum = behind * ratio;
    }
    out_radiance = vec4(min(finite_or_zero(sum), vec3(HDR_MAX)), 0.0);
}
