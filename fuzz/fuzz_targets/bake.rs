//! A whole bake of whatever the reader accepts, on a small budget (one 64² atlas, 2 cm texels):
//! an error or atlases, never a panic, a hang or an abort.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("lumatlas-fuzz-bake-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("in.glb");
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let mut settings = lumatlas::settings::Settings::default();
    settings.atlas.atlases = 1;
    settings.atlas.atlas_size = 64;
    settings.texture.texel_m = 0.02;
    let Ok(scene) = lumatlas::scene::load(&path, &settings.input) else {
        return;
    };
    let _ = lumatlas::bake(&scene, &settings, &lumatlas::Quiet, &mut |_, _| Ok(()));
});
