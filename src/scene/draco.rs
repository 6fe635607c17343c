//! KHR_draco_mesh_compression: a primitive whose attributes and indices are one Draco stream
//! (what `gltf-transform draco` writes), decoded by the pure-Rust `draco-core` crate. The
//! decoded values are written, in each accessor's own component type, into a buffer of their
//! own that the accessors then point at: the accessor reader (quantization, normalization,
//! counts) is the same as for any other file.
//!
//! The extension: the primitive's extension object names the stream's `bufferView` and, per
//! attribute name, the Draco attribute's unique id; the primitive's accessors keep their
//! `count`, `componentType` and `type` but have no buffer view. Draco's integer attributes come
//! out as their integer values and the stream does not carry glTF's `normalized`, so writing
//! them back as integers lets the accessor's own flag apply, as the specification intends.

use std::path::Path;

use draco_core::{DecodeLimits, DecoderBuffer, Mesh, MeshDecoder, PointIndex};
use gltf::json::accessor::{ComponentType, GenericComponentType};
use gltf::json::validation::Checked;
use gltf::json::{self, Index};
use serde_json::Value;

use crate::error::{LoadError, MeshName, PrimitiveProblem};

pub(super) const EXTENSION: &str = "KHR_draco_mesh_compression";

/// Decodes every Draco-compressed primitive's stream and returns the document with those
/// primitives' accessors pointing at the decoded data, appended to `buffers` as one buffer;
/// `None` when no primitive is compressed (the document stands as it is).
/// Only the attributes a bake reads are written: POSITION, NORMAL, TEXCOORD_n and `attribute`.
pub(super) fn decompress(
    path: &Path,
    raw: &Value,
    document: &gltf::Document,
    buffers: &mut Vec<Vec<u8>>,
    attribute: &str,
) -> Result<Option<gltf::Document>, LoadError> {
    let meshes = raw.get("meshes").and_then(Value::as_array);
    let compressed = meshes
        .into_iter()
        .flatten()
        .enumerate()
        .flat_map(|(m, mesh)| {
            let primitives = mesh.get("primitives").and_then(Value::as_array);
            (primitives.into_iter().flatten().enumerate()).filter_map(move |(p, primitive)| {
                let extension = primitive.get("extensions")?.get(EXTENSION)?;
                Some((m, mesh, p, primitive, extension))
            })
        });
    let mut root: Option<json::Root> = None;
    let mut data = Vec::new();
    let mut written = std::collections::HashSet::new();
    let first_view = document.as_json().buffer_views.len();
    for (m, mesh, p, primitive, extension) in compressed {
        let error = |problem| LoadError::Primitive {
            path: path.to_path_buf(),
            mesh: MeshName {
                index: m,
                name: mesh.get("name").and_then(Value::as_str).map(str::to_string),
            },
            primitive: p,
            problem,
        };
        let draco = |reason: String| error(PrimitiveProblem::Draco { reason });
        let root = root.get_or_insert_with(|| document.as_json().clone());
        let view = (extension.get("bufferView").and_then(Value::as_u64))
            .and_then(|v| root.buffer_views.get(v as usize))
            .ok_or_else(|| draco("its bufferView is missing or dangling".into()))?;
        let offset = view.byte_offset.map_or(0, |o| o.0 as usize);
        let length = view.byte_length.0 as usize;
        let stream = (buffers.get(view.buffer.value()))
            .and_then(|b| b.get(offset..offset.checked_add(length)?))
            .ok_or_else(|| {
                draco(format!(
                    "its bufferView's {length} bytes lie outside the buffer"
                ))
            })?;
        let decoded = decode(stream).map_err(draco)?;

        let ids = extension.get("attributes").and_then(Value::as_object);
        let attributes = primitive.get("attributes").and_then(Value::as_object);
        for (name, id) in ids.into_iter().flatten() {
            let used = name == "POSITION"
                || name == "NORMAL"
                || name.starts_with("TEXCOORD_")
                || name == attribute;
            let accessor = attributes.and_then(|a| a.get(name)?.as_u64());
            let (Some(accessor), true) = (accessor, used) else {
                continue;
            };
            let id = id.as_u64().unwrap_or(u64::MAX);
            let values = (decoded.attributes.iter())
                .find(|a| a.id as u64 == id)
                .ok_or_else(|| {
                    draco(format!(
                        "{name}'s Draco attribute {id} is not in the stream"
                    ))
                })?;
            write_accessor(
                root,
                accessor as usize,
                values,
                decoded.vertices,
                &mut data,
                &mut written,
            )
            .map_err(|reason| draco(format!("{name}: {reason}")))?;
        }
        let indices = primitive.get("indices").and_then(Value::as_u64);
        let indices =
            indices.ok_or_else(|| draco("the primitive has no indices accessor".into()))?;
        let triangles = Attribute {
            id: u32::MAX,
            components: 1,
            values: decoded.indices.iter().map(|&i| i as f64).collect(),
        };
        let count = decoded.indices.len();
        write_accessor(
            root,
            indices as usize,
            &triangles,
            count,
            &mut data,
            &mut written,
        )
        .map_err(|reason| draco(format!("indices: {reason}")))?;
    }
    let Some(mut root) = root else {
        return Ok(None);
    };
    root.buffers.push(json::Buffer {
        byte_length: data.len().into(),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let buffer = buffers.len();
    for view in &mut root.buffer_views[first_view..] {
        view.buffer = Index::new(buffer as u32);
    }
    buffers.push(data);
    Ok(Some(gltf::Document::from_json_without_validation(root)))
}

/// Writes one decoded attribute into `data` in the accessor's component type, and points the
/// accessor at it through a new buffer view (its buffer set by the caller).
fn write_accessor(
    root: &mut json::Root,
    index: usize,
    attribute: &Attribute,
    elements: usize,
    data: &mut Vec<u8>,
    written: &mut std::collections::HashSet<usize>,
) -> Result<(), String> {
    let views = root.buffer_views.len();
    let accessor =
        (root.accessors.get_mut(index)).ok_or(format!("accessor {index} does not exist"))?;
    if !written.insert(index) {
        return Err(format!(
            "accessor {index} is decoded by more than one Draco primitive"
        ));
    }
    let (Checked::Valid(GenericComponentType(component)), Checked::Valid(kind)) =
        (accessor.component_type, accessor.type_)
    else {
        return Err(format!("accessor {index} has an invalid type"));
    };
    if accessor.count.0 as usize != elements || kind.multiplicity() != attribute.components {
        return Err(format!(
            "accessor {index} declares {} × {} components, the stream holds {elements} × {}",
            accessor.count.0,
            kind.multiplicity(),
            attribute.components
        ));
    }
    let start = data.len();
    let fits = |v: f64, min: f64, max: f64| v.fract() == 0.0 && (min..=max).contains(&v);
    for &v in &attribute.values {
        let bytes: &[u8] = match component {
            ComponentType::F32 => &(v as f32).to_le_bytes(),
            ComponentType::U32 if fits(v, 0.0, u32::MAX as f64) => &(v as u32).to_le_bytes(),
            ComponentType::U16 if fits(v, 0.0, u16::MAX as f64) => &(v as u16).to_le_bytes(),
            ComponentType::I16 if fits(v, i16::MIN as f64, i16::MAX as f64) => {
                &(v as i16).to_le_bytes()
            }
            ComponentType::U8 if fits(v, 0.0, u8::MAX as f64) => &[v as u8],
            ComponentType::I8 if fits(v, i8::MIN as f64, i8::MAX as f64) => {
                &(v as i8).to_le_bytes()
            }
            _ => {
                return Err(format!(
                    "value {v} does not fit accessor {index}'s {component:?}"
                ))
            }
        };
        data.extend_from_slice(bytes);
    }
    let length = data.len() - start;
    data.resize(data.len().next_multiple_of(4), 0);
    root.buffer_views.push(json::buffer::View {
        buffer: Index::new(0),
        byte_length: length.into(),
        byte_offset: Some(start.into()),
        byte_stride: None,
        name: None,
        target: None,
        extensions: None,
        extras: Default::default(),
    });
    let accessor = &mut root.accessors[index];
    accessor.buffer_view = Some(Index::new(views as u32));
    accessor.byte_offset = None;
    Ok(())
}

/// One decoded Draco attribute.
struct Attribute {
    /// Its unique id: what the extension's `attributes` map names.
    id: u32,
    components: usize,
    /// `vertices × components` values, vertex-major: floats dequantised (normals as unit
    /// vectors), integers as their values.
    values: Vec<f64>,
}

/// A decoded Draco triangle mesh.
struct Decoded {
    /// Triangle list; every index is below `vertices`.
    indices: Vec<u32>,
    vertices: usize,
    attributes: Vec<Attribute>,
}

/// Decodes one stream. Anything that is not a well-formed Draco triangle mesh is an error: a
/// truncated or corrupt stream, a point cloud, an attribute without a value for every point,
/// a face naming a point that does not exist. A stream that would decode to more than 2²⁸
/// points or 1 GiB is refused before it is allocated.
fn decode(bytes: &[u8]) -> Result<Decoded, String> {
    let limits = DecodeLimits::default()
        .with_max_points(1 << 28)
        .with_max_faces(1 << 29)
        .with_max_decoded_bytes(1 << 30);
    let mut buffer = DecoderBuffer::new(bytes).with_limits(limits);
    let mut mesh = Mesh::new();
    (MeshDecoder::new().decode(&mut buffer, &mut mesh))
        .map_err(|e| format!("the stream is malformed or truncated ({e})"))?;
    let vertices = mesh.num_points();
    let limit = u32::try_from(vertices).map_err(|_| format!("{vertices} points"))?;
    let faces = mesh.faces();
    let mut indices = Vec::with_capacity(faces.len() * 3);
    for (f, face) in faces.iter().enumerate() {
        for corner in face {
            if corner.0 >= limit {
                return Err(format!("face {f} names point {} of {vertices}", corner.0));
            }
            indices.push(corner.0);
        }
    }
    let mut attributes = Vec::new();
    for a in 0..mesh.num_attributes() {
        let attribute = mesh
            .try_attribute(a)
            .map_err(|e| format!("attribute {a}: {e}"))?;
        let components = attribute.num_components() as usize;
        // `read_f32s` fills a point without a stored value with zeros, silently.
        let stored = attribute.size();
        if (0..limit).any(|p| attribute.mapped_index(PointIndex(p)).0 as usize >= stored) {
            return Err(format!(
                "attribute {} lacks values for some points",
                attribute.unique_id()
            ));
        }
        attributes.push(Attribute {
            id: attribute.unique_id(),
            components,
            values: (attribute.read_f32s(vertices, components).into_iter())
                .map(f64::from)
                .collect(),
        });
    }
    Ok(Decoded {
        indices,
        vertices,
        attributes,
    })
}
