//! `render --budget-ms` and `--target-error` through the binary, with a calibration written
//! here: the chosen configuration is the one the calibration predicts, and `--json` names it.

use std::process::Command;

fn calibration(dir: &std::path::Path) -> std::path::PathBuf {
    // 1 ms + 1e-4 ms per light and output pixel: 64 x 64 pixels, 16 lights ~ 7.6 ms, 64 ~ 27 ms.
    let json = r#"{
        "time_model": 2,
        "device": "test",
        "time_coefficients": [1.0, 0.0, 1e-4, 0.0, 0.0, 0.0],
        "time_median_relative_error": 0.1,
        "time_worst_relative_error": 0.2,
        "configs": [
            {"config": {"lights": 16, "shadow_maps": 8, "shadow_res": 256, "ssaa": 1},
             "median_rel_mse": 0.02, "worst_rel_mse": 0.05},
            {"config": {"lights": 64, "shadow_maps": 16, "shadow_res": 256, "ssaa": 2},
             "median_rel_mse": 0.005, "worst_rel_mse": 0.01}
        ]
    }"#;
    let path = dir.join("calibration.json");
    std::fs::write(&path, json).unwrap();
    path
}

fn render(args: &[&str]) -> serde_json::Value {
    let output = Command::new(env!("CARGO_BIN_EXE_probelight"))
        .args(["render", "--width", "64", "--height", "64", "--json"])
        .args(args)
        .env("PROBELIGHT_VALIDATION", "1")
        .output()
        .expect("run probelight");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_str(stdout.lines().last().expect("a JSON line")).expect("JSON")
}

#[test]
fn budgets_and_targets_choose_from_the_calibration() {
    let dir = std::env::temp_dir().join(format!("probelight-budget-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let calibration = calibration(&dir);
    let out = dir.join("x.exr");
    let common = [
        "--calibration",
        calibration.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let tight = render(&[&["--budget-ms", "10"][..], &common].concat());
    assert_eq!(tight["chosen"]["config"]["lights"], 16, "{tight}");
    assert_eq!(tight["ssaa"], 1, "{tight}");
    let ample = render(&[&["--budget-ms", "100"][..], &common].concat());
    assert_eq!(ample["chosen"]["config"]["lights"], 64, "{ample}");
    assert_eq!(ample["ssaa"], 2, "{ample}");
    assert_eq!(ample["shadow_maps"], 16, "{ample}");
    let target = render(&[&["--target-error", "0.01"][..], &common].concat());
    assert_eq!(target["chosen"]["config"]["lights"], 64, "{target}");
    assert!(
        target["chosen"]["predicted_ms"].as_f64().is_some(),
        "{target}"
    );
    let plain = render(&common);
    assert!(plain["chosen"].is_null(), "{plain}");
}
