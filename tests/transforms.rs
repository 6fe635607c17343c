//! Node transforms the hand-made files cannot show: normals under non-uniform scale (inverse
//! transpose) and mirroring transforms (winding reversed, glTF 2.0 §3.7.4).

use base64::Engine;
use glam::{DVec3, Vec3};
use lumatlas::scene::{load, LoadOptions, Scene};

/// A one-triangle glTF with the given node JSON (the node gets `"mesh": 0`), written to a
/// temporary folder.
fn scene_with_node(name: &str, node: serde_json::Value) -> Scene {
    // Triangle in the plane x + y = 1, normal (1, 1, 0)/√2, counter-clockwise seen from it.
    let positions: [[f32; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 1.0]];
    let n = std::f32::consts::FRAC_1_SQRT_2;
    let normals = [[n, n, 0.0]; 3];
    let illuminance = [5.0f32, 6.0, 7.0];
    let mut bin: Vec<u8> = Vec::new();
    for p in positions.iter().chain(&normals) {
        p.iter().for_each(|f| bin.extend(f.to_le_bytes()));
    }
    illuminance.iter().for_each(|f| bin.extend(f.to_le_bytes()));
    let mut node = node;
    node["mesh"] = serde_json::json!(0);
    let json = serde_json::json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [node],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0, "NORMAL": 1, "_ILLUMINANCE": 2 } }] }],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0] },
            { "bufferView": 0, "byteOffset": 36, "componentType": 5126, "count": 3, "type": "VEC3" },
            { "bufferView": 1, "componentType": 5126, "count": 3, "type": "SCALAR" }
        ],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 72 },
            { "buffer": 0, "byteOffset": 72, "byteLength": 12 }
        ],
        "buffers": [{
            "byteLength": bin.len(),
            "uri": format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(&bin))
        }]
    });
    let dir = std::env::temp_dir().join(format!("lumatlas-transforms-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
    load(&path, &LoadOptions::default()).unwrap()
}

fn face_normal(scene: &Scene) -> DVec3 {
    let [a, b, c] = scene.triangles[0].vertices.map(|v| scene.world_position(v));
    (b - a).cross(c - a).normalize()
}

#[test]
fn non_uniform_scale_uses_the_inverse_transpose() {
    let scene = scene_with_node("scaled", serde_json::json!({ "scale": [2.0, 1.0, 1.0] }));
    // World plane x/2 + y = 1: normal ∝ (0.5, 1, 0), not the naive M·n ∝ (2, 1, 0).
    let want = Vec3::new(0.5, 1.0, 0.0).normalize();
    for n in &scene.vertices.normal {
        assert!((*n - want).length() < 1e-6, "{n:?}");
    }
    assert!((face_normal(&scene).as_vec3() - want).length() < 1e-6);
}

#[test]
fn mirroring_reverses_the_winding() {
    let scene = scene_with_node("mirrored", serde_json::json!({ "scale": [-1.0, 1.0, 1.0] }));
    let want = Vec3::new(-1.0, 1.0, 0.0).normalize();
    for n in &scene.vertices.normal {
        assert!((*n - want).length() < 1e-6, "{n:?}");
    }
    // The triangle still winds counter-clockwise seen from its (transformed) normal.
    assert!((face_normal(&scene).as_vec3() - want).length() < 1e-6);
}

#[test]
fn matrix_and_trs_agree() {
    let trs = scene_with_node(
        "trs",
        serde_json::json!({ "translation": [1.0, 2.0, 3.0], "rotation": [0.0, 0.38268343, 0.0, 0.92387953], "scale": [1.0, 3.0, 1.0] }),
    );
    let r = glam::DQuat::from_xyzw(0.0, 0.38268343, 0.0, 0.92387953).normalize();
    let m = glam::DMat4::from_scale_rotation_translation(
        DVec3::new(1.0, 3.0, 1.0),
        r,
        DVec3::new(1.0, 2.0, 3.0),
    );
    let matrix = scene_with_node("matrix", serde_json::json!({ "matrix": m.to_cols_array() }));
    for v in 0..3 {
        let (a, b) = (trs.world_position(v), matrix.world_position(v));
        assert!((a - b).length() < 1e-9, "{a:?} vs {b:?}");
        assert!(
            (trs.vertices.normal[v as usize] - matrix.vertices.normal[v as usize]).length() < 1e-6
        );
    }
}

#[test]
fn nodes_are_placed_in_file_order() {
    let scene = lumatlas::scene::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nested.gltf"),
        &LoadOptions::default(),
    )
    .unwrap();
    // Roots [A, C]: A's child B comes first, at z = 5; C's copy second, at z = 0.
    assert!((scene.world_position(scene.triangles[0].vertices[0]).z - 5.0).abs() < 1e-9);
    assert!(scene.world_position(scene.triangles[1].vertices[0]).z.abs() < 1e-9);
}
