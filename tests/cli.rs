//! The `lumatlas` binary: `inspect` and `sample` as a user runs them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn lumatlas(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lumatlas"))
        .args(args)
        .output()
        .expect("runs")
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lumatlas-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn inspect_prints_counts_and_statistics() {
    let out = lumatlas(&["inspect", repo("samples/room.glb").to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for line in [
        "meshes",
        "triangles",
        "vertices",
        "materials",
        "FloorPlanks: base colour texture 512x512",
        "_ILLUMINANCE (FLOAT VEC3)",
        "median",
        "surface area",
        "bounds",
        "warnings      0 degenerate triangles, 0 NaN, 0 Inf, 0 negative",
    ] {
        assert!(text.contains(line), "no {line:?} in\n{text}");
    }
}

#[test]
fn malformed_inputs_fail_in_one_line_without_panicking() {
    for name in [
        "not_json.gltf",
        "truncated.glb",
        "index_out_of_range.gltf",
        "uri_dotdot.gltf",
    ] {
        let out = lumatlas(&[
            "inspect",
            repo(&format!("tests/bad/{name}")).to_str().unwrap(),
        ]);
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(4), "{name}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.starts_with("lumatlas: error: "), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(out.stdout.is_empty());
    }
    let out = lumatlas(&["inspect", "/nonexistent.glb"]);
    assert_eq!(out.status.code(), Some(3));
}

#[test]
fn unknown_sample_is_a_callers_mistake() {
    let out = lumatlas(&[
        "sample",
        "castle",
        "-o",
        temp("castle.glb").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8(out.stderr)
        .unwrap()
        .contains("unknown sample \"castle\""));
    let out = lumatlas(&[
        "sample",
        "room",
        "--triangles",
        "5",
        "-o",
        temp("r.glb").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(3));
}

#[test]
fn committed_samples_are_what_sample_writes() {
    for name in ["cornell", "room"] {
        let path = temp(&format!("{name}.glb"));
        let out = lumatlas(&["sample", name, "-o", path.to_str().unwrap()]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let written = std::fs::read(&path).unwrap();
        let committed = std::fs::read(repo(&format!("samples/{name}.glb"))).unwrap();
        assert!(
            written == committed,
            "samples/{name}.glb differs from `lumatlas sample {name}`; regenerate it"
        );
        assert!(!path.with_extension("glb.partial").exists());
    }
}

#[test]
fn cabin_size_follows_the_triangle_target() {
    for target in [60_000usize, 250_000] {
        let path = temp(&format!("cabin{target}.glb"));
        let out = lumatlas(&[
            "sample",
            "cabin",
            "--triangles",
            &target.to_string(),
            "-o",
            path.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let scene = lumatlas::scene::load(&path, &Default::default()).unwrap();
        let n = scene.triangles.len() as f64;
        assert!(
            (n / target as f64 - 1.0).abs() < 0.1,
            "{n} triangles for a target of {target}"
        );
    }
}
