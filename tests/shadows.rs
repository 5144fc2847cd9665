//! Shadow-map quality on lavapipe: no acne on a flat caster under many grazing lights, no acne
//! on a convex caster, and a contact shadow that reaches the contact point (no peter-panning).

mod common;

use std::path::Path;

use glam::Vec3;
use probelight::env::EnvMap;
use probelight::job::{Job, Overrides};
use probelight::metrics::Image;
use probelight::passes::light_tiles::MAX_MAPS;

/// A square of side `size` at y = 0, as a caster (unlike the ground plane, which never casts).
fn write_quad(path: &Path, size: f32) {
    let h = size / 2.0;
    let positions = [[-h, 0.0, -h], [-h, 0.0, h], [h, 0.0, h], [h, 0.0, -h]];
    common::write_gltf(path, &positions, &[[0.0, 1.0, 0.0]; 4], &[0, 1, 2, 0, 2, 3]);
}

fn render(scene: &Path, overrides: &Overrides) -> Image {
    let r = common::renderer();
    let job = Job::prepare(Some(scene), overrides).unwrap();
    common::render_job(&r, &job)
}

/// The scene rendered with its shadows, and with `--no-shadows`.
fn with_and_without_shadows(scene: &Path) -> (Image, Image) {
    let unshadowed = Overrides {
        no_shadows: true,
        ..Default::default()
    };
    (
        render(scene, &Overrides::default()),
        render(scene, &unshadowed),
    )
}

/// A flat caster lit by the studio map's 64 lights (many near the horizon) looks exactly the
/// same with and without shadows: no light shadows the plane it lights. Without the bias
/// (`--shadow-bias 0`) it does: the acne the bias is there for.
#[test]
fn plane_without_occluder_has_no_shadowed_pixel() {
    let dir = common::temp_dir("shadows-plane");
    write_quad(&dir.join("quad.gltf"), 3.0);
    let studio = common::repo().join("assets/studio.exr");
    let scene = common::write_scene(
        &dir,
        &format!(
            r#"
[environment]
path = "{}"
[camera]
position = [0.0, 1.2, 2.0]
target = [0.0, 0.0, 0.0]
[[object]]
path = "quad.gltf"
[object.material]
base_color = [0.8, 0.8, 0.8]
specular = 0.0
[ground]
enabled = false
[render]
width = 96
height = 96
lights = 64
hemisphere = "upper"
glow = false
"#,
            studio.display()
        ),
    );
    let (shadowed, unshadowed) = with_and_without_shadows(&scene);
    let tol = common::Tolerance {
        abs: 1e-4,
        rel: 2e-3,
        max_bad_fraction: 0.0,
    };
    let (bad, _) = common::bad_pixels(&shadowed, &unshadowed, tol);
    assert_eq!(
        bad, 0,
        "{bad} pixels of an unoccluded plane are shadowed (acne)"
    );
    let unbiased = render(
        &scene,
        &Overrides {
            shadow_bias: Some(0.0),
            ..Default::default()
        },
    );
    let (acne, _) = common::bad_pixels(&unbiased, &unshadowed, tol);
    let pixels = unshadowed.width * unshadowed.height;
    // Measured: 7,296 of 9,216 pixels (79%).
    assert!(
        acne * 2 > pixels,
        "without the bias only {acne} of {pixels} pixels show acne: the test no longer sees what the bias prevents"
    );
}

/// A map that is black but for a small bright patch around `dir`: one light in effect.
fn write_sun_map(path: &Path, dir: Vec3) {
    let (w, h) = (256, 128);
    let mut map = EnvMap::constant(w, h, [0.0; 3]);
    let u = (dir.x.atan2(-dir.z) / (2.0 * std::f32::consts::PI)).rem_euclid(1.0);
    let v = dir.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
    let (cx, cy) = ((u * w as f32) as usize, (v * h as f32) as usize);
    for y in cy - 1..=cy + 1 {
        for x in cx - 1..=cx + 1 {
            map.texels[y * w + x] = [1000.0; 3];
        }
    }
    map.write_exr(path).unwrap();
}

/// Pixel of a world point for the scene's camera.
fn pixel_of(job: &Job, p: Vec3, width: u32, height: u32) -> (usize, usize) {
    let (near, far) = job.scene.depth_range();
    let clip = job
        .scene
        .camera
        .view_projection(width as f32 / height as f32, near, far)
        * p.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    (
        ((ndc.x * 0.5 + 0.5) * width as f32) as usize,
        ((ndc.y * 0.5 + 0.5) * height as f32) as usize,
    )
}

/// A sphere on the ground under one light from 45 degrees: the sphere itself is acne-free (it is
/// convex, so shadows change none of its pixels), and the ground's shadow reaches the exact
/// tangent point in front of the sphere, z = R (sqrt 2 - 1), to a couple of pixels.
#[test]
fn sphere_contact_shadow_touches_without_acne() {
    let dir = common::temp_dir("shadows-sphere");
    let radius = 0.25;
    common::write_sphere_gltf(
        &dir.join("sphere.gltf"),
        radius,
        [0.0, radius, 0.0],
        64,
        128,
    );
    let light = Vec3::new(0.0, 1.0, 1.0).normalize();
    write_sun_map(&dir.join("sun.exr"), light);
    let (width, height) = (256, 256);
    let scene = common::write_scene(
        &dir,
        &format!(
            r#"
[environment]
path = "sun.exr"
[camera]
position = [0.0, 0.45, 1.4]
target = [0.0, 0.08, 0.0]
fov_y_deg = 30.0
[[object]]
path = "sphere.gltf"
[object.material]
specular = 0.0
[ground]
enabled = true
size = 6.0
[render]
width = {width}
height = {height}
lights = 16
shadow_res = 2048
glow = false
"#
        ),
    );
    let (shadowed, unshadowed) = with_and_without_shadows(&scene);
    let job = Job::prepare(Some(&scene), &Overrides::default()).unwrap();

    // The sphere's own pixels: identical with and without shadows, but for the band along the
    // terminator where a triangle (of 2.8 degrees) faces away from the light that the smooth
    // normal still faces (`a_coarse_mesh_hides_the_lights_behind_its_facets`).
    let center = Vec3::new(0.0, radius, 0.0);
    let sphere_pixels: Vec<usize> = (0..shadowed.rgb.len())
        .filter(|&i| {
            let (x, y) = (
                (i % width as usize) as f32 + 0.5,
                (i / width as usize) as f32 + 0.5,
            );
            let (origin, ray) = job.scene.camera.pixel_ray(x, y, width, height);
            let to_center = center - origin;
            let t = to_center.dot(ray);
            let off_axis = (to_center - ray * t).length();
            let hit = origin + ray * (t - (radius * radius - off_axis * off_axis).max(0.0).sqrt());
            off_axis < radius * 0.97 && ((hit - center) / radius).dot(light).abs() > 0.06
        })
        .collect();
    assert!(
        sphere_pixels.len() > 1000,
        "the sphere covers {} pixels",
        sphere_pixels.len()
    );
    let acne = sphere_pixels
        .iter()
        .filter(|&&i| {
            (0..3).any(|c| {
                (shadowed.rgb[i][c] - unshadowed.rgb[i][c]).abs()
                    > 2e-3 * unshadowed.rgb[i][c].abs() + 1e-4
            })
        })
        .count();
    assert_eq!(
        acne, 0,
        "{acne} sphere pixels are darkened by their own shadow"
    );

    // Along the ground line x = 0 toward the light: shadowed up to the tangent point, lit after.
    let tangent = radius * (2f32.sqrt() - 1.0);
    let lum = |(x, y): (usize, usize)| {
        let p = shadowed.rgb[y * width as usize + x];
        (p[0] + p[1] + p[2]) / 3.0
    };
    let lit = lum(pixel_of(&job, Vec3::new(0.0, 0.0, 0.5), width, height));
    assert!(lit > 0.1, "the open ground is lit ({lit})");
    let margin = 0.02; // about two pixels at this distance
    for z in [tangent - margin, tangent * 0.5] {
        let v = lum(pixel_of(&job, Vec3::new(0.0, 0.0, z), width, height));
        assert!(
            v < 0.05 * lit,
            "ground at z = {z:.3} (inside the contact shadow) has {v}, open ground {lit}"
        );
    }
    let v = lum(pixel_of(
        &job,
        Vec3::new(0.0, 0.0, tangent + margin),
        width,
        height,
    ));
    assert!(
        v > 0.9 * lit,
        "ground at z = {:.3} (just outside the shadow) has {v}, open ground {lit}",
        tangent + margin
    );
}

/// The nearest triangle of (`positions`, `indices`) that the ray from `origin` along `ray`
/// meets: its facet normal, its smoothly interpolated normal and the smallest barycentric
/// coordinate of the hit (how near an edge it is). Moeller and Trumbore's test.
fn trace_mesh(
    (positions, normals, indices): &common::SphereMesh,
    origin: Vec3,
    ray: Vec3,
) -> Option<(Vec3, Vec3, f32)> {
    let mut nearest: Option<(f32, Vec3, Vec3, f32)> = None;
    for t in indices.chunks(3) {
        let [a, b, c] = [0, 1, 2].map(|k| Vec3::from(positions[t[k] as usize]));
        let (e1, e2) = (b - a, c - a);
        let p = ray.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            continue;
        }
        let s = origin - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = ray.dot(q) / det;
        let d = e2.dot(q) / det;
        if u < 0.0 || v < 0.0 || u + v > 1.0 || d <= 0.0 || nearest.is_some_and(|n| n.0 <= d) {
            continue;
        }
        let [na, nb, nc] = [0, 1, 2].map(|k| Vec3::from(normals[t[k] as usize]));
        let smooth = (na * (1.0 - u - v) + nb * u + nc * v).normalize();
        let facet = e1.cross(e2).normalize();
        let facet = if facet.dot(ray) > 0.0 { -facet } else { facet };
        nearest = Some((d, facet, smooth, u.min(v).min(1.0 - u - v)));
    }
    nearest.map(|(_, facet, smooth, edge)| (facet, smooth, edge))
}

/// A coarse sphere (6 x 12 quads) with smooth normals under one light: where the smooth normal
/// faces the light but the triangle under the pixel does not, a ray toward the light enters
/// the mesh at once (what a ray tracer finds, and the references show on the spot's coarse
/// mesh), so with shadows the pixel is dark; where the triangle faces the light, shadows
/// change nothing (the sphere is convex). The shadow maps alone, through their bias, left the
/// first lit (`light_batch.frag`, `hidden_by_facet`).
#[test]
fn a_coarse_mesh_hides_the_lights_behind_its_facets() {
    let dir = common::temp_dir("shadows-facets");
    let sphere = common::sphere_mesh(0.5, [0.0; 3], 6, 12);
    common::write_gltf(&dir.join("sphere.gltf"), &sphere.0, &sphere.1, &sphere.2);
    // From the right and a little behind: the terminator crosses the sphere's visible half.
    let light = Vec3::new(1.0, 0.3, -0.4).normalize();
    write_sun_map(&dir.join("sun.exr"), light);
    let size = 96u32;
    let scene = common::write_scene(
        &dir,
        &format!(
            r#"
[environment]
path = "sun.exr"
[camera]
position = [0.0, 0.0, 2.2]
target = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
[[object]]
path = "sphere.gltf"
[object.material]
specular = 0.0
[ground]
enabled = false
[render]
width = {size}
height = {size}
lights = 16
glow = false
"#
        ),
    );
    let (shadowed, unshadowed) = with_and_without_shadows(&scene);
    let job = Job::prepare(Some(&scene), &Overrides::default()).unwrap();
    let luminance = |image: &Image, i: usize| probelight::env::luminance(image.rgb[i]);
    let (mut behind, mut behind_dark, mut facing, mut facing_same) = (0, 0, 0, 0);
    for i in 0..(size * size) as usize {
        let (x, y) = (
            (i % size as usize) as f32 + 0.5,
            (i / size as usize) as f32 + 0.5,
        );
        let (origin, ray) = job.scene.camera.pixel_ray(x, y, size, size);
        // Pixels near a triangle's edge may see its neighbour in the G-buffer.
        let Some((facet, smooth, edge)) = trace_mesh(&sphere, origin, ray) else {
            continue;
        };
        if edge < 0.03 || smooth.dot(light) < 0.1 {
            continue;
        }
        let (lit, unlit) = (luminance(&shadowed, i), luminance(&unshadowed, i));
        if facet.dot(light) < -0.02 {
            behind += 1;
            behind_dark += usize::from(lit < 0.02 * unlit);
        } else if facet.dot(light) > 0.02 {
            facing += 1;
            facing_same += usize::from((lit - unlit).abs() <= 0.01 * unlit);
        }
    }
    eprintln!(
        "light behind the facet: {behind_dark} of {behind} pixels dark; facing it: \
         {facing_same} of {facing} as without shadows"
    );
    // Measured: 67 of 67 and 551 of 551; with the shadow maps alone (the shaders before) 0 of 67.
    assert!(
        behind > 50,
        "only {behind} pixels have their light behind their facet"
    );
    assert_eq!(behind_dark, behind, "pixels lit through their own facet");
    assert!(
        facing_same * 100 >= facing * 99,
        "{facing_same} of {facing} facing pixels unchanged"
    );
}

fn hdr_of(frame: probelight::frame::RenderedFrame) -> Image {
    Image {
        width: frame.width as usize,
        height: frame.height as usize,
        rgb: frame.hdr_rgb,
    }
}

/// Kept shadow maps (`ShadowCache`, as `probelight view` keeps them): after a camera move the
/// frame renders no shadow map and equals a frame rendered from scratch; new lights make the
/// next frame render them again. The frames run on one kept `Executor`, as in the window: a
/// frame of the last frame's shape reuses its plan, and its images equal fresh ones.
#[test]
fn kept_shadow_maps_equal_maps_rendered_from_scratch() {
    kept_maps_equal_fresh_ones("pcf");
}

/// The same with pre-filtered maps (`--shadow-filter moments`), whose cache keeps the filtered
/// moments instead of the depths.
#[test]
fn kept_shadow_moments_equal_moments_filtered_from_scratch() {
    kept_maps_equal_fresh_ones("moments");
}

fn kept_maps_equal_fresh_ones(filter: &str) {
    use probelight::frame::{self, Output};
    use probelight::passes::shadow::ShadowCache;
    use probelight::vk::Executor;
    let r = common::renderer();
    let job = common::job(
        "spot_studio.toml",
        &Overrides {
            lights: Some(16),
            width: Some(64),
            height: Some(64),
            shadow_filter: Some(filter.to_owned()),
            ..Default::default()
        },
    );
    let settings = job.settings(Output::Hdr).unwrap();
    let mut scene = job.upload(&r, &settings).unwrap();
    let mut cache = ShadowCache::new(
        &r.ctx,
        settings.shadow_resolution,
        scene.shadow_map_count,
        settings.shadow_filter,
    )
    .unwrap();
    let mut executor = Executor::new();
    let has_shadow_pass = |f: &frame::RenderedFrame| {
        f.timings
            .passes
            .iter()
            .any(|(name, _)| name.starts_with("shadow_maps"))
    };
    let mut cached = |cache: &mut ShadowCache, scene: &probelight::renderer::SceneGpu| {
        let mut caches = frame::FrameCaches {
            shadows: Some(cache),
            mean: None,
            executor: Some(&mut executor),
        };
        frame::render_cached(&r, scene, &settings, &mut caches).unwrap()
    };
    let first = cached(&mut cache, &scene);
    assert!(has_shadow_pass(&first), "the first frame renders the maps");
    // The camera moves, twice: the maps are kept, the second frame reuses the first's plan.
    let mut moved = job.scene.camera;
    for step in [Vec3::new(0.4, 0.1, -0.2), Vec3::new(0.1, 0.0, 0.1)] {
        moved.position += step;
        scene.set_camera(moved.view_projection(1.0, 0.05, 50.0), moved.position);
        let frame = cached(&mut cache, &scene);
        assert!(
            !has_shadow_pass(&frame),
            "a camera move renders no shadow map"
        );
        let fresh = frame::render(&r, &scene, &settings).unwrap();
        assert!(has_shadow_pass(&fresh));
        assert_eq!(
            hdr_of(frame).rgb,
            hdr_of(fresh).rgb,
            "kept maps or a kept plan change the image"
        );
    }
    // New lights: the maps are rendered again.
    let view_proj = moved.view_projection(1.0, 0.05, 50.0);
    let lights = probelight::accumulate::FrameLights::default().light_set(&job, 1);
    scene
        .set_lights(&r.ctx, &job.scene_inputs(&settings, &lights, view_proj))
        .unwrap();
    let relit = cached(&mut cache, &scene);
    assert!(has_shadow_pass(&relit), "new lights render the maps again");
    // first (compiled), moved (compiled), moved again (reused), relit (first's shape: reused).
    assert_eq!((executor.plans.misses(), executor.plans.hits()), (2, 2));
    // Each shape's transients made once (two shapes, at most two sets).
    assert!(
        executor.transient_sets_created() <= 2,
        "{}",
        executor.transient_sets_created()
    );
    executor.destroy(&r.ctx);
    scene.destroy(&r.ctx);
    cache.destroy(&r.ctx);
    common::assert_no_validation_messages(&r);
}

/// Frames in flight: new lights go into the current frame copy only (the other frame in
/// flight keeps reading its own buffers), and the other copy takes them up when it is next
/// used, so a frame rendered from it shows the new lights, not the old ones.
#[test]
fn each_frame_copy_keeps_its_lights_until_it_is_used_again() {
    use probelight::frame::{self, Output};
    let r = common::renderer();
    let job = common::job(
        "spot_studio.toml",
        &Overrides {
            lights: Some(8),
            width: Some(32),
            height: Some(32),
            ..Default::default()
        },
    );
    let settings = job.settings(Output::Hdr).unwrap();
    let mut scene = job.upload(&r, &settings).unwrap();
    let old = hdr_of(frame::render(&r, &scene, &settings).unwrap());
    scene.use_frame_copy(&r.ctx, 1).unwrap();
    let copy_1 = scene.bindings(&r).lights;
    let lights = probelight::accumulate::FrameLights::default().light_set(&job, 1);
    let view_proj = job.view_projection(&settings);
    scene
        .set_lights(&r.ctx, &job.scene_inputs(&settings, &lights, view_proj))
        .unwrap();
    let new = hdr_of(frame::render(&r, &scene, &settings).unwrap());
    assert!(old.rgb != new.rgb, "light set 1 looks like light set 0");
    scene.use_frame_copy(&r.ctx, 0).unwrap();
    assert_ne!(
        scene.bindings(&r).lights,
        copy_1,
        "the copies share a buffer"
    );
    let again = hdr_of(frame::render(&r, &scene, &settings).unwrap());
    assert!(again.rgb == new.rgb, "copy 0 still holds the old lights");
    scene.destroy(&r.ctx);
    common::assert_no_validation_messages(&r);
}

/// The studio at 64 x 64 with 16 lights, and what `change` sets.
fn small_studio(change: fn(&mut Overrides)) -> Image {
    let mut overrides = Overrides {
        width: Some(64),
        height: Some(64),
        lights: Some(16),
        ..Overrides::default()
    };
    change(&mut overrides);
    render(&common::scene_path("spot_studio.toml"), &overrides)
}

/// Pre-filtered maps (`--shadow-filter moments`: variance shadow maps, one tap per lookup)
/// shadow like PCF: the studio differs from its PCF render by little, but it differs (the
/// filter ran), and the shadow under the spot stays.
#[test]
fn shadow_moments_shadow_like_pcf() {
    let pcf = small_studio(|_| {});
    let moments = small_studio(|o| o.shadow_filter = Some("moments".to_owned()));
    let unshadowed = small_studio(|o| o.no_shadows = true);
    let error = probelight::metrics::rel_mse(&moments, &pcf).unwrap();
    let shadowing = probelight::metrics::rel_mse(&unshadowed, &pcf).unwrap();
    assert!(error > 0.0, "--shadow-filter moments changed nothing");
    // Measured 0.050 (lavapipe); leaving the shadows out is 11.8 (the pixels under the spot
    // are near black, and relMSE divides by them).
    assert!(
        error < 0.1 && error < 0.02 * shadowing,
        "moments moved the image by relMSE {error}, shadows themselves make {shadowing}"
    );
}

/// The shadow pass sets only what the light batches read to the far plane, each map's corner
/// of its layer and `LOOKUP_REACH_TEXELS` around it (`passes::shadow`), and leaves the rest of
/// the array undefined. The image is the same whether that rest holds the nearest depth (which
/// shadows whatever reads it) or the farthest (`FrameSettings::poison_transients`), for PCF
/// and for moments, on the default scene's 32 maps of 256^2 to 1024^2 texels. (With a margin
/// of 0 instead the PCF image differs: checked by hand.)
#[test]
fn the_light_batches_read_only_what_the_shadow_pass_clears() {
    use probelight::vk::Poison;
    let r = common::renderer();
    for filter in ["pcf", "moments"] {
        let overrides = Overrides {
            width: Some(64),
            height: Some(64),
            shadow_filter: Some(filter.to_owned()),
            ..Default::default()
        };
        let job = Job::prepare(None, &overrides).unwrap();
        let mut settings = job.settings(probelight::frame::Output::Hdr).unwrap();
        let shares = {
            let mut scene = job.upload(&r, &settings).unwrap();
            let shares = scene.shadow_map_shares(0..scene.shadow_map_count);
            scene.destroy(&r.ctx);
            shares
        };
        assert!(
            shares.iter().any(|&s| s < 0.5) && shares.contains(&1.0),
            "{shares:?}: maps of every size"
        );
        let mut poisoned = |depth| {
            settings.poison_transients = Some(Poison { depth });
            common::render_with(&r, &job, &settings).rgb
        };
        assert_eq!(
            poisoned(0.0),
            poisoned(1.0),
            "{filter}: a lookup read what the shadow pass left undefined"
        );
    }
    common::assert_no_validation_messages(&r);
}

/// Shadow level of detail changes what the shadow maps cost, not the picture: the studio
/// rendered with it (the default) and without it (`--no-shadow-lod`: every map at full
/// resolution with every caster triangle, as the paper did) differ, but by little.
#[test]
fn shadow_level_of_detail_keeps_the_image() {
    let with_lod = small_studio(|_| {});
    let without = small_studio(|o| o.no_shadow_lod = true);
    let error = probelight::metrics::rel_mse(&with_lod, &without).unwrap();
    assert!(error > 0.0, "--no-shadow-lod changed nothing");
    // Measured 0.00049 (lavapipe).
    assert!(
        error < 0.0015,
        "level of detail moved the image by relMSE {error}"
    );
}

/// Culling the shadow-map lookups per tile (`passes::light_tiles`) changes no pixel beyond
/// the HDR target's rounding, and neither does every way a light batch can read the tiles: supersampled with
/// edge-aware shading (pixels shaded once at their samples' mean), batches whose maps straddle
/// two batches, pre-filtered moments, the paper's G-buffer, a shadow catcher. Culled, the
/// ground and the catcher start from their batch's upward irradiance and shade only the
/// looked-up maps' lights (`upward_light` in `light_batch.frag`); unculled, they shade every
/// light.
#[test]
fn culling_the_shadow_lookups_per_tile_changes_no_pixel() {
    let r = common::renderer();
    let small = Overrides {
        width: Some(96),
        height: Some(96),
        ..Overrides::default()
    };
    let configs: Vec<(&str, Option<&str>, Overrides)> = vec![
        ("default scene", None, small.clone()),
        (
            "SSAA 3, edges",
            None,
            Overrides {
                ssaa: Some(3),
                ..small.clone()
            },
        ),
        (
            "batches of 5",
            None,
            Overrides {
                batch: Some(5),
                ..small.clone()
            },
        ),
        // Culled, the one batch of 200 maps is cut at 128; compared with the same two batches
        // unculled (a sum over two passes rounds differently in the fp16 target).
        (
            "200 maps",
            None,
            Overrides {
                lights: Some(200),
                shadow_maps: Some(200),
                ..small.clone()
            },
        ),
        (
            "no shadow bias",
            None,
            Overrides {
                shadow_bias: Some(0.0),
                ..small.clone()
            },
        ),
        (
            "moments, SSAA 2",
            None,
            Overrides {
                shadow_filter: Some("moments".into()),
                ssaa: Some(2),
                ..small.clone()
            },
        ),
        (
            "paper G-buffer",
            None,
            Overrides {
                gbuffer: Some("paper".into()),
                ..small.clone()
            },
        ),
        ("shadow catcher", Some("spot_catcher.toml"), small.clone()),
    ];
    for (name, scene, overrides) in configs {
        let job = |no_shadow_culling: bool| {
            let batch = match (no_shadow_culling, overrides.shadow_maps) {
                (true, Some(maps)) if maps > MAX_MAPS => Some(MAX_MAPS),
                _ => overrides.batch,
            };
            let overrides = Overrides {
                no_shadow_culling,
                batch,
                ..overrides.clone()
            };
            match scene {
                Some(scene) => common::job(scene, &overrides),
                None => Job::prepare(None, &overrides).unwrap(),
            }
        };
        let culled = common::render_job(&r, &job(false));
        let everywhere = common::render_job(&r, &job(true));
        let error = probelight::metrics::rel_mse(&culled, &everywhere).unwrap();
        let largest = culled
            .rgb
            .iter()
            .zip(&everywhere.rgb)
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs() / b[c].abs().max(1e-3)))
            .fold(0.0f32, f32::max);
        println!("{name}: relMSE {error:.2e}, largest relative difference {largest:.2e}");
        // The two sum the same terms in another order: a pixel may round to the next fp16
        // value (2^-10 relative) or the one after.
        assert!(
            error < 1e-9 && largest < 2.0 * 2f32.powi(-10),
            "{name}: relMSE {error}, largest {largest}"
        );
    }
}

/// The shares of the first light batch's maps that each pixel's tile looks up, from the
/// `shadow-lookups` debug view (sRGB grey levels): their sum, and the number of pixels that
/// look some map up.
fn shadow_lookups(r: &probelight::renderer::Renderer, overrides: &Overrides) -> (f64, usize) {
    let job = Job::prepare(None, overrides).unwrap();
    let mut settings = job.settings(probelight::frame::Output::Ldr).unwrap();
    settings.debug_view = Some(probelight::passes::debug_view::DebugView::ShadowLookups);
    let mut scene = job.upload(r, &settings).unwrap();
    let frame = probelight::frame::render(r, &scene, &settings);
    scene.destroy(&r.ctx);
    let frame = frame.unwrap();
    common::assert_no_validation_messages(r);
    let to_linear = |c: u8| {
        let c = c as f64 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let shares: Vec<f64> = frame
        .ldr_rgba
        .chunks_exact(4)
        .filter(|p| p[0] > 0)
        .map(|p| to_linear(p[0]))
        .collect();
    (shares.iter().sum::<f64>(), shares.len())
}

/// The culling is not vacuous: on the default scene the tiles look up fewer than 3/4 of the
/// maps on average (the ground away from the spot few, the spot itself most), and without it
/// every pixel with geometry looks up every map.
#[test]
fn the_tiles_look_up_fewer_maps_than_the_batch_has() {
    let r = common::renderer();
    let small = Overrides {
        width: Some(128),
        height: Some(128),
        ..Overrides::default()
    };
    let (culled, _) = shadow_lookups(&r, &small);
    let everywhere = Overrides {
        no_shadow_culling: true,
        ..small.clone()
    };
    let (all, geometry) = shadow_lookups(&r, &everywhere);
    let share = culled / geometry as f64;
    println!("maps looked up: {share:.3} of the batch's on {geometry} pixels with geometry");
    assert!(share < 0.75 && share > 0.05, "{share}");
    assert!((all - geometry as f64).abs() < 1e-6, "{all} on {geometry}");
}

/// Back faces of solids culled (the default) and both sides of every triangle drawn
/// (`--no-back-face-culling`) give the same image up to the shadow maps' depth bias: seen from
/// outside, a closed mesh wound outward shows only front faces, in the G-buffer and in every
/// shadow map. Not vacuous: the spot is a solid, culled in both passes; the ground and the
/// bunny are not.
#[test]
fn culling_the_back_faces_of_solids_changes_no_pixel() {
    let r = common::renderer();
    let bunny =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/spot_bunny_warehouse.toml");
    let small = Overrides {
        width: Some(96),
        height: Some(96),
        ..Overrides::default()
    };
    let configs: Vec<(&str, Option<&Path>, Overrides)> = vec![
        ("default scene", None, small.clone()),
        ("bunny and spot", Some(&bunny), small.clone()),
        (
            "SSAA 2, no shadow bias",
            None,
            Overrides {
                ssaa: Some(2),
                shadow_bias: Some(0.0),
                ..small.clone()
            },
        ),
        (
            "moments, paper G-buffer",
            Some(&bunny),
            Overrides {
                shadow_filter: Some("moments".into()),
                gbuffer: Some("paper".into()),
                ..small.clone()
            },
        ),
    ];
    for (name, scene, overrides) in configs {
        let job = |no_back_face_culling: bool| {
            let overrides = Overrides {
                no_back_face_culling,
                ..overrides.clone()
            };
            Job::prepare(scene, &overrides).unwrap()
        };
        let culled_job = job(false);
        let settings = culled_job.settings(probelight::frame::Output::Hdr).unwrap();
        let mut uploaded = culled_job.upload(&r, &settings).unwrap();
        let gbuffer = uploaded.gbuffer_draws(settings.height * settings.ssaa, true, true);
        let shadows = uploaded.shadow_draws(true);
        uploaded.destroy(&r.ctx);
        let solids = |culled: Vec<bool>| culled.iter().filter(|&&c| c).count();
        let culled_in_gbuffer = solids(gbuffer.iter().map(|d| d.cull_back_faces).collect());
        let culled_in_maps = solids(shadows.iter().map(|d| d.cull_shadow_back_faces).collect());
        assert_eq!(
            (culled_in_gbuffer, culled_in_maps),
            (1, 1),
            "{name}: the spot is a solid, culled in both passes; the ground and the bunny \
             (open at its base) are not"
        );

        let culled = common::render_job(&r, &culled_job);
        let both_sides = common::render_job(&r, &job(true));
        let largest = culled
            .rgb
            .iter()
            .zip(&both_sides.rgb)
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
            .fold(0.0f32, f32::max);
        let differing = culled
            .rgb
            .iter()
            .zip(&both_sides.rgb)
            .filter(|(a, b)| a != b)
            .count();
        let error = probelight::metrics::rel_mse(&culled, &both_sides).unwrap();
        println!("{name}: largest difference {largest:.2e}, {differing} pixels differ, relMSE {error:.2e}");
        // The depth bias grows with a face's slope, so at a caster's outline (as the light
        // sees it) a steep back face could end up nearer than the front face before it; with
        // no bias the two images are one.
        if overrides.shadow_bias == Some(0.0) {
            assert_eq!(largest, 0.0, "{name}");
        } else {
            assert!(error < 5e-5, "{name}: relMSE {error}");
        }
    }
}

/// A cube of side 4 about the origin, wound outward, each face its own four vertices.
fn write_room(path: &Path) {
    let corner = |i: u32| [i & 1, (i >> 1) & 1, (i >> 2) & 1].map(|b| b as f32 * 4.0 - 2.0);
    // Corner bits x = 1, y = 2, z = 4; each face counter-clockwise seen from outside.
    let faces: [([u32; 4], [f32; 3]); 6] = [
        ([0, 2, 3, 1], [0.0, 0.0, -1.0]),
        ([4, 5, 7, 6], [0.0, 0.0, 1.0]),
        ([0, 1, 5, 4], [0.0, -1.0, 0.0]),
        ([2, 6, 7, 3], [0.0, 1.0, 0.0]),
        ([0, 4, 6, 2], [-1.0, 0.0, 0.0]),
        ([1, 3, 7, 5], [1.0, 0.0, 0.0]),
    ];
    let (mut positions, mut normals, mut indices) = (Vec::new(), Vec::new(), Vec::new());
    for (face, normal) in faces {
        let base = positions.len() as u32;
        positions.extend(face.map(corner));
        normals.extend([normal; 4]);
        indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    common::write_gltf(path, &positions, &normals, &indices);
}

/// From inside a solid the camera sees its back faces: the G-buffer draws them (culled, the
/// background would show through the walls), while the shadow maps, which see the solid from
/// outside, still cull. The image is the one with both sides drawn.
#[test]
fn a_camera_inside_a_solid_sees_its_walls() {
    let r = common::renderer();
    let dir = common::temp_dir("shadows-room");
    write_room(&dir.join("room.gltf"));
    let studio = common::repo().join("assets/studio.exr");
    let scene = common::write_scene(
        &dir,
        &format!(
            r#"
[environment]
path = "{}"
[camera]
position = [0.5, 0.3, 1.0]
target = [-1.0, -0.5, -1.5]
[[object]]
path = "room.gltf"
[ground]
enabled = false
[render]
width = 48
height = 48
lights = 16
glow = false
"#,
            studio.display()
        ),
    );
    let job = |no_back_face_culling: bool| {
        let overrides = Overrides {
            no_back_face_culling,
            ..Overrides::default()
        };
        Job::prepare(Some(&scene), &overrides).unwrap()
    };
    let culled_job = job(false);
    let settings = culled_job.settings(probelight::frame::Output::Hdr).unwrap();
    let mut uploaded = culled_job.upload(&r, &settings).unwrap();
    let gbuffer = uploaded.gbuffer_draws(settings.height, true, true);
    let shadows = uploaded.shadow_draws(true);
    uploaded.destroy(&r.ctx);
    assert!(
        gbuffer.iter().all(|d| !d.cull_back_faces),
        "seen from inside"
    );
    assert!(
        shadows.iter().all(|d| d.cull_shadow_back_faces),
        "a solid to the maps"
    );

    let culled = common::render_job(&r, &culled_job);
    let both_sides = common::render_job(&r, &job(true));
    let error = probelight::metrics::rel_mse(&culled, &both_sides).unwrap();
    assert!(error < 5e-5, "relMSE {error}");
}
