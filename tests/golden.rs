//! Golden-image tests on lavapipe with the validation layer on: small scenes rendered to linear
//! HDR and compared per pixel with `tests/golden/*.exr` (re-bless with `PROBELIGHT_BLESS=1`).
//!
//! Re-blessed on 2026-12-22 (25e71cd) for the coverage pass (`probelight::passes::coverage`):
//! default_scene, spot_catcher, spot_metal, spot_studio, spot_studio_no_shadows and
//! spot_sunrise differed beyond the tolerance in 1.0-2.1% of their pixels (157-345 of 16384),
//! on the outline against the background and the ground's far edge, where each pixel now
//! holds its covered share of geometry instead of its one sample's all-or-nothing; against the
//! path-traced references the same pass lowered relMSE 0.37-0.91x (`tests/accuracy.rs`), and
//! against SSAA 8 of the default scene 0.01374 -> 0.00696.

mod common;

use common::{assert_golden, job, render_job, renderer, GOLDEN};
use probelight::job::{Job, Overrides};

fn small(lights: u32) -> Overrides {
    Overrides {
        width: Some(128),
        height: Some(128),
        lights: Some(lights),
        no_glow: true,
        ..Default::default()
    }
}

#[test]
fn default_scene() {
    let r = renderer();
    let job = Job::prepare(None, &small(16)).unwrap();
    let image = render_job(&r, &job);
    let mean = common::mean(&image);
    assert!(
        mean.iter().all(|&m| m > 0.01),
        "the default scene renders non-black, mean {mean:?}"
    );
    assert_golden("default_scene", &image, GOLDEN);
}

#[test]
fn spot_studio() {
    let r = renderer();
    assert_golden(
        "spot_studio",
        &render_job(&r, &job("spot_studio.toml", &Overrides::default())),
        GOLDEN,
    );
}

#[test]
fn spot_studio_without_shadows() {
    let r = renderer();
    let overrides = Overrides {
        no_shadows: true,
        ..Default::default()
    };
    assert_golden(
        "spot_studio_no_shadows",
        &render_job(&r, &job("spot_studio.toml", &overrides)),
        GOLDEN,
    );
}

#[test]
fn spot_sunrise() {
    let r = renderer();
    assert_golden(
        "spot_sunrise",
        &render_job(&r, &job("spot_sunrise.toml", &Overrides::default())),
        GOLDEN,
    );
}

#[test]
fn spot_metal() {
    let r = renderer();
    assert_golden(
        "spot_metal",
        &render_job(&r, &job("spot_metal.toml", &Overrides::default())),
        GOLDEN,
    );
}

/// Light-batch passes add up: 1, 4 and all lights per pass give the same image to fp16 rounding.
/// Each pass's blend rounds the running sum to fp16 (at most half an ulp, 2^-11 relative), so
/// k passes may differ from one pass by k * 2^-11.
#[test]
fn batch_sizes_agree() {
    let r = renderer();
    let render = |batch| {
        render_job(
            &r,
            &job(
                "spot_studio.toml",
                &Overrides {
                    batch,
                    ..Default::default()
                },
            ),
        )
    };
    let all = render(None);
    let lights = 32;
    for batch in [1, 4] {
        let image = render(Some(batch));
        let passes = (lights / batch) as f32;
        let tol = common::Tolerance {
            abs: 1e-3,
            rel: passes * 2f32.powi(-11),
            max_bad_fraction: 0.0,
        };
        let (bad, _) = common::bad_pixels(&image, &all, tol);
        assert_eq!(
            bad, 0,
            "batch {batch}: {bad} pixels differ from one pass of all lights"
        );
    }
}

/// The paper's G-buffer (four RGBA16F targets, fp16 positions) and the lean one (depth,
/// octahedral normals) shade the same scene alike, the lean one without the facet normals the
/// paper's has no room for (`--no-facet-shadows`). Measured relMSE 6e-5; the bound keeps an
/// 8x margin.
#[test]
fn gbuffer_layouts_agree() {
    let r = renderer();
    let render = |layout: &str| {
        let overrides = Overrides {
            gbuffer: Some(layout.into()),
            no_facet_shadows: true,
            ..Default::default()
        };
        render_job(&r, &job("spot_studio.toml", &overrides))
    };
    let (lean, paper) = (render("lean"), render("paper"));
    let error = probelight::metrics::rel_mse(&paper, &lean).unwrap();
    assert!(error < 5e-4, "paper vs lean G-buffer: relMSE {error}");
}

/// The shadow catcher shows the map behind the ground, darkened only where the spot shadows
/// it: with shadows no pixel (ground or spot) gets brighter than without, and the shadow darkens
/// some.
#[test]
fn shadow_catcher() {
    let r = renderer();
    let image = render_job(&r, &job("spot_catcher.toml", &Overrides::default()));
    let unshadowed = render_job(
        &r,
        &job(
            "spot_catcher.toml",
            &Overrides {
                no_shadows: true,
                ..Default::default()
            },
        ),
    );
    let luminance = |p: &[f32; 3]| p[0] + p[1] + p[2];
    let brighter = image
        .rgb
        .iter()
        .zip(&unshadowed.rgb)
        .filter(|(a, b)| luminance(a) > luminance(b) * 1.002 + 1e-4)
        .count();
    let darker = image
        .rgb
        .iter()
        .zip(&unshadowed.rgb)
        .filter(|(a, b)| luminance(a) < luminance(b) * 0.9)
        .count();
    assert_eq!(
        brighter, 0,
        "{brighter} pixels got brighter through shadows"
    );
    assert!(
        darker > 200,
        "the spot's shadow darkens only {darker} pixels"
    );
    assert_golden("spot_catcher", &image, GOLDEN);
}
