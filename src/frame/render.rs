//! Running a declared frame: compile it against the device, execute it, read its output back.

use std::time::Instant;

use anyhow::{Context as _, Result};
use ash::vk;
use probelight_graph::{CompileOptions, CompiledGraph, Plan, PlanCache, RenderGraph};

use super::{declare, FrameCaches, FrameGraph, FrameSettings, Output};
use crate::passes::debug_view::DebugView;
use crate::passes::resolve;
use crate::renderer::{Renderer, SceneGpu};
use crate::vk::{executor, CpuScope, ExecuteOptions, FrameTimings, Imports, RecordCtx};

/// Compiles a declared graph against the device's real image sizes (asked of the device, no
/// image created), for the output size of `settings`; with `plans`, a frame of the last
/// frame's shape reuses its plan.
pub fn compile(
    renderer: &Renderer,
    graph: RenderGraph<RecordCtx>,
    settings: &FrameSettings,
    plans: Option<&mut PlanCache>,
) -> Result<CompiledGraph<RecordCtx>> {
    let ctx = &renderer.ctx;
    resolve::check_supersampled_size(
        &ctx.properties.limits,
        settings.width,
        settings.height,
        settings.ssaa,
    )?;
    let sizes = |image: &probelight_graph::PlannedImage| {
        let r = executor::image_memory_requirements(ctx, image);
        (r.size, r.alignment)
    };
    let options = CompileOptions {
        output_width: settings.width,
        output_height: settings.height,
        image_memory: Some(&sizes),
        alias_transients: settings.alias_transients,
    };
    match plans {
        Some(plans) => graph.compile_cached(&options, plans),
        None => graph.compile(&options),
    }
    .context("compiling the frame graph")
}

/// A rendered frame, read back.
pub struct RenderedFrame {
    pub width: u32,
    pub height: u32,
    /// `Output::Hdr`: RGB f32 per pixel; `Output::Ldr`: empty.
    pub hdr_rgb: Vec<[f32; 3]>,
    /// `Output::Ldr`: RGBA8 sRGB per pixel; `Output::Hdr`: empty.
    pub ldr_rgba: Vec<u8>,
    pub timings: FrameTimings,
    pub plan: Plan,
    /// The triangles the G-buffer drew (fewer than the scene's where geometry level of detail
    /// drew simplified copies).
    pub gbuffer_triangles: u64,
}

/// Declares, compiles and executes one frame and reads its output back.
pub fn render(
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
) -> Result<RenderedFrame> {
    // A shadow map's debug view shows a map of the cache, which holds them all.
    let mut shadows = None;
    if let Some(DebugView::ShadowMap(map)) = settings.debug_view {
        if let Some(summary) = scene.shadow_map_summary(map) {
            log::info!("{summary}");
        }
        let maps = scene.shadow_map_count;
        super::ensure_shadow_cache(&renderer.ctx, &mut shadows, settings, maps)?;
    }
    let mut caches = FrameCaches {
        shadows: shadows.as_mut(),
        ..FrameCaches::default()
    };
    let frame = render_cached(renderer, scene, settings, &mut caches);
    if let Some(mut cache) = shadows {
        cache.destroy(&renderer.ctx);
    }
    frame
}

/// [`render`] with what `caches` keeps across frames: kept shadow maps (a frame whose lights,
/// geometry and shadow settings are those of the maps renders no shadow map) and a running mean
/// (the frame reads back the mean of every frame rendered into it).
pub fn render_cached(
    renderer: &Renderer,
    scene: &SceneGpu,
    settings: &FrameSettings,
    caches: &mut FrameCaches,
) -> Result<RenderedFrame> {
    let ctx = &renderer.ctx;
    let declaring = Instant::now();
    let FrameGraph {
        graph,
        readback: readback_id,
        readback_bytes,
        shadow_import,
        mean_import,
        shown_import,
        gbuffer_triangles,
    } = declare(renderer, scene, settings, caches)?;
    let compiling = Instant::now();
    let mut compiled = compile(
        renderer,
        graph,
        settings,
        caches.executor.as_deref_mut().map(|e| &mut e.plans),
    )?;
    let compiled_at = Instant::now();
    let mut buffer = crate::passes::readback::host_buffer(ctx, "readback", readback_bytes)?;
    let imports = caches.imports(
        Imports {
            images: Vec::new(),
            buffers: vec![(readback_id, buffer.buffer)],
        },
        shadow_import,
        mean_import,
        shown_import,
    );
    let options = ExecuteOptions {
        poison_transients: settings.poison_transients,
        pipeline_statistics: settings.pipeline_statistics,
    };
    let timings = caches.execute(ctx, &mut compiled, &imports, &options);
    caches.frame_finished(timings.is_ok());
    let result = timings.map(|mut timings| {
        let reading = Instant::now();
        let bytes = &buffer.mapped()[..readback_bytes as usize];
        let (hdr_rgb, ldr_rgba) = match settings.output {
            Output::Hdr => (decode_hdr(bytes, renderer.hdr_format), Vec::new()),
            Output::Ldr => (Vec::new(), bytes.to_vec()),
        };
        let scope = |name, start, end| CpuScope { name, start, end };
        timings.cpu_scopes.splice(
            0..0,
            [
                scope("declare", declaring, compiling),
                scope("compile", compiling, compiled_at),
            ],
        );
        timings
            .cpu_scopes
            .push(scope("readback", reading, Instant::now()));
        RenderedFrame {
            width: settings.width,
            height: settings.height,
            hdr_rgb,
            ldr_rgba,
            timings,
            plan: compiled.plan.clone(),
            gbuffer_triangles,
        }
    });
    buffer.destroy(ctx);
    result
}

/// The RGB of a read-back HDR image of `format` (RGBA32F or RGBA16F).
pub fn decode_hdr(bytes: &[u8], format: vk::Format) -> Vec<[f32; 3]> {
    if format == vk::Format::R32G32B32A32_SFLOAT {
        bytes
            .chunks_exact(16)
            .map(|t| {
                let c = |i: usize| f32::from_le_bytes([t[i], t[i + 1], t[i + 2], t[i + 3]]);
                [c(0), c(4), c(8)]
            })
            .collect()
    } else {
        bytes
            .chunks_exact(8)
            .map(|t| {
                let c = |i: usize| half::f16::from_le_bytes([t[i], t[i + 1]]).to_f32();
                [c(0), c(2), c(4)]
            })
            .collect()
    }
}
