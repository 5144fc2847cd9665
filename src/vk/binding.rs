//! Binding a pipeline's descriptors: what its shaders declare (reflected, [`BindingLayout`]),
//! the descriptors a pass pushes ([`Descriptor`], [`bind`]), and the fullscreen draw.

use anyhow::Result;
use ash::vk;

use super::executor::RecordCtx;
use super::pipeline::Pipeline;

/// The most descriptors one pipeline binds.
pub const MAX_BINDINGS: usize = 16;

/// The descriptor types of a pipeline's bindings `0..len`, reflected from its shaders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BindingLayout {
    name: &'static str,
    types: [vk::DescriptorType; MAX_BINDINGS],
    len: usize,
}

impl BindingLayout {
    pub(super) fn new(name: &str, types: &[vk::DescriptorType]) -> Result<BindingLayout> {
        if types.len() > MAX_BINDINGS {
            anyhow::bail!("{name}: {} bindings, at most {MAX_BINDINGS}", types.len());
        }
        let mut layout = BindingLayout {
            // Pipelines are built once per description; their names live as long as the
            // program, for the messages of `check`.
            name: Box::leak(name.to_owned().into_boxed_str()),
            types: [vk::DescriptorType::SAMPLER; MAX_BINDINGS],
            len: types.len(),
        };
        layout.types[..types.len()].copy_from_slice(types);
        Ok(layout)
    }

    pub fn types(&self) -> &[vk::DescriptorType] {
        &self.types[..self.len]
    }

    /// Panics unless `descriptors` fill the bindings one to one with their types, naming the
    /// pipeline and the first binding that differs (a pass's bind list against its shaders).
    pub fn check(&self, descriptors: &[Descriptor]) {
        let given: Vec<vk::DescriptorType> = descriptors.iter().map(Descriptor::ty).collect();
        if given != self.types() {
            let first = given
                .iter()
                .zip(self.types())
                .position(|(a, b)| a != b)
                .unwrap_or(given.len().min(self.len));
            panic!(
                "pipeline '{}': binding {first}: the pass binds {:?}, the shaders declare {:?} \
                 ({} descriptors given, {} declared)",
                self.name,
                given.get(first),
                self.types().get(first),
                given.len(),
                self.len
            );
        }
    }

    /// Panics if a descriptor is a null handle (a per-draw binding the pass left unfilled),
    /// naming the pipeline and the binding.
    pub fn check_not_null(&self, descriptors: &[Descriptor]) {
        if let Some(binding) = descriptors.iter().position(Descriptor::is_null) {
            panic!(
                "pipeline '{}': binding {binding}: the pass binds a null {:?}",
                self.name,
                descriptors[binding].ty()
            );
        }
    }
}

/// A descriptor write for a push-descriptor set, built by the pass at record time.
#[derive(Clone, Copy, Debug)]
pub enum Descriptor {
    Uniform(vk::Buffer),
    /// A buffer of records read as texels (`usamplerBuffer`).
    TexelBuffer(vk::BufferView),
    /// Combined image sampler in `READ_ONLY_OPTIMAL`.
    Sampled(vk::ImageView, vk::Sampler),
}

impl Descriptor {
    fn is_null(&self) -> bool {
        match *self {
            Descriptor::Uniform(b) => b == vk::Buffer::null(),
            Descriptor::TexelBuffer(view) => view == vk::BufferView::null(),
            Descriptor::Sampled(view, sampler) => {
                view == vk::ImageView::null() || sampler == vk::Sampler::null()
            }
        }
    }

    pub fn ty(&self) -> vk::DescriptorType {
        match self {
            Descriptor::Uniform(_) => vk::DescriptorType::UNIFORM_BUFFER,
            Descriptor::TexelBuffer(_) => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            Descriptor::Sampled(..) => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        }
    }
}

/// Binds `pipeline` and pushes its descriptors, binding i = `descriptors[i]`.
pub fn bind(
    device: &ash::Device,
    push: &ash::khr::push_descriptor::Device,
    cmd: vk::CommandBuffer,
    pipeline: &Pipeline,
    descriptors: &[Descriptor],
) {
    if cfg!(debug_assertions) {
        pipeline.bindings.check(descriptors);
        pipeline.bindings.check_not_null(descriptors);
    }
    let buffer_infos: Vec<_> = descriptors
        .iter()
        .map(|d| match d {
            Descriptor::Uniform(b) => [vk::DescriptorBufferInfo {
                buffer: *b,
                offset: 0,
                range: vk::WHOLE_SIZE,
            }],
            _ => [vk::DescriptorBufferInfo::default()],
        })
        .collect();
    let image_infos: Vec<_> = descriptors
        .iter()
        .map(|d| match d {
            Descriptor::Sampled(view, sampler) => [vk::DescriptorImageInfo {
                sampler: *sampler,
                image_view: *view,
                image_layout: vk::ImageLayout::READ_ONLY_OPTIMAL,
            }],
            _ => [vk::DescriptorImageInfo::default()],
        })
        .collect();
    let texel_views: Vec<_> = descriptors
        .iter()
        .map(|d| match d {
            Descriptor::TexelBuffer(view) => [*view],
            _ => [vk::BufferView::null()],
        })
        .collect();
    let writes: Vec<_> = descriptors
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let w = vk::WriteDescriptorSet::default()
                .dst_binding(i as u32)
                .descriptor_type(d.ty());
            match d {
                Descriptor::Uniform(_) => w.buffer_info(&buffer_infos[i]),
                Descriptor::TexelBuffer(_) => w.texel_buffer_view(&texel_views[i]),
                Descriptor::Sampled(..) => w.image_info(&image_infos[i]),
            }
        })
        .collect();
    unsafe {
        device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline.pipeline);
        push.cmd_push_descriptor_set(
            cmd,
            vk::PipelineBindPoint::GRAPHICS,
            pipeline.layout,
            0,
            &writes,
        );
    }
}

/// The whole draw of a fullscreen pass: a viewport over the render extent, `pipeline` with
/// its descriptors and push constants, and the one triangle of `fullscreen.vert`.
pub fn draw_fullscreen<T: bytemuck::Pod>(
    rec: &RecordCtx,
    pipeline: &Pipeline,
    descriptors: &[Descriptor],
    constants: Option<&T>,
) {
    draw_fullscreen_layers(rec, pipeline, descriptors, constants, 1);
}

/// [`draw_fullscreen`] into each of `layers` layers of a layered target: instance i draws
/// layer i (`shadow_moments.vert` sets `gl_Layer`).
pub fn draw_fullscreen_layers<T: bytemuck::Pod>(
    rec: &RecordCtx,
    pipeline: &Pipeline,
    descriptors: &[Descriptor],
    constants: Option<&T>,
    layers: u32,
) {
    rec.set_full_viewport();
    bind(
        &rec.device,
        &rec.push_descriptor,
        rec.cmd,
        pipeline,
        descriptors,
    );
    if let Some(constants) = constants {
        push_constants(&rec.device, rec.cmd, pipeline, constants);
    }
    unsafe { rec.device.cmd_draw(rec.cmd, 3, layers, 0, 0) };
}

/// Pushes `data` as the pipeline's push constants (vertex + fragment stages).
pub fn push_constants<T: bytemuck::Pod>(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    pipeline: &Pipeline,
    data: &T,
) {
    let bytes = bytemuck::bytes_of(data);
    unsafe {
        device.cmd_push_constants(
            cmd,
            pipeline.layout,
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            0,
            bytes,
        )
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[should_panic(
        expected = "pipeline 'tonemap': binding 1: the pass binds Some(UNIFORM_BUFFER), the shaders declare Some(COMBINED_IMAGE_SAMPLER)"
    )]
    fn a_bind_list_that_differs_from_the_shaders_names_the_binding() {
        let sampled = vk::DescriptorType::COMBINED_IMAGE_SAMPLER;
        let layout = BindingLayout::new("tonemap", &[sampled, sampled]).unwrap();
        let view = vk::ImageView::null();
        layout.check(&[
            Descriptor::Sampled(view, vk::Sampler::null()),
            Descriptor::Uniform(vk::Buffer::null()),
        ]);
    }

    #[test]
    #[should_panic(
        expected = "pipeline 'gbuffer': binding 1: the pass binds a null COMBINED_IMAGE_SAMPLER"
    )]
    fn a_per_draw_binding_left_unfilled_names_the_binding() {
        let types = [
            vk::DescriptorType::UNIFORM_BUFFER,
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        ];
        let layout = BindingLayout::new("gbuffer", &types).unwrap();
        let buffer = vk::Handle::from_raw(1);
        layout.check_not_null(&[
            Descriptor::Uniform(buffer),
            Descriptor::Sampled(vk::ImageView::null(), vk::Sampler::null()),
        ]);
    }

    #[test]
    fn a_bind_list_that_matches_passes() {
        let layout = BindingLayout::new("p", &[vk::DescriptorType::UNIFORM_BUFFER]).unwrap();
        layout.check(&[Descriptor::Uniform(vk::Buffer::null())]);
        assert!(BindingLayout::new("p", &[vk::DescriptorType::SAMPLER; MAX_BINDINGS + 1]).is_err());
    }
}
