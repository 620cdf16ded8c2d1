//! Reading glTF accessors into plain vectors, with every byte range checked first.
//!
//! gltf-rs's own reader slices buffers without bounds checks and panics on an accessor that runs
//! past its buffer view; this reader checks every range (with overflow-safe arithmetic), applies
//! sparse substitution (including sparse accessors without a buffer view, which start as zeros,
//! glTF 2.0 §3.6.2.3) and decodes normalized integers with the spec's formulas (§3.11).

use gltf::accessor::{sparse::IndexType, Accessor, DataType};
use gltf::buffer::View;

/// Largest element count accepted for an accessor without a bufferView (all zeros until sparse
/// substitution): its size is not bounded by any file, so a damaged count could exhaust memory.
/// 2²⁴ vertices is far beyond any avatar.
const MAX_VIEWLESS_ELEMENTS: usize = 1 << 24;

/// The bytes of `view`, checked against its buffer's loaded data.
pub(super) fn view_bytes<'b>(view: &View<'_>, buffers: &'b [Vec<u8>]) -> Result<&'b [u8], String> {
    let buffer = view.buffer().index();
    let data = buffers
        .get(buffer)
        .ok_or_else(|| format!("bufferView {} names missing buffer {buffer}", view.index()))?;
    let end = view.offset().checked_add(view.length());
    match end {
        Some(end) if end <= data.len() => Ok(&data[view.offset()..end]),
        _ => Err(format!(
            "bufferView {} (bytes {}..+{}) runs past the end of buffer {buffer} ({} bytes)",
            view.index(),
            view.offset(),
            view.length(),
            data.len()
        )),
    }
}

/// `accessor 3 ("name")`, for messages.
fn describe(accessor: &Accessor<'_>) -> String {
    match accessor.name() {
        Some(name) => format!("accessor {} ({name:?})", accessor.index()),
        None => format!("accessor {}", accessor.index()),
    }
}

/// Checks that `count` elements of `element_size` bytes at `offset` with `stride` fit in `bytes`.
fn check_range(len: usize, offset: usize, stride: usize, element_size: usize, count: usize) -> bool {
    if count == 0 {
        return offset <= len;
    }
    (count - 1)
        .checked_mul(stride)
        .and_then(|span| span.checked_add(offset))
        .and_then(|start_of_last| start_of_last.checked_add(element_size))
        .is_some_and(|end| end <= len)
}

/// One component as f32: floats as they are, normalized integers mapped to [0, 1] or [-1, 1],
/// other integers by value.
fn float_component(bytes: &[u8], data_type: DataType, normalized: bool) -> f32 {
    match (data_type, normalized) {
        (DataType::F32, _) => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
        (DataType::U8, true) => f32::from(bytes[0]) / 255.0,
        (DataType::U8, false) => f32::from(bytes[0]),
        (DataType::I8, true) => (f32::from(bytes[0] as i8) / 127.0).max(-1.0),
        (DataType::I8, false) => f32::from(bytes[0] as i8),
        (DataType::U16, true) => f32::from(u16::from_le_bytes([bytes[0], bytes[1]])) / 65535.0,
        (DataType::U16, false) => f32::from(u16::from_le_bytes([bytes[0], bytes[1]])),
        (DataType::I16, true) => (f32::from(i16::from_le_bytes([bytes[0], bytes[1]])) / 32767.0).max(-1.0),
        (DataType::I16, false) => f32::from(i16::from_le_bytes([bytes[0], bytes[1]])),
        (DataType::U32, _) => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f32,
    }
}

/// One unsigned index component.
fn index_component(bytes: &[u8], size: usize) -> u32 {
    match size {
        1 => u32::from(bytes[0]),
        2 => u32::from(u16::from_le_bytes([bytes[0], bytes[1]])),
        _ => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]),
    }
}

/// Reads every element's raw bytes (sparse substitution applied) and hands each component to
/// `decode`; returns `count × components` values.
fn read_with<T: Copy + Default>(
    accessor: &Accessor<'_>,
    buffers: &[Vec<u8>],
    decode: impl Fn(&[u8]) -> T,
) -> Result<Vec<T>, String> {
    let name = describe(accessor);
    let components = accessor.dimensions().multiplicity();
    let component_size = accessor.data_type().size();
    let element_size = components * component_size;
    let count = accessor.count();
    let total = count.checked_mul(components).ok_or_else(|| format!("{name}: count {count} too large"))?;
    let mut out = Vec::new();
    match accessor.view() {
        Some(view) => {
            let bytes = view_bytes(&view, buffers).map_err(|e| format!("{name}: {e}"))?;
            let stride = view.stride().unwrap_or(element_size).max(element_size);
            if !check_range(bytes.len(), accessor.offset(), stride, element_size, count) {
                return Err(format!(
                    "{name}: {count} elements of {element_size} bytes (stride {stride}) from offset {} run \
                     past the end of bufferView {} ({} bytes)",
                    accessor.offset(),
                    view.index(),
                    bytes.len()
                ));
            }
            out.reserve_exact(total);
            for i in 0..count {
                let start = accessor.offset() + i * stride;
                for c in 0..components {
                    let at = start + c * component_size;
                    out.push(decode(&bytes[at..at + component_size]));
                }
            }
        }
        None if count > MAX_VIEWLESS_ELEMENTS => {
            return Err(format!("{name}: {count} elements without a bufferView is implausibly many"))
        }
        None => out.resize(total, T::default()),
    }
    if let Some(sparse) = accessor.sparse() {
        let sparse_count = sparse.count();
        if sparse_count > count {
            return Err(format!("{name}: sparse count {sparse_count} exceeds the accessor's count {count}"));
        }
        let indices = sparse.indices();
        let index_size = match indices.index_type() {
            IndexType::U8 => 1,
            IndexType::U16 => 2,
            IndexType::U32 => 4,
        };
        let index_bytes =
            view_bytes(&indices.view(), buffers).map_err(|e| format!("{name} sparse indices: {e}"))?;
        if !check_range(index_bytes.len(), indices.offset(), index_size, index_size, sparse_count) {
            return Err(format!(
                "{name}: sparse indices run past the end of bufferView {}",
                indices.view().index()
            ));
        }
        let values = sparse.values();
        let value_bytes =
            view_bytes(&values.view(), buffers).map_err(|e| format!("{name} sparse values: {e}"))?;
        if !check_range(value_bytes.len(), values.offset(), element_size, element_size, sparse_count) {
            return Err(format!(
                "{name}: sparse values run past the end of bufferView {}",
                values.view().index()
            ));
        }
        for k in 0..sparse_count {
            let at = indices.offset() + k * index_size;
            let target = index_component(&index_bytes[at..at + index_size], index_size) as usize;
            if target >= count {
                return Err(format!("{name}: sparse index {target} is out of range (count {count})"));
            }
            let start = values.offset() + k * element_size;
            for c in 0..components {
                let at = start + c * component_size;
                out[target * components + c] = decode(&value_bytes[at..at + component_size]);
            }
        }
    }
    Ok(out)
}

/// Reads a float (or normalized integer) accessor with `components` per element; `what` names
/// the attribute for messages. Every value must be finite.
pub(super) fn read_floats(
    accessor: &Accessor<'_>,
    buffers: &[Vec<u8>],
    allowed_components: &[usize],
    what: &str,
) -> Result<Vec<f32>, String> {
    let name = describe(accessor);
    let components = accessor.dimensions().multiplicity();
    if !allowed_components.contains(&components) {
        return Err(format!(
            "{what} {name} has {components} components per element, expected {allowed_components:?}"
        ));
    }
    let (data_type, normalized) = (accessor.data_type(), accessor.normalized());
    if data_type == DataType::U32 && normalized {
        return Err(format!("{what} {name}: normalized UNSIGNED_INT is not allowed"));
    }
    let values = read_with(accessor, buffers, |bytes| float_component(bytes, data_type, normalized))
        .map_err(|e| format!("{what} {e}"))?;
    if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
        return Err(format!("{what} {name}: element {} is not finite ({})", bad / components, values[bad]));
    }
    Ok(values)
}

/// Reads an index accessor (unsigned byte, short or int scalars).
pub(super) fn read_indices(accessor: &Accessor<'_>, buffers: &[Vec<u8>]) -> Result<Vec<u32>, String> {
    let name = describe(accessor);
    let size = match accessor.data_type() {
        DataType::U8 => 1,
        DataType::U16 => 2,
        DataType::U32 => 4,
        other => return Err(format!("indices {name}: component type {other:?} is not an unsigned integer")),
    };
    if accessor.dimensions().multiplicity() != 1 {
        return Err(format!("indices {name}: not a SCALAR accessor"));
    }
    read_with(accessor, buffers, |bytes| index_component(bytes, size)).map_err(|e| format!("indices {e}"))
}
