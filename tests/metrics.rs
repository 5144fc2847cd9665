//! Error metrics (no GPU): known values by hand, error cases, and the committed Mitsuba
//! references in tests/reference/.

use std::path::{Path, PathBuf};

use probelight::metrics::{
    compare, compare_exr_files, flip, read_exr, rel_mse, rmse, srgb_decode, tone_map_srgb8,
    write_exr, Image, MetricsError,
};

const TOLERANCE: f64 = 1e-9;

/// A small image with some structure, so that FLIP's spatial filters see edges.
fn checker(width: usize, height: usize, dark: f32, bright: f32) -> Image {
    let rgb = (0..width * height)
        .map(|i| {
            let (x, y) = (i % width, i / width);
            let v = if (x / 4 + y / 4) % 2 == 0 {
                dark
            } else {
                bright
            };
            [v, 0.5 * v, 0.25 * v]
        })
        .collect();
    Image { width, height, rgb }
}

fn scratch_file(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("probelight-metrics-{}-{name}", std::process::id()))
}

#[test]
fn identical_images_have_zero_error() {
    let image = checker(32, 24, 0.1, 3.0);
    let c = compare(&image, &image, 1.0).unwrap();
    assert_eq!((c.rel_mse, c.rmse, c.flip), (0.0, 0.0, 0.0));
}

#[test]
fn rel_mse_and_rmse_by_hand() {
    // One pixel, channel errors (1, 0, 0) against reference (1, 0, 0):
    // relMSE = (1 / (1 + 0.01) + 0 + 0) / 3, RMSE = sqrt(1 / 3).
    let x = Image::filled(1, 1, [2.0, 0.0, 0.0]);
    let r = Image::filled(1, 1, [1.0, 0.0, 0.0]);
    assert!((rel_mse(&x, &r).unwrap() - 1.0 / (3.0 * 1.01)).abs() < TOLERANCE);
    assert!((rmse(&x, &r).unwrap() - (1.0f64 / 3.0).sqrt()).abs() < TOLERANCE);

    // Against black, relMSE is the squared error over 0.01.
    let grey = Image::filled(2, 1, [0.5; 3]);
    let black = Image::filled(2, 1, [0.0; 3]);
    assert!((rel_mse(&grey, &black).unwrap() - 25.0).abs() < TOLERANCE);
    assert!((rmse(&grey, &black).unwrap() - 0.5).abs() < TOLERANCE);

    // relMSE is relative: the same 10% error at two brightness levels.
    let relative = |level: f32| {
        rel_mse(
            &Image::filled(1, 1, [1.1 * level; 3]),
            &Image::filled(1, 1, [level; 3]),
        )
        .unwrap()
    };
    assert!((relative(100.0) - relative(1000.0)).abs() < 1e-6);
    assert!((relative(100.0) - 0.01).abs() < 1e-5);
}

#[test]
fn rel_mse_is_not_symmetric() {
    let a = Image::filled(1, 1, [1.0; 3]);
    let b = Image::filled(1, 1, [2.0; 3]);
    assert!((rel_mse(&a, &b).unwrap() - 1.0 / 4.01).abs() < TOLERANCE);
    assert!((rel_mse(&b, &a).unwrap() - 1.0 / 1.01).abs() < TOLERANCE);
}

#[test]
fn tone_mapping_by_hand() {
    // 1 - exp(-ln 2) = 0.5, sRGB(0.5) = 0.7354 -> 187.5 -> 188; 1 - exp(-0.5) = 0.3935 -> 168.4;
    // negative radiance clamps to black, huge radiance saturates.
    let image = Image {
        width: 3,
        height: 1,
        rgb: vec![
            [0.0, -1.0, 1e6],
            [std::f32::consts::LN_2; 3],
            [0.5, 0.5, 0.5],
        ],
    };
    let bytes = tone_map_srgb8(&image, 1.0).unwrap();
    assert_eq!(&bytes[..6], &[0, 0, 255, 188, 188, 188]);
    assert_eq!(&bytes[6..], &[168, 168, 168]);
    // Exposure 2: 1 - exp(-1) = 0.6321 -> sRGB 0.8165 -> 208.2.
    assert_eq!(
        tone_map_srgb8(&Image::filled(1, 1, [0.5; 3]), 2.0).unwrap(),
        vec![208; 3]
    );
    assert!(matches!(
        tone_map_srgb8(&image, 0.0),
        Err(MetricsError::Exposure(_))
    ));
}

/// `srgb_decode` inverts the encoding `tone_map_srgb8` writes (a running mean read back as a
/// PNG is tested for convergence in linear values): 188 is 0.5 encoded, 255 is 1.
#[test]
fn srgb_decode_inverts_the_encoding() {
    assert_eq!(srgb_decode(0.0), 0.0);
    assert!((srgb_decode(1.0) - 1.0).abs() < 1e-6);
    assert!((srgb_decode(188.0 / 255.0) - 0.5).abs() < 0.003);
    assert!((srgb_decode(0.02) - 0.02 / 12.92).abs() < 1e-9);
}

#[test]
fn flip_grows_with_the_difference() {
    let reference = checker(64, 64, 0.2, 1.0);
    let slightly = checker(64, 64, 0.22, 1.05);
    let very = checker(64, 64, 1.0, 0.2);
    let small = flip(&slightly, &reference, 1.0).unwrap();
    let large = flip(&very, &reference, 1.0).unwrap();
    assert!(
        0.0 < small && small < large && large <= 1.0,
        "{small} {large}"
    );
}

#[test]
fn size_mismatch_names_both_images() {
    let error = rel_mse(
        &Image::filled(2, 2, [0.0; 3]),
        &Image::filled(2, 3, [0.0; 3]),
    )
    .unwrap_err()
    .to_string();
    assert!(
        error.contains("test image is (2, 2)") && error.contains("reference image is (2, 3)"),
        "{error}"
    );
}

#[test]
fn non_finite_pixels_are_errors_naming_image_and_pixel() {
    let good = Image::filled(3, 2, [1.0; 3]);
    let mut bad = good.clone();
    bad.rgb[4] = [1.0, f32::NAN, 1.0];
    let error = compare(&good, &bad, 1.0).unwrap_err().to_string();
    assert!(
        error.contains("reference image") && error.contains("(1, 1)"),
        "{error}"
    );
    bad.rgb[4] = [f32::INFINITY, 1.0, 1.0];
    assert!(matches!(
        rmse(&bad, &good),
        Err(MetricsError::NonFinite { x: 1, y: 1, .. })
    ));
}

#[test]
fn malformed_images_are_errors() {
    let short = Image {
        width: 2,
        height: 2,
        rgb: vec![[0.0; 3]; 3],
    };
    let full = Image::filled(2, 2, [0.0; 3]);
    assert!(matches!(
        rmse(&short, &full),
        Err(MetricsError::PixelCount { pixels: 3, .. })
    ));
    let empty = Image::filled(0, 0, [0.0; 3]);
    assert!(matches!(
        rmse(&empty, &empty),
        Err(MetricsError::Empty { .. })
    ));
}

#[test]
fn exr_round_trip_is_lossless() {
    let path = scratch_file("round-trip.exr");
    let image = checker(7, 5, 1e-4, 3489.25);
    write_exr(&path, &image).unwrap();
    let read = read_exr(&path);
    std::fs::remove_file(&path).unwrap();
    assert_eq!(read.unwrap(), image);
}

#[test]
fn file_errors_name_the_file() {
    let missing = scratch_file("missing.exr");
    let error = read_exr(&missing).unwrap_err().to_string();
    assert!(error.contains(&missing.display().to_string()), "{error}");

    let not_exr = scratch_file("not-an-exr.exr");
    std::fs::write(&not_exr, b"not an image").unwrap();
    let error = compare_exr_files(&not_exr, &not_exr, 1.0);
    std::fs::remove_file(&not_exr).unwrap();
    assert!(matches!(error, Err(MetricsError::Read { path, .. }) if path == not_exr));

    // A size mismatch between files names the files.
    let (a, b) = (scratch_file("a.exr"), scratch_file("b.exr"));
    write_exr(&a, &Image::filled(2, 2, [1.0; 3])).unwrap();
    write_exr(&b, &Image::filled(4, 2, [1.0; 3])).unwrap();
    let error = compare_exr_files(&a, &b, 1.0).unwrap_err().to_string();
    std::fs::remove_file(&a).unwrap();
    std::fs::remove_file(&b).unwrap();
    assert!(error.contains(&a.display().to_string()), "{error}");
    assert!(error.contains(&b.display().to_string()), "{error}");
}

/// The committed references: each EXR has its record, matches it, and is far less noisy than
/// the renderer's accuracy tolerance (relMSE ~0.01).
#[test]
fn committed_references_are_readable_and_quiet() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference");
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(
        scenes.len() >= 5,
        "expected the reference scenes in {dir:?}"
    );

    for scene in scenes {
        let (exr, json) = (scene.with_extension("exr"), scene.with_extension("json"));
        let record: serde_json::Value = std::fs::read_to_string(&json)
            .map_err(|e| e.to_string())
            .and_then(|text| serde_json::from_str(&text).map_err(|e| e.to_string()))
            .unwrap_or_else(|e| panic!("{json:?}: {e}"));
        let image = read_exr(&exr).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (image.width as u64, image.height as u64),
            (
                record["width"].as_u64().unwrap(),
                record["height"].as_u64().unwrap()
            ),
            "{exr:?}"
        );
        assert!(
            image
                .rgb
                .iter()
                .flatten()
                .all(|c| c.is_finite() && *c >= 0.0),
            "{exr:?} has negative or non-finite pixels"
        );
        // The record's mean was computed from this very EXR (guards against a stale pair).
        for (channel, recorded) in record["mean_rgb"].as_array().unwrap().iter().enumerate() {
            let mean = image.rgb.iter().map(|p| f64::from(p[channel])).sum::<f64>()
                / image.rgb.len() as f64;
            let recorded = recorded.as_f64().unwrap();
            assert!(
                (mean - recorded).abs() <= 1e-4 * recorded.max(1.0),
                "{exr:?}: mean {mean} vs recorded {recorded}"
            );
        }
        let noise = record["noise_rel_mse"].as_f64().unwrap();
        assert!(noise < 1e-3, "{exr:?}: reference noise {noise} is too high");
        assert_eq!(compare(&image, &image, 1.0).unwrap().rel_mse, 0.0);
    }
}
