//! Light extraction: timings on a 2048 x 1024 map and the irradiance error of every method on
//! every shared map. Prints Markdown tables (pasted into `tools/lights_report.md`).
//!
//! `cargo bench --bench lights_extract` (release). The shared maps are read from
//! `../shared/assets/hdri` or `$PROBELIGHT_SHARED_ASSETS/hdri`; without them only the timings
//! run, on a synthetic map.

use std::path::{Path, PathBuf};
use std::time::Instant;

use probelight::env::{extract_lights, EnvMap, Hemisphere, IrradianceProbe, Method};

const TIMED_N: [usize; 2] = [64, 1024];
const ERROR_N: [usize; 4] = [16, 64, 256, 1024];
const NORMALS: usize = 4096;
const RUNS: usize = 5;

fn main() {
    let hdri = hdri_dir();
    let (map, source) = timing_map(hdri.as_deref());
    println!("## Extraction time, 2048 x 1024 map ({source}), upper hemisphere\n");
    println!("Median of {RUNS} runs, including the summed-area tables.\n");
    println!("| method | N = 64 | N = 1024 |\n|---|---|---|");
    for method in Method::ALL {
        let times: Vec<String> = TIMED_N
            .iter()
            .map(|&n| {
                format!(
                    "{:.1} ms",
                    median_ms(|| extract_lights(&map, n, method, Hemisphere::Upper))
                )
            })
            .collect();
        println!("| {method} | {} |", times.join(" | "));
    }

    let Some(hdri) = hdri else {
        println!("\n(no shared maps found: irradiance errors skipped)");
        return;
    };
    for hemisphere in [Hemisphere::Upper, Hemisphere::Full] {
        print_error_table(&hdri, hemisphere);
    }
}

fn hdri_dir() -> Option<PathBuf> {
    let root = std::env::var_os("PROBELIGHT_SHARED_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets"));
    let dir = root.join("hdri");
    dir.is_dir().then_some(dir)
}

/// `studio` resampled to 2048 x 1024 when the shared maps are there (small, very bright
/// sources: the hard case), else a synthetic sky with a sun.
fn timing_map(hdri: Option<&Path>) -> (EnvMap, &'static str) {
    let studio = hdri.and_then(|dir| EnvMap::load(&dir.join("studio.exr")).ok());
    let mut map = EnvMap::constant(2048, 1024, [0.0; 3]);
    for y in 0..map.height {
        for x in 0..map.width {
            let d = map.texel_direction(x, y);
            map.texels[y * map.width + x] = match &studio {
                Some((s, _)) => s.radiance(d.as_vec3()),
                None => {
                    let sky = (0.5 + 0.5 * d.y.max(0.0)) as f32;
                    let sun = if d.dot(glam::DVec3::new(0.6, 0.3, -0.74).normalize()) > 0.9995 {
                        5e4
                    } else {
                        0.0
                    };
                    [sky + sun, sky + sun, 1.5 * sky + sun]
                }
            };
        }
    }
    (
        map,
        if studio.is_some() {
            "studio.exr, bilinearly upsampled"
        } else {
            "synthetic sky and sun"
        },
    )
}

fn median_ms<T>(mut run: impl FnMut() -> T) -> f64 {
    let mut times: Vec<f64> = (0..RUNS)
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(run());
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[RUNS / 2]
}

fn print_error_table(hdri: &Path, hemisphere: Hemisphere) {
    println!("\n## Irradiance error, {hemisphere} hemisphere\n");
    println!("RMS over {NORMALS} normals of |E'(n) - E(n)| / E(n), in percent.\n");
    let mut header = String::from("| map |");
    let mut rule = String::from("|---|");
    for method in Method::ALL {
        for n in ERROR_N {
            header += &format!(" {method} {n} |");
            rule += "---|";
        }
    }
    println!("{header}\n{rule}");
    let mut maps: Vec<PathBuf> = std::fs::read_dir(hdri)
        .map(|entries| entries.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    maps.sort();
    for path in maps {
        let Ok((map, _)) = EnvMap::load(&path) else {
            continue;
        };
        let probe = IrradianceProbe::new(&map, hemisphere, NORMALS);
        let mut row = format!(
            "| {} |",
            path.file_name().unwrap_or_default().to_string_lossy()
        );
        for method in Method::ALL {
            for n in ERROR_N {
                let error = probe.error(&extract_lights(&map, n, method, hemisphere));
                row += &format!(" {:.2} |", 100.0 * error);
            }
        }
        println!("{row}");
    }
}
