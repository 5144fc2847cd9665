//! Declaring a frame: resources, and passes that say how they use them.
//!
//! Declaration records; it never fails. Every check happens in `compile()`, which can then
//! name all the passes involved in a mistake. Each declaring method is `#[track_caller]`: the
//! declaration keeps its caller's source location, which the errors print.

use std::panic::Location;

use ash::vk;
use serde::Serialize;

use crate::compile::{self, CompileOptions};
use crate::error::{GraphError, Site};
use crate::plan::CompiledGraph;
use crate::resource::{
    BufferDesc, BufferHandle, GraphTag, Handle, ImageDesc, ImageHandle, ImageState, ResourceId,
};
use crate::usage::{BufferUsage, ImageUsage};

/// What an attachment starts from.
#[derive(Copy, Clone, Debug, PartialEq, Serialize)]
pub enum LoadOp {
    /// Cleared to this value as the pass begins.
    Clear(ClearValue),
    /// The previous contents, so some earlier pass must have written them (or it is imported).
    Load,
    /// The previous contents are not needed and may be discarded.
    DontCare,
}

/// The value an attachment is cleared to.
#[derive(Copy, Clone, Debug, PartialEq, Serialize)]
pub enum ClearValue {
    /// RGBA, for a colour attachment.
    Color([f32; 4]),
    /// Depth, for a depth attachment.
    Depth(f32),
}

/// Which queue capabilities a pass needs (the recorder picks the queue).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
pub enum PassKind {
    /// Draws (rasterisation into attachments): needs graphics capabilities.
    Graphics,
    /// Dispatches compute work: needs compute capabilities.
    Compute,
    /// Transfer commands only: copies, blits and clears.
    Transfer,
}

/// The callback that records a pass's commands.
pub(crate) type Callback<C> = Box<dyn FnMut(&mut C)>;

/// A frame under construction. `C` is the recorder's context, handed to each pass callback.
pub struct RenderGraph<C> {
    declared: Declarations,
    callbacks: Vec<Option<Callback<C>>>,
}

/// Everything declared, as plain data: the input of `compile()`.
#[derive(Debug)]
pub(crate) struct Declarations {
    /// Which graph's handles are valid here.
    pub tag: GraphTag,
    pub images: Vec<ImageDecl>,
    pub buffers: Vec<BufferDecl>,
    pub passes: Vec<PassDecl>,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ImageDecl {
    pub name: String,
    pub desc: ImageDesc,
    /// `Some((initial, final))` for an imported image.
    pub import: Option<(ImageState, ImageState)>,
    pub at: &'static Location<'static>,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BufferDecl {
    pub name: String,
    pub desc: BufferDesc,
    pub imported: bool,
    pub at: &'static Location<'static>,
}

#[derive(Debug)]
pub(crate) struct PassDecl {
    pub name: String,
    pub kind: PassKind,
    pub accesses: Vec<Access>,
    pub side_effect: bool,
    pub at: &'static Location<'static>,
}

/// One builder call: which version of which resource, used how.
#[derive(Clone, Debug)]
pub(crate) struct Access {
    pub graph: GraphTag,
    pub resource: ResourceKey,
    pub version: u32,
    pub usage: Usage,
    pub at: &'static Location<'static>,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) enum ResourceKey {
    Image(ResourceId),
    Buffer(ResourceId),
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Usage {
    Image(ImageUsage),
    Buffer(BufferUsage),
}

impl Usage {
    pub fn writes(&self) -> bool {
        match self {
            Usage::Image(usage) => usage.writes(),
            Usage::Buffer(usage) => usage.writes,
        }
    }

    pub fn needs_contents(&self) -> bool {
        match self {
            Usage::Image(usage) => usage.needs_contents(),
            Usage::Buffer(usage) => !usage.writes,
        }
    }

    /// Buffer writes may be partial, so they keep the previous contents.
    pub fn keeps_contents(&self) -> bool {
        match self {
            Usage::Image(usage) => usage.keeps_contents(),
            Usage::Buffer(_) => true,
        }
    }
}

impl ResourceKey {
    pub fn index(self) -> usize {
        match self {
            ResourceKey::Image(id) | ResourceKey::Buffer(id) => id.0 as usize,
        }
    }
}

impl Declarations {
    pub fn name_of(&self, key: ResourceKey) -> &str {
        let name = match key {
            ResourceKey::Image(id) => self.images.get(id.0 as usize).map(|i| i.name.as_str()),
            ResourceKey::Buffer(id) => self.buffers.get(id.0 as usize).map(|b| b.name.as_str()),
        };
        name.unwrap_or("<unknown>")
    }

    /// Where the image or buffer called `name` was declared, for error messages.
    pub fn resource_site(&self, name: &str) -> Option<Site> {
        let image = self.images.iter().find(|i| i.name == name);
        let buffer = self.buffers.iter().find(|b| b.name == name);
        match (image, buffer) {
            (Some(image), _) => Some(Site {
                what: format!("image '{name}'"),
                at: image.at,
            }),
            (None, Some(buffer)) => Some(Site {
                what: format!("buffer '{name}'"),
                at: buffer.at,
            }),
            (None, None) => None,
        }
    }

    pub fn is_imported(&self, key: ResourceKey) -> bool {
        match key {
            ResourceKey::Image(id) => self
                .images
                .get(id.0 as usize)
                .is_some_and(|i| i.import.is_some()),
            ResourceKey::Buffer(id) => self.buffers.get(id.0 as usize).is_some_and(|b| b.imported),
        }
    }

    pub fn resource_count(&self, key: ResourceKey) -> usize {
        match key {
            ResourceKey::Image(_) => self.images.len(),
            ResourceKey::Buffer(_) => self.buffers.len(),
        }
    }
}

impl<C> Default for RenderGraph<C> {
    fn default() -> Self {
        Self::new()
    }
}

impl<C> RenderGraph<C> {
    /// An empty frame. Its handles are its own: using them in another graph is an error.
    pub fn new() -> Self {
        let declared = Declarations {
            tag: GraphTag::fresh(),
            images: Vec::new(),
            buffers: Vec::new(),
            passes: Vec::new(),
        };
        Self {
            declared,
            callbacks: Vec::new(),
        }
    }

    /// A transient image: the graph decides its memory; contents live within the frame.
    #[track_caller]
    pub fn create_image(&mut self, name: &str, desc: ImageDesc) -> ImageHandle {
        self.add_image(ImageDecl {
            name: name.to_owned(),
            desc,
            import: None,
            at: Location::caller(),
        })
    }

    /// An image that lives outside the frame (swapchain image, history buffer, environment
    /// map). Its final version is a sink: passes writing it are never culled.
    #[track_caller]
    pub fn import_image(
        &mut self,
        name: &str,
        desc: ImageDesc,
        initial: ImageState,
        final_state: ImageState,
    ) -> ImageHandle {
        self.add_image(ImageDecl {
            name: name.to_owned(),
            desc,
            import: Some((initial, final_state)),
            at: Location::caller(),
        })
    }

    /// What `image` was declared as (its format and size), e.g. to size a readback of it.
    /// Panics for a handle of another graph.
    pub fn image_desc(&self, image: &ImageHandle) -> &ImageDesc {
        assert!(
            image.graph == self.declared.tag,
            "image_desc: the handle belongs to another graph"
        );
        &self.declared.images[image.id.0 as usize].desc
    }

    /// A transient buffer.
    #[track_caller]
    pub fn create_buffer(&mut self, name: &str, desc: BufferDesc) -> BufferHandle {
        self.add_buffer(BufferDecl {
            name: name.to_owned(),
            desc,
            imported: false,
            at: Location::caller(),
        })
    }

    /// A buffer that lives outside the frame, e.g. a readback target: a sink.
    #[track_caller]
    pub fn import_buffer(&mut self, name: &str, desc: BufferDesc) -> BufferHandle {
        self.add_buffer(BufferDecl {
            name: name.to_owned(),
            desc,
            imported: true,
            at: Location::caller(),
        })
    }

    /// Declares a pass; it is registered when the builder is dropped or `execute` is called.
    #[track_caller]
    pub fn add_pass(&mut self, name: &str, kind: PassKind) -> PassBuilder<'_, C> {
        let pass = PassDecl {
            name: name.to_owned(),
            kind,
            accesses: Vec::new(),
            side_effect: false,
            at: Location::caller(),
        };
        PassBuilder {
            graph: self,
            pass: Some(pass),
            record: None,
        }
    }

    /// Validates the frame and derives its plan; see the crate docs for the phases.
    pub fn compile(self, options: &CompileOptions) -> Result<CompiledGraph<C>, GraphError> {
        let plan = compile::plan_frame(&self.declared, options)?;
        Ok(CompiledGraph::new(plan, self.callbacks))
    }

    /// The declarations and the callbacks, for `compile_cached`.
    pub(crate) fn into_parts(self) -> (Declarations, Vec<Option<Callback<C>>>) {
        (self.declared, self.callbacks)
    }

    fn add_image(&mut self, decl: ImageDecl) -> ImageHandle {
        let id = ResourceId(self.declared.images.len() as u32);
        self.declared.images.push(decl);
        Handle::first(self.declared.tag, id)
    }

    fn add_buffer(&mut self, decl: BufferDecl) -> BufferHandle {
        let id = ResourceId(self.declared.buffers.len() as u32);
        self.declared.buffers.push(decl);
        Handle::first(self.declared.tag, id)
    }
}

/// Declares how one pass uses resources. Writes consume the handle and return the next version.
pub struct PassBuilder<'g, C> {
    graph: &'g mut RenderGraph<C>,
    /// Taken when the pass is registered (on drop).
    pass: Option<PassDecl>,
    record: Option<Callback<C>>,
}

impl<C> PassBuilder<'_, C> {
    /// Renders into a colour attachment (ATTACHMENT_OPTIMAL).
    #[track_caller]
    pub fn write_color(&mut self, image: ImageHandle, load: LoadOp) -> ImageHandle {
        self.use_image(&image, ImageUsage::ColorAttachment { load });
        image.next_version()
    }

    /// Depth test and depth write (ATTACHMENT_OPTIMAL).
    #[track_caller]
    pub fn write_depth(&mut self, image: ImageHandle, load: LoadOp) -> ImageHandle {
        self.use_image(&image, ImageUsage::DepthAttachment { load });
        image.next_version()
    }

    /// Depth test without depth write: a read-only attachment (READ_ONLY_OPTIMAL), which the
    /// same pass may also sample.
    #[track_caller]
    pub fn read_depth(&mut self, image: &ImageHandle) {
        self.use_image(image, ImageUsage::ReadOnlyDepth);
    }

    /// Sampled in shaders of `stages` (READ_ONLY_OPTIMAL).
    #[track_caller]
    pub fn read_sampled(&mut self, image: &ImageHandle, stages: vk::PipelineStageFlags2) {
        self.use_image(image, ImageUsage::Sampled { stages });
    }

    /// Read as a storage image in `stages` (GENERAL).
    #[track_caller]
    pub fn read_storage(&mut self, image: &ImageHandle, stages: vk::PipelineStageFlags2) {
        self.use_image(image, ImageUsage::StorageRead { stages });
    }

    /// Written as a storage image in `stages` (GENERAL). Declare `read_storage` of the same
    /// handle too for read-modify-write.
    #[track_caller]
    pub fn write_storage(
        &mut self,
        image: ImageHandle,
        stages: vk::PipelineStageFlags2,
    ) -> ImageHandle {
        self.use_image(&image, ImageUsage::StorageWrite { stages });
        image.next_version()
    }

    /// Copy/blit source (TRANSFER_SRC_OPTIMAL).
    #[track_caller]
    pub fn read_transfer(&mut self, image: &ImageHandle) {
        self.use_image(image, ImageUsage::TransferRead);
    }

    /// Copy/blit/clear destination (TRANSFER_DST_OPTIMAL).
    #[track_caller]
    pub fn write_transfer(&mut self, image: ImageHandle) -> ImageHandle {
        self.use_image(&image, ImageUsage::TransferWrite);
        image.next_version()
    }

    /// Read in `stages` with `access`, which must name no write (vertex, index, uniform,
    /// indirect or storage reads, a copy source).
    #[track_caller]
    pub fn read_buffer(
        &mut self,
        buffer: &BufferHandle,
        stages: vk::PipelineStageFlags2,
        access: vk::AccessFlags2,
    ) {
        self.use_buffer(
            buffer,
            BufferUsage {
                stages,
                access,
                writes: false,
            },
        );
    }

    /// Written in `stages` with `access`, which must name a write. The write may be partial,
    /// so the previous contents are kept: their writer is not culled while this pass lives.
    #[track_caller]
    pub fn write_buffer(
        &mut self,
        buffer: BufferHandle,
        stages: vk::PipelineStageFlags2,
        access: vk::AccessFlags2,
    ) -> BufferHandle {
        self.use_buffer(
            &buffer,
            BufferUsage {
                stages,
                access,
                writes: true,
            },
        );
        buffer.next_version()
    }

    /// Hands the image to presentation (PRESENT_SRC_KHR). A sink: this pass is never culled.
    #[track_caller]
    pub fn present(&mut self, image: ImageHandle) {
        self.use_image(&image, ImageUsage::Present);
    }

    /// Marks the pass as doing something the graph cannot see (a host-visible write, a query):
    /// never culled.
    pub fn side_effect(&mut self) {
        if let Some(pass) = self.pass.as_mut() {
            pass.side_effect = true;
        }
    }

    /// Sets the callback that records the pass's commands, and registers the pass.
    pub fn execute(mut self, record: impl FnMut(&mut C) + 'static) {
        self.record = Some(Box::new(record));
    }

    #[track_caller]
    fn use_image(&mut self, image: &ImageHandle, usage: ImageUsage) {
        let resource = ResourceKey::Image(image.id);
        self.record_access(image.graph, resource, image.version, Usage::Image(usage));
    }

    #[track_caller]
    fn use_buffer(&mut self, buffer: &BufferHandle, usage: BufferUsage) {
        let resource = ResourceKey::Buffer(buffer.id);
        self.record_access(buffer.graph, resource, buffer.version, Usage::Buffer(usage));
    }

    #[track_caller]
    fn record_access(
        &mut self,
        graph: GraphTag,
        resource: ResourceKey,
        version: u32,
        usage: Usage,
    ) {
        if let Some(pass) = self.pass.as_mut() {
            pass.accesses.push(Access {
                graph,
                resource,
                version,
                usage,
                at: Location::caller(),
            });
        }
    }
}

impl<C> Drop for PassBuilder<'_, C> {
    fn drop(&mut self) {
        if let Some(pass) = self.pass.take() {
            self.graph.declared.passes.push(pass);
            self.graph.callbacks.push(self.record.take());
        }
    }
}

impl Access {
    /// Whether the handle came from another graph (or names nothing declared here).
    pub fn is_foreign(&self, declared: &Declarations) -> bool {
        self.graph != declared.tag
            || self.resource.index() >= declared.resource_count(self.resource)
    }
}
