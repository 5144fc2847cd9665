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
    let from_environment = std::env::var_os("PROBELIGHT_SHADER_DIR").map(PathBuf::from);
    if let Some(dir) = dir.or(from_environment.as_deref()) {
        return compile_glsl(&dir.join(name), &dir.join("include")).map_err(|e| anyhow!(e));
    }
    BUILTIN_SHADERS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, words)| words.to_vec())
        .ok_or_else(|| anyhow!("no built-in shader named {name}"))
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
