//! Reading accessors: every component type glTF allows for the attributes a bake uses, with
//! KHR_mesh_quantization's integer positions, normals and texture coordinates dequantised to
//! `f32` as the glTF specification defines (the node transform that a quantizing tool adds
//! carries the scale back, and the reader applies it in `f64` like any other).

use gltf::accessor::{DataType, Dimensions, Item};

use crate::error::PrimitiveProblem;

/// A component as `f32`: normalized integers map to [0, 1] (unsigned) or [−1, 1] (signed,
/// the most negative value clamped to −1), as glTF 2.0 §3.11 defines; other integers keep
/// their value.
trait Component: Item + Copy {
    fn to_f32(self, normalized: bool) -> f32;
}

impl Component for f32 {
    fn to_f32(self, _: bool) -> f32 {
        self
    }
}

macro_rules! integer_component {
    ($t:ty, $signed:expr) => {
        impl Component for $t {
            fn to_f32(self, normalized: bool) -> f32 {
                if !normalized {
                    self as f32
                } else if $signed {
                    (self as f32 / <$t>::MAX as f32).max(-1.0)
                } else {
                    self as f32 / <$t>::MAX as f32
                }
            }
        }
    };
}
integer_component!(i8, true);
integer_component!(u8, false);
integer_component!(i16, true);
integer_component!(u16, false);

/// The component types and normalization an attribute may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Allowed {
    /// FLOAT, or any 8- or 16-bit integer, normalized or not (KHR_mesh_quantization's
    /// POSITION and TEXCOORD_n; core glTF's TEXCOORD_n takes normalized unsigned ones).
    AnyQuantized,
    /// FLOAT, or normalized BYTE / SHORT (KHR_mesh_quantization's NORMAL).
    SignedNormalized,
    /// FLOAT, or normalized UNSIGNED_BYTE / UNSIGNED_SHORT (core glTF's COLOR_n).
    UnsignedNormalized,
}

impl Allowed {
    fn admits(self, data_type: DataType, normalized: bool) -> bool {
        match (self, data_type) {
            (_, DataType::F32) => !normalized,
            (
                Allowed::AnyQuantized,
                DataType::I8 | DataType::U8 | DataType::I16 | DataType::U16,
            ) => true,
            (Allowed::SignedNormalized, DataType::I8 | DataType::I16) => normalized,
            (Allowed::UnsignedNormalized, DataType::U8 | DataType::U16) => normalized,
            _ => false,
        }
    }
}

fn converted<T: Component, const N: usize>(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
    semantic: &str,
) -> Result<Vec<[f32; N]>, PrimitiveProblem>
where
    [T; N]: Item,
{
    let normalized = accessor.normalized();
    Ok(read_accessor::<[T; N]>(accessor, buffers, semantic)?
        .into_iter()
        .map(|v| v.map(|c| c.to_f32(normalized)))
        .collect())
}

/// A SCALAR accessor as `f32`, dequantised, if its component type is one that `allowed`
/// admits; otherwise the layout problem, naming what was found.
pub(super) fn read_scalars(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
    semantic: &str,
    allowed: Allowed,
) -> Result<Vec<f32>, PrimitiveProblem> {
    fn scalars<T: Component>(
        accessor: &gltf::Accessor,
        buffers: &[Vec<u8>],
        semantic: &str,
    ) -> Result<Vec<f32>, PrimitiveProblem> {
        let normalized = accessor.normalized();
        Ok(read_accessor::<T>(accessor, buffers, semantic)?
            .into_iter()
            .map(|c| c.to_f32(normalized))
            .collect())
    }
    check_layout(accessor, semantic, 1, allowed)?;
    match accessor.data_type() {
        DataType::F32 => scalars::<f32>(accessor, buffers, semantic),
        DataType::I8 => scalars::<i8>(accessor, buffers, semantic),
        DataType::U8 => scalars::<u8>(accessor, buffers, semantic),
        DataType::I16 => scalars::<i16>(accessor, buffers, semantic),
        DataType::U16 => scalars::<u16>(accessor, buffers, semantic),
        DataType::U32 => unreachable!("no attribute admits UNSIGNED_INT"),
    }
}

/// The layout problem, unless the accessor has `n` components of a type `allowed` admits.
fn check_layout(
    accessor: &gltf::Accessor,
    semantic: &str,
    n: usize,
    allowed: Allowed,
) -> Result<(), PrimitiveProblem> {
    let (data_type, normalized) = (accessor.data_type(), accessor.normalized());
    if accessor.dimensions().multiplicity() == n && allowed.admits(data_type, normalized) {
        return Ok(());
    }
    Err(PrimitiveProblem::AttributeLayout {
        accessor: accessor.index(),
        semantic: semantic.to_string(),
        found: layout_name(accessor),
    })
}

/// An accessor's layout as the errors name it: "normalized UNSIGNED_SHORT VEC4".
pub(super) fn layout_name(accessor: &gltf::Accessor) -> String {
    format!(
        "{}{} {}",
        if accessor.normalized() {
            "normalized "
        } else {
            ""
        },
        data_type_name(accessor.data_type()),
        dimensions_name(accessor.dimensions())
    )
}

/// An accessor of `N` components per element (`N` = 2, 3 or 4) as `f32`, dequantised, if
/// its dimensions are `N`'s and its component type is one that `allowed` admits; otherwise
/// the layout problem, naming what was found.
pub(super) fn read_floats<const N: usize>(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
    semantic: &str,
    allowed: Allowed,
) -> Result<Vec<[f32; N]>, PrimitiveProblem>
where
    [f32; N]: Item,
    [i8; N]: Item,
    [u8; N]: Item,
    [i16; N]: Item,
    [u16; N]: Item,
{
    check_layout(accessor, semantic, N, allowed)?;
    match accessor.data_type() {
        DataType::F32 => converted::<f32, N>(accessor, buffers, semantic),
        DataType::I8 => converted::<i8, N>(accessor, buffers, semantic),
        DataType::U8 => converted::<u8, N>(accessor, buffers, semantic),
        DataType::I16 => converted::<i16, N>(accessor, buffers, semantic),
        DataType::U16 => converted::<u16, N>(accessor, buffers, semantic),
        DataType::U32 => unreachable!("no attribute admits UNSIGNED_INT"),
    }
}

/// Reads an accessor, refusing (instead of panicking on) layouts that do not fit their buffers.
fn read_accessor<T: gltf::accessor::Item>(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
    semantic: &str,
) -> Result<Vec<T>, PrimitiveProblem> {
    let out_of_bounds = || PrimitiveProblem::AccessorOutOfBounds {
        accessor: accessor.index(),
        semantic: semantic.to_string(),
    };
    let empty = || PrimitiveProblem::AccessorEmpty {
        accessor: accessor.index(),
        semantic: semantic.to_string(),
    };
    let element = std::mem::size_of::<T>();
    if accessor.count() == 0 {
        return Err(empty());
    }
    if accessor.size() != element {
        return Err(out_of_bounds());
    }
    let views =
        std::iter::once(accessor.view()).chain(accessor.sparse().map(|s| Some(s.values().view())));
    for view in views.flatten() {
        if let Some(stride) = view.stride().filter(|&s| s < element) {
            return Err(PrimitiveProblem::StrideTooShort {
                accessor: accessor.index(),
                semantic: semantic.to_string(),
                view: view.index() as u32,
                stride: stride as u8,
                element: element as u8,
            });
        }
    }
    if accessor.sparse().is_some_and(|s| s.count() == 0) {
        return Err(empty());
    }
    let iter = gltf::accessor::Iter::<T>::new(accessor.clone(), |b: gltf::Buffer| {
        buffers.get(b.index()).map(Vec::as_slice)
    })
    .ok_or_else(out_of_bounds)?;
    let values: Vec<T> = iter.collect();
    if values.len() != accessor.count() {
        return Err(out_of_bounds());
    }
    Ok(values)
}

/// The count problem, unless a primitive's attribute has one element per vertex.
pub(super) fn check_count(
    accessor: &gltf::Accessor,
    semantic: &str,
    expected: usize,
    found: usize,
) -> Result<(), PrimitiveProblem> {
    if found == expected {
        return Ok(());
    }
    Err(PrimitiveProblem::AttributeCount {
        accessor: accessor.index(),
        semantic: semantic.to_string(),
        expected,
        found,
    })
}

/// A FLOAT MAT4 accessor (inverse bind matrices), column-major as glTF stores it.
pub(super) fn read_matrices(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
    semantic: &str,
) -> Result<Vec<[[f32; 4]; 4]>, PrimitiveProblem> {
    if accessor.dimensions() != Dimensions::Mat4 || accessor.data_type() != DataType::F32 {
        return Err(PrimitiveProblem::AttributeLayout {
            accessor: accessor.index(),
            semantic: semantic.to_string(),
            found: layout_name(accessor),
        });
    }
    read_accessor::<[[f32; 4]; 4]>(accessor, buffers, semantic)
}

pub(super) fn read_indices(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
) -> Result<Vec<u32>, PrimitiveProblem> {
    let semantic = "indices";
    if accessor.dimensions() != Dimensions::Scalar {
        return Err(PrimitiveProblem::AccessorOutOfBounds {
            accessor: accessor.index(),
            semantic: semantic.to_string(),
        });
    }
    match accessor.data_type() {
        DataType::U8 => Ok(read_accessor::<u8>(accessor, buffers, semantic)?
            .into_iter()
            .map(u32::from)
            .collect()),
        DataType::U16 => Ok(read_accessor::<u16>(accessor, buffers, semantic)?
            .into_iter()
            .map(u32::from)
            .collect()),
        DataType::U32 => read_accessor::<u32>(accessor, buffers, semantic),
        other => Err(PrimitiveProblem::AttributeLayout {
            accessor: accessor.index(),
            semantic: semantic.to_string(),
            found: data_type_name(other).to_string(),
        }),
    }
}

pub(super) fn data_type_name(t: DataType) -> &'static str {
    match t {
        DataType::I8 => "BYTE",
        DataType::U8 => "UNSIGNED_BYTE",
        DataType::I16 => "SHORT",
        DataType::U16 => "UNSIGNED_SHORT",
        DataType::U32 => "UNSIGNED_INT",
        DataType::F32 => "FLOAT",
    }
}

pub(super) fn dimensions_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::read::LoadOptions;

    #[test]
    fn normalized_integers_map_to_the_unit_range_as_the_spec_says() {
        // Signed: the most negative value clamps to −1 (glTF 2.0 §3.11: max(c / 127, −1)).
        assert_eq!((-128i8).to_f32(true), -1.0);
        assert_eq!((-127i8).to_f32(true), -1.0);
        assert_eq!(0i8.to_f32(true), 0.0);
        assert_eq!(127i8.to_f32(true), 1.0);
        assert_eq!(64i8.to_f32(true), 64.0 / 127.0);
        assert_eq!(i16::MIN.to_f32(true), -1.0);
        assert_eq!((-32767i16).to_f32(true), -1.0);
        assert_eq!(i16::MAX.to_f32(true), 1.0);
        // Unsigned: c / 255, c / 65535.
        assert_eq!(0u8.to_f32(true), 0.0);
        assert_eq!(255u8.to_f32(true), 1.0);
        assert_eq!(51u8.to_f32(true), 0.2);
        assert_eq!(u16::MAX.to_f32(true), 1.0);
        assert_eq!(32768u16.to_f32(true), 32768.0 / 65535.0);
        // Not normalized: the integer itself (KHR_mesh_quantization's plain BYTE .. USHORT).
        assert_eq!((-128i8).to_f32(false), -128.0);
        assert_eq!(255u8.to_f32(false), 255.0);
        assert_eq!(i16::MIN.to_f32(false), -32768.0);
        assert_eq!(u16::MAX.to_f32(false), 65535.0);
        assert_eq!(1.5f32.to_f32(false), 1.5);
    }

    #[test]
    fn each_attribute_admits_the_types_its_specification_allows() {
        use DataType::*;
        let q = Allowed::AnyQuantized;
        assert!(q.admits(F32, false) && !q.admits(F32, true) && !q.admits(U32, false));
        for t in [I8, U8, I16, U16] {
            assert!(q.admits(t, false) && q.admits(t, true), "{t:?}");
        }
        let n = Allowed::SignedNormalized;
        assert!(n.admits(F32, false) && n.admits(I8, true) && n.admits(I16, true));
        assert!(!n.admits(I8, false) && !n.admits(U8, true) && !n.admits(U16, true));
        let c = Allowed::UnsignedNormalized;
        assert!(c.admits(F32, false) && c.admits(U8, true) && c.admits(U16, true));
        assert!(!c.admits(U8, false) && !c.admits(I16, true));
    }

    /// A one-triangle glTF whose positions are normalized SHORTs at `positions` (the node
    /// scaled by 2, as a quantizing tool writes it), normals normalized BYTEs and texture
    /// coordinates UNSIGNED_SHORTs (not normalized), in a folder of its own.
    fn quantized_triangle(name: &str, positions: [[i16; 3]; 3]) -> std::path::PathBuf {
        let lux: Vec<u8> = [100.0f32, 200.0, 300.0]
            .iter()
            .flat_map(|e| [*e; 3])
            .flat_map(f32::to_le_bytes)
            .collect();
        triangle_with(name, positions, (5126, false, "VEC3", lux))
    }

    /// [`quantized_triangle`] with the illuminance accessor's componentType, normalized flag,
    /// type and bytes (3 elements, each padded to 4 bytes).
    fn triangle_with(
        name: &str,
        positions: [[i16; 3]; 3],
        (component, normalized, kind, illuminance): (u32, bool, &str, Vec<u8>),
    ) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("lumatlas_quant_{}_{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut bin = Vec::new();
        for p in positions {
            // Stride 8: glTF aligns each vertex attribute element to 4 bytes.
            p.iter().for_each(|c| bin.extend(c.to_le_bytes()));
            bin.extend([0u8; 2]);
        }
        for _ in 0..3 {
            bin.extend([0u8, 127, 0, 0]); // normal +Y as normalized BYTEs, padded
        }
        for uv in [[0u16, 0], [2, 0], [0, 2]] {
            uv.iter().for_each(|c| bin.extend(c.to_le_bytes()));
        }
        let lux_length = illuminance.len();
        bin.extend(illuminance);
        std::fs::write(dir.join("tri.bin"), &bin).unwrap();
        let (lo, hi) = (0..3).fold(([i16::MAX; 3], [i16::MIN; 3]), |(lo, hi), k| {
            let p = positions[k];
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        });
        let json = serde_json::json!({
            "asset": {"version": "2.0"},
            "extensionsUsed": ["KHR_mesh_quantization"],
            "extensionsRequired": ["KHR_mesh_quantization"],
            "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0, "scale": [2.0, 2.0, 2.0]}],
            "meshes": [{"primitives": [{"attributes": {
                "POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2, "_ILLUMINANCE": 3}}]}],
            "buffers": [{"uri": "tri.bin", "byteLength": bin.len()}],
            "bufferViews": [
                {"buffer": 0, "byteOffset": 0, "byteLength": 24, "byteStride": 8},
                {"buffer": 0, "byteOffset": 24, "byteLength": 12, "byteStride": 4},
                {"buffer": 0, "byteOffset": 36, "byteLength": 12},
                {"buffer": 0, "byteOffset": 48, "byteLength": lux_length,
                 "byteStride": lux_length / 3}
            ],
            "accessors": [
                {"bufferView": 0, "componentType": 5122, "normalized": true, "count": 3,
                 "type": "VEC3", "min": lo, "max": hi},
                {"bufferView": 1, "componentType": 5120, "normalized": true, "count": 3,
                 "type": "VEC3"},
                {"bufferView": 2, "componentType": 5123, "count": 3, "type": "VEC2"},
                {"bufferView": 3, "componentType": component, "normalized": normalized,
                 "count": 3, "type": kind}
            ]
        });
        let path = dir.join("tri.gltf");
        std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
        path
    }

    #[test]
    fn a_quantized_file_reads_as_its_dequantised_floats_under_the_node_scale() {
        let corners = [[0, 0, 0], [32767, 0, 0], [0, 0, -32768]];
        let path = quantized_triangle("read", corners);
        let scene = crate::scene::load(&path, &LoadOptions::default()).unwrap();
        assert_eq!(scene.triangles.len(), 1);
        let world: Vec<[f64; 3]> = (0..3).map(|v| scene.world_position(v).to_array()).collect();
        // 2 × (c / 32767), −32768 clamped to −1 (the winding faces +Y, as the normals say).
        for expected in [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, -2.0]] {
            assert!(
                world
                    .iter()
                    .any(|p| (0..3).all(|k| (p[k] - expected[k]).abs() < 1e-6)),
                "{expected:?} not among {world:?}"
            );
        }
        for n in &scene.vertices.normal {
            assert!((n.y - 1.0).abs() < 1e-6, "{n:?}");
        }
        let lux: Vec<f32> = scene.vertices.illuminance.iter().map(|e| e.x).collect();
        let mut sorted = lux.clone();
        sorted.sort_by(f32::total_cmp);
        assert_eq!(sorted, [100.0, 200.0, 300.0]);
        std::fs::remove_dir_all(path.parent().unwrap()).ok();
    }

    fn illuminance_of(path: &std::path::Path, options: &LoadOptions) -> Vec<[f32; 3]> {
        let scene = crate::scene::load(path, options).unwrap();
        let mut values: Vec<[f32; 3]> = scene
            .vertices
            .illuminance
            .iter()
            .map(|e| e.to_array())
            .collect();
        values.sort_by(|a, b| a[0].total_cmp(&b[0]));
        std::fs::remove_dir_all(path.parent().unwrap()).ok();
        values
    }

    const CORNERS: [[i16; 3]; 3] = [[0, 0, 0], [32767, 0, 0], [0, 0, -32767]];

    #[test]
    fn normalized_illuminance_is_scaled_and_a_vec4_alpha_ignored_and_counted() {
        // COLOR_0-like: normalized UNSIGNED_SHORT VEC4, 0, 1/2 and 1 of 400 lux.
        let shorts: Vec<u8> = [
            [0u16, 0, 0, 9],
            [32768, 65535, 0, 9],
            [65535, 65535, 65535, 9],
        ]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
        let path = triangle_with("vec4", CORNERS, (5123, true, "VEC4", shorts));
        let options = LoadOptions {
            illuminance_scale: 400.0,
            ..LoadOptions::default()
        };
        let scene = crate::scene::load(&path, &options).unwrap();
        assert_eq!(scene.warnings.illuminance_alpha_ignored, 1);
        assert_eq!(
            scene.source.illuminance_types[0].to_string(),
            "normalized UNSIGNED_SHORT VEC4"
        );
        let half = 400.0 * 32768.0 / 65535.0;
        assert_eq!(
            illuminance_of(&path, &options),
            [[0.0, 0.0, 0.0], [half, 400.0, 0.0], [400.0, 400.0, 400.0]]
        );
        // Normalized UNSIGNED_BYTE SCALAR (each padded to 4 bytes): grey, at the default 1.
        let bytes = vec![0u8, 0, 0, 0, 51, 0, 0, 0, 255, 0, 0, 0];
        let path = triangle_with("scalar", CORNERS, (5121, true, "SCALAR", bytes));
        let grey = illuminance_of(&path, &LoadOptions::default());
        assert_eq!(grey, [[0.0; 3], [0.2; 3], [1.0; 3]]);
        // FLOAT is lux as it is, whatever the scale.
        let path = quantized_triangle("float", CORNERS);
        let lux = illuminance_of(&path, &options);
        assert_eq!(lux, [[100.0; 3], [200.0; 3], [300.0; 3]]);
    }

    #[test]
    fn integer_illuminance_that_is_not_normalized_unsigned_is_refused_by_name() {
        for (component, normalized, kind) in [(5123, false, "VEC3"), (5122, true, "VEC3")] {
            let shorts = vec![0u8; 24];
            let name = format!("refused_{component}_{normalized}");
            let path = triangle_with(&name, CORNERS, (component, normalized, kind, shorts));
            let error = crate::scene::load(&path, &LoadOptions::default()).unwrap_err();
            let message = error.to_string();
            std::fs::remove_dir_all(path.parent().unwrap()).ok();
            let found = if normalized {
                "normalized SHORT VEC3"
            } else {
                "UNSIGNED_SHORT VEC3"
            };
            assert!(message.contains(&format!("found {found}")), "{message}");
        }
    }
}
