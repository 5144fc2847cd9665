//! GLSL -> SPIR-V with shaderc (glslang). Shared by `build.rs` (every shader under `shaders/` is
//! compiled at build time, so a shader error fails the build with file and line) and by the
//! runtime path (`PROBELIGHT_SHADER_DIR`: recompile from disk, e.g. while editing shaders).
//!
//! This file depends on nothing but `shaderc` and `std`, because `build.rs` includes it too.

use std::path::{Path, PathBuf};

/// The pipeline stage a shader file is for, from its extension.
pub fn shader_kind(path: &Path) -> Option<shaderc::ShaderKind> {
    match path.extension()?.to_str()? {
        "vert" => Some(shaderc::ShaderKind::Vertex),
        "frag" => Some(shaderc::ShaderKind::Fragment),
        "comp" => Some(shaderc::ShaderKind::Compute),
        _ => None,
    }
}

/// Compiles one GLSL file to SPIR-V words. `#include "x.glsl"` resolves against `include_dir`.
/// The error string carries glslang's `file:line: message` lines.
pub fn compile_glsl(path: &Path, include_dir: &Path) -> Result<Vec<u32>, String> {
    let kind = shader_kind(path).ok_or_else(|| {
        format!(
            "{}: unknown shader stage (expected .vert, .frag or .comp)",
            path.display()
        )
    })?;
    let source = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let compiler = shaderc::Compiler::new().map_err(|e| format!("shaderc: {e}"))?;
    let mut options = shaderc::CompileOptions::new().map_err(|e| format!("shaderc: {e}"))?;
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_3 as u32,
    );
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    options.set_generate_debug_info();
    let include_dir: PathBuf = include_dir.to_path_buf();
    options.set_include_callback(move |name, _kind, _from, _depth| {
        let file = include_dir.join(name);
        let content = std::fs::read_to_string(&file)
            .map_err(|e| format!("#include \"{name}\": {}: {e}", file.display()))?;
        Ok(shaderc::ResolvedInclude {
            resolved_name: file.display().to_string(),
            content,
        })
    });
    let file_name = path.display().to_string();
    let artifact = compiler
        .compile_into_spirv(&source, kind, &file_name, "main", Some(&options))
        .map_err(|e| e.to_string())?;
    Ok(artifact.as_binary().to_vec())
}
