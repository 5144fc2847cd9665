//! `probelight fuzz`: the command line of the loaders' mutation fuzzer (`probelight::fuzz`).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Result};

use probelight::fuzz::{self, FuzzOptions, Target};

#[derive(clap::Args)]
pub struct FuzzArgs {
    /// Targets, comma-separated: hdr, exr, gltf, scene, lights (default: all).
    #[arg(long, value_delimiter = ',')]
    target: Option<Vec<String>>,
    /// Executions per target.
    #[arg(long, default_value_t = 1_000_000)]
    executions: u64,
    /// Stop each target after this many seconds even if --executions were not reached.
    #[arg(long)]
    seconds: Option<f64>,
    /// Seed of the mutations (a run is reproducible from it).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Where inputs that break a loader are written.
    #[arg(long, default_value = "fuzz-findings")]
    findings: PathBuf,
    /// Kept regression inputs (DIR/TARGET/*), replayed first and mutated like the seeds.
    #[arg(long, default_value = "tests/fuzz")]
    regressions: PathBuf,
    /// Print one JSON object (the report per target) instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: FuzzArgs) -> Result<()> {
    let targets = match &args.target {
        None => Target::ALL.to_vec(),
        Some(names) => names
            .iter()
            .map(|n| Target::parse(n.trim()))
            .collect::<Result<_>>()?,
    };
    let time_limit = match args.seconds {
        None => None,
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => bail!("--seconds: expected a positive number of seconds, got {s}"),
    };
    let options = FuzzOptions {
        targets,
        executions: args.executions,
        time_limit,
        seed: args.seed,
        findings: args.findings,
        regressions: Some(args.regressions),
    };
    let bar = probelight::progress::bar(args.executions * options.targets.len() as u64, "");
    let mut done_before = 0;
    let mut current = None;
    let reports = fuzz::run(&options, |target, executions| {
        if current != Some(target) {
            done_before = bar.position();
            current = Some(target);
            bar.set_message(target.name());
        }
        bar.set_position(done_before + executions);
    })?;
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::json!({ "targets": reports }));
    } else {
        println!(
            "target,executions,seconds,executions_per_second,accepted,rejected,slowest_ms,findings"
        );
        for r in &reports {
            println!(
                "{},{},{:.1},{:.0},{},{},{:.1},{}",
                r.target.name(),
                r.executions,
                r.seconds,
                r.executions_per_second,
                r.accepted,
                r.rejected,
                r.slowest_ms,
                r.findings.len()
            );
        }
    }
    let findings: Vec<_> = reports.iter().flat_map(|r| &r.findings).collect();
    for (path, what) in &findings {
        eprintln!("finding: {}: {what}", path.display());
    }
    if !findings.is_empty() {
        bail!(
            "{} finding(s), inputs in {}",
            findings.len(),
            options.findings.display()
        );
    }
    Ok(())
}
