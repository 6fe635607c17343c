//! The glTF reader on the hand-made files in `tests/data` (their README gives every expected
//! number) and on the files in `tests/bad`, each of which must fail with a given message.

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec2, Vec3, Vec4};
use lumatlas::scene::{load, LoadOptions, MissingIlluminance, Scene, Wrap};
use lumatlas::ErrorKind;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(name)
}

fn read(name: &str) -> Scene {
    load(&data(name), &LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn world(scene: &Scene) -> Vec<DVec3> {
    (0..scene.vertices.len() as u32)
        .map(|v| scene.world_position(v))
        .collect()
}

fn close(a: DVec3, b: DVec3, tolerance: f64) -> bool {
    (a - b).abs().max_element() <= tolerance
}

/// The reference quad of tests/data/README.md, as loaded from any of its three forms.
fn assert_reference_quad(scene: &Scene, scalar: bool) {
    assert_eq!(scene.triangles.len(), 2);
    assert_eq!(scene.vertices.len(), 4);
    let expected = [
        (
            DVec3::new(0.0, 0.0, 0.0),
            Vec3::new(100.0, 200.0, 300.0),
            100.0,
        ),
        (DVec3::new(0.0, 0.0, 1.0), Vec3::new(10.0, 20.0, 30.0), 10.0),
        (DVec3::new(1.0, 0.0, 1.0), Vec3::ZERO, 0.0),
        (DVec3::new(1.0, 0.0, 0.0), Vec3::splat(1000.0), 1000.0),
    ];
    let positions = world(scene);
    for (position, vec3, grey) in expected {
        let v = positions
            .iter()
            .position(|p| close(*p, position, 1e-6))
            .expect("vertex present");
        let e = scene.vertices.illuminance[v];
        assert_eq!(e, if scalar { Vec3::splat(grey) } else { vec3 });
        assert!((scene.vertices.normal[v] - Vec3::Y).length() < 1e-6);
    }
    for t in &scene.triangles {
        let [a, b, c] = t.vertices.map(|v| positions[v as usize]);
        assert!(
            (b - a).cross(c - a).y > 0.0,
            "counter-clockwise seen from +Y"
        );
    }
    assert!((scene.surface_area() - 1.0).abs() < 1e-9);
}

fn assert_checker_material(scene: &Scene) {
    assert_eq!(scene.materials.len(), 1);
    let m = &scene.materials[0];
    assert_eq!(m.name.as_deref(), Some("Checker"));
    assert_eq!(m.base_color_factor, Vec4::new(0.8, 0.8, 0.8, 1.0));
    assert!(m.double_sided);
    let t = m.base_color_texture.expect("textured");
    assert_eq!(t.tex_coord, 0);
    let texture = &scene.textures[t.texture.0 as usize];
    assert_eq!(texture.image.dimensions(), (4, 4));
    assert_eq!(texture.image.get_pixel(0, 0).0, [255, 0, 0, 255]);
    assert_eq!(texture.image.get_pixel(1, 0).0, [0, 0, 255, 255]);
    assert_eq!(
        (texture.wrap_s, texture.wrap_t),
        (Wrap::Repeat, Wrap::ClampToEdge)
    );
    let positions = world(scene);
    let v = positions
        .iter()
        .position(|p| close(*p, DVec3::new(1.0, 0.0, 1.0), 1e-6))
        .unwrap();
    assert_eq!(scene.vertices.uv[v], Vec2::new(2.0, 2.0));
}

#[test]
fn gltf_with_external_bin_and_png() {
    let scene = read("data/quad_external.gltf");
    assert_reference_quad(&scene, false);
    assert_checker_material(&scene);
    let types: Vec<String> = (scene.source.illuminance_types.iter())
        .map(|t| t.to_string())
        .collect();
    assert_eq!(types, ["FLOAT VEC3"]);
    assert_eq!(scene.warnings, Default::default());
}

#[test]
fn glb_with_image_in_a_buffer_view() {
    let scene = read("data/quad.glb");
    assert_reference_quad(&scene, false);
    assert_checker_material(&scene);
}

#[test]
fn data_uris_scalar_illuminance_and_computed_normals() {
    let scene = read("data/quad_datauri.gltf");
    assert_reference_quad(&scene, true);
    let types: Vec<String> = (scene.source.illuminance_types.iter())
        .map(|t| t.to_string())
        .collect();
    assert_eq!(types, ["FLOAT SCALAR"]);
    let m = &scene.materials[0];
    assert_eq!(m.base_color_factor, Vec4::new(0.5, 0.25, 1.0, 1.0));
    assert!(!m.double_sided);
    assert!(m.base_color_texture.is_none());
    assert!(
        scene.textures.is_empty(),
        "an image no material uses is not decoded"
    );
    assert_eq!(scene.warnings.computed_normals, 4);
}

#[test]
fn nested_transforms_and_instancing() {
    let scene = read("data/nested.gltf");
    assert_eq!(scene.triangles.len(), 2);
    assert_eq!(scene.source.mesh_instances, 2);
    let positions = world(&scene);
    let expected = [
        [
            DVec3::new(10.0, 0.0, 5.0),
            DVec3::new(10.0, 2.0, 5.0),
            DVec3::new(9.0, 0.0, 5.0),
        ],
        [
            DVec3::new(0.0, -3.0, 0.0),
            DVec3::new(1.0, -3.0, 0.0),
            DVec3::new(0.0, -2.0, 0.0),
        ],
    ];
    for want in expected {
        let t = scene
            .triangles
            .iter()
            .find(|t| close(positions[t.vertices[0] as usize], want[0], 1e-5))
            .expect("instance present");
        for k in 0..3 {
            let v = t.vertices[k] as usize;
            assert!(
                close(positions[v], want[k], 1e-5),
                "{:?} vs {:?}",
                positions[v],
                want[k]
            );
            assert!((scene.vertices.normal[v] - Vec3::Z).length() < 1e-6);
            let e = [
                Vec3::new(1.0, 2.0, 3.0),
                Vec3::new(4.0, 5.0, 6.0),
                Vec3::new(7.0, 8.0, 9.0),
            ][k];
            assert_eq!(scene.vertices.illuminance[v], e);
        }
    }
}

#[test]
fn strips_fans_and_skipped_lines() {
    let scene = read("data/strip_fan.gltf");
    assert_eq!(scene.triangles.len(), 6);
    assert_eq!(scene.warnings.non_triangle_primitives, 1);
    let positions = world(&scene);
    let mut illuminance: Vec<[u32; 3]> = scene
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.vertices.map(|v| positions[v as usize]);
            assert!(
                ((b - a).cross(c - a) - DVec3::Z).length() < 1e-9,
                "faces +Z, area 0.5"
            );
            // Rotate so the smallest value leads: compares up to rotation, never reversed.
            let mut e = t
                .vertices
                .map(|v| scene.vertices.illuminance[v as usize].x as u32);
            let k = (0..3).min_by_key(|&k| e[k]).unwrap();
            e.rotate_left(k);
            e
        })
        .collect();
    illuminance.sort();
    assert_eq!(
        illuminance,
        vec![
            [11, 12, 13],
            [12, 14, 13],
            [13, 14, 15],
            [21, 22, 25],
            [22, 23, 25],
            [23, 24, 25]
        ]
    );
}

#[test]
fn odd_values_are_counted_and_zeroed() {
    let scene = read("data/odd_values.gltf");
    assert_eq!(scene.triangles.len(), 2);
    let w = &scene.warnings;
    assert_eq!(
        (
            w.nan_illuminance,
            w.inf_illuminance,
            w.negative_illuminance,
            w.degenerate_triangles
        ),
        (1, 1, 1, 1)
    );
    let positions = world(&scene);
    let at = |p: DVec3| positions.iter().position(|q| close(*q, p, 1e-9)).unwrap();
    let e = &scene.vertices.illuminance;
    assert_eq!(e[at(DVec3::new(0.0, 0.0, 1.0))], Vec3::new(0.0, 20.0, 30.0));
    assert_eq!(e[at(DVec3::new(1.0, 0.0, 1.0))], Vec3::ZERO);
    assert_eq!(
        e[at(DVec3::new(1.0, 0.0, 0.0))],
        Vec3::new(1000.0, 1000.0, 0.0)
    );
    assert!(scene
        .vertices
        .normal
        .iter()
        .all(|n| (*n - Vec3::Y).length() < 1e-6));
}

#[test]
fn far_from_origin_keeps_millimetres() {
    let scene = read("data/far_origin.gltf");
    let positions = world(&scene);
    for want in [
        DVec3::new(512345.125, 37.5, 6123456.25),
        DVec3::new(512345.125, 37.5, 6123457.25),
        DVec3::new(512346.125, 37.5, 6123457.25),
        DVec3::new(512346.125, 37.5, 6123456.25),
    ] {
        assert!(
            positions.iter().any(|p| close(*p, want, 1e-3)),
            "{want:?} missing: {positions:?}"
        );
    }
    // Local f32 coordinates are small: the origin sits at the centre of the bounds.
    assert!(scene
        .vertices
        .position
        .iter()
        .all(|p| p.abs().max_element() <= 0.5 + 1e-6));
}

#[test]
fn a_triangle_that_collapses_in_f32_is_dropped() {
    // One mesh, a 1 m triangle and a 20 µm one, placed at x = 0 and x = 2000: both are sound
    // in f64 world coordinates, but stored in f32 about the centre (x = 1000, 61 µm steps) the
    // small ones collapse. They must be dropped and counted, not handed to the stages.
    use base64::Engine;
    let positions: [[f32; 3]; 6] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 0.0, -1.0],
        [0.5, 0.0, -0.5],
        [0.50002, 0.0, -0.5],
        [0.5, 0.0, -0.50002],
    ];
    let mut bin: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    bin.extend((0..6).flat_map(|_| 100.0f32.to_le_bytes()));
    bin.extend((0..6u16).flat_map(|i| i.to_le_bytes()));
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0, 1]}}],
        "nodes": [{{"mesh": 0}}, {{"mesh": 0, "translation": [2000, 0, 0]}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "_ILLUMINANCE": 1}},
            "indices": 2}}]}}],
        "buffers": [{{"byteLength": {len}, "uri": "data:application/octet-stream;base64,{data}"}}],
        "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 72}},
            {{"buffer": 0, "byteOffset": 72, "byteLength": 24}},
            {{"buffer": 0, "byteOffset": 96, "byteLength": 12}}],
        "accessors": [
            {{"bufferView": 0, "componentType": 5126, "count": 6, "type": "VEC3",
              "min": [0, 0, -1], "max": [1, 0, 0]}},
            {{"bufferView": 1, "componentType": 5126, "count": 6, "type": "SCALAR"}},
            {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}]}}"#,
        len = bin.len(),
        data = base64::engine::general_purpose::STANDARD.encode(&bin),
    );
    let dir = std::env::temp_dir().join(format!("lumatlas-f32-collapse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("collapse.gltf");
    std::fs::write(&path, json).unwrap();
    let scene = load(&path, &LoadOptions::default());
    let _ = std::fs::remove_dir_all(&dir);
    let scene = scene.unwrap();
    assert_eq!(scene.triangles.len(), 2);
    assert_eq!(scene.warnings.degenerate_triangles, 2);
    for t in &scene.triangles {
        let [a, b, c] = t
            .vertices
            .map(|v| scene.vertices.position[v as usize].as_dvec3());
        assert!((b - a).cross(c - a).length() > 0.1, "{a} {b} {c}");
    }
}

/// Writes a one-mesh glTF (100 lux everywhere; with TEXCOORD_0 and a 4 × 4 texture when `uv`
/// is given) into a fresh temporary folder and loads it.
fn load_generated(
    name: &str,
    positions: &[[f32; 3]],
    uv: Option<&[[f32; 2]]>,
    indices: &[u16],
) -> Scene {
    use base64::Engine;
    let n = positions.len();
    let mut bin: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    bin.extend((0..n).flat_map(|_| 100.0f32.to_le_bytes()));
    let uv_offset = bin.len();
    if let Some(uv) = uv {
        bin.extend(uv.iter().flatten().flat_map(|c| c.to_le_bytes()));
    }
    let index_offset = bin.len();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    let b64 = |bytes: &[u8]| base64::engine::general_purpose::STANDARD.encode(bytes);
    let mut png = Vec::new();
    image::RgbImage::from_pixel(4, 4, image::Rgb([200, 100, 50]))
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let textured = uv.is_some();
    let json = serde_json::json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{
            "attributes": if textured {
                serde_json::json!({"POSITION": 0, "_ILLUMINANCE": 1, "TEXCOORD_0": 3})
            } else {
                serde_json::json!({"POSITION": 0, "_ILLUMINANCE": 1})
            },
            "indices": 2, "material": 0}]}],
        "materials": [if textured {
            serde_json::json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}})
        } else {
            serde_json::json!({})
        }],
        "textures": [{"source": 0}],
        "images": [{"uri": format!("data:image/png;base64,{}", b64(&png))}],
        "buffers": [{"byteLength": bin.len(),
            "uri": format!("data:application/octet-stream;base64,{}", b64(&bin))}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 12 * n},
            {"buffer": 0, "byteOffset": 12 * n, "byteLength": 4 * n},
            {"buffer": 0, "byteOffset": index_offset, "byteLength": 2 * indices.len()},
            {"buffer": 0, "byteOffset": uv_offset, "byteLength": 8 * n}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
             "min": (0..3).map(|a| positions.iter().map(|p| p[a]).fold(f32::MAX, f32::min)).collect::<Vec<_>>(),
             "max": (0..3).map(|a| positions.iter().map(|p| p[a]).fold(f32::MIN, f32::max)).collect::<Vec<_>>()},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "SCALAR"},
            {"bufferView": 2, "componentType": 5123, "count": indices.len(), "type": "SCALAR"},
            {"bufferView": 3, "componentType": 5126, "count": n, "type": "VEC2"}]
    });
    let dir = std::env::temp_dir().join(format!("lumatlas-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, json.to_string()).unwrap();
    let scene = load(&path, &LoadOptions::default());
    let _ = std::fs::remove_dir_all(&dir);
    scene.unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn a_stray_vertex_is_dropped_not_baked() {
    // A 1 m quad and one triangle reaching to x = 10⁷ m: the scene's bounds, origin and f32
    // precision must follow the quad. (At 3·10³⁸ the triangle's area overflows and it is
    // dropped as degenerate already.)
    let positions = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, -1.0],
        [0.0, 0.0, -1.0],
        [1.0e7, 0.0, 0.0],
    ];
    let scene = load_generated("stray", &positions, None, &[0, 1, 2, 0, 2, 3, 1, 4, 2]);
    assert_eq!(scene.triangles.len(), 2);
    assert_eq!(scene.warnings.outlier_positions, 1);
    assert_eq!(scene.warnings.degenerate_triangles, 0);
    assert_eq!(scene.vertices.len(), 4, "the stray vertex goes too");
    assert!(
        (scene.origin - DVec3::new(0.5, 0.0, -0.5)).length() < 1e-9,
        "{}",
        scene.origin
    );
}

#[test]
fn an_unaddressable_texture_coordinate_is_dropped() {
    // u = 10⁶ at one vertex of a textured quad (f32 steps of 1/16 there): its triangle goes,
    // the other stays.
    let positions = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, -1.0],
        [0.0, 0.0, -1.0],
    ];
    let uv = [[0.0, 0.0], [1.0e6, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let scene = load_generated("uv", &positions, Some(&uv), &[0, 1, 2, 0, 2, 3]);
    assert_eq!(scene.triangles.len(), 1);
    assert_eq!(scene.warnings.outlier_uvs, 1);
    assert!(scene
        .vertices
        .uv
        .iter()
        .all(|t| t.abs().max_element() <= 1.0));
}

#[test]
fn the_triangle_limit_counts_instances_before_reading() {
    // nested.gltf places one mesh several times: the limit applies to the instanced count.
    let path = data("data/nested.gltf");
    let scene = read("data/nested.gltf");
    let n = scene.triangles.len() as u64;
    let limited = |max_triangles| LoadOptions {
        max_triangles,
        ..LoadOptions::default()
    };
    assert_eq!(load(&path, &limited(n)).unwrap().triangles.len() as u64, n);
    let error = load(&path, &limited(n - 1)).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Caller);
    let message = error.to_string();
    assert!(
        message.contains(&format!("holds {n} triangles after instancing"))
            && message.contains("--max-triangles"),
        "{message}"
    );
    assert!(scene.source.mesh_instances > 1, "instancing is exercised");
}

#[test]
fn missing_illuminance_alternatives() {
    let path = data("bad/missing_illum.gltf");
    let zero = LoadOptions {
        missing_illuminance: MissingIlluminance::Zero,
        ..LoadOptions::default()
    };
    let scene = load(&path, &zero).unwrap();
    assert_eq!(scene.warnings.missing_illuminance_zeroed, 1);
    let skip = LoadOptions {
        missing_illuminance: MissingIlluminance::Skip,
        ..LoadOptions::default()
    };
    let skipped = load(&path, &skip).unwrap();
    assert_eq!(skipped.warnings.missing_illuminance_skipped, 1);
    assert!(skipped.triangles.len() < scene.triangles.len());
}

#[test]
fn another_attribute_name() {
    let options = LoadOptions {
        attribute: "_IRRADIANCE".to_string(),
        ..LoadOptions::default()
    };
    let error = load(&data("data/quad_external.gltf"), &options)
        .unwrap_err()
        .to_string();
    assert!(error.contains("has no _IRRADIANCE attribute"), "{error}");
}

/// Each file in tests/bad and the words its one-line error must contain.
const BAD: &[(&str, ErrorKind, &[&str])] = &[
    (
        "illum_vec2.gltf",
        ErrorKind::InvalidInput,
        &[
            "mesh 0 \"Wall\" primitive 0",
            "_ILLUMINANCE must be FLOAT or normalized UNSIGNED_BYTE / UNSIGNED_SHORT, SCALAR, VEC3 or VEC4, found FLOAT VEC2",
        ],
    ),
    (
        "illum_ubyte.gltf",
        ErrorKind::InvalidInput,
        &["found UNSIGNED_BYTE VEC3"],
    ),
    (
        "missing_illum.gltf",
        ErrorKind::InvalidInput,
        &[
            "mesh 0 \"Floor\" primitive 1",
            "has no _ILLUMINANCE attribute",
            "--missing-illuminance",
        ],
    ),
    (
        "uri_absolute.gltf",
        ErrorKind::InvalidInput,
        &["\"/etc/passwd\" refused", "absolute paths are not allowed"],
    ),
    (
        "uri_dotdot.gltf",
        ErrorKind::InvalidInput,
        &["\"../secret.bin\" refused", "outside the input's folder"],
    ),
    (
        "uri_http.gltf",
        ErrorKind::InvalidInput,
        &["\"http://example.com/a.bin\" refused", "no network"],
    ),
    (
        "index_out_of_range.gltf",
        ErrorKind::InvalidInput,
        &["index 7 is out of range", "4 vertices"],
    ),
    (
        "truncated.glb",
        ErrorKind::InvalidInput,
        &["not a valid glTF 2.0 file"],
    ),
    (
        "buffer_short.gltf",
        ErrorKind::InvalidInput,
        &["buffer 0 holds 48 bytes but declares byteLength 200"],
    ),
    (
        "accessor_overrun.gltf",
        ErrorKind::InvalidInput,
        &["accessor 0 (POSITION) lies outside its buffer data"],
    ),
    (
        "not_json.gltf",
        ErrorKind::InvalidInput,
        &["not a valid glTF 2.0 file"],
    ),
    (
        "empty.gltf",
        ErrorKind::InvalidInput,
        &["holds no triangles"],
    ),
    (
        "dangling_position.gltf",
        ErrorKind::InvalidInput,
        &["/meshes/0/primitives/0/attributes/POSITION is 9, but the file has 3 accessors"],
    ),
    (
        "image_view_no_mime.glb",
        ErrorKind::InvalidInput,
        &["image 0: it has a bufferView but no mimeType"],
    ),
    (
        "glb_length_below_header.glb",
        ErrorKind::InvalidInput,
        &["not a valid glTF 2.0 file", "declares a length of 11 bytes"],
    ),
    (
        "quantized_scale_zero.gltf",
        ErrorKind::InvalidInput,
        &["the scene holds no triangles"],
    ),
    (
        "instancing_counts_differ.gltf",
        ErrorKind::InvalidInput,
        &["node 0 has an invalid transform (its EXT_mesh_gpu_instancing attributes hold different numbers of instances)"],
    ),
    (
        "draco_truncated.gltf",
        ErrorKind::InvalidInput,
        &["primitive 0: KHR_draco_mesh_compression: the stream is malformed or truncated"],
    ),
    (
        "meshopt_truncated.gltf",
        ErrorKind::InvalidInput,
        &["bufferView 3 EXT_meshopt_compression: the vertex stream is malformed or truncated"],
    ),
    (
        "avif_required.gltf",
        ErrorKind::Unsupported,
        &[
            "requires the glTF extension EXT_texture_avif",
            "convert the textures to PNG, JPEG or WebP first",
        ],
    ),
    (
        "stride_short.gltf",
        ErrorKind::InvalidInput,
        &[
            "accessor 0 (POSITION)",
            "bufferView 0 has byteStride 8, less than its 12-byte element",
        ],
    ),
    (
        "index_count_zero.gltf",
        ErrorKind::InvalidInput,
        &["accessor 2 (indices) has no elements (count 0)"],
    ),
    (
        "image_text_png.gltf",
        ErrorKind::InvalidInput,
        &["image 0: cannot decode", "PNG signature"],
    ),
];

#[test]
fn bad_files_fail_with_their_message() {
    let listed: Vec<&str> = BAD.iter().map(|(name, ..)| *name).collect();
    for entry in std::fs::read_dir(data("bad")).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".gltf") || name.ends_with(".glb") {
            assert!(
                listed.contains(&name.as_str()),
                "tests/bad/{name} has no expected message"
            );
        }
    }
    for (name, kind, words) in BAD {
        let error = load(&data(&format!("bad/{name}")), &LoadOptions::default())
            .err()
            .unwrap_or_else(|| panic!("{name} loaded"));
        let message = error.to_string();
        assert!(!message.contains('\n'), "{name}: one line: {message}");
        assert!(message.contains(name), "{name}: names the file: {message}");
        for w in *words {
            assert!(message.contains(w), "{name}: {message:?} lacks {w:?}");
        }
        assert_eq!(error.kind(), *kind, "{name}");
    }
}

#[test]
fn a_missing_input_is_the_callers_mistake() {
    let error = load(
        Path::new("/nonexistent/scene.gltf"),
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Caller);
    assert!(error
        .to_string()
        .starts_with("cannot read /nonexistent/scene.gltf"));
}

/// A folder of its own holding `data/quad_external.gltf`'s buffer and image, and that file's
/// JSON, for a test to edit and write beside them.
fn quad_variant(name: &str) -> (PathBuf, serde_json::Value) {
    let dir = std::env::temp_dir().join(format!("lumatlas_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for file in ["quad_external.bin", "checker.png"] {
        std::fs::copy(data(&format!("data/{file}")), dir.join(file)).unwrap();
    }
    let json = std::fs::read(data("data/quad_external.gltf")).unwrap();
    (dir, serde_json::from_slice(&json).unwrap())
}

/// KHR_texture_transform on the base colour: the UVs the bake uses are the transformed ones,
/// u' = ox + cos·sx·u + sin·sy·v, v' = oy − sin·sx·u + cos·sy·v (the extension's matrix).
#[test]
fn a_texture_transform_moves_the_base_colour_uvs() {
    let plain = read("data/quad_external.gltf");
    let (dir, mut json) = quad_variant("transform");
    // Offset (0.5, 0), a quarter turn, scale (2, 1), and required (a viewer must apply it).
    json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] = serde_json::json!(
        {"KHR_texture_transform": {"offset": [0.5, 0.0], "rotation": std::f64::consts::FRAC_PI_2, "scale": [2.0, 1.0]}}
    );
    json["extensionsUsed"] = serde_json::json!(["KHR_texture_transform"]);
    json["extensionsRequired"] = serde_json::json!(["KHR_texture_transform"]);
    let path = dir.join("quad_transformed.gltf");
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let moved = load(&path, &LoadOptions::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(moved.vertices.uv.len(), plain.vertices.uv.len());
    for (a, b) in plain.vertices.uv.iter().zip(&moved.vertices.uv) {
        // cos = 0, sin = 1: u' = 0.5 + v, v' = −2u.
        let expected = Vec2::new(0.5 + a.y, -2.0 * a.x);
        assert!(
            (*b - expected).length() < 1e-6,
            "{a} became {b}, not {expected}"
        );
    }
    // Read, so not reported as ignored.
    assert!(
        moved.warnings.ignored_extensions.is_empty(),
        "{:?}",
        moved.warnings
    );
}

/// EXT_mesh_gpu_instancing: each instance is the mesh under TRANSLATION · ROTATION · SCALE
/// (then the node's own transform, here none): three instances, three times the triangles.
#[test]
fn every_gpu_instance_is_placed() {
    let plain = read("data/quad_external.gltf");
    let (dir, mut json) = quad_variant("instancing");
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let translations = [[0.0f32, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0]];
    let scales = [[1.0f32, 1.0, 1.0], [2.0, 2.0, 2.0], [1.0, 1.0, 1.0]];
    let rotations = [
        [0.0f32, 0.0, 0.0, 1.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, h, h],
    ];
    let bytes: Vec<u8> = (translations.iter().flatten())
        .chain(scales.iter().flatten())
        .chain(rotations.iter().flatten())
        .flat_map(|c| c.to_le_bytes())
        .collect();
    std::fs::write(dir.join("instances.bin"), &bytes).unwrap();
    json["buffers"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"uri": "instances.bin", "byteLength": bytes.len()}));
    let views = json["bufferViews"].as_array_mut().unwrap();
    let first_view = views.len();
    for (offset, length) in [(0, 36), (36, 36), (72, 48)] {
        views.push(serde_json::json!({"buffer": 1, "byteOffset": offset, "byteLength": length}));
    }
    let accessors = json["accessors"].as_array_mut().unwrap();
    let first = accessors.len();
    for (k, kind) in ["VEC3", "VEC3", "VEC4"].iter().enumerate() {
        accessors.push(serde_json::json!(
            {"bufferView": first_view + k, "componentType": 5126, "count": 3, "type": kind}
        ));
    }
    json["nodes"][0]["extensions"] = serde_json::json!({"EXT_mesh_gpu_instancing": {"attributes": {
        "TRANSLATION": first, "SCALE": first + 1, "ROTATION": first + 2}}});
    json["extensionsUsed"] = serde_json::json!(["EXT_mesh_gpu_instancing"]);
    let path = dir.join("instanced.gltf");
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let scene = load(&path, &LoadOptions::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(scene.triangles.len(), 3 * plain.triangles.len());
    assert!(
        scene.warnings.ignored_extensions.is_empty(),
        "{:?}",
        scene.warnings
    );
    let positions = world(&scene);
    let close = |p: DVec3| positions.iter().any(|q| (*q - p).length() < 1e-5);
    for p in world(&plain) {
        // The first as it is; the second doubled and moved 10 m along x; the third turned a
        // quarter about z ((x, y, z) to (−y, x, z)) and moved 10 m along y.
        assert!(close(p), "{p} missing");
        assert!(
            close(2.0 * p + DVec3::new(10.0, 0.0, 0.0)),
            "{p} doubled missing"
        );
        assert!(
            close(DVec3::new(-p.y, p.x + 10.0, p.z)),
            "{p} turned missing"
        );
    }
}

/// `data/quad_external.gltf` with every buffer view compressed by EXT_meshopt_compression, as
/// gltf-transform and gltfpack write it: the compressed bytes in a buffer of their own, the
/// views' buffer a fallback without data. `cut` truncates the first vertex stream to that many
/// bytes. Returns the folder and the file.
fn meshopt_quad(name: &str, cut: Option<usize>) -> (PathBuf, PathBuf) {
    let (dir, mut json) = quad_variant(name);
    let plain = std::fs::read(dir.join("quad_external.bin")).unwrap();
    let mut compressed = Vec::new();
    for (k, view) in json["bufferViews"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .enumerate()
    {
        let (offset, length) = (
            view["byteOffset"].as_u64().unwrap() as usize,
            view["byteLength"].as_u64().unwrap() as usize,
        );
        let bytes = &plain[offset..offset + length];
        let words = |b: &[u8]| -> Vec<u32> {
            b.chunks(4)
                .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        let (stream, mode, stride, count) = if view["target"] == 34963 {
            let indices: Vec<u32> = (bytes.chunks(2))
                .map(|c| u16::from_le_bytes([c[0], c[1]]) as u32)
                .collect();
            let stream = meshopt::encode_index_buffer(&indices, 4).unwrap();
            (stream, "TRIANGLES", 2, indices.len())
        } else if length / 4 == 12 {
            let v: Vec<[u32; 3]> = words(bytes).chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
            (
                meshopt::encode_vertex_buffer(&v).unwrap(),
                "ATTRIBUTES",
                12,
                4,
            )
        } else {
            let v: Vec<[u32; 2]> = words(bytes).chunks(2).map(|c| [c[0], c[1]]).collect();
            (
                meshopt::encode_vertex_buffer(&v).unwrap(),
                "ATTRIBUTES",
                8,
                4,
            )
        };
        let stream = match cut {
            Some(cut) if k == 0 => stream[..cut].to_vec(),
            _ => stream,
        };
        view["extensions"] = serde_json::json!({"EXT_meshopt_compression": {
            "buffer": 1, "byteOffset": compressed.len(), "byteLength": stream.len(),
            "byteStride": stride, "count": count, "mode": mode}});
        compressed.extend(&stream);
        compressed.resize(compressed.len().next_multiple_of(4), 0);
    }
    std::fs::write(dir.join("compressed.bin"), &compressed).unwrap();
    json["buffers"] = serde_json::json!([
        {"byteLength": plain.len(), "extensions": {"EXT_meshopt_compression": {"fallback": true}}},
        {"uri": "compressed.bin", "byteLength": compressed.len()}
    ]);
    json["extensionsUsed"] = serde_json::json!(["EXT_meshopt_compression"]);
    json["extensionsRequired"] = serde_json::json!(["EXT_meshopt_compression"]);
    let path = dir.join("quad_meshopt.gltf");
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    (dir, path)
}

/// EXT_meshopt_compression decodes to exactly the uncompressed file's data; a truncated stream
/// is an error naming the buffer view.
#[test]
fn meshopt_compressed_views_read_as_the_uncompressed_file() {
    let plain = read("data/quad_external.gltf");
    let (dir, path) = meshopt_quad("meshopt", None);
    let scene = load(&path, &LoadOptions::default());
    std::fs::remove_dir_all(&dir).ok();
    let scene = scene.unwrap();
    assert_eq!(world(&scene), world(&plain));
    assert_eq!(scene.vertices.normal, plain.vertices.normal);
    assert_eq!(scene.vertices.uv, plain.vertices.uv);
    assert_eq!(scene.vertices.illuminance, plain.vertices.illuminance);
    let corners = |s: &Scene| s.triangles.iter().map(|t| t.vertices).collect::<Vec<_>>();
    assert_eq!(corners(&scene), corners(&plain));
    assert!(scene.warnings.ignored_extensions.is_empty());

    let (dir, path) = meshopt_quad("meshopt_cut", Some(9));
    let error = load(&path, &LoadOptions::default()).unwrap_err();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(error.kind(), ErrorKind::InvalidInput);
    let message = error.to_string();
    assert!(
        message.contains("bufferView 0 EXT_meshopt_compression: the vertex stream is malformed"),
        "{message}"
    );
}

/// EXT_texture_webp: a texture whose only image is WebP (as `gltf-transform webp` writes it,
/// no core `source`) decodes to the same pixels as the PNG it was made from (lossless WebP).
#[test]
fn a_webp_only_texture_decodes_to_its_pixels() {
    let plain = read("data/quad_external.gltf");
    let (dir, mut json) = quad_variant("webp");
    let png = image::open(dir.join("checker.png")).unwrap().to_rgba8();
    let mut webp = std::io::Cursor::new(Vec::new());
    png.write_to(&mut webp, image::ImageFormat::WebP).unwrap();
    std::fs::write(dir.join("checker.webp"), webp.into_inner()).unwrap();
    json["images"] = serde_json::json!([{"uri": "checker.webp", "mimeType": "image/webp"}]);
    json["textures"][0] = serde_json::json!({"extensions": {"EXT_texture_webp": {"source": 0}}});
    json["extensionsUsed"] = serde_json::json!(["EXT_texture_webp"]);
    json["extensionsRequired"] = serde_json::json!(["EXT_texture_webp"]);
    let path = dir.join("quad_webp.gltf");
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let scene = load(&path, &LoadOptions::default());
    // The same texture without any image it can show is refused, naming the texture.
    json["textures"][0] = serde_json::json!({});
    json["extensionsUsed"] = serde_json::json!([]);
    json["extensionsRequired"] = serde_json::json!([]);
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let without = load(&path, &LoadOptions::default());
    std::fs::remove_dir_all(&dir).ok();
    let scene = scene.unwrap();
    assert_eq!(scene.textures.len(), 1);
    assert_eq!(scene.textures[0].image, plain.textures[0].image);
    assert!(scene.warnings.ignored_extensions.is_empty());
    let error = without.unwrap_err();
    assert!(
        error.to_string().contains("texture 0 has no image"),
        "{error}"
    );
}

/// KHR_draco_mesh_compression: `data/quad_draco.gltf` is gltf-transform's Draco encoding of
/// `data/quad.glb` (14-bit positions, 12-bit texture coordinates and illuminance by default):
/// the same quad within those quantization steps, its illuminance found by attribute id.
#[test]
fn a_draco_primitive_reads_as_its_source_within_the_quantization() {
    let plain = read("data/quad.glb");
    let draco = read("data/quad_draco.gltf");
    assert_eq!(draco.triangles.len(), plain.triangles.len());
    assert!(draco.warnings.ignored_extensions.is_empty());
    let (p, d) = (world(&plain), world(&draco));
    // Draco reorders the vertices: match each by position.
    for (i, q) in p.iter().enumerate() {
        let (j, distance) = (d.iter().enumerate())
            .map(|(j, r)| (j, (*r - *q).length()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        // A 1 m quad at 14 bits: half a step is 31 µm.
        assert!(
            distance < 4e-5,
            "vertex {i} {q} is {distance} m from the nearest"
        );
        let (a, b) = (plain.vertices.illuminance[i], draco.vertices.illuminance[j]);
        let range = plain
            .vertices
            .illuminance
            .iter()
            .map(|e| e.max_element())
            .fold(0.0, f32::max);
        assert!(
            (a - b).abs().max_element() <= range / 4095.0,
            "{a} against {b}"
        );
        assert!(
            (plain.vertices.uv[i] - draco.vertices.uv[j])
                .abs()
                .max_element()
                < 1e-3
        );
    }
}

/// Writes `bytes` as a new buffer of the variant in `dir`, one buffer view over it, and one
/// accessor per (offset, componentType, type, count) on that view; returns the accessor indices.
fn add_accessors(
    dir: &Path,
    json: &mut serde_json::Value,
    name: &str,
    bytes: &[u8],
    accessors: &[(usize, u32, &str, usize)],
) -> Vec<usize> {
    std::fs::write(dir.join(name), bytes).unwrap();
    let buffer = json["buffers"].as_array().unwrap().len();
    (json["buffers"].as_array_mut().unwrap())
        .push(serde_json::json!({"uri": name, "byteLength": bytes.len()}));
    let view = json["bufferViews"].as_array().unwrap().len();
    (json["bufferViews"].as_array_mut().unwrap())
        .push(serde_json::json!({"buffer": buffer, "byteLength": bytes.len()}));
    let list = json["accessors"].as_array_mut().unwrap();
    (accessors.iter())
        .map(|&(offset, component, kind, count)| {
            list.push(serde_json::json!({"bufferView": view, "byteOffset": offset,
                "componentType": component, "type": kind, "count": count}));
            list.len() - 1
        })
        .collect()
}

/// Morph targets are applied at the default weights, the node's before the mesh's: a target
/// that lifts the quad 1 m along y, at weight 0.5 (the mesh's), then 1 (the node's).
#[test]
fn morph_targets_apply_at_their_default_weights() {
    let plain = read("data/quad_external.gltf");
    let (dir, mut json) = quad_variant("morph");
    let lift: Vec<u8> = [[0.0f32, 1.0, 0.0]; 4]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let [target] = add_accessors(&dir, &mut json, "morph.bin", &lift, &[(0, 5126, "VEC3", 4)])[..]
    else {
        unreachable!()
    };
    json["meshes"][0]["primitives"][0]["targets"] = serde_json::json!([{"POSITION": target}]);
    json["meshes"][0]["weights"] = serde_json::json!([0.5]);
    let path = dir.join("quad_morph.gltf");
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let half = load(&path, &LoadOptions::default());
    json["nodes"][0]["weights"] = serde_json::json!([1.0]);
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let full = load(&path, &LoadOptions::default());
    std::fs::remove_dir_all(&dir).ok();
    for (scene, lift) in [(half.unwrap(), 0.5), (full.unwrap(), 1.0)] {
        for (a, b) in world(&plain).iter().zip(world(&scene)) {
            assert!(
                (b - (*a + DVec3::new(0.0, lift, 0.0))).length() < 1e-6,
                "{a} → {b}"
            );
        }
    }
}

/// A skinned mesh is posed by its joints (the node's own transform ignored, glTF §3.7.3.3):
/// every vertex weighted fully to joint 1, 2 m along z, but vertex 0 half to each joint.
#[test]
fn a_skinned_mesh_is_posed_by_its_joints() {
    let plain = read("data/quad_external.gltf");
    let (dir, mut json) = quad_variant("skin");
    let joints: Vec<u8> = [[0u8, 1, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]].concat();
    let weights = [
        [0.5f32, 0.5, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
    ];
    let mut bytes = joints;
    bytes.extend(weights.iter().flatten().flat_map(|c| c.to_le_bytes()));
    let accessors = add_accessors(
        &dir,
        &mut json,
        "skin.bin",
        &bytes,
        &[(0, 5121, "VEC4", 4), (16, 5126, "VEC4", 4)],
    );
    let attributes = &mut json["meshes"][0]["primitives"][0]["attributes"];
    attributes["JOINTS_0"] = accessors[0].into();
    attributes["WEIGHTS_0"] = accessors[1].into();
    json["nodes"][0]["skin"] = 0.into();
    json["nodes"][0]["translation"] = serde_json::json!([100.0, 0.0, 0.0]);
    (json["nodes"].as_array_mut().unwrap()).extend([
        serde_json::json!({"name": "joint 0"}),
        serde_json::json!({"name": "joint 1", "translation": [0.0, 0.0, 2.0]}),
    ]);
    json["scenes"][0]["nodes"] = serde_json::json!([0, 1, 2]);
    json["skins"] = serde_json::json!([{"joints": [1, 2]}]);
    let path = dir.join("quad_skin.gltf");
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let posed = load(&path, &LoadOptions::default());
    // A joint index beyond the skin's joints is an error naming it.
    json["skins"] = serde_json::json!([{"joints": [1]}]);
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let short = load(&path, &LoadOptions::default());
    std::fs::remove_dir_all(&dir).ok();
    let posed = posed.unwrap();
    for (v, (a, b)) in world(&plain).iter().zip(world(&posed)).enumerate() {
        let z = if v == 0 { 1.0 } else { 2.0 };
        assert!(
            (b - (*a + DVec3::new(0.0, 0.0, z))).length() < 1e-6,
            "vertex {v}: {a} → {b}"
        );
    }
    let message = short.unwrap_err().to_string();
    assert!(
        message.contains("weighted to joint 1, but the node's skin has 1 joints"),
        "{message}"
    );
}

/// gltfpack removes every custom attribute: its file without illuminance gets an error that
/// says so. Under `--attribute COLOR_0`, a primitive without COLOR_0 is white (glTF's
/// definition; gltfpack drops a constant white one), counted.
#[test]
fn gltfpack_files_and_a_missing_color_0_are_explained() {
    let (dir, mut json) = quad_variant("gltfpack");
    json["asset"]["generator"] = "gltfpack 1.3".into();
    let attributes = &mut json["meshes"][0]["primitives"][0]["attributes"];
    attributes.as_object_mut().unwrap().remove("_ILLUMINANCE");
    let path = dir.join("quad_gltfpack.gltf");
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let missing = load(&path, &LoadOptions::default());
    let colour = LoadOptions {
        attribute: "COLOR_0".into(),
        illuminance_scale: 250.0,
        ..LoadOptions::default()
    };
    let white = load(&path, &colour);
    // A FLOAT COLOR_0 holds 0–1 too (glTF bounds it): the scale applies as to integers.
    let attributes = &mut json["meshes"][0]["primitives"][0]["attributes"];
    attributes["COLOR_0"] = 3.into();
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    let float = load(&path, &colour);
    std::fs::remove_dir_all(&dir).ok();
    let plain = read("data/quad_external.gltf");
    for (a, b) in plain
        .vertices
        .illuminance
        .iter()
        .zip(&float.unwrap().vertices.illuminance)
    {
        assert!(
            (*a * 250.0 - *b).abs().max_element() < 1e-3,
            "{a} × 250 is not {b}"
        );
    }
    let message = missing.unwrap_err().to_string();
    assert!(
        message.contains("has no _ILLUMINANCE attribute (gltfpack, which wrote this file, removes custom vertex attributes"),
        "{message}"
    );
    let white = white.unwrap();
    assert!(white
        .vertices
        .illuminance
        .iter()
        .all(|&e| e == Vec3::splat(250.0)));
    assert_eq!(white.warnings.missing_color_white, 1);
}

/// The limits are checked on the counts a Draco primitive declares, before its stream is
/// decoded: a truncated stream over the triangle limit is refused for the limit.
#[test]
fn draco_counts_meet_the_limits_before_decoding() {
    let options = LoadOptions {
        max_triangles: 1,
        ..LoadOptions::default()
    };
    let error = load(&data("bad/draco_truncated.gltf"), &options).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Caller, "{error}");
    assert!(error.to_string().contains("2 triangles"), "{error}");
}

/// KHR_texture_basisu: the checker as UASTC (Zstandard) and ETC1S KTX2 files (Basis Universal
/// 1.16.3's encoder), the texture's only image, decodes to the checker's pixels within the
/// codecs' loss; a truncated KTX2 is an error naming the image.
#[test]
fn a_basisu_only_texture_decodes_to_its_pixels() {
    let plain = read("data/quad_external.gltf");
    let (dir, mut json) = quad_variant("basisu");
    for name in ["checker_uastc.ktx2", "checker_etc1s.ktx2"] {
        std::fs::copy(data(&format!("data/{name}")), dir.join(name)).unwrap();
    }
    let bytes = std::fs::read(dir.join("checker_uastc.ktx2")).unwrap();
    std::fs::write(dir.join("cut.ktx2"), &bytes[..bytes.len() / 2]).unwrap();
    json["textures"][0] =
        serde_json::json!({"sampler": 0, "extensions": {"KHR_texture_basisu": {"source": 0}}});
    json["extensionsUsed"] = serde_json::json!(["KHR_texture_basisu"]);
    json["extensionsRequired"] = serde_json::json!(["KHR_texture_basisu"]);
    let path = dir.join("quad_basisu.gltf");
    let mut results = Vec::new();
    for name in ["checker_uastc.ktx2", "checker_etc1s.ktx2", "cut.ktx2"] {
        json["images"] = serde_json::json!([{"uri": name, "mimeType": "image/ktx2"}]);
        std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
        results.push(load(&path, &LoadOptions::default()));
    }
    std::fs::remove_dir_all(&dir).ok();
    let expected = &plain.textures[0].image;
    let mean = |image: &image::RgbaImage| -> [f64; 4] {
        let n = (image.width() * image.height()) as f64;
        [0, 1, 2, 3].map(|c| image.pixels().map(|p| p[c] as f64).sum::<f64>() / n)
    };
    for (k, scene) in results.drain(..2).enumerate() {
        let scene = scene.unwrap();
        assert!(scene.warnings.ignored_extensions.is_empty());
        let image = &scene.textures[0].image;
        assert_eq!(image.dimensions(), expected.dimensions());
        if k == 0 {
            // UASTC: each texel within 4 levels.
            for (a, b) in image.pixels().zip(expected.pixels()) {
                let worst = (0..4).map(|c| a[c].abs_diff(b[c])).max().unwrap();
                assert!(worst <= 4, "UASTC: {a:?} against {b:?}");
            }
        } else {
            // ETC1S: one colour line per 4 × 4 block, so a checker of four hues keeps only
            // its mean.
            let (a, b) = (mean(image), mean(expected));
            assert!(
                (0..4).all(|c| (a[c] - b[c]).abs() < 16.0),
                "ETC1S: {a:?} against {b:?}"
            );
        }
    }
    let error = results.pop().unwrap().unwrap_err().to_string();
    assert!(
        error.contains("image 0: cannot decode") && error.contains("KTX2"),
        "{error}"
    );
}
