//! `probelight fuzz`: a mutation fuzzer for every loader and for the path from a map to lights.
//!
//! Coverage-guided fuzzing is not available on this toolchain (`cargo fuzz` and `cargo afl`
//! are not installed, and their instrumentation needs nightly flags or AFL++; see the README),
//! so this fuzzer is blind: it starts from small valid files of each format ([`seeds`]) and
//! the kept regression inputs, and mutates them ([`mutate`]: bit flips, interesting integers
//! in headers, truncations, splices, repeated and inserted chunks, numbers in text replaced by
//! huge, negative or non-finite ones).
//!
//! Each execution runs one input through its target in this process. What counts as a
//! finding:
//! - a panic (a loader must answer bad input with an error, never a panic);
//! - an error message that is not one line naming the input (the user sees only that line);
//! - for `lights`: a light that is not finite, no light at all, or energy that does not add
//!   up to the map's;
//! - an execution slower than [`SLOW_MS`] (kept as a slow input), and one slower than
//!   [`HANG_S`], which a watchdog thread writes out before it ends the process.
//!
//! Findings are written to the findings folder, named by target and a hash of the input; the
//! ones fixed are kept under `tests/fuzz/TARGET/` and replayed by the test suite.

pub mod mutate;
pub mod seeds;

use std::hash::{Hash, Hasher};
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use rand::rngs::SmallRng;
use rand::{RngExt as _, SeedableRng};
use serde::Serialize;

use crate::env::{extract_lights, EnvMap, Hemisphere, Method};
use crate::scene::{load_gltf_bytes, SceneFile};

/// An execution slower than this is kept as a slow input.
pub const SLOW_MS: u128 = 2000;
/// An execution slower than this is taken for a hang: the watchdog writes the input out and
/// ends the process.
pub const HANG_S: u64 = 30;
/// Mutated inputs are cut to this size (the seeds are a few kilobytes).
pub const MAX_INPUT_BYTES: usize = 1 << 20;

/// What is fuzzed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    /// Radiance `.hdr` maps (`EnvMap::from_bytes`).
    Hdr,
    /// OpenEXR maps.
    Exr,
    /// glTF 2.0, `.gltf` (JSON, embedded buffers) and `.glb`.
    Gltf,
    /// Scene files (TOML), parsed and validated.
    Scene,
    /// A decoded `.hdr` map turned into lights by every method, both hemispheres.
    Lights,
}

impl Target {
    pub const ALL: [Target; 5] = [
        Target::Hdr,
        Target::Exr,
        Target::Gltf,
        Target::Scene,
        Target::Lights,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Target::Hdr => "hdr",
            Target::Exr => "exr",
            Target::Gltf => "gltf",
            Target::Scene => "scene",
            Target::Lights => "lights",
        }
    }

    pub fn parse(name: &str) -> Result<Target> {
        Target::ALL
            .into_iter()
            .find(|t| t.name() == name)
            .with_context(|| {
                format!(
                    "--target: unknown target '{name}' (expected hdr, exr, gltf, scene or lights)"
                )
            })
    }

    /// The file name an input of this target is loaded under (its extension picks the
    /// format; errors must name it).
    fn input_name(self, input: &[u8]) -> &'static str {
        match self {
            Target::Hdr | Target::Lights => "fuzz.hdr",
            Target::Exr => "fuzz.exr",
            Target::Gltf if input.starts_with(b"glTF") => "fuzz.glb",
            Target::Gltf => "fuzz.gltf",
            Target::Scene => "fuzz.toml",
        }
    }
}

/// What one execution showed.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Loaded (or, for `lights`, turned into good lights).
    Accepted,
    /// Refused with a proper one-line error.
    Rejected,
    /// A finding: what was wrong.
    Finding(String),
}

/// Runs `input` through `target`, catching panics.
pub fn execute(target: Target, input: &[u8]) -> Outcome {
    match panic::catch_unwind(AssertUnwindSafe(|| check(target, input))) {
        Ok(outcome) => outcome,
        Err(payload) => Outcome::Finding(format!(
            "panic: {}",
            crate::decoder_guard::panic_message(payload.as_ref())
        )),
    }
}

fn check(target: Target, input: &[u8]) -> Outcome {
    let name = target.input_name(input);
    let error = match target {
        Target::Hdr | Target::Exr => EnvMap::from_bytes(input, name).err().map(|e| e.to_string()),
        Target::Gltf => load_gltf_bytes(input, Path::new(name), None)
            .err()
            .map(|e| e.to_string()),
        Target::Scene => match std::str::from_utf8(input) {
            // `SceneFile::load` refuses a file that is not UTF-8 before parsing.
            Err(_) => return Outcome::Rejected,
            Ok(text) => SceneFile::parse(text, Path::new(name))
                .err()
                .map(|e| e.to_string()),
        },
        Target::Lights => match EnvMap::from_bytes(input, name) {
            Err(e) => Some(e.to_string()),
            Ok((map, _)) => return check_lights(&map),
        },
    };
    match error {
        None => Outcome::Accepted,
        Some(message) if message.contains('\n') => {
            Outcome::Finding(format!("error of more than one line: {message:?}"))
        }
        Some(message) if !message.contains(name) => {
            Outcome::Finding(format!("error does not name the file: {message:?}"))
        }
        Some(_) => Outcome::Rejected,
    }
}

/// Every method on both hemispheres: finite lights, at least one, and the map's energy.
fn check_lights(map: &EnvMap) -> Outcome {
    for method in [Method::Uniform, Method::MedianCut, Method::VarianceMin] {
        for hemisphere in [Hemisphere::Upper, Hemisphere::Full] {
            let set = extract_lights(map, 16, method, hemisphere);
            let what = format!("{} over the {hemisphere:?} hemisphere", method.name());
            if set.lights.is_empty() {
                return Outcome::Finding(format!("{what}: no light"));
            }
            if let Some(l) = set
                .lights
                .iter()
                .find(|l| !l.dir.is_finite() || l.rgb.iter().any(|c| !c.is_finite() || *c < 0.0))
            {
                return Outcome::Finding(format!("{what}: a bad light {l}"));
            }
            if method == Method::Uniform {
                continue; // the grid samples the map: its energy is an estimate
            }
            for c in 0..3 {
                let (lights, map) = (set.total_rgb[c], set.map_integral_rgb[c]);
                if (lights - map).abs() > 1e-3 * map.abs().max(1e-6) {
                    return Outcome::Finding(format!(
                        "{what}: the lights carry {lights:e} in channel {c}, the map {map:e}"
                    ));
                }
            }
        }
    }
    Outcome::Accepted
}

/// How a fuzzing run is bounded.
#[derive(Clone, Debug)]
pub struct FuzzOptions {
    pub targets: Vec<Target>,
    /// Executions per target.
    pub executions: u64,
    /// Stop each target after this long even if `executions` were not reached.
    pub time_limit: Option<Duration>,
    pub seed: u64,
    /// Where findings are written (created when there is one).
    pub findings: PathBuf,
    /// The kept regression inputs, `DIR/TARGET/*`, replayed first and mutated like seeds.
    pub regressions: Option<PathBuf>,
}

/// What fuzzing one target did.
#[derive(Clone, Debug, Serialize)]
pub struct TargetReport {
    pub target: Target,
    pub executions: u64,
    pub seconds: f64,
    pub executions_per_second: f64,
    pub accepted: u64,
    pub rejected: u64,
    /// Slowest execution, milliseconds.
    pub slowest_ms: f64,
    /// Each finding's file and what was wrong.
    pub findings: Vec<(PathBuf, String)>,
}

/// Fuzzes each target of `options`; `progress` is told each target's executions so far.
pub fn run(
    options: &FuzzOptions,
    mut progress: impl FnMut(Target, u64),
) -> Result<Vec<TargetReport>> {
    if options.executions == 0 {
        bail!("--executions: expected at least 1, got 0");
    }
    let watchdog = Watchdog::start(options.findings.clone());
    // Panics are findings, caught and reported: the default hook would print each one. The
    // loaders' warnings (one per mutant) would drown the progress.
    let hook = panic::take_hook();
    panic::set_hook(Box::new(|_| {}));
    let log_level = log::max_level();
    log::set_max_level(log::LevelFilter::Error);
    let result = options
        .targets
        .iter()
        .map(|&target| fuzz_target(target, options, &watchdog, &mut progress))
        .collect();
    log::set_max_level(log_level);
    panic::set_hook(hook);
    result
}

fn fuzz_target(
    target: Target,
    options: &FuzzOptions,
    watchdog: &Watchdog,
    progress: &mut impl FnMut(Target, u64),
) -> Result<TargetReport> {
    let mut corpus = seeds::seeds(target);
    if let Some(dir) = &options.regressions {
        corpus.extend(read_inputs(&dir.join(target.name()))?);
    }
    let mut rng = SmallRng::seed_from_u64(options.seed ^ target as u64);
    let mut report = TargetReport {
        target,
        executions: 0,
        seconds: 0.0,
        executions_per_second: 0.0,
        accepted: 0,
        rejected: 0,
        slowest_ms: 0.0,
        findings: Vec::new(),
    };
    let start = Instant::now();
    while report.executions < options.executions {
        if options
            .time_limit
            .is_some_and(|limit| start.elapsed() >= limit)
        {
            break;
        }
        // The corpus itself first (seeds and regression inputs), then mutants of it.
        let n = report.executions as usize;
        let input = if n < corpus.len() {
            corpus[n].clone()
        } else {
            let parent = &corpus[rng.random_range(0..corpus.len())];
            let other = &corpus[rng.random_range(0..corpus.len())];
            mutate::mutate(parent, other, target, &mut rng)
        };
        watchdog.begin(target, &input);
        let began = Instant::now();
        let outcome = execute(target, &input);
        let ms = began.elapsed().as_secs_f64() * 1e3;
        watchdog.end();
        report.executions += 1;
        report.slowest_ms = report.slowest_ms.max(ms);
        let finding = match outcome {
            Outcome::Accepted => {
                report.accepted += 1;
                None
            }
            Outcome::Rejected => {
                report.rejected += 1;
                None
            }
            Outcome::Finding(what) => Some(what),
        };
        let finding =
            finding.or_else(|| (ms as u128 > SLOW_MS).then(|| format!("slow: {ms:.0} ms")));
        if let Some(what) = finding {
            // One file per distinct problem and input.
            let path = write_finding(&options.findings, target, &input)?;
            if !report.findings.iter().any(|(p, _)| *p == path) {
                report.findings.push((path, what));
            }
        }
        if report.executions.is_multiple_of(1024) {
            progress(target, report.executions);
        }
    }
    report.seconds = start.elapsed().as_secs_f64();
    report.executions_per_second = report.executions as f64 / report.seconds.max(1e-9);
    Ok(report)
}

/// The files of `dir` (none if it does not exist), in name order.
pub fn read_inputs(dir: &Path) -> Result<Vec<Vec<u8>>> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(Vec::new());
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| std::fs::read(p).with_context(|| format!("{}: cannot read", p.display())))
        .collect()
}

fn input_hash(input: &[u8]) -> u64 {
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    input.hash(&mut hasher);
    hasher.finish()
}

/// `DIR/TARGET-HASH.EXT`, the extension the loader picks the format by, so that the finding
/// replays through the command line (`probelight render --env DIR/exr-....exr`).
fn write_finding(dir: &Path, target: Target, input: &[u8]) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let extension = Path::new(target.input_name(input))
        .extension()
        .map_or(String::new(), |e| e.to_string_lossy().into_owned());
    let path = dir.join(format!(
        "{}-{:016x}.{extension}",
        target.name(),
        input_hash(input)
    ));
    std::fs::write(&path, input).with_context(|| format!("{}: cannot write", path.display()))?;
    Ok(path)
}

/// A thread that ends the process when one execution runs longer than [`HANG_S`], after
/// writing the input out as a `hang-` finding.
struct Watchdog {
    /// Milliseconds since `epoch` when the current execution began; 0 between executions.
    began_ms: Arc<AtomicU64>,
    current: Arc<Mutex<(Target, Vec<u8>)>>,
    epoch: Instant,
}

impl Watchdog {
    fn start(findings: PathBuf) -> Watchdog {
        let watchdog = Watchdog {
            began_ms: Arc::new(AtomicU64::new(0)),
            current: Arc::new(Mutex::new((Target::Hdr, Vec::new()))),
            epoch: Instant::now(),
        };
        let (began_ms, current, epoch) = (
            watchdog.began_ms.clone(),
            watchdog.current.clone(),
            watchdog.epoch,
        );
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(500));
            let began = began_ms.load(Ordering::SeqCst);
            let now = epoch.elapsed().as_millis() as u64;
            if began > 0 && now.saturating_sub(began) > HANG_S * 1000 {
                let (target, input) = current
                    .lock()
                    .map(|c| c.clone())
                    .unwrap_or((Target::Hdr, Vec::new()));
                let path = write_finding(&findings, target, &input)
                    .map_or_else(|e| e.to_string(), |p| p.display().to_string());
                eprintln!(
                    "probelight fuzz: a {} input ran for more than {HANG_S} s (a hang); kept as {path}",
                    target.name()
                );
                std::process::exit(3);
            }
        });
        watchdog
    }

    fn begin(&self, target: Target, input: &[u8]) {
        if let Ok(mut current) = self.current.lock() {
            current.0 = target;
            current.1.clear();
            current.1.extend_from_slice(input);
        }
        let now = self.epoch.elapsed().as_millis() as u64;
        self.began_ms.store(now.max(1), Ordering::SeqCst);
    }

    fn end(&self) {
        self.began_ms.store(0, Ordering::SeqCst);
    }
}
