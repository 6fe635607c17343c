//! EXT_meshopt_compression: buffer views stored as meshoptimizer's vertex, index or index
//! sequence codec (what `gltf-transform optimize` and `gltfpack -c` write), decoded by the
//! `meshopt` crate's copy of meshoptimizer into the buffer each view names, so that every
//! accessor then reads as from an uncompressed file.
//!
//! The extension (glTF extension registry, EXT_meshopt_compression): a buffer view's extension
//! object names the compressed bytes (`buffer`, `byteOffset`, `byteLength`), the decoded
//! layout (`count` elements of `byteStride` bytes), the codec (`mode`) and a `filter` run over
//! the decoded attributes. The view's own buffer is the *fallback*: with
//! `"fallback": true` it holds no data, and the decoded bytes are its only content.

use std::path::Path;

use serde_json::Value;

use crate::error::LoadError;

pub(super) const EXTENSION: &str = "EXT_meshopt_compression";

/// Whether buffer `index` is a fallback buffer that holds no data of its own: the loader
/// allocates it (its `byteLength` of zeros) instead of reading it, and [`decompress`] fills it.
pub(super) fn is_fallback(json: &Value, index: usize) -> bool {
    let buffer = json.get("buffers").and_then(|b| b.get(index));
    let extension = buffer.and_then(|b| b.get("extensions")?.get(EXTENSION));
    extension.and_then(|e| e.get("fallback")?.as_bool()) == Some(true)
}

/// `length` zero bytes for a fallback buffer, or `None` where they cannot be allocated (a
/// declared length is not to be trusted, and an allocation failure would abort).
pub(super) fn fallback(length: usize) -> Option<Vec<u8>> {
    let mut buffer = Vec::new();
    buffer.try_reserve_exact(length).ok()?;
    buffer.resize(length, 0);
    Some(buffer)
}

/// Decodes every compressed buffer view of the document into its place in its own buffer.
/// A malformed stream or layout is an error naming the view, never a panic.
pub(super) fn decompress(
    path: &Path,
    json: &Value,
    buffers: &mut [Vec<u8>],
) -> Result<(), LoadError> {
    let views = json.get("bufferViews").and_then(Value::as_array);
    for (index, view) in views.into_iter().flatten().enumerate() {
        let Some(extension) = view.get("extensions").and_then(|e| e.get(EXTENSION)) else {
            continue;
        };
        let error = |reason: String| LoadError::Meshopt {
            path: path.to_path_buf(),
            view: Some(index),
            reason,
        };
        let stream = Stream::parse(extension).map_err(|r| error(r.to_string()))?;
        let source = (buffers.get(stream.buffer))
            .and_then(|b| b.get(stream.offset..stream.offset.checked_add(stream.length)?))
            .ok_or_else(|| {
                error(format!(
                    "the compressed bytes ({} at offset {} of buffer {}) lie outside the buffer",
                    stream.length, stream.offset, stream.buffer
                ))
            })?;
        let decoded = stream.decode(source).map_err(error)?;
        let (buffer, offset) = (
            number(view, "buffer").ok_or_else(|| error("has no buffer".into()))?,
            number(view, "byteOffset").unwrap_or(0),
        );
        let length = number(view, "byteLength").unwrap_or(0);
        if length != decoded.len() {
            return Err(error(format!(
                "decodes to {} bytes ({} × {}) but the view's byteLength is {length}",
                decoded.len(),
                stream.count,
                stream.stride
            )));
        }
        let target = (buffers.get_mut(buffer))
            .and_then(|b| b.get_mut(offset..offset.checked_add(length)?))
            .ok_or_else(|| {
                error(format!(
                    "its {length} bytes at offset {offset} lie outside buffer {buffer}"
                ))
            })?;
        target.copy_from_slice(&decoded);
    }
    Ok(())
}

fn number(object: &Value, key: &str) -> Option<usize> {
    object
        .get(key)?
        .as_u64()
        .and_then(|n| usize::try_from(n).ok())
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Attributes,
    Triangles,
    Indices,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Filter {
    None,
    Octahedral,
    Quaternion,
    Exponential,
}

/// One compressed buffer view, as its extension object describes it.
#[derive(Debug)]
struct Stream {
    buffer: usize,
    offset: usize,
    length: usize,
    stride: usize,
    count: usize,
    mode: Mode,
    filter: Filter,
}

impl Stream {
    fn parse(extension: &Value) -> Result<Stream, &'static str> {
        let required = |key, missing| number(extension, key).ok_or(missing);
        let mode = match extension.get("mode").and_then(Value::as_str) {
            Some("ATTRIBUTES") => Mode::Attributes,
            Some("TRIANGLES") => Mode::Triangles,
            Some("INDICES") => Mode::Indices,
            _ => return Err("mode must be ATTRIBUTES, TRIANGLES or INDICES"),
        };
        let filter = match extension.get("filter").and_then(Value::as_str) {
            None | Some("NONE") => Filter::None,
            Some("OCTAHEDRAL") => Filter::Octahedral,
            Some("QUATERNION") => Filter::Quaternion,
            Some("EXPONENTIAL") => Filter::Exponential,
            Some(_) => return Err("filter must be NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL"),
        };
        let stream = Stream {
            buffer: required("buffer", "has no buffer")?,
            offset: number(extension, "byteOffset").unwrap_or(0),
            length: required("byteLength", "has no byteLength")?,
            stride: required("byteStride", "has no byteStride")?,
            count: required("count", "has no count")?,
            mode,
            filter,
        };
        // The layouts the specification allows, checked here because the decoders assume them.
        let stride_ok = match (mode, filter) {
            (Mode::Attributes, Filter::None | Filter::Exponential) => {
                stream.stride.is_multiple_of(4) && (4..=256).contains(&stream.stride)
            }
            (Mode::Attributes, Filter::Octahedral) => matches!(stream.stride, 4 | 8),
            (Mode::Attributes, Filter::Quaternion) => stream.stride == 8,
            (Mode::Triangles | Mode::Indices, Filter::None) => matches!(stream.stride, 2 | 4),
            _ => return Err("index streams take no filter"),
        };
        if !stride_ok {
            return Err("byteStride is not one its mode and filter allow");
        }
        if mode == Mode::Triangles && !stream.count.is_multiple_of(3) {
            return Err("a TRIANGLES stream's count must be a multiple of 3");
        }
        Ok(stream)
    }

    /// The decoded bytes, `count × stride` of them.
    fn decode(&self, source: &[u8]) -> Result<Vec<u8>, String> {
        let size = (self.count)
            .checked_mul(self.stride)
            .filter(|&s| s <= isize::MAX as usize / 2)
            .ok_or("count × byteStride overflows")?;
        // The decoders allocate `size` bytes up front: refuse what cannot be allocated rather
        // than abort (a declared count is not to be trusted).
        Vec::<u8>::new()
            .try_reserve_exact(size)
            .map_err(|_| format!("{size} decoded bytes cannot be allocated"))?;
        let what = match self.mode {
            Mode::Attributes => "vertex",
            Mode::Triangles => "triangle index",
            Mode::Indices => "index sequence",
        };
        let malformed =
            |e: meshopt::Error| format!("the {what} stream is malformed or truncated ({e})");
        match (self.mode, self.stride) {
            (Mode::Attributes, _) => attributes(source, self.count, self.stride, self.filter),
            (Mode::Triangles, 2) => meshopt::decode_index_buffer::<u16>(source, self.count)
                .map(|i| i.iter().flat_map(|i| i.to_le_bytes()).collect()),
            (Mode::Triangles, _) => meshopt::decode_index_buffer::<u32>(source, self.count)
                .map(|i| i.iter().flat_map(|i| i.to_le_bytes()).collect()),
            (Mode::Indices, 2) => meshopt::decode_index_sequence::<u16>(source, self.count)
                .map(|i| i.iter().flat_map(|i| i.to_le_bytes()).collect()),
            (Mode::Indices, _) => meshopt::decode_index_sequence::<u32>(source, self.count)
                .map(|i| i.iter().flat_map(|i| i.to_le_bytes()).collect()),
        }
        .map_err(malformed)
    }
}

/// One decoded vertex of `K` 32-bit words: meshoptimizer's vertex codec decodes elements of
/// any multiple of 4 bytes up to 256, and the `meshopt` crate decodes into a type of that size.
#[derive(Clone, Copy)]
struct Words<const K: usize>([u32; K]);

impl<const K: usize> Default for Words<K> {
    fn default() -> Self {
        Words([0; K])
    }
}

/// A vertex stream of `stride` bytes per element, decoded and filtered, as little-endian bytes.
fn attributes(
    source: &[u8],
    count: usize,
    stride: usize,
    filter: Filter,
) -> Result<Vec<u8>, meshopt::Error> {
    fn decoded<const K: usize>(
        source: &[u8],
        count: usize,
        filter: Filter,
    ) -> Result<Vec<u8>, meshopt::Error> {
        let vertices: Vec<Words<K>> = meshopt::decode_vertex_buffer(source, count)?;
        let mut words: Vec<[u32; K]> = vertices.into_iter().map(|w| w.0).collect();
        if filter == Filter::Exponential {
            meshopt::decode_filter_exp(&mut words);
        }
        Ok(words
            .iter()
            .flatten()
            .flat_map(|w| w.to_ne_bytes())
            .collect())
    }
    macro_rules! by_words {
        ($($k:literal)*) => {
            match stride / 4 {
                $($k => decoded::<$k>(source, count, filter),)*
                _ => unreachable!("the stride was checked: a multiple of 4 up to 256"),
            }
        };
    }
    let mut bytes = by_words!(
        1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32
        33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61
        62 63 64
    )?;
    // The octahedral and quaternion filters work on 8- or 16-bit components in place.
    match (filter, stride) {
        (Filter::Octahedral, 4) => {
            let mut c: Vec<[i8; 4]> = (bytes.chunks_exact(4))
                .map(|e| [0, 1, 2, 3].map(|i| e[i] as i8))
                .collect();
            meshopt::decode_filter_oct(&mut c);
            bytes = c.iter().flatten().map(|&v| v as u8).collect();
        }
        (Filter::Octahedral | Filter::Quaternion, _) => {
            let mut c: Vec<[i16; 4]> = (bytes.chunks_exact(8))
                .map(|e| [0, 1, 2, 3].map(|i| i16::from_le_bytes([e[2 * i], e[2 * i + 1]])))
                .collect();
            if filter == Filter::Octahedral {
                meshopt::decode_filter_oct(&mut c);
            } else {
                meshopt::decode_filter_quat(&mut c);
            }
            bytes = c.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        }
        _ => {}
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn stream(mode: &str, filter: &str, stride: usize, count: usize, length: usize) -> Stream {
        Stream::parse(&json!({
            "buffer": 0, "byteLength": length, "byteStride": stride, "count": count,
            "mode": mode, "filter": filter
        }))
        .unwrap()
    }

    #[test]
    fn vertex_and_index_codecs_decode_what_meshoptimizer_encoded() {
        let vertices: Vec<[u16; 4]> = (0..100u16).map(|i| [i, i * 7, 65535 - i, 0]).collect();
        let encoded = meshopt::encode_vertex_buffer(&vertices).unwrap();
        let decoded = stream("ATTRIBUTES", "NONE", 8, 100, encoded.len())
            .decode(&encoded)
            .unwrap();
        let expected: Vec<u8> = vertices
            .iter()
            .flatten()
            .flat_map(|c| c.to_le_bytes())
            .collect();
        assert_eq!(decoded, expected);

        let triangles: Vec<u32> = vec![0, 1, 2, 2, 1, 3, 3, 1, 4, 65_000, 3, 4];
        let encoded = meshopt::encode_index_buffer(&triangles, 65_001).unwrap();
        for stride in [2usize, 4] {
            let bytes = stream("TRIANGLES", "NONE", stride, 12, encoded.len())
                .decode(&encoded)
                .unwrap();
            let read: Vec<u32> = bytes
                .chunks(stride)
                .map(|c| c.iter().rev().fold(0u32, |a, &b| a << 8 | b as u32))
                .collect();
            // The codec may rotate a triangle's corners; the winding stays.
            let rotated = |t: &[u32]| {
                let first = (0..3).min_by_key(|&i| t[i]).unwrap();
                [0, 1, 2].map(|k| t[(first + k) % 3])
            };
            let canonical = |i: &[u32]| i.chunks(3).map(rotated).collect::<Vec<_>>();
            assert_eq!(
                canonical(&read),
                canonical(&triangles),
                "index size {stride}"
            );
        }
        let sequence: Vec<u32> = vec![5, 9, 9, 0, 70_000, 1];
        let encoded = meshopt::encode_index_sequence(&sequence, 70_001).unwrap();
        let bytes = stream("INDICES", "NONE", 4, 6, encoded.len())
            .decode(&encoded)
            .unwrap();
        let read: Vec<u32> = bytes
            .chunks(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(read, sequence);
    }

    #[test]
    fn filters_restore_unit_vectors_and_floats() {
        // Octahedral: 16-bit normals at stride 8 and 8-bit ones at stride 4.
        let normals = [
            [0.0f32, 0.0, 1.0, 0.0],
            [0.6, -0.8, 0.0, 0.0],
            [-1.0, 0.0, 0.0, 0.0],
            [0.0, -1.0, 0.0, 0.0],
        ];
        let encoded: Vec<[i16; 4]> = meshopt::encode_filter_oct(&normals, 16);
        let vertex = meshopt::encode_vertex_buffer(&encoded).unwrap();
        let bytes = stream("ATTRIBUTES", "OCTAHEDRAL", 8, 4, vertex.len())
            .decode(&vertex)
            .unwrap();
        for (n, e) in normals.iter().zip(bytes.chunks(8)) {
            let c = |i: usize| i16::from_le_bytes([e[2 * i], e[2 * i + 1]]) as f32 / 32767.0;
            for (k, &expected) in n[..3].iter().enumerate() {
                assert!((c(k) - expected).abs() < 1e-3, "{n:?}: {}", c(k));
            }
        }
        let encoded: Vec<[i8; 4]> = meshopt::encode_filter_oct(&normals, 8);
        let vertex = meshopt::encode_vertex_buffer(&encoded).unwrap();
        let bytes = stream("ATTRIBUTES", "OCTAHEDRAL", 4, 4, vertex.len())
            .decode(&vertex)
            .unwrap();
        for (n, e) in normals.iter().zip(bytes.chunks(4)) {
            for (k, &expected) in n[..3].iter().enumerate() {
                let c = e[k] as i8 as f32 / 127.0;
                assert!((c - expected).abs() < 0.02, "{n:?}: {c}");
            }
        }

        // Quaternion: unit rotations (EXT_mesh_gpu_instancing's ROTATION) at 12 bits, stride 8.
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let rotations = [
            [0.0f32, 0.0, 0.0, 1.0],
            [0.0, 0.0, h, h],
            [0.5, -0.5, 0.5, 0.5],
        ];
        let encoded = meshopt::encode_filter_quat(&rotations, 12);
        let vertex = meshopt::encode_vertex_buffer(&encoded).unwrap();
        let bytes = stream("ATTRIBUTES", "QUATERNION", 8, 3, vertex.len())
            .decode(&vertex)
            .unwrap();
        for (q, e) in rotations.iter().zip(bytes.chunks(8)) {
            let c: Vec<f32> = (0..4)
                .map(|i| i16::from_le_bytes([e[2 * i], e[2 * i + 1]]) as f32 / 32767.0)
                .collect();
            // q and −q are the same rotation.
            let dot: f32 = q.iter().zip(&c).map(|(a, b)| a * b).sum();
            assert!(dot.abs() > 0.999, "{q:?} decoded as {c:?}");
        }

        // Exponential: floats of any magnitude (illuminance in lux) at stride 12.
        let values = [[0.0f32, 1.0, 53_000.25], [1e-3, -7.5, 12.0]];
        let encoded = meshopt::encode_filter_exp(&values, 24, meshopt::EncodeExpMode::Separate);
        let vertex = meshopt::encode_vertex_buffer(&encoded).unwrap();
        let bytes = stream("ATTRIBUTES", "EXPONENTIAL", 12, 2, vertex.len())
            .decode(&vertex)
            .unwrap();
        for (v, e) in values.iter().flatten().zip(bytes.chunks(4)) {
            let d = f32::from_le_bytes(e.try_into().unwrap());
            assert!((d - v).abs() <= v.abs() * 1e-6, "{v} → {d}");
        }
    }

    #[test]
    fn malformed_streams_and_layouts_are_errors() {
        let vertices: Vec<[f32; 3]> = (0..50).map(|i| [i as f32, 0.5, -1.0]).collect();
        let encoded = meshopt::encode_vertex_buffer(&vertices).unwrap();
        for cut in [0, 1, 10, encoded.len() / 2, encoded.len() - 1] {
            let result = stream("ATTRIBUTES", "NONE", 12, 50, cut).decode(&encoded[..cut]);
            assert!(result.is_err(), "truncated to {cut} bytes");
        }
        let index = meshopt::encode_index_buffer(&[0, 1, 2], 3).unwrap();
        assert!(stream("TRIANGLES", "NONE", 4, 3, 5)
            .decode(&index[..5])
            .is_err());
        for bad in [
            json!({"buffer": 0, "byteLength": 4, "byteStride": 6, "count": 1, "mode": "ATTRIBUTES"}),
            json!({"buffer": 0, "byteLength": 4, "byteStride": 12, "count": 1, "mode": "ATTRIBUTES", "filter": "OCTAHEDRAL"}),
            json!({"buffer": 0, "byteLength": 4, "byteStride": 4, "count": 4, "mode": "TRIANGLES"}),
            json!({"buffer": 0, "byteLength": 4, "byteStride": 4, "count": 3, "mode": "TRIANGLES", "filter": "EXPONENTIAL"}),
            json!({"buffer": 0, "byteLength": 4, "byteStride": 4, "count": 3, "mode": "STRIPS"}),
            json!({"byteLength": 4, "byteStride": 4, "count": 3, "mode": "INDICES"}),
        ] {
            assert!(Stream::parse(&bad).is_err(), "{bad}");
        }
        let huge = stream("ATTRIBUTES", "NONE", 256, usize::MAX / 16, 4);
        assert!(huge.decode(&[0; 4]).is_err());
    }
}
