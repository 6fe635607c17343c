//! The reader never panics: truncated and corrupted versions of valid files fail cleanly.

use lumatlas::scene::{load, LoadOptions};

/// A small deterministic generator (SplitMix64).
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[test]
fn corrupted_files_never_panic() {
    let dir = std::env::temp_dir().join(format!("lumatlas-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let mut state = 7u64;
    for name in [
        "quad.glb",
        "quad_datauri.gltf",
        "strip_fan.gltf",
        "nested.gltf",
    ] {
        let original = std::fs::read(root.join(name)).unwrap();
        let path = dir.join(name);
        for round in 0..1500 {
            let mut bytes = original.clone();
            if round % 4 == 0 {
                bytes.truncate(next(&mut state) as usize % original.len());
            } else {
                for _ in 0..1 + round % 3 {
                    let at = next(&mut state) as usize % bytes.len();
                    bytes[at] = next(&mut state) as u8;
                }
            }
            std::fs::write(&path, &bytes).unwrap();
            // Loading may succeed (the change may be harmless) or fail; it must not panic.
            if let Ok(scene) = load(&path, &LoadOptions::default()) {
                assert!(scene.vertices.position.iter().all(|p| p.is_finite()));
                assert!(scene
                    .vertices
                    .illuminance
                    .iter()
                    .all(|e| e.is_finite() && e.min_element() >= 0.0));
                let n = scene.vertices.len() as u32;
                assert!(scene
                    .triangles
                    .iter()
                    .all(|t| t.vertices.iter().all(|&v| v < n)));
            }
        }
    }
}
