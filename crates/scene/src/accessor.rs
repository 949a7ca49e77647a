//! Bounds-checked accessor reading.
//!
//! The `gltf` crate's reader slices buffers without checking that an accessor fits its buffer
//! view, so a hostile or truncated file could make it panic. Every read here checks offsets,
//! strides and counts first and returns an error naming the accessor instead.

use gltf::accessor::{DataType, Dimensions};

/// Largest element count accepted for an accessor with no buffer view (all zeros): glTF allows
/// them for sparse accessors, and no real file needs more.
const MAX_IMPLICIT: usize = 1 << 26;

/// Why an accessor could not be read; the caller adds the file and JSON path.
pub(crate) type AccessorResult<T> = std::result::Result<T, String>;

fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

fn read_component(bytes: &[u8], t: DataType, normalized: bool) -> f32 {
    // Callers have checked that `bytes` holds at least one component.
    match t {
        DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
        DataType::U8 => {
            let v = bytes[0] as f32;
            if normalized {
                v / 255.0
            } else {
                v
            }
        }
        DataType::I8 => {
            let v = bytes[0] as i8 as f32;
            if normalized {
                (v / 127.0).max(-1.0)
            } else {
                v
            }
        }
        DataType::U16 => {
            let v = u16::from_le_bytes([bytes[0], bytes[1]]) as f32;
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
        DataType::I16 => {
            let v = i16::from_le_bytes([bytes[0], bytes[1]]) as f32;
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f32,
    }
}

fn read_index(bytes: &[u8], t: DataType) -> AccessorResult<u32> {
    Ok(match t {
        DataType::U8 => bytes[0] as u32,
        DataType::U16 => u16::from_le_bytes([bytes[0], bytes[1]]) as u32,
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
        other => return Err(format!("index component type {other:?} is not unsigned")),
    })
}

/// The bytes of a buffer view, checked against its buffer.
pub(crate) fn view_bytes<'a>(
    view: &gltf::buffer::View,
    buffers: &'a [Vec<u8>],
) -> AccessorResult<&'a [u8]> {
    let data = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("bufferViews[{}] names a missing buffer", view.index()))?;
    let end = view
        .offset()
        .checked_add(view.length())
        .filter(|&e| e <= data.len())
        .ok_or_else(|| {
            format!(
                "bufferViews[{}] (offset {}, length {}) runs past the end of buffers[{}] ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                view.buffer().index(),
                data.len()
            )
        })?;
    Ok(&data[view.offset()..end])
}

/// Element `i` of a strided array at `offset` in `bytes`, each element `elem` bytes long.
fn strided<'a>(
    bytes: &'a [u8],
    offset: usize,
    stride: usize,
    elem: usize,
    count: usize,
) -> AccessorResult<impl Fn(usize) -> &'a [u8] + 'a> {
    if count > 0 {
        let last_end = stride
            .checked_mul(count - 1)
            .and_then(|v| v.checked_add(offset))
            .and_then(|v| v.checked_add(elem))
            .ok_or("accessor size overflows")?;
        if last_end > bytes.len() {
            return Err(format!(
                "{count} elements of {elem} bytes (stride {stride}, offset {offset}) need {last_end} bytes but the buffer view has {}",
                bytes.len()
            ));
        }
    }
    Ok(move |i: usize| &bytes[offset + i * stride..offset + i * stride + elem])
}

/// Reads an accessor as `N`-component float vectors, applying sparse substitution.
pub(crate) fn read_vec<const N: usize>(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
) -> AccessorResult<Vec<[f32; N]>> {
    let dims = accessor.dimensions().multiplicity();
    if dims != N {
        return Err(format!(
            "expected {N} components per element, found {:?}",
            accessor.dimensions()
        ));
    }
    let t = accessor.data_type();
    let cs = component_size(t);
    let elem = cs * N;
    let count = accessor.count();
    let decode = |b: &[u8]| -> [f32; N] {
        std::array::from_fn(|c| read_component(&b[c * cs..], t, accessor.normalized()))
    };
    // Check the size before allocating: a hostile count must not exhaust memory.
    let mut out;
    if let Some(view) = accessor.view() {
        let bytes = view_bytes(&view, buffers)?;
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(format!("byteStride {stride} is smaller than an element ({elem} bytes)"));
        }
        let get = strided(bytes, accessor.offset(), stride, elem, count)?;
        out = Vec::with_capacity(count);
        for i in 0..count {
            out.push(decode(get(i)));
        }
    } else {
        if count > MAX_IMPLICIT {
            return Err(format!(
                "{count} elements without a buffer view (more than {MAX_IMPLICIT})"
            ));
        }
        out = vec![[0.0f32; N]; count];
    }
    if let Some(sparse) = accessor.sparse() {
        let n = sparse.count();
        let ib = view_bytes(&sparse.indices().view(), buffers)?;
        let it = match sparse.indices().index_type() {
            gltf::accessor::sparse::IndexType::U8 => DataType::U8,
            gltf::accessor::sparse::IndexType::U16 => DataType::U16,
            gltf::accessor::sparse::IndexType::U32 => DataType::U32,
        };
        let isz = component_size(it);
        let iget = strided(ib, sparse.indices().offset(), isz, isz, n)?;
        let vb = view_bytes(&sparse.values().view(), buffers)?;
        let vget = strided(vb, sparse.values().offset(), elem, elem, n)?;
        for k in 0..n {
            let idx = read_index(iget(k), it)? as usize;
            let slot = out.get_mut(idx).ok_or_else(|| {
                format!("sparse index {idx} is past the accessor's count {count}")
            })?;
            *slot = decode(vget(k));
        }
    }
    Ok(out)
}

/// Reads a scalar index accessor as `u32`.
pub(crate) fn read_indices(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
) -> AccessorResult<Vec<u32>> {
    if accessor.dimensions() != Dimensions::Scalar {
        return Err(format!("index accessor must be SCALAR, found {:?}", accessor.dimensions()));
    }
    if accessor.sparse().is_some() {
        // Sparse index buffers are legal but never produced by exporters; decode via floats
        // would lose precision above 2^24, so refuse them clearly.
        return Err("sparse index accessors are not supported".into());
    }
    let t = accessor.data_type();
    let cs = component_size(t);
    let count = accessor.count();
    let Some(view) = accessor.view() else {
        if count > MAX_IMPLICIT {
            return Err(format!("{count} indices without a buffer view"));
        }
        return Ok(vec![0; count]);
    };
    let bytes = view_bytes(&view, buffers)?;
    let stride = view.stride().unwrap_or(cs);
    let get = strided(bytes, accessor.offset(), stride, cs, count)?;
    (0..count).map(|i| read_index(get(i), t)).collect()
}
