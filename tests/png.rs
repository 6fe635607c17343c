//! `--png-compression`: every PNG a bake writes follows it, and the pixels never do.

use std::path::{Path, PathBuf};

mod common;
use common::{lumatlas, repo};

/// Bakes the Cornell box in lightmap mode (atlases, lightmap atlases and an exported texture:
/// every kind of PNG a bake writes) on a small budget, at `compression`; returns the folder.
fn bake(compression: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("lumatlas-png-{}-{compression}", std::process::id()));
    let input = repo("samples/cornell.glb");
    let out = lumatlas(&[
        "bake",
        input.to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--gltf-mode",
        "lightmap",
        "--atlases",
        "1",
        "--atlas-size",
        "256",
        "--png-compression",
        compression,
    ]);
    assert!(
        out.status.success(),
        "--png-compression {compression}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

/// The PNG files of a bake folder, sorted by name.
fn pngs(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".png"))
        .collect();
    names.sort();
    names
}

#[test]
fn every_compression_writes_the_same_pixels() {
    // The three bakes are independent: run them side by side.
    let dirs: Vec<PathBuf> = ["fast", "default", "best"]
        .map(|c| std::thread::spawn(move || bake(c)))
        .into_iter()
        .map(|t| t.join().unwrap())
        .collect();
    let names = pngs(&dirs[0]);
    for prefix in ["atlas_", "lightmap_", "texture_"] {
        assert!(names.iter().any(|n| n.starts_with(prefix)), "{names:?}");
    }
    let mut bytes = [0u64; 3];
    for name in &names {
        let fast = image::open(dirs[0].join(name)).unwrap().to_rgba8();
        for (i, dir) in dirs.iter().enumerate() {
            assert_eq!(pngs(dir), names);
            bytes[i] += std::fs::metadata(dir.join(name)).unwrap().len();
            let other = image::open(dir.join(name)).unwrap().to_rgba8();
            assert!(
                other.dimensions() == fast.dimensions() && other.as_raw() == fast.as_raw(),
                "{name} differs in {}",
                dir.display()
            );
        }
    }
    // The setting reached the encoder: zlib's best level is smaller than the fast encoder.
    assert!(bytes[2] < bytes[0], "fast, default, best: {bytes:?} bytes");
    for dir in dirs {
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn an_unknown_compression_is_refused() {
    let out = lumatlas(&[
        "bake",
        "nothing.glb",
        "-o",
        "nowhere",
        "--png-compression",
        "tiny",
    ]);
    // A usage error (clap's exit code 2), before anything is read.
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("fast") && stderr.contains("best"),
        "{stderr}"
    );
}
