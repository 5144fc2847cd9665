//! Compiles every shader in `shaders/` to SPIR-V at build time (a GLSL error fails the build
//! with file and line) and writes `$OUT_DIR/shaders.rs`, a table the binary embeds.

#[path = "src/vk/shader_compiler.rs"]
mod shader_compiler;

use std::fmt::Write as _;
use std::path::Path;

fn main() {
    let shader_dir = Path::new("shaders");
    let include_dir = shader_dir.join("include");
    println!("cargo:rerun-if-changed=shaders");
    let out_dir = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");

    let mut entries: Vec<_> = std::fs::read_dir(shader_dir)
        .expect("shaders/ exists")
        .map(|e| e.expect("readable shaders/ entry").path())
        .filter(|p| shader_compiler::shader_kind(p).is_some())
        .collect();
    entries.sort();

    let mut table =
        String::from("/// (file name, SPIR-V) of every shader, compiled by build.rs.\n");
    table.push_str("pub static BUILTIN_SHADERS: &[(&str, &[u32])] = &[\n");
    let mut failures = Vec::new();
    for path in &entries {
        println!("cargo:rerun-if-changed={}", path.display());
        match shader_compiler::compile_glsl(path, &include_dir) {
            Ok(words) => {
                let name = path.file_name().unwrap().to_string_lossy();
                writeln!(table, "    ({name:?}, &{words:?}),").unwrap();
            }
            Err(message) => failures.push(message),
        }
    }
    table.push_str("];\n");
    if !failures.is_empty() {
        for f in &failures {
            eprintln!("{f}");
        }
        panic!("shader compilation failed:\n{}", failures.join("\n"));
    }
    std::fs::write(Path::new(&out_dir).join("shaders.rs"), table).unwrap();
}
