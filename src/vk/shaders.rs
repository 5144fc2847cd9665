//! Shader modules: the SPIR-V that `build.rs` compiled into the binary, or, when
//! `PROBELIGHT_SHADER_DIR` points at a `shaders/` folder, a fresh compile from disk (the
//! runtime path, for editing shaders without a rebuild).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Result};
use ash::vk;

use super::context::Context;
use super::shader_compiler::compile_glsl;

include!(concat!(env!("OUT_DIR"), "/shaders.rs"));

/// SPIR-V words of the shader file `name` (e.g. `"light_batch.frag"`): compiled from `dir`
/// when given (the window's shader reload), else from `PROBELIGHT_SHADER_DIR` when set, else
/// the built-in SPIR-V.
pub fn spirv(name: &str, dir: Option<&Path>) -> Result<Vec<u32>> {
    if let Some(dir) = source_dir(dir) {
        return compile_glsl(&dir.join(name), &dir.join("include")).map_err(|e| anyhow!(e));
    }
    builtin_spirv(name)
        .map(<[u32]>::to_vec)
        .ok_or_else(|| anyhow!("no built-in shader named {name}"))
}

/// The built-in SPIR-V of shader file `name`, compiled into the binary.
pub fn builtin_spirv(name: &str) -> Option<&'static [u32]> {
    BUILTIN_SHADERS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, words)| &words[..])
}

/// The folder [`spirv`] compiles from: `dir`, else `PROBELIGHT_SHADER_DIR`; None for the
/// built-in SPIR-V.
pub fn source_dir(dir: Option<&Path>) -> Option<PathBuf> {
    dir.map(Path::to_path_buf)
        .or_else(|| std::env::var_os("PROBELIGHT_SHADER_DIR").map(PathBuf::from))
}

/// A hash of what shader file `name` in `dir` is compiled from: its text and that of every
/// file under `dir/include` (so an include's edit recompiles every shader). An unchanged hash
/// means unchanged source: a reload compiles only the files that changed.
pub fn source_hash(name: &str, dir: &Path) -> Result<u64> {
    use std::hash::{Hash, Hasher};
    let mut hasher = std::hash::DefaultHasher::new();
    read(&dir.join(name))?.hash(&mut hasher);
    let mut includes = Vec::new();
    files_under(&dir.join("include"), &mut includes);
    includes.sort();
    for path in &includes {
        path.hash(&mut hasher);
        read(path)?.hash(&mut hasher);
    }
    Ok(hasher.finish())
}

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// Every file below `dir`, in any order (nothing where it cannot be read).
fn files_under(dir: &Path, files: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            files_under(&path, files);
        } else {
            files.push(path);
        }
    }
}

/// A shader module of the SPIR-V `words` of shader file `name`.
pub fn create_module(ctx: &Context, name: &str, words: &[u32]) -> Result<vk::ShaderModule> {
    let module = unsafe {
        ctx.device
            .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(words), None)?
    };
    ctx.set_name(module, name);
    Ok(module)
}

/// The value of `const TYPE name = VALUE;` in GLSL `source` (a `u` suffix and a trailing
/// comment allowed): what tests compare the Rust side's constants with.
#[cfg(test)]
pub fn declared_constant<T: std::str::FromStr>(source: &str, name: &str) -> Option<T> {
    source.lines().find_map(|line| {
        let rest = line.trim().strip_prefix("const ")?;
        let (_, rest) = rest.split_once(' ')?;
        let value = rest.strip_prefix(name)?.trim_start().strip_prefix('=')?;
        value
            .split(';')
            .next()?
            .trim()
            .trim_end_matches('u')
            .parse()
            .ok()
    })
}
