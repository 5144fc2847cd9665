//! Reusing a compiled plan. A window declares the same frame again and again: the same passes
//! reading and writing the same resources, only the callbacks' captured values differ.
//! [`PlanCache`] keeps the shapes of the last few declarations (everything `compile()` reads,
//! with the graph's handles compared by resource and version, not by which graph made them)
//! and their plans; a frame of a kept shape gets its plan back without running a phase. A
//! window alternates between a few shapes (a full frame, a camera move with kept shadow maps,
//! a post-processing-only frame), so a few are kept, the least recently used dropped first.

use crate::builder::{BufferDecl, Declarations, ImageDecl, PassKind, ResourceKey, Usage};
use crate::compile::{self, CompileOptions};
use crate::error::GraphError;
use crate::plan::{CompiledGraph, Plan};
use crate::RenderGraph;

/// The last [`PlanCache::CAPACITY`] compiled declarations and their plans, most recently used
/// first. The `image_memory` callback of the options is not compared: one cache must be used
/// with one device (the callback's answers are the device's).
#[derive(Default)]
pub struct PlanCache {
    recent: Vec<(Shape, Plan)>,
    hits: u64,
    misses: u64,
}

impl PlanCache {
    /// How many shapes are kept.
    pub const CAPACITY: usize = 4;

    /// An empty cache: its first frame compiles.
    pub fn new() -> Self {
        Self::default()
    }

    /// Frames whose plan was reused.
    pub fn hits(&self) -> u64 {
        self.hits
    }

    /// Frames that were compiled (the first, and every change of shape).
    pub fn misses(&self) -> u64 {
        self.misses
    }
}

/// Everything of a declaration that `compile()` reads.
#[derive(Clone, Debug, PartialEq)]
struct Shape {
    output: (u32, u32),
    alias_transients: bool,
    images: Vec<ImageDecl>,
    buffers: Vec<BufferDecl>,
    passes: Vec<PassShape>,
}

#[derive(Clone, Debug, PartialEq)]
struct PassShape {
    name: String,
    kind: PassKind,
    side_effect: bool,
    /// (resource, version, usage, whether the handle came from another graph).
    accesses: Vec<(ResourceKey, u32, Usage, bool)>,
}

impl Shape {
    fn of(declared: &Declarations, options: &CompileOptions) -> Self {
        Shape {
            output: (options.output_width, options.output_height),
            alias_transients: options.alias_transients,
            images: declared.images.clone(),
            buffers: declared.buffers.clone(),
            passes: declared
                .passes
                .iter()
                .map(|pass| PassShape {
                    name: pass.name.clone(),
                    kind: pass.kind,
                    side_effect: pass.side_effect,
                    accesses: pass
                        .accesses
                        .iter()
                        .map(|a| {
                            (
                                a.resource,
                                a.version,
                                a.usage.clone(),
                                a.graph != declared.tag,
                            )
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

impl<C> RenderGraph<C> {
    /// [`RenderGraph::compile`], reusing `cache`'s plan where this declaration has the shape
    /// of one compiled recently (the errors of a new shape are reported as by `compile`).
    pub fn compile_cached(
        self,
        options: &CompileOptions,
        cache: &mut PlanCache,
    ) -> Result<CompiledGraph<C>, GraphError> {
        let (declared, callbacks) = self.into_parts();
        let shape = Shape::of(&declared, options);
        if let Some(i) = cache.recent.iter().position(|(kept, _)| *kept == shape) {
            cache.hits += 1;
            let entry = cache.recent.remove(i);
            let plan = entry.1.clone();
            cache.recent.insert(0, entry);
            return Ok(CompiledGraph::new(plan, callbacks));
        }
        let plan = compile::plan_frame(&declared, options)?;
        cache.misses += 1;
        cache.recent.insert(0, (shape, plan.clone()));
        cache.recent.truncate(PlanCache::CAPACITY);
        Ok(CompiledGraph::new(plan, callbacks))
    }
}

#[cfg(test)]
mod tests {
    use ash::vk;

    use super::*;
    use crate::{ClearValue, ImageDesc, ImageState, LoadOp};

    /// An imported 8 x 8 image the frame writes (a sink).
    fn import_target(graph: &mut RenderGraph<()>) -> crate::ImageHandle {
        graph.import_image(
            "target",
            ImageDesc::absolute(vk::Format::R8G8B8A8_UNORM, 8, 8),
            ImageState::UNDEFINED,
            ImageState::UNDEFINED,
        )
    }

    /// A two-pass frame into an imported image; `width` sizes the transient.
    fn frame(width: u32) -> RenderGraph<()> {
        let mut graph = RenderGraph::new();
        let color = graph.create_image(
            "color",
            ImageDesc::absolute(vk::Format::R8G8B8A8_UNORM, width, 8),
        );
        let target = import_target(&mut graph);
        let mut draw = graph.add_pass("draw", PassKind::Graphics);
        let color = draw.write_color(color, LoadOp::Clear(ClearValue::Color([0.0; 4])));
        drop(draw);
        let mut copy = graph.add_pass("copy", PassKind::Transfer);
        copy.read_transfer(&color);
        copy.write_transfer(target);
        drop(copy);
        graph
    }

    #[test]
    fn the_same_shape_reuses_the_plan_and_a_new_one_compiles() {
        let options = CompileOptions::new(8, 8);
        let mut cache = PlanCache::new();
        let first = frame(8).compile_cached(&options, &mut cache).unwrap();
        let again = frame(8).compile_cached(&options, &mut cache).unwrap();
        assert_eq!((cache.misses(), cache.hits()), (1, 1));
        assert_eq!(first.plan, again.plan);
        assert_eq!(first.plan, frame(8).compile(&options).unwrap().plan);
        // Another size, other options: compiled again.
        let wider = frame(16).compile_cached(&options, &mut cache).unwrap();
        assert_eq!(wider.plan, frame(16).compile(&options).unwrap().plan);
        frame(16)
            .compile_cached(&CompileOptions::new(4, 4), &mut cache)
            .unwrap();
        assert_eq!((cache.misses(), cache.hits()), (3, 1));
        // Alternating between kept shapes compiles nothing.
        for width in [8, 16, 8, 16] {
            frame(width).compile_cached(&options, &mut cache).unwrap();
        }
        assert_eq!((cache.misses(), cache.hits()), (3, 5));
        // More shapes than it keeps: the least recently used goes.
        for width in [1, 2, 3, 4] {
            frame(width).compile_cached(&options, &mut cache).unwrap();
        }
        frame(8).compile_cached(&options, &mut cache).unwrap();
        assert_eq!((cache.misses(), cache.hits()), (8, 5));
    }

    #[test]
    fn a_cached_plan_runs_the_new_frames_callbacks() {
        use std::cell::Cell;
        use std::rc::Rc;
        let options = CompileOptions::new(8, 8);
        let mut cache = PlanCache::new();
        let ran = Rc::new(Cell::new(0));
        for frame_number in 1..=2 {
            let mut graph = RenderGraph::<()>::new();
            let target = import_target(&mut graph);
            let mut draw = graph.add_pass("draw", PassKind::Graphics);
            draw.write_color(target, LoadOp::DontCare);
            let sink = ran.clone();
            draw.execute(move |_| sink.set(frame_number));
            let mut compiled = graph.compile_cached(&options, &mut cache).unwrap();
            let pass = compiled.plan.passes[0].id;
            compiled.record_pass(pass, &mut ());
            assert_eq!(
                ran.get(),
                frame_number,
                "this frame's callback, not the cached one's"
            );
        }
        assert_eq!(cache.hits(), 1);
    }

    #[test]
    fn an_invalid_frame_is_rejected_and_not_cached() {
        let options = CompileOptions::new(8, 8);
        let mut cache = PlanCache::new();
        let mut graph = RenderGraph::<()>::new();
        let color = graph.create_image(
            "color",
            ImageDesc::absolute(vk::Format::R8G8B8A8_UNORM, 8, 8),
        );
        // Reads what nobody wrote.
        let mut read = graph.add_pass("read", PassKind::Graphics);
        read.read_sampled(&color, vk::PipelineStageFlags2::FRAGMENT_SHADER);
        read.side_effect();
        drop(read);
        assert!(graph.compile_cached(&options, &mut cache).is_err());
        assert_eq!((cache.misses(), cache.hits()), (0, 0));
    }
}
