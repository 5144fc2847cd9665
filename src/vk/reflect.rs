//! The descriptor bindings a SPIR-V module declares, read from the module itself, so that a
//! pipeline's layout comes from its shaders' `layout(binding = N)` and is never a second list
//! kept in step by hand.
//!
//! Only what probelight's shaders use is recognised: one descriptor set (0), combined image
//! samplers (`sampler2D`, `sampler2DArray`, `sampler2DArrayShadow`), uniform blocks and storage
//! blocks, one descriptor per binding. Anything else is an error naming the binding.

use ash::vk;

/// One `layout(binding = N)` variable of a shader.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReflectedBinding {
    pub binding: u32,
    pub ty: vk::DescriptorType,
    /// The variable's name in the GLSL source (empty when the module has no debug names).
    pub name: String,
}

// SPIR-V opcodes, decorations and storage classes (SPIR-V 1.6 specification, section 3).
const OP_NAME: u32 = 5;
const OP_TYPE_IMAGE: u32 = 25;
const OP_TYPE_SAMPLER: u32 = 26;
const OP_TYPE_SAMPLED_IMAGE: u32 = 27;
const OP_TYPE_ARRAY: u32 = 28;
const OP_TYPE_RUNTIME_ARRAY: u32 = 29;
const OP_TYPE_STRUCT: u32 = 30;
const OP_TYPE_POINTER: u32 = 32;
const OP_VARIABLE: u32 = 59;
const OP_DECORATE: u32 = 71;
const DECORATION_BLOCK: u32 = 2;
const DECORATION_BUFFER_BLOCK: u32 = 3;
const DECORATION_BINDING: u32 = 33;
const DECORATION_DESCRIPTOR_SET: u32 = 34;
const STORAGE_UNIFORM_CONSTANT: u32 = 0;
const STORAGE_UNIFORM: u32 = 2;
/// `OpTypeImage`'s dimensionality of a texel buffer (`samplerBuffer`).
const DIM_BUFFER: u32 = 5;
const STORAGE_STORAGE_BUFFER: u32 = 12;

/// What the module says about one id, gathered in one pass over its instructions.
#[derive(Clone, Default)]
struct Id {
    name: String,
    binding: Option<u32>,
    set: Option<u32>,
    block: bool,
    buffer_block: bool,
    /// The opcode that defined this id, and its operands after the result id.
    op: u32,
    operands: Vec<u32>,
}

/// The descriptor bindings of `spirv`, sorted by binding. `shader` names the module in
/// errors.
pub fn descriptor_bindings(shader: &str, spirv: &[u32]) -> Result<Vec<ReflectedBinding>, String> {
    if spirv.len() < 5 || spirv[0] != 0x0723_0203 {
        return Err(format!("{shader}: not a SPIR-V module"));
    }
    let bound = spirv[3] as usize;
    let mut ids = vec![Id::default(); bound];
    let mut variables = Vec::new();
    let mut at = 5;
    while at < spirv.len() {
        let (count, op) = ((spirv[at] >> 16) as usize, spirv[at] & 0xffff);
        let words = spirv
            .get(at + 1..at + count.max(1))
            .ok_or_else(|| format!("{shader}: truncated SPIR-V instruction at word {at}"))?;
        let id = |i: usize| -> Result<usize, String> {
            let id = *words
                .get(i)
                .ok_or(format!("{shader}: short instruction {op}"))? as usize;
            (id < bound)
                .then_some(id)
                .ok_or(format!("{shader}: id {id} out of bounds"))
        };
        match op {
            OP_NAME => ids[id(0)?].name = literal_string(&words[1..]),
            OP_DECORATE => {
                let target = id(0)?;
                match (words.get(1).copied(), words.get(2).copied()) {
                    (Some(DECORATION_BINDING), Some(n)) => ids[target].binding = Some(n),
                    (Some(DECORATION_DESCRIPTOR_SET), Some(n)) => ids[target].set = Some(n),
                    (Some(DECORATION_BLOCK), _) => ids[target].block = true,
                    (Some(DECORATION_BUFFER_BLOCK), _) => ids[target].buffer_block = true,
                    _ => {}
                }
            }
            OP_TYPE_IMAGE
            | OP_TYPE_SAMPLER
            | OP_TYPE_SAMPLED_IMAGE
            | OP_TYPE_ARRAY
            | OP_TYPE_RUNTIME_ARRAY
            | OP_TYPE_STRUCT
            | OP_TYPE_POINTER => {
                let result = id(0)?;
                ids[result].op = op;
                ids[result].operands = words[1..].to_vec();
            }
            // OpVariable: result type, result id, storage class.
            OP_VARIABLE => {
                let (pointer, result) = (id(0)?, id(1)?);
                ids[result].op = op;
                ids[result].operands = vec![pointer as u32, *words.get(2).unwrap_or(&0)];
                variables.push(result);
            }
            _ => {}
        }
        at += count.max(1);
    }
    let mut bindings = Vec::new();
    for variable in variables {
        let var = &ids[variable];
        let Some(binding) = var.binding else { continue };
        let name = var.name.clone();
        let what = || format!("{shader}: binding {binding} ('{name}')");
        if var.set.unwrap_or(0) != 0 {
            return Err(format!(
                "{}: descriptor set {} (only set 0 is used)",
                what(),
                var.set.unwrap_or(0)
            ));
        }
        let storage = var.operands[1];
        // The pointer's pointee, through any arrays.
        let mut ty = ids[var.operands[0] as usize]
            .operands
            .get(1)
            .copied()
            .unwrap_or(0) as usize;
        while matches!(
            ids.get(ty).map(|t| t.op),
            Some(OP_TYPE_ARRAY | OP_TYPE_RUNTIME_ARRAY)
        ) {
            ty = ids[ty].operands[0] as usize;
        }
        let pointee = ids.get(ty).ok_or_else(|| format!("{}: bad type", what()))?;
        // An image type's operands after the result id: sampled type, dimensionality,
        // depth, arrayed, multisampled, sampled (1: with a sampler, 2: storage), format.
        let image = &pointee.operands;
        let texel_buffer = image.get(1) == Some(&DIM_BUFFER) && image.get(5) == Some(&1);
        let descriptor = match (storage, pointee.op) {
            // `samplerBuffer`: glslang declares the image itself, without a sampler.
            (STORAGE_UNIFORM_CONSTANT, OP_TYPE_IMAGE) if texel_buffer => {
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER
            }
            (STORAGE_UNIFORM_CONSTANT, OP_TYPE_SAMPLED_IMAGE) => {
                vk::DescriptorType::COMBINED_IMAGE_SAMPLER
            }
            (STORAGE_UNIFORM, OP_TYPE_STRUCT) if pointee.buffer_block => {
                vk::DescriptorType::STORAGE_BUFFER
            }
            (STORAGE_UNIFORM, OP_TYPE_STRUCT) if pointee.block => {
                vk::DescriptorType::UNIFORM_BUFFER
            }
            (STORAGE_STORAGE_BUFFER, OP_TYPE_STRUCT) => vk::DescriptorType::STORAGE_BUFFER,
            _ => {
                return Err(format!(
                    "{}: a kind of descriptor probelight does not bind (storage class {storage}, \
                     type opcode {})",
                    what(),
                    pointee.op
                ))
            }
        };
        bindings.push(ReflectedBinding {
            binding,
            ty: descriptor,
            name,
        });
    }
    bindings.sort_by_key(|b| b.binding);
    Ok(bindings)
}

/// A SPIR-V literal string: UTF-8 bytes packed little-endian into words, NUL-terminated.
fn literal_string(words: &[u32]) -> String {
    let bytes: Vec<u8> = words
        .iter()
        .flat_map(|w| w.to_le_bytes())
        .take_while(|&b| b != 0)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// The layout of a pipeline whose stages declare `stages`: every binding with the stages that
/// use it. Bindings must be dense from 0 (probelight pushes descriptor i to binding i) and
/// agree on their type where several stages declare them.
pub fn merge_stages(
    pipeline: &str,
    stages: &[(vk::ShaderStageFlags, Vec<ReflectedBinding>)],
) -> Result<Vec<(vk::DescriptorType, vk::ShaderStageFlags)>, String> {
    let mut layout: Vec<Option<(vk::DescriptorType, vk::ShaderStageFlags, &str)>> = Vec::new();
    for (stage, bindings) in stages {
        for b in bindings {
            let i = b.binding as usize;
            if layout.len() <= i {
                layout.resize(i + 1, None);
            }
            match &mut layout[i] {
                Some((ty, flags, name)) if *ty == b.ty => {
                    *flags |= *stage;
                    if name.is_empty() {
                        *name = &b.name;
                    }
                }
                Some((ty, _, name)) => {
                    return Err(format!(
                        "{pipeline}: binding {i} is {ty:?} ('{name}') in one stage and {:?} \
                         ('{}') in another",
                        b.ty, b.name
                    ))
                }
                slot @ None => *slot = Some((b.ty, *stage, &b.name)),
            }
        }
    }
    layout
        .iter()
        .enumerate()
        .map(|(i, slot)| {
            slot.map(|(ty, flags, _)| (ty, flags)).ok_or_else(|| {
                format!(
                    "{pipeline}: no shader declares binding {i} (bindings must run 0, 1, 2, ...)"
                )
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A module of the shape glslang writes for
    /// `layout(binding = 1) uniform sampler2D hdr; layout(binding = 0) uniform Frame {...};`.
    fn module() -> Vec<u32> {
        let name = |id: u32, text: &str| {
            let mut bytes = text.as_bytes().to_vec();
            bytes.resize((bytes.len() / 4 + 1) * 4, 0);
            let mut words = vec![0, id];
            words.extend(
                bytes
                    .chunks(4)
                    .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])),
            );
            words[0] = (words.len() as u32) << 16 | OP_NAME;
            words
        };
        let inst = |op: u32, operands: &[u32]| {
            let mut words = vec![((operands.len() as u32 + 1) << 16) | op];
            words.extend_from_slice(operands);
            words
        };
        let mut m = vec![0x0723_0203, 0x0001_0000, 0, 20, 0];
        m.extend(name(10, "hdr"));
        m.extend(name(11, "frame"));
        m.extend(inst(OP_DECORATE, &[10, DECORATION_BINDING, 1]));
        m.extend(inst(OP_DECORATE, &[10, DECORATION_DESCRIPTOR_SET, 0]));
        m.extend(inst(OP_DECORATE, &[11, DECORATION_BINDING, 0]));
        m.extend(inst(OP_DECORATE, &[5, DECORATION_BLOCK]));
        m.extend(inst(OP_TYPE_IMAGE, &[2, 1, 1, 0, 0, 0, 1, 0]));
        m.extend(inst(OP_TYPE_SAMPLED_IMAGE, &[3, 2]));
        m.extend(inst(OP_TYPE_POINTER, &[4, STORAGE_UNIFORM_CONSTANT, 3]));
        m.extend(inst(OP_TYPE_STRUCT, &[5, 1]));
        m.extend(inst(OP_TYPE_POINTER, &[6, STORAGE_UNIFORM, 5]));
        m.extend(inst(OP_VARIABLE, &[4, 10, STORAGE_UNIFORM_CONSTANT]));
        m.extend(inst(OP_VARIABLE, &[6, 11, STORAGE_UNIFORM]));
        m
    }

    #[test]
    fn finds_samplers_and_blocks_by_binding() {
        let bindings = descriptor_bindings("test.frag", &module()).unwrap();
        assert_eq!(
            bindings,
            vec![
                ReflectedBinding {
                    binding: 0,
                    ty: vk::DescriptorType::UNIFORM_BUFFER,
                    name: "frame".into()
                },
                ReflectedBinding {
                    binding: 1,
                    ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                    name: "hdr".into()
                },
            ]
        );
    }

    #[test]
    fn a_sampled_buffer_is_a_texel_buffer() {
        // The module's sampler made a texel buffer: `usamplerBuffer hdr`, which glslang
        // declares as the image type itself, of dimensionality Buffer.
        let mut m = module();
        let image = m
            .iter()
            .position(|&w| w == (9 << 16 | OP_TYPE_IMAGE))
            .expect("the module has an image type");
        m[image + 3] = DIM_BUFFER;
        let pointer = m
            .windows(4)
            .position(|w| w == [4 << 16 | OP_TYPE_POINTER, 4, STORAGE_UNIFORM_CONSTANT, 3])
            .expect("the module has the sampler's pointer type");
        m[pointer + 3] = 2; // to the image type
        let bindings = descriptor_bindings("test.frag", &m).unwrap();
        assert_eq!(bindings[1].ty, vk::DescriptorType::UNIFORM_TEXEL_BUFFER);
    }

    #[test]
    fn bad_modules_and_layouts_are_errors_naming_them() {
        assert!(descriptor_bindings("x.frag", &[1, 2, 3])
            .unwrap_err()
            .contains("x.frag: not a SPIR-V module"));
        let mut truncated = module();
        truncated.truncate(truncated.len() - 1);
        assert!(descriptor_bindings("x.frag", &truncated)
            .unwrap_err()
            .contains("truncated"));
        let sampled = |binding| ReflectedBinding {
            binding,
            ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            name: format!("b{binding}"),
        };
        let fragment = vk::ShaderStageFlags::FRAGMENT;
        let gap = merge_stages("p", &[(fragment, vec![sampled(0), sampled(2)])]).unwrap_err();
        assert!(gap.contains("p: no shader declares binding 1"), "{gap}");
        let mut buffer = sampled(0);
        buffer.ty = vk::DescriptorType::UNIFORM_BUFFER;
        let clash = merge_stages(
            "p",
            &[
                (vk::ShaderStageFlags::VERTEX, vec![buffer]),
                (fragment, vec![sampled(0)]),
            ],
        )
        .unwrap_err();
        assert!(clash.contains("p: binding 0"), "{clash}");
        let both = merge_stages(
            "p",
            &[
                (vk::ShaderStageFlags::VERTEX, vec![sampled(0)]),
                (fragment, vec![sampled(0), sampled(1)]),
            ],
        )
        .unwrap();
        assert_eq!(
            both,
            vec![
                (
                    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                    vk::ShaderStageFlags::VERTEX | fragment
                ),
                (vk::DescriptorType::COMBINED_IMAGE_SAMPLER, fragment),
            ]
        );
    }
}
