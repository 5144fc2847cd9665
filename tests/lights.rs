//! CPU tests of `probelight::env`: loading, cleaning, light extraction and its energy.
//!
//! The real maps are read from `../shared/assets/hdri` (or `$PROBELIGHT_SHARED_ASSETS/hdri`);
//! where they are absent, tests that need them fail under CI and say what they skipped
//! elsewhere (`common::missing_input`).

mod common;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use glam::Vec3;
use probelight::env::{
    extract_lights, extract_lights_with, irradiance_error, luminance, uniform_grid,
    uv_from_direction, EnvError, EnvMap, ExtractOptions, Hemisphere, LightPosition, LightSet,
    Method, Partition,
};

const PARTITIONING: [Method; 2] = [Method::MedianCut, Method::VarianceMin];
const BOTH: [Hemisphere; 2] = [Hemisphere::Upper, Hemisphere::Full];

fn shared_hdri() -> Option<PathBuf> {
    let root = std::env::var_os("PROBELIGHT_SHARED_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets"));
    let dir = root.join("hdri");
    if dir.is_dir() {
        Some(dir)
    } else {
        common::missing_input(&format!(
            "no shared maps at {} (set PROBELIGHT_SHARED_ASSETS)",
            dir.display()
        ));
        None
    }
}

fn shared_maps() -> Vec<PathBuf> {
    let Some(dir) = shared_hdri() else {
        return Vec::new();
    };
    let mut maps: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("shared hdri folder is readable")
        .map(|e| e.expect("directory entry").path())
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("hdr" | "exr")))
        .collect();
    maps.sort();
    maps
}

fn relative_difference(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3)
        .map(|c| (a[c] - b[c]).abs() / b[c].abs().max(1e-300))
        .fold(0.0, f64::max)
}

fn assert_energy_conserved(set: &LightSet, what: &str) {
    let d = relative_difference(set.total_rgb, set.map_integral_rgb);
    assert!(
        d < 1e-6,
        "{what}: lights sum {:?} vs map {:?} (rel {d:e})",
        set.total_rgb,
        set.map_integral_rgb
    );
}

fn angle_between(a: Vec3, b: Vec3) -> f32 {
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos()
}

/// A dim map with one very bright texel at `(x, y)`.
fn spike_map(width: usize, height: usize, x: usize, y: usize, peak: f32) -> EnvMap {
    let mut map = EnvMap::constant(width, height, [0.01; 3]);
    map.texels[y * width + x] = [peak; 3];
    map
}

fn hdr_bytes(map: &EnvMap) -> Vec<u8> {
    let pixels: Vec<image::Rgb<f32>> = map.texels.iter().map(|&t| image::Rgb(t)).collect();
    let mut bytes = Vec::new();
    image::codecs::hdr::HdrEncoder::new(&mut bytes)
        .encode(&pixels, map.width, map.height)
        .expect("encode hdr");
    bytes
}

fn exr_bytes(map: &EnvMap, dir: &Path) -> Vec<u8> {
    let path = dir.join("map.exr");
    map.write_exr(&path).expect("write exr");
    std::fs::read(&path).expect("read back exr")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("probelight-lights-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

// ---------------------------------------------------------------- energy

#[test]
fn constant_map_integrates_to_2pi_and_4pi() {
    let radiance = 0.7;
    let map = EnvMap::constant(512, 256, [radiance; 3]);
    for (hemisphere, expected) in [(Hemisphere::Upper, 2.0 * PI), (Hemisphere::Full, 4.0 * PI)] {
        let expected = expected * radiance as f64;
        let integral = map.integral(hemisphere);
        // The midpoint rule over 128 or 256 rows is good to ~1e-5.
        assert!(
            relative_difference(integral, [expected; 3]) < 1e-4,
            "{hemisphere}: {integral:?}"
        );
        for method in Method::ALL {
            let set = extract_lights(&map, 64, method, hemisphere);
            let tolerance = if method == Method::Uniform {
                1e-4
            } else {
                1e-6
            };
            let d = relative_difference(set.total_rgb, integral);
            assert!(
                d < tolerance,
                "{method} {hemisphere}: {:?} vs {integral:?}",
                set.total_rgb
            );
            assert_eq!(
                set.lights.len(),
                64,
                "{method} {hemisphere}: equal lights are not merged"
            );
            if hemisphere == Hemisphere::Upper {
                assert!(
                    set.lights.iter().all(|l| l.dir.y >= 0.0),
                    "{method}: light below horizon"
                );
            }
            assert!(set
                .lights
                .iter()
                .all(|l| (l.dir.length() - 1.0).abs() < 1e-5));
        }
    }
}

#[test]
fn partitioning_methods_give_exactly_n_lights_for_any_n() {
    let map = EnvMap::constant(256, 128, [1.0, 0.5, 0.25]);
    for method in PARTITIONING {
        for n in [1, 2, 3, 5, 17, 100, 1000] {
            let set = extract_lights(&map, n, method, Hemisphere::Upper);
            assert_eq!(set.lights.len(), n, "{method} n={n}");
            assert_energy_conserved(&set, &format!("{method} n={n}"));
        }
    }
}

#[test]
fn uniform_grid_has_n_cells_in_documented_rows() {
    assert_eq!(uniform_grid(64, Hemisphere::Upper), vec![16; 4]);
    assert_eq!(uniform_grid(32, Hemisphere::Full), vec![8; 4]);
    for hemisphere in BOTH {
        for n in [1, 2, 7, 16, 63, 64, 65, 1000, 1024] {
            let rows = uniform_grid(n, hemisphere);
            assert_eq!(rows.iter().sum::<usize>(), n, "{hemisphere} n={n}");
            let (min, max) = (rows.iter().min().unwrap(), rows.iter().max().unwrap());
            assert!(max - min <= 1, "{hemisphere} n={n}: {rows:?}");
        }
    }
}

#[test]
fn uniform_converges_to_the_integral_on_a_smooth_map() {
    // A sky that brightens toward the zenith and varies with azimuth.
    let (width, height) = (256, 128);
    let mut map = EnvMap::constant(width, height, [0.0; 3]);
    for y in 0..height {
        for x in 0..width {
            let d = map.texel_direction(x, y);
            let v = (1.0 + 4.0 * d.y.max(0.0).powi(4) + 0.3 * d.x) as f32;
            map.texels[y * width + x] = [v, 0.5 * v, 0.25 * v];
        }
    }
    for hemisphere in BOTH {
        let integral = map.integral(hemisphere);
        let errors: Vec<f64> = [4, 64, 1024]
            .iter()
            .map(|&n| {
                relative_difference(
                    extract_lights(&map, n, Method::Uniform, hemisphere).total_rgb,
                    integral,
                )
            })
            .collect();
        assert!(
            errors[2] < errors[0] && errors[2] < 1e-3,
            "{hemisphere}: {errors:?}"
        );
    }
}

#[test]
fn energy_is_conserved_on_every_shared_map() {
    for path in shared_maps() {
        let (map, _) = EnvMap::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for method in PARTITIONING {
            for hemisphere in BOTH {
                for n in [100, 1024] {
                    let set = extract_lights(&map, n, method, hemisphere);
                    assert_energy_conserved(
                        &set,
                        &format!("{} {method} {hemisphere} n={n}", path.display()),
                    );
                    assert!(set.lights.len() <= n && !set.lights.is_empty());
                }
            }
        }
    }
}

/// The window and `render --accumulate` keep one partition for all frames of a still view:
/// its lights must be those a fresh extraction gives, whatever order the frames come in.
#[test]
fn a_kept_partition_gives_every_frame_the_lights_of_a_new_one() {
    let Some(dir) = shared_hdri() else { return };
    let (map, _) = EnvMap::load(&dir.join("sunset.exr")).unwrap_or_else(|e| panic!("{e}"));
    for method in PARTITIONING {
        let options = ExtractOptions {
            below_horizon: 0.1,
            ..ExtractOptions::default()
        };
        let partition = Partition::new(&map, 48, method, Hemisphere::Upper, &options);
        let positions = (0..6)
            .rev()
            .map(|frame| LightPosition::Stratified { frame })
            .chain([LightPosition::Centroid]);
        for position in positions {
            let fresh = extract_lights_with(
                &map,
                48,
                method,
                Hemisphere::Upper,
                &ExtractOptions {
                    position,
                    ..options
                },
            );
            assert_eq!(
                partition.lights(&map, position),
                fresh,
                "{method} {position:?}"
            );
        }
    }
}

#[test]
fn dim_lights_are_merged_and_energy_kept() {
    // Bright upper half of the sky, nearly black elsewhere: most uniform cells are dim.
    let (width, height) = (128, 64);
    let mut map = EnvMap::constant(width, height, [1e-7; 3]);
    for y in 0..height / 4 {
        for x in 0..width {
            map.texels[y * width + x] = [5.0; 3];
        }
    }
    let options = ExtractOptions::default();
    for method in Method::ALL {
        let all = extract_lights_with(
            &map,
            64,
            method,
            Hemisphere::Full,
            &ExtractOptions {
                dim_fraction: 0.0,
                ..ExtractOptions::default()
            },
        );
        let merged = extract_lights_with(&map, 64, method, Hemisphere::Full, &options);
        assert!(merged.lights.len() <= all.lights.len(), "{method}");
        if method == Method::Uniform {
            assert!(
                merged.lights.len() < all.lights.len(),
                "{method}: nothing merged"
            );
        }
        let d = relative_difference(merged.total_rgb, all.total_rgb);
        assert!(d < 1e-6, "{method}: merging changed the energy by {d}");
        let mean = luminance_of(&all) / 64.0;
        assert!(
            merged
                .lights
                .iter()
                .all(|l| luminance(l.rgb) >= 0.01 * mean),
            "{method}"
        );
    }
}

fn luminance_of(set: &LightSet) -> f64 {
    set.lights.iter().map(|l| luminance(l.rgb)).sum()
}

// ---------------------------------------------------------------- small bright sources

#[test]
fn partitioning_finds_a_single_bright_texel_and_uniform_misses_it() {
    let (width, height, x, y) = (256, 128, 77, 40);
    let map = spike_map(width, height, x, y, 1e5);
    let spike_dir = map.texel_direction(x, y).as_vec3();
    let spike_energy = 1e5 * map.texel_solid_angle(y);
    let texel_angle = (PI / height as f64) as f32;
    for method in PARTITIONING {
        let set = extract_lights(&map, 16, method, Hemisphere::Upper);
        let nearest = set
            .lights
            .iter()
            .min_by(|a, b| {
                angle_between(a.dir, spike_dir).total_cmp(&angle_between(b.dir, spike_dir))
            })
            .unwrap();
        let angle = angle_between(nearest.dir, spike_dir);
        assert!(
            angle <= texel_angle,
            "{method}: nearest light {angle} rad from the spike"
        );
        let carried = nearest.rgb[0] as f64 / spike_energy;
        assert!(
            (0.99..1.05).contains(&carried),
            "{method}: carries {carried} of the spike"
        );
    }
    // The paper's failure: with 16 grid lights, the spike falls between cell centres.
    let uniform = extract_lights(&map, 16, Method::Uniform, Hemisphere::Upper);
    let integral = map.integral(Hemisphere::Upper)[0];
    assert!(
        uniform.total_rgb[0] < 0.1 * integral,
        "uniform caught the spike: {:?}",
        uniform.total_rgb
    );
    assert!(uniform
        .lights
        .iter()
        .all(|l| (l.rgb[0] as f64) < 0.01 * spike_energy));
}

#[test]
fn variance_min_beats_median_cut_on_irradiance_error() {
    // Two small sources and a gradient sky.
    let (width, height) = (256, 128);
    let mut map = spike_map(width, height, 30, 20, 300.0);
    map.texels[50 * width + 180] = [800.0; 3];
    for y in 0..height / 2 {
        for x in 0..width {
            map.texels[y * width + x][2] += 1.0 - y as f32 / height as f32;
        }
    }
    for n in [16, 64, 256] {
        let error = |m| {
            irradiance_error(
                &map,
                &extract_lights(&map, n, m, Hemisphere::Upper),
                Hemisphere::Upper,
                256,
            )
        };
        let (median, variance) = (error(Method::MedianCut), error(Method::VarianceMin));
        assert!(
            variance < median,
            "n={n}: variance-min {variance} vs median cut {median}"
        );
    }
}

// ---------------------------------------------------------------- rotation

#[test]
fn rotation_follows_mitsuba_and_keeps_energy() {
    let (width, height) = (360, 180);
    // A spike toward +Z (u = 0.5, on the horizon).
    let map = spike_map(width, height, width / 2, height / 2, 1e4);
    let rotated = map.rotated_y(90.0);
    // Mitsuba rotate([0,1,0], 90) on the emitter: world d looks up R(-90) d; R(-90) +X = +Z.
    assert!(
        rotated.radiance(Vec3::X)[0] > 1e3,
        "spike not at +X after rotating"
    );
    assert!(rotated.radiance(Vec3::Z)[0] < 1.0);
    assert!(
        relative_difference(
            rotated.integral(Hemisphere::Full),
            map.integral(Hemisphere::Full)
        ) < 1e-6
    );
    let light = extract_lights(&rotated, 8, Method::MedianCut, Hemisphere::Full)
        .lights
        .into_iter()
        .max_by(|a, b| a.rgb[0].total_cmp(&b.rgb[0]))
        .unwrap();
    assert!(
        angle_between(light.dir, Vec3::X) < 0.02,
        "brightest light at {}",
        light.dir
    );
    // Whole turns and fractional shifts keep the integral too.
    assert_eq!(map.rotated_y(360.0), map);
    let fractional = map.rotated_y(12.345);
    assert!(
        relative_difference(
            fractional.integral(Hemisphere::Full),
            map.integral(Hemisphere::Full)
        ) < 1e-6
    );
    assert!(
        relative_difference(
            map.rotated_y(-30.0)
                .rotated_y(30.0)
                .integral(Hemisphere::Full),
            map.integral(Hemisphere::Full)
        ) < 1e-6
    );
}

#[test]
fn scaled_multiplies_energy() {
    let map = EnvMap::constant(64, 32, [1.0, 2.0, 3.0]);
    let integral = map.integral(Hemisphere::Full);
    let scaled = map.scaled(2.5).integral(Hemisphere::Full);
    assert!(relative_difference(scaled, integral.map(|c| c * 2.5)) < 1e-6);
}

#[test]
fn radiance_is_bilinear_and_uv_follows_the_contract() {
    let (u, v) = uv_from_direction(Vec3::new(0.0, 0.0, -1.0));
    assert!(u.abs() < 1e-9 && (v - 0.5).abs() < 1e-9);
    let (u, _) = uv_from_direction(Vec3::X);
    assert!((u - 0.25).abs() < 1e-9);
    let (_, v) = uv_from_direction(Vec3::Y);
    assert!(v.abs() < 1e-9);
    // Two columns 0 and 1: halfway between their centres is the mean.
    let mut map = EnvMap::constant(4, 2, [0.0; 3]);
    map.texels[1] = [4.0; 3];
    map.texels[5] = [4.0; 3];
    let halfway = probelight::env::direction_from_uv(0.25, 0.25).as_vec3();
    assert!((map.radiance(halfway)[0] - 2.0).abs() < 1e-4);
    assert_eq!(
        map.radiance(Vec3::NAN),
        map.radiance(Vec3::Y),
        "no panic on NaN"
    );
}

// ---------------------------------------------------------------- small and black maps

#[test]
fn one_texel_and_black_maps_work() {
    let one = EnvMap::constant(1, 1, [2.0; 3]);
    for method in Method::ALL {
        for hemisphere in BOTH {
            let set = extract_lights(&one, 16, method, hemisphere);
            assert!(!set.lights.is_empty(), "{method} {hemisphere}");
            assert!(set
                .lights
                .iter()
                .all(|l| l.dir.is_finite() && l.rgb.iter().all(|c| c.is_finite())));
        }
    }
    let black = EnvMap::constant(64, 32, [0.0; 3]);
    for method in Method::ALL {
        let set = extract_lights(&black, 64, method, Hemisphere::Upper);
        assert_eq!(set.lights.len(), 1, "{method}: a black map gives one light");
        assert_eq!(set.lights[0].rgb, [0.0; 3]);
        assert_eq!(set.lights[0].dir, Vec3::Y);
        assert_eq!(irradiance_error(&black, &set, Hemisphere::Upper, 64), 0.0);
    }
    assert_eq!(
        extract_lights(&black, 0, Method::MedianCut, Hemisphere::Full)
            .lights
            .len(),
        1
    );
}

// ---------------------------------------------------------------- loading

#[test]
fn every_shared_map_loads_clean_and_finite() {
    for path in shared_maps() {
        let (map, report) = EnvMap::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((map.width, map.height), (512, 256), "{}", path.display());
        assert!(
            map.texels
                .iter()
                .flatten()
                .all(|c| c.is_finite() && *c >= 0.0),
            "{}",
            path.display()
        );
        // Cleaning keeps the integral of the file's values (sum over the signed values).
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if report.negative > 0 {
            assert!(report.negative_energy.iter().any(|&e| e > 0.0), "{name}");
        }
        assert_eq!(report.unrecovered_energy, [0.0; 3], "{name}");
    }
}

#[test]
fn dwab_and_zip_versions_of_city_agree() {
    let Some(dir) = shared_hdri() else { return };
    let (dwab, _) = EnvMap::load(&dir.join("city-dwab.exr")).expect("dwab loads");
    let (zip, _) = EnvMap::load(&dir.join("city.exr")).expect("zip loads");
    assert_eq!((dwab.width, dwab.height), (zip.width, zip.height));
    let d = relative_difference(
        dwab.integral(Hemisphere::Full),
        zip.integral(Hemisphere::Full),
    );
    assert!(d < 1e-3, "integrals differ by {d}");
}

#[test]
fn rle_hdr_and_exr_of_studio_agree() {
    let Some(dir) = shared_hdri() else { return };
    let (hdr, _) = EnvMap::load(&dir.join("studio.hdr")).expect("hdr loads");
    let (exr, _) = EnvMap::load(&dir.join("studio.exr")).expect("exr loads");
    // RGBE keeps ~1% per texel; the integral agrees far better.
    let d = relative_difference(
        hdr.integral(Hemisphere::Full),
        exr.integral(Hemisphere::Full),
    );
    assert!(d < 0.02, "integrals differ by {d}");
}

#[test]
fn hdr_round_trip_with_rle_and_flat_scanlines() {
    let mut map = EnvMap::constant(64, 32, [0.25, 0.5, 1.0]);
    map.texels[100] = [100.0, 10.0, 1.0];
    let (decoded, report) = EnvMap::from_bytes(&hdr_bytes(&map), "rle.HDR").expect("rle hdr");
    assert!(report.is_clean());
    assert_eq!((decoded.width, decoded.height), (64, 32));
    for (a, b) in decoded.texels.iter().zip(&map.texels) {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() <= 0.01 * b[c], "{a:?} vs {b:?}");
        }
    }
    // Flat (uncompressed) scanlines under the `#?RGBE` signature; exponent +1 doubles.
    let mut flat = b"#?RGBE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 2\n".to_vec();
    flat.extend_from_slice(&[128, 128, 128, 129, 128, 128, 128, 130]);
    let (decoded, _) = EnvMap::from_bytes(&flat, "flat.hdr").expect("flat hdr");
    let (a, b) = (decoded.texels[0][0], decoded.texels[1][0]);
    assert!(
        (a - 1.0).abs() < 0.01 && (b - 2.0 * a).abs() < 1e-6,
        "{a} {b}"
    );
}

#[test]
fn exr_round_trip_is_exact_and_cleans_bad_values() {
    let dir = temp_dir("exr");
    let mut map = EnvMap::constant(32, 16, [1.0; 3]);
    map.texels[3] = [f32::NAN, 1.0, 1.0];
    map.texels[40] = [f32::INFINITY, 1.0, f32::NEG_INFINITY];
    map.texels[200] = [-0.5, 2.0, 1.0];
    map.texels[201] = [7.0, 2.0, 1.0];
    let bytes = exr_bytes(&map, &dir);
    let (decoded, report) = EnvMap::from_bytes(&bytes, "bad.exr").expect("exr");
    assert_eq!((report.nan, report.infinite, report.negative), (1, 2, 1));
    assert!(decoded
        .texels
        .iter()
        .flatten()
        .all(|c| c.is_finite() && *c >= 0.0));
    assert_eq!(
        decoded.texels[40],
        [7.0, 1.0, 0.0],
        "+inf becomes the channel's largest finite value"
    );
    // The red channel's signed integral (NaN and inf replaced as above) is kept.
    let mut expected = map.clone();
    expected.texels[3][0] = 0.0;
    expected.texels[40] = [7.0, 1.0, 0.0];
    let want = expected.integral(Hemisphere::Full)[0];
    let got = decoded.integral(Hemisphere::Full)[0];
    assert!(((got - want) / want).abs() < 1e-6, "{got} vs {want}");

    // A clean map survives write_exr -> from_bytes bit for bit.
    let clean = EnvMap::constant(5, 3, [0.125, 3.5, 1e-3]).scaled(1.7);
    let (back, report) = EnvMap::from_bytes(&exr_bytes(&clean, &dir), "clean.exr").expect("exr");
    assert!(report.is_clean());
    assert_eq!(back, clean);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn negative_texels_borrow_from_neighbours_deterministically() {
    let mut map = EnvMap::constant(64, 32, [1.0; 3]);
    for i in [500, 501, 900, 1500] {
        map.texels[i] = [-3.0, -0.5, 0.0];
    }
    let before = map.integral(Hemisphere::Full);
    let mut a = map.clone();
    let report = a.sanitize();
    assert_eq!(report.negative, 8);
    assert!(relative_difference(a.integral(Hemisphere::Full), before) < 1e-6);
    assert!(a.texels.iter().flatten().all(|&c| c >= 0.0));
    // Far texels are untouched: the deficit stays local.
    assert_eq!(a.texels[2000], [1.0; 3]);
    let mut b = map.clone();
    b.sanitize();
    assert_eq!(a, b);
}

/// Radiance near f32's top (an RGBE exponent of 127: found by `probelight fuzz`) would sum to
/// infinite lights: it is clamped to MAX_RADIANCE, and every method's lights stay finite.
#[test]
fn radiance_near_the_top_of_f32_is_clamped_and_lights_stay_finite() {
    let mut map = EnvMap::constant(16, 8, [3e38, 1.0, 3e38]);
    map.texels[5] = [f32::INFINITY, 2e38, 1.0];
    let report = map.sanitize();
    // Red and blue of every texel but the fifth, and its green (its red is the infinity).
    assert_eq!(report.too_bright, 127 + 127 + 1, "{report}");
    assert_eq!(report.infinite, 1, "{report}");
    assert!(report.to_string().contains("clamped"), "{report}");
    assert!(map
        .texels
        .iter()
        .flatten()
        .all(|&c| c <= probelight::env::MAX_RADIANCE));
    for method in [Method::Uniform, Method::MedianCut, Method::VarianceMin] {
        let set = extract_lights(&map, 16, method, Hemisphere::Full);
        assert!(
            set.lights
                .iter()
                .all(|l| l.rgb.iter().all(|c| c.is_finite())),
            "{method:?}"
        );
    }
}

#[test]
fn a_channel_with_negative_integral_becomes_black() {
    let mut map = EnvMap::constant(8, 4, [-1.0, 1.0, 1.0]);
    map.texels[0][0] = 0.1;
    let report = map.sanitize();
    assert!(report.unrecovered_energy[0] > 0.0);
    assert!(map.texels.iter().all(|t| t[0] == 0.0 && t[1] == 1.0));
}

// ---------------------------------------------------------------- broken input

fn assert_rejected(bytes: &[u8], name: &str, expect: &str) {
    match EnvMap::from_bytes(bytes, name) {
        Ok((map, _)) => panic!(
            "{name}: accepted a broken file as {}x{}",
            map.width, map.height
        ),
        Err(e) => {
            let message = e.to_string();
            assert!(
                message.starts_with(name),
                "message does not name the file: {message}"
            );
            assert!(
                !message.contains('\n'),
                "message is not one line: {message}"
            );
            assert!(
                message.contains(expect),
                "{name}: '{message}' should mention '{expect}'"
            );
        }
    }
}

#[test]
fn missing_file_and_unknown_extension_are_errors() {
    let missing = Path::new("/nonexistent/probelight/sky.exr");
    let err = EnvMap::load(missing).unwrap_err();
    assert!(matches!(err, EnvError::Io { .. }));
    assert!(err.to_string().contains("sky.exr"));
    assert_rejected(b"whatever", "sky.png", "unknown environment map extension");
    assert_rejected(b"whatever", "sky", "unknown environment map extension");
}

#[test]
fn broken_hdr_files_are_errors() {
    // Varied texels, so that run-length encoding cannot shrink the scanlines much.
    let mut map = EnvMap::constant(64, 32, [1.0; 3]);
    for (i, t) in map.texels.iter_mut().enumerate() {
        *t = [(i % 7) as f32, (i % 13) as f32, (i % 3) as f32];
    }
    let good = hdr_bytes(&map);
    assert_rejected(b"", "empty.hdr", "signature");
    assert_rejected(b"GIF89a garbage", "garbage.hdr", "signature");
    assert_rejected(&good[..good.len() / 2], "truncated.hdr", "not a readable");
    assert_rejected(
        b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n",
        "no-dimensions.hdr",
        "not a readable",
    );
    assert_rejected(b"#?RADIANCE\n\n-Y 0 +X 16\n", "zero.hdr", "empty");
    assert_rejected(
        b"#?RADIANCE\n\n-Y 100000 +X 200000\n",
        "absurd.hdr",
        "limit",
    );
    assert_rejected(
        b"#?RADIANCE\n\n-Y 4096 +X 8192\n\x02\x02\x20\x00",
        "lying.hdr",
        "too few",
    );
    assert_rejected(
        b"#?RADIANCE\n\n-Y 2 +X x\n",
        "bad-number.hdr",
        "not a readable",
    );
    // A corrupt run length inside an otherwise complete file.
    let mut corrupt = good.clone();
    let body = corrupt.len() - 200;
    corrupt[body..].fill(0xff);
    assert_rejected(&corrupt, "corrupt.hdr", "not a readable");
}

#[test]
fn broken_exr_files_are_errors() {
    let dir = temp_dir("broken-exr");
    let good = exr_bytes(&EnvMap::constant(64, 32, [1.0; 3]), &dir);
    assert_rejected(b"", "empty.exr", "not a readable");
    assert_rejected(b"\x76\x2f\x31\x01garbage", "garbage.exr", "not a readable");
    assert_rejected(&good[..good.len() / 2], "truncated.exr", "not a readable");
    assert_rejected(&good[..40], "header-only.exr", "not a readable");
    // Patch the data window (box2i: xmin, ymin, xmax, ymax) to claim other sizes.
    let with_window = |xmax: i32, ymax: i32| {
        let mut bytes = good.clone();
        let key = b"dataWindow\0box2i\0";
        let at = bytes
            .windows(key.len())
            .position(|w| w == key)
            .expect("dataWindow")
            + key.len()
            + 4;
        bytes[at + 8..at + 12].copy_from_slice(&xmax.to_le_bytes());
        bytes[at + 12..at + 16].copy_from_slice(&ymax.to_le_bytes());
        bytes
    };
    assert_rejected(&with_window(99_999, 99_999), "absurd.exr", "limit");
    assert_rejected(&with_window(8191, 4095), "lying.exr", "too few");
    // Twice the rows the file holds: plausible by size, but the chunks are missing.
    assert_rejected(&with_window(63, 63), "missing-chunks.exr", "not a readable");
    assert_rejected(&with_window(-5, 31), "negative.exr", "not a readable");
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------- output

#[test]
fn json_has_the_contract_shape() {
    let map = EnvMap::constant(64, 32, [1.0; 3]);
    let set = extract_lights(&map, 4, Method::MedianCut, Hemisphere::Upper);
    let json = set.to_json();
    let lights = json["lights"].as_array().expect("lights array");
    assert_eq!(lights.len(), 4);
    assert_eq!(lights[0]["dir"].as_array().unwrap().len(), 3);
    assert_eq!(lights[0]["rgb"].as_array().unwrap().len(), 3);
    assert_eq!(json["total_rgb"].as_array().unwrap().len(), 3);
    assert_eq!(json["map_integral_rgb"].as_array().unwrap().len(), 3);
    assert_eq!(set.to_string().lines().count(), 4);
}

#[test]
fn methods_parse_and_print_their_cli_names() {
    for method in Method::ALL {
        assert_eq!(method.to_string().parse::<Method>(), Ok(method));
    }
    assert_eq!("median-cut".parse::<Method>(), Ok(Method::MedianCut));
    assert!("median"
        .parse::<Method>()
        .unwrap_err()
        .contains("median-cut"));
    assert_eq!("upper".parse::<Hemisphere>(), Ok(Hemisphere::Upper));
    assert_eq!(Hemisphere::default_for_scene(true), Hemisphere::Upper);
}

#[test]
fn plot_writes_a_whole_png_or_nothing() {
    let dir = temp_dir("plot");
    let map = spike_map(128, 64, 20, 10, 1e3);
    let set = extract_lights(&map, 16, Method::MedianCut, Hemisphere::Upper);
    let path = dir.join("lights.png");
    probelight::env::plot_lights(&map, &set, &path).expect("plot");
    let png = image::open(&path).expect("a readable png");
    assert_eq!((png.width(), png.height()), (512, 256));
    let into_missing = dir.join("no-such-dir").join("lights.png");
    let err = probelight::env::plot_lights(&map, &set, &into_missing).unwrap_err();
    assert!(err.to_string().contains("lights.png"));
    assert!(!into_missing.exists());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "temporary files left: {leftovers:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn mutated_files_never_panic() {
    let dir = temp_dir("mutated");
    let mut map = EnvMap::constant(40, 20, [1.0; 3]);
    for (i, t) in map.texels.iter_mut().enumerate() {
        *t = [(i % 7) as f32, (i % 13) as f32 * 0.1, (i % 5) as f32];
    }
    let originals = [(exr_bytes(&map, &dir), "m.exr"), (hdr_bytes(&map), "m.hdr")];
    // xorshift64: a fixed, dependency-free sequence of mutations.
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for i in 0..2000 {
        let (original, name) = &originals[i % 2];
        let mut bytes = original.clone();
        for _ in 0..1 + next() % 8 {
            let at = next() as usize % bytes.len();
            match next() % 4 {
                0 => bytes[at] = next() as u8,
                1 => bytes[at] ^= 1 << (next() % 8),
                2 => bytes.truncate(at.max(1)),
                _ => bytes[at] = 0xff,
            }
        }
        if let Ok((map, _)) = EnvMap::from_bytes(&bytes, name) {
            assert!(map
                .texels
                .iter()
                .flatten()
                .all(|c| c.is_finite() && *c >= 0.0));
            extract_lights(&map, 8, Method::VarianceMin, Hemisphere::Upper);
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_scene_numbers_do_not_poison_the_map() {
    let map = EnvMap::constant(16, 8, [1.0; 3]);
    assert!(map
        .clone()
        .scaled(f32::NAN)
        .texels
        .iter()
        .flatten()
        .all(|&c| c == 0.0));
    assert!(map
        .clone()
        .scaled(-1.0)
        .texels
        .iter()
        .flatten()
        .all(|&c| c == 0.0));
    assert!(map
        .clone()
        .scaled(f32::MAX)
        .scaled(10.0)
        .texels
        .iter()
        .flatten()
        .all(|c| c.is_finite()));
    assert_eq!(map.rotated_y(f32::INFINITY), map);
    let capped = extract_lights(&map, usize::MAX, Method::Uniform, Hemisphere::Full);
    assert!(capped.lights.len() <= probelight::env::MAX_EXTRACTED_LIGHTS);
}

/// `--keep-dim-lights` (`render.merge_dim_lights = false`) keeps the paper's whole grid: on the
/// built-in map, whose lower sky is dark, the uniform grid of 64 merges some of its lights into
/// their neighbours by default, and keeps all 64 with the option; the energy is the same.
#[test]
fn keeping_dim_lights_keeps_the_whole_grid() {
    use probelight::job::{Job, Overrides};
    let uniform = Overrides {
        lights: Some(64),
        method: Some("uniform".into()),
        ..Overrides::default()
    };
    let merged = Job::prepare(None, &uniform).unwrap().lights;
    let kept = Job::prepare(
        None,
        &Overrides {
            keep_dim_lights: true,
            ..uniform
        },
    )
    .unwrap()
    .lights;
    assert_eq!(kept.lights.len(), 64);
    assert!(merged.lights.len() < 64, "{} lights", merged.lights.len());
    for c in 0..3 {
        let (a, b) = (merged.total_rgb[c], kept.total_rgb[c]);
        assert!((a - b).abs() <= 1e-5 * b, "channel {c}: {a} vs {b}");
    }
}

/// With a band under the horizon (a finite ground's, `Scene::horizon_band`), the partitioning
/// methods place lights over the hemisphere and the band apart: every light lies on one side
/// of the horizon, the lights under it carry exactly the band's energy, and together they
/// carry the widened cap's. The uniform grid keeps to the hemisphere.
#[test]
fn band_under_the_horizon_gets_lights_of_its_own() {
    let band = 0.2f64;
    let mut map = EnvMap::constant(256, 128, [1.0; 3]);
    // A bright row just above the horizon and one in the band: regions across the horizon
    // would pull light from one side to the other.
    for x in 0..map.width {
        map.texels[63 * map.width + x] = [20.0; 3];
        map.texels[65 * map.width + x] = [20.0; 3];
    }
    let options = ExtractOptions {
        below_horizon: band,
        ..ExtractOptions::default()
    };
    let cap = Hemisphere::Upper.widened(band);
    let upper_rows = Hemisphere::Upper.rows(map.height);
    let band_energy = luminance(map.integral_over(cap).map(|c| c as f32))
        - luminance(map.integral(Hemisphere::Upper).map(|c| c as f32));
    for method in PARTITIONING {
        let set = extract_lights_with(&map, 64, method, Hemisphere::Upper, &options);
        assert_eq!(set.cap, cap, "{method}");
        let below: Vec<_> = set.lights.iter().filter(|l| l.dir.y < 0.0).collect();
        assert!(!below.is_empty(), "{method}: no light under the horizon");
        let lowest = set.lights.iter().map(|l| l.dir.y).fold(1.0f32, f32::min);
        assert!(
            f64::from(lowest) >= -band.sin() - 1e-6,
            "{method}: a light at y = {lowest} is below the band"
        );
        let below_energy: f64 = below.iter().map(|l| luminance(l.rgb)).sum();
        assert!(
            (below_energy - band_energy).abs() <= 1e-4 * band_energy,
            "{method}: lights under the horizon carry {below_energy}, the band {band_energy}"
        );
        for c in 0..3 {
            let (total, integral) = (set.total_rgb[c], set.map_integral_rgb[c]);
            assert!(
                (total - integral).abs() <= 1e-5 * integral,
                "{method}: {total} vs {integral}"
            );
        }
    }
    let grid = extract_lights_with(&map, 64, Method::Uniform, Hemisphere::Upper, &options);
    assert_eq!(grid.cap, Hemisphere::Upper.cap());
    assert!(grid.lights.iter().all(|l| l.dir.y >= 0.0));
    // The caps' rows: an odd height's middle row is on the horizon and counts as upper.
    assert_eq!(
        (Hemisphere::Upper.rows(4), Hemisphere::Upper.rows(5)),
        (2, 3)
    );
    assert_eq!(Hemisphere::Upper.widened(10.0).rows(5), 5);
    assert_eq!(upper_rows, 64);
}

/// Each light's spread is the RMS angle of the radiance it stands for: on a constant map the
/// regions of N lights over the upper hemisphere are about sqrt(2 pi / N) across, so their
/// spreads are about that over sqrt(6) (a uniform square); the light that holds a very bright
/// texel stands for that texel alone, so its spread is under the texel's size; and a light
/// at a drawn texel (accumulated frames) has none.
#[test]
fn a_lights_spread_is_the_angle_of_its_radiance() {
    let n = 64;
    let size = (2.0 * PI / n as f64).sqrt();
    let map = EnvMap::constant(256, 128, [1.0; 3]);
    for method in PARTITIONING {
        let set = extract_lights(&map, n, method, Hemisphere::Upper);
        for light in &set.lights {
            let ratio = f64::from(light.spread) / (size / 6f64.sqrt());
            assert!(
                (0.5..2.0).contains(&ratio),
                "{method}: spread {} against a region of {size:.3} rad",
                light.spread
            );
        }
    }
    let uniform = extract_lights(&map, n, Method::Uniform, Hemisphere::Upper);
    assert!(uniform
        .lights
        .iter()
        .all(|l| (0.5..2.0).contains(&(f64::from(l.spread) / (size / 6f64.sqrt())))));

    let (width, height) = (256, 128);
    let texel = PI / height as f64;
    let spike = spike_map(width, height, 60, 30, 1e6);
    let set = extract_lights(&spike, n, Method::MedianCut, Hemisphere::Upper);
    let brightest = set
        .lights
        .iter()
        .max_by(|a, b| luminance(a.rgb).total_cmp(&luminance(b.rgb)))
        .unwrap();
    assert!(
        f64::from(brightest.spread) < texel,
        "the spike's light: spread {} against a texel of {texel:.4} rad",
        brightest.spread
    );

    let partition = Partition::new(
        &map,
        n,
        Method::MedianCut,
        Hemisphere::Upper,
        &ExtractOptions::default(),
    );
    let drawn = partition.lights(&map, LightPosition::Stratified { frame: 1 });
    assert!(drawn.lights.iter().all(|l| l.spread == 0.0));
}
