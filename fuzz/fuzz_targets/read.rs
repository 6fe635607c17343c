//! The reader on arbitrary bytes, as a .glb and as a .gltf: an error or a scene, never a panic,
//! a hang or an abort.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("lumatlas-fuzz-read-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    for name in ["in.glb", "in.gltf"] {
        let path = dir.join(name);
        if std::fs::write(&path, data).is_ok() {
            let _ = lumatlas::scene::load(&path, &lumatlas::scene::LoadOptions::default());
        }
    }
});
