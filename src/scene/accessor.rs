//! Bounds-checked reading of glTF accessors.
//!
//! The `gltf` crate's own readers trust the file more than a loader of arbitrary input may
//! (debug assertions on element sizes, an unbounded iterator for sparse accessors without a
//! buffer view), so the few accessor kinds a mesh needs are decoded here, with every offset
//! checked against the buffer it points into. Errors are plain messages; the caller adds the
//! file name.

use gltf::accessor::{DataType, Dimensions};
use gltf::Accessor;

/// More elements than this in one accessor is refused rather than allocated.
const MAX_ELEMENTS: usize = 1 << 28;

/// Reads a float vector attribute (`POSITION`, `NORMAL`, `TEXCOORD_n`) with `N` components.
/// Integer components are accepted when `normalized` and mapped to [0, 1] or [-1, 1].
pub fn read_vectors<const N: usize>(
    accessor: &Accessor,
    buffers: &[gltf::buffer::Data],
    what: &str,
) -> Result<Vec<[f32; N]>, String> {
    let ty = accessor.data_type();
    if accessor.dimensions().multiplicity() != N || accessor.dimensions() == Dimensions::Mat2 {
        return Err(format!(
            "{what}: accessor {} has type {:?}, expected a {N}-component vector",
            accessor.index(),
            accessor.dimensions()
        ));
    }
    if ty != DataType::F32 && !accessor.normalized() {
        return Err(format!(
            "{what}: accessor {} has non-normalized {ty:?} components, expected float",
            accessor.index()
        ));
    }
    let size = ty.size();
    read_elements(accessor, buffers, what, [0.0; N], |bytes| {
        std::array::from_fn(|k| component_to_f32(&bytes[k * size..(k + 1) * size], ty))
    })
}

/// Reads a triangle index accessor (unsigned scalars of 8, 16 or 32 bits).
pub fn read_indices(
    accessor: &Accessor,
    buffers: &[gltf::buffer::Data],
) -> Result<Vec<u32>, String> {
    let ty = accessor.data_type();
    if accessor.dimensions() != Dimensions::Scalar
        || !matches!(ty, DataType::U8 | DataType::U16 | DataType::U32)
    {
        return Err(format!(
            "indices: accessor {} is {:?} {ty:?}, expected unsigned scalars",
            accessor.index(),
            accessor.dimensions()
        ));
    }
    read_elements(accessor, buffers, "indices", 0, |bytes| match bytes.len() {
        1 => u32::from(bytes[0]),
        2 => u32::from(u16::from_le_bytes([bytes[0], bytes[1]])),
        _ => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
    })
}

/// One component as f32, normalising integers the way glTF defines it.
fn component_to_f32(bytes: &[u8], ty: DataType) -> f32 {
    match ty {
        DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
        DataType::U8 => f32::from(bytes[0]) / 255.0,
        DataType::U16 => f32::from(u16::from_le_bytes([bytes[0], bytes[1]])) / 65535.0,
        DataType::I8 => (f32::from(bytes[0] as i8) / 127.0).max(-1.0),
        DataType::I16 => (f32::from(i16::from_le_bytes([bytes[0], bytes[1]])) / 32767.0).max(-1.0),
        // Not valid for vertex attributes; rejected by the callers' type checks.
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f32,
    }
}

/// Decodes `accessor.count()` elements of `accessor.size()` bytes each: from its buffer view
/// (or `zero` when it has none), then with its sparse substitutions applied.
fn read_elements<T: Copy>(
    accessor: &Accessor,
    buffers: &[gltf::buffer::Data],
    what: &str,
    zero: T,
    decode: impl Fn(&[u8]) -> T,
) -> Result<Vec<T>, String> {
    let count = accessor.count();
    let size = accessor.size();
    let fail = |message: String| format!("{what}: accessor {}: {message}", accessor.index());
    if count == 0 {
        return Err(fail("has no elements".to_owned()));
    }
    if count > MAX_ELEMENTS {
        return Err(fail(format!("too many elements ({count})")));
    }

    let mut elements = match accessor.view() {
        None => vec![zero; count],
        Some(view) => {
            let stride = view.stride().unwrap_or(size);
            if stride < size {
                return Err(fail(format!(
                    "byte stride {stride} is smaller than the element size {size}"
                )));
            }
            let data = view_bytes(&view, buffers).map_err(&fail)?;
            let start = accessor.offset();
            strided(data, start, stride, size, count)
                .ok_or_else(|| fail("reads past the end of its buffer view".to_owned()))?
                .map(&decode)
                .collect()
        }
    };

    if let Some(sparse) = accessor.sparse() {
        let n = sparse.count();
        if n == 0 {
            return Err(fail("sparse substitution with no elements".to_owned()));
        }
        let indices = sparse.indices();
        let index_size = indices.index_type().size();
        let index_data = view_bytes(&indices.view(), buffers).map_err(&fail)?;
        let value_data = view_bytes(&sparse.values().view(), buffers).map_err(&fail)?;
        let targets = strided(index_data, indices.offset(), index_size, index_size, n)
            .ok_or_else(|| fail("sparse indices read past their buffer view".to_owned()))?;
        let values = strided(value_data, sparse.values().offset(), size, size, n)
            .ok_or_else(|| fail("sparse values read past their buffer view".to_owned()))?;
        for (target, value) in targets.zip(values) {
            let target = match index_size {
                1 => usize::from(target[0]),
                2 => usize::from(u16::from_le_bytes([target[0], target[1]])),
                _ => u32::from_le_bytes([target[0], target[1], target[2], target[3]]) as usize,
            };
            let slot = elements
                .get_mut(target)
                .ok_or_else(|| fail(format!("sparse index {target} is out of range")))?;
            *slot = decode(value);
        }
    }
    Ok(elements)
}

/// The bytes of a buffer view, checked against its buffer.
fn view_bytes<'b>(
    view: &gltf::buffer::View,
    buffers: &'b [gltf::buffer::Data],
) -> Result<&'b [u8], String> {
    let buffer = &buffers[view.buffer().index()];
    view.offset()
        .checked_add(view.length())
        .and_then(|end| buffer.get(view.offset()..end))
        .ok_or_else(|| {
            format!(
                "buffer view {} (bytes {}..+{}) lies outside buffer {} ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                view.buffer().index(),
                buffer.len()
            )
        })
}

/// `count` slices of `size` bytes at `start + i * stride`, or `None` if any lies outside
/// `data`.
fn strided(
    data: &[u8],
    start: usize,
    stride: usize,
    size: usize,
    count: usize,
) -> Option<impl Iterator<Item = &[u8]>> {
    let last_end = (count.checked_sub(1)?)
        .checked_mul(stride)?
        .checked_add(start)?
        .checked_add(size)?;
    if last_end > data.len() {
        return None;
    }
    Some((0..count).map(move |i| &data[start + i * stride..start + i * stride + size]))
}
