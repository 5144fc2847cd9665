//! Declaring what a pass reads and binding it, in one call each.
//!
//! A pass's shader reads its inputs at `layout(binding = N)`; the render graph must know the
//! same inputs to place barriers; the callback must push them as descriptors in that order.
//! [`BoundPass`] makes that one list: every `sample`, `uniform`, `texel_buffer` or `texture` call
//! declares the access (for graph images) and appends the descriptor for the next binding, and
//! the callback receives the descriptors resolved to this frame's images (with a null
//! placeholder for a `texture_per_draw` binding, which it fills before each draw). In debug builds the
//! list is checked against the bindings reflected from the pipeline's shaders
//! ([`crate::vk::binding::BindingLayout::check`]), and a lookup of an image the pass did not
//! declare panics ([`RecordCtx`]), both naming the pass.
//!
//! ```ignore
//! let mut pass = BoundPass::graphics(graph, "tonemap");
//! pass.sample(&hdr, samplers.nearest);          // binding 0: read, barrier, descriptor
//! let ldr = pass.color(ldr, LoadOp::DontCare);  // the attachment
//! pass.draw_fullscreen(pipeline, exposure);
//! ```

use ash::vk;
use probelight_graph::{ImageHandle, LoadOp, PassBuilder, PassKind, RenderGraph, ResourceId};

use crate::vk::pipeline::{draw_fullscreen, Descriptor, Pipeline};
use crate::vk::RecordCtx;

/// One binding of a [`BoundPass`], as declared.
#[derive(Clone, Copy)]
enum Bound {
    /// An image of the graph, sampled by the fragment shader: its view is this frame's.
    Image {
        id: ResourceId,
        sampler: vk::Sampler,
        /// Bound through its `TYPE_2D_ARRAY` view (`sampler2DArray`, however many layers).
        array: bool,
    },
    /// A buffer or image that lives outside the graph (the frame's constants, the map).
    Fixed(Descriptor),
    /// A texture the callback picks per draw (a mesh's own).
    PerDraw,
}

/// A pass being declared, with the descriptor list its reads make (see the module docs).
pub struct BoundPass<'g> {
    pass: PassBuilder<'g, RecordCtx>,
    bindings: Vec<Bound>,
}

impl<'g> BoundPass<'g> {
    /// Starts declaring graphics pass `name`.
    #[track_caller]
    pub fn graphics(graph: &'g mut RenderGraph<RecordCtx>, name: &str) -> Self {
        BoundPass {
            pass: graph.add_pass(name, PassKind::Graphics),
            bindings: Vec::new(),
        }
    }

    /// The next binding samples `image` in the fragment shader with `sampler`.
    #[track_caller]
    pub fn sample(&mut self, image: &ImageHandle, sampler: vk::Sampler) -> &mut Self {
        self.sample_view(image, sampler, false)
    }

    /// [`BoundPass::sample`] through the image's array view (`sampler2DArray`).
    #[track_caller]
    pub fn sample_array(&mut self, image: &ImageHandle, sampler: vk::Sampler) -> &mut Self {
        self.sample_view(image, sampler, true)
    }

    #[track_caller]
    fn sample_view(&mut self, image: &ImageHandle, sampler: vk::Sampler, array: bool) -> &mut Self {
        self.pass
            .read_sampled(image, vk::PipelineStageFlags2::FRAGMENT_SHADER);
        self.bindings.push(Bound::Image {
            id: image.id(),
            sampler,
            array,
        });
        self
    }

    /// The next binding is the uniform buffer `buffer` (outside the graph, written before it).
    pub fn uniform(&mut self, buffer: vk::Buffer) -> &mut Self {
        self.bindings
            .push(Bound::Fixed(Descriptor::Uniform(buffer)));
        self
    }

    /// The next binding is the texel buffer `view` (outside the graph, written before it).
    pub fn texel_buffer(&mut self, view: vk::BufferView) -> &mut Self {
        self.bindings
            .push(Bound::Fixed(Descriptor::TexelBuffer(view)));
        self
    }

    /// The next binding samples `view`, an image outside the graph (uploaded before it).
    pub fn texture(&mut self, view: vk::ImageView, sampler: vk::Sampler) -> &mut Self {
        self.bindings
            .push(Bound::Fixed(Descriptor::Sampled(view, sampler)));
        self
    }

    /// The next binding is a texture outside the graph that the callback picks for each draw
    /// (a mesh's own): the descriptors it receives hold a null placeholder at the returned
    /// index, to be replaced before each `bind` (in debug builds `bind` panics on a null
    /// descriptor, naming the pipeline and the binding).
    pub fn texture_per_draw(&mut self) -> usize {
        self.bindings.push(Bound::PerDraw);
        self.bindings.len() - 1
    }

    /// Renders into `image` as a colour attachment; returns its new version.
    #[track_caller]
    pub fn color(&mut self, image: ImageHandle, load: LoadOp) -> ImageHandle {
        self.pass.write_color(image, load)
    }

    /// Renders into `image` as the depth attachment; returns its new version.
    #[track_caller]
    pub fn depth(&mut self, image: ImageHandle, load: LoadOp) -> ImageHandle {
        self.pass.write_depth(image, load)
    }

    /// The graph's pass builder, for accesses that bind nothing (depth attachments).
    pub fn graph_pass(&mut self) -> &mut PassBuilder<'g, RecordCtx> {
        &mut self.pass
    }

    /// Records with `record`, given the descriptors of this frame in binding order.
    pub fn record(self, mut record: impl FnMut(&mut RecordCtx, &[Descriptor]) + 'static) {
        let bindings = self.bindings;
        self.pass.execute(move |rec: &mut RecordCtx| {
            let descriptors: Vec<Descriptor> = bindings
                .iter()
                .map(|bound| match *bound {
                    Bound::Image {
                        id,
                        sampler,
                        array: false,
                    } => Descriptor::Sampled(rec.view(id), sampler),
                    Bound::Image {
                        id,
                        sampler,
                        array: true,
                    } => Descriptor::Sampled(rec.array_view(id), sampler),
                    Bound::Fixed(descriptor) => descriptor,
                    Bound::PerDraw => {
                        Descriptor::Sampled(vk::ImageView::null(), vk::Sampler::null())
                    }
                })
                .collect();
            record(rec, &descriptors);
        });
    }

    /// Records one fullscreen triangle with `pipeline`, the bound descriptors and `constants`
    /// as push constants (`()` for none).
    pub fn draw_fullscreen<T: bytemuck::Pod>(self, pipeline: Pipeline, constants: T) {
        let has_constants = std::mem::size_of::<T>() > 0;
        self.record(move |rec, descriptors| {
            draw_fullscreen(
                rec,
                &pipeline,
                descriptors,
                has_constants.then_some(&constants),
            );
        });
    }
}
