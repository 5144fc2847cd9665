//! The loaders' fuzzer, bounded: every kept regression input (`tests/fuzz/TARGET/*`, inputs
//! that once broke a loader) replays without a finding, and a short seeded run of each target
//! finds nothing new. The long run is `probelight fuzz` (README, "Fuzzing").

use std::path::Path;

use probelight::fuzz::{self, execute, FuzzOptions, Outcome, Target};

#[test]
fn kept_regression_inputs_replay_without_a_finding() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz");
    for target in Target::ALL {
        for (i, input) in fuzz::read_inputs(&root.join(target.name()))
            .unwrap()
            .iter()
            .enumerate()
        {
            if let Outcome::Finding(what) = execute(target, input) {
                panic!("{} regression input {i}: {what}", target.name());
            }
        }
    }
}

#[test]
fn a_short_seeded_run_of_every_target_finds_nothing() {
    let findings = std::env::temp_dir().join(format!("probelight-fuzz-{}", std::process::id()));
    let options = FuzzOptions {
        targets: Target::ALL.to_vec(),
        executions: 2000,
        time_limit: None,
        seed: 20261216,
        findings: findings.clone(),
        regressions: None,
    };
    let reports = fuzz::run(&options, |_, _| {}).unwrap();
    for report in &reports {
        let name = report.target.name();
        assert_eq!(report.executions, 2000, "{name}");
        // Both answers happen: the mutants are neither all valid nor all garbage.
        assert!(
            report.accepted > 0 && report.rejected > 0,
            "{name}: {report:?}"
        );
        assert!(report.findings.is_empty(), "{name}: {:?}", report.findings);
    }
    assert!(
        !findings.exists(),
        "a finding was written to {}",
        findings.display()
    );
}
