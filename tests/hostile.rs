//! Hostile geometry (issue 10, "bounded work, whatever the geometry"): tiny files whose
//! triangles make naive chart growth, adjacency or the stage-2 cap's search super-linear or
//! endless. Each case runs the built binary under a timeout and must end, within seconds, with
//! finite outputs or a clear error and its exit code.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::json;

/// Past this, the case counts as hung (the cases take well under a second in release mode).
const TIMEOUT: Duration = Duration::from_secs(20);

/// A GLB of one mesh: positions, `_ILLUMINANCE` (FLOAT VEC3, per vertex) and u32 indices.
fn glb(positions: &[[f32; 3]], illuminance: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    for p in positions.iter().chain(illuminance).flatten() {
        bin.extend_from_slice(&p.to_le_bytes());
    }
    for i in triangles.iter().flatten() {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let vec3_bytes = positions.len() * 12;
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let gltf = json!({
        "asset": { "version": "2.0", "generator": "lumatlas tests/hostile.rs" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{
            "attributes": { "POSITION": 0, "_ILLUMINANCE": 1 },
            "indices": 2,
            "mode": 4
        }] }],
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": vec3_bytes, "target": 34962 },
            { "buffer": 0, "byteOffset": vec3_bytes, "byteLength": vec3_bytes, "target": 34962 },
            { "buffer": 0, "byteOffset": 2 * vec3_bytes, "byteLength": triangles.len() * 12,
              "target": 34963 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": positions.len(), "type": "VEC3",
              "min": lo, "max": hi },
            { "bufferView": 1, "componentType": 5126, "count": positions.len(), "type": "VEC3" },
            { "bufferView": 2, "componentType": 5125, "count": triangles.len() * 3,
              "type": "SCALAR" }
        ]
    });
    let mut json = serde_json::to_vec(&gltf).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// A fresh folder for one case.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lumatlas_hostile_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

struct Outcome {
    code: i32,
    stderr: String,
    seconds: f64,
}

/// Runs `lumatlas bake input -o out args…`, killing it (and failing) past [`TIMEOUT`].
fn bake(input: &Path, out: &Path, args: &[&str]) -> Outcome {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_lumatlas"))
        .arg("bake")
        .arg(input)
        .arg("-o")
        .arg(out)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Stderr is read on a thread so a chatty run cannot fill the pipe and stall.
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut pipe, &mut s).unwrap();
        s
    });
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > TIMEOUT {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("{} did not finish within {TIMEOUT:?}", input.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Outcome {
        code: status.code().unwrap_or(-1),
        stderr: reader.join().unwrap(),
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// A successful run wrote atlases and a mesh whose every float is finite.
fn assert_finite_outputs(out: &Path, outcome: &Outcome) {
    assert_eq!(outcome.code, 0, "{}", outcome.stderr);
    let mut files = 0;
    for entry in std::fs::read_dir(out).unwrap() {
        let path = entry.unwrap().path();
        files += 1;
        let bytes = std::fs::read(&path).unwrap();
        let beside: Vec<u8>;
        // The mesh's float data: each FLOAT accessor's bufferView of the binary buffer (the
        // GLB's BIN chunk, or scene.bin beside scene.gltf), read as f32.
        let (json, bin): (serde_json::Value, &[u8]) =
            if path.extension().is_some_and(|e| e == "glb") {
                let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
                let json = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
                (json, &bytes[20 + json_len + 8..])
            } else if path.extension().is_some_and(|e| e == "gltf") {
                let json: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                beside = std::fs::read(out.join("scene.bin")).unwrap();
                (json, &beside[..])
            } else {
                continue;
            };
        let views = json["bufferViews"].as_array().unwrap();
        let floats = json["accessors"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|a| a["componentType"] == 5126);
        for accessor in floats {
            let view = &views[accessor["bufferView"].as_u64().unwrap() as usize];
            let start = view["byteOffset"].as_u64().unwrap_or(0) as usize
                + accessor["byteOffset"].as_u64().unwrap_or(0) as usize;
            let end = view["byteOffset"].as_u64().unwrap_or(0) as usize
                + view["byteLength"].as_u64().unwrap() as usize;
            for w in bin[start..end].chunks_exact(4) {
                let f = f32::from_le_bytes(w.try_into().unwrap());
                assert!(f.is_finite(), "{} holds {f}", path.display());
            }
        }
    }
    assert!(files > 0, "no outputs in {}", out.display());
    // The VRML scene as text: every number finite, and no NaN or infinity spelled out as a
    // value (Rust prints them "NaN", "inf", "-inf").
    let wrl = std::fs::read_to_string(out.join("scene.wrl")).unwrap();
    for token in wrl.split(|c: char| c.is_whitespace() || ",[]{}".contains(c)) {
        let bare = token.trim_start_matches(['-', '+']).to_ascii_lowercase();
        assert!(
            !matches!(bare.as_str(), "nan" | "inf" | "infinity"),
            "scene.wrl holds {token}"
        );
        if let Ok(f) = token.parse::<f64>() {
            assert!(f.is_finite(), "scene.wrl holds {token}");
        }
    }
}

/// Removes a passed case's folder (a failed one stays for a look).
fn clean(dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
}

fn lit(n: usize) -> Vec<[f32; 3]> {
    vec![[500.0, 400.0, 300.0]; n]
}

/// `copies` identical triangles on three shared vertices.
fn identical(copies: usize) -> Vec<u8> {
    let positions = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    glb(&positions, &lit(3), &vec![[0, 2, 1]; copies])
}

#[test]
fn a_thousand_identical_triangles() {
    let dir = folder("identical_1000");
    let input = dir.join("in.glb");
    std::fs::write(&input, identical(1000)).unwrap();
    let out = dir.join("out");
    let outcome = bake(&input, &out, &[]);
    assert_finite_outputs(&out, &outcome);
    eprintln!("1,000 identical triangles: {:.2} s", outcome.seconds);
    clean(&dir);
}

/// Memory: a fan of 200k copies on every edge gave 4·10¹⁰ adjacency pairs.
#[test]
fn two_hundred_thousand_identical_triangles() {
    let dir = folder("identical_200k");
    let input = dir.join("in.glb");
    std::fs::write(&input, identical(200_000)).unwrap();
    let out = dir.join("out");
    let outcome = bake(&input, &out, &["--atlases", "1", "--atlas-size", "1024"]);
    // Either outcome is bounded; what matters is that it ends with one of them.
    if outcome.code == 0 {
        assert_finite_outputs(&out, &outcome);
    } else {
        assert_eq!(outcome.code, 3, "{}", outcome.stderr);
        assert!(
            outcome.stderr.contains("lumatlas: error:"),
            "{}",
            outcome.stderr
        );
    }
    eprintln!("200k identical triangles: {:.2} s", outcome.seconds);
    clean(&dir);
}

/// 2,000 triangles on one edge, their third corners on a circle around it (a non-manifold
/// fan: normals turn through every direction, neighbours overlap in every chart's plane).
#[test]
fn a_two_thousand_triangle_fan_on_one_edge() {
    let k = 2000;
    let mut positions = vec![[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let mut triangles = Vec::new();
    for i in 0..k {
        let a = i as f32 / k as f32 * std::f32::consts::TAU;
        positions.push([a.cos(), 0.5, a.sin()]);
        triangles.push([0, 1, 2 + i as u32]);
    }
    let dir = folder("fan_2000");
    let input = dir.join("in.glb");
    std::fs::write(&input, glb(&positions, &lit(positions.len()), &triangles)).unwrap();
    let out = dir.join("out");
    let outcome = bake(&input, &out, &[]);
    assert_finite_outputs(&out, &outcome);
    eprintln!("2,000-triangle fan: {:.2} s", outcome.seconds);
    clean(&dir);
}

/// The same fan flattened into one plane: every triangle overlaps every other.
#[test]
fn a_two_thousand_triangle_coplanar_fan() {
    let k = 2000;
    let mut positions = vec![[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let mut triangles = Vec::new();
    for i in 0..k {
        positions.push([1.0 + i as f32 * 1e-3, 0.0, 0.5]);
        triangles.push([0, 1, 2 + i as u32]);
    }
    let dir = folder("coplanar_fan_2000");
    let input = dir.join("in.glb");
    std::fs::write(&input, glb(&positions, &lit(positions.len()), &triangles)).unwrap();
    let out = dir.join("out");
    let outcome = bake(&input, &out, &[]);
    assert_finite_outputs(&out, &outcome);
    eprintln!("2,000-triangle coplanar fan: {:.2} s", outcome.seconds);
    clean(&dir);
}

/// More charts than texels: every chart costs at least one texel, so the stage-2 cap's search
/// for a floor texel never ended. The layout must report the scene over budget.
#[test]
fn more_charts_than_texels_is_over_budget() {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for i in 0..2000u32 {
        let (x, z) = ((i % 50) as f32 * 2.0, (i / 50) as f32 * 2.0);
        positions.extend([[x, 0.0, z], [x + 1.0, 0.0, z], [x, 0.0, z + 1.0]]);
        triangles.push([3 * i, 3 * i + 2, 3 * i + 1]);
    }
    let dir = folder("separate_2000");
    let input = dir.join("in.glb");
    std::fs::write(&input, glb(&positions, &lit(positions.len()), &triangles)).unwrap();
    let out = dir.join("out");
    let outcome = bake(&input, &out, &["--atlases", "1", "--atlas-size", "16"]);
    assert!(
        outcome.stderr.contains("lumatlas: error:")
            && outcome.stderr.contains("cannot hold the 2000 charts"),
        "{}",
        outcome.stderr
    );
    assert_eq!(outcome.code, 3, "{}", outcome.stderr);
    eprintln!("2,000 separate triangles in 16²: {:.2} s", outcome.seconds);
    clean(&dir);
}

/// Illuminance near f32's largest value under Reinhard: f32 arithmetic gave NaN, so black texels.
#[test]
fn reinhard_on_the_largest_illuminance_is_white_not_black() {
    let dir = folder("reinhard_max");
    let input = dir.join("in.glb");
    let positions = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
    ];
    let light = vec![[3.4e38, 3.4e38, 3.4e38]; 4];
    std::fs::write(&input, glb(&positions, &light, &[[0, 2, 1], [0, 3, 2]])).unwrap();
    let out = dir.join("out");
    let outcome = bake(
        &input,
        &out,
        &["--tonemap", "reinhard", "--quantity", "illuminance"],
    );
    assert_finite_outputs(&out, &outcome);
    let atlas = image::open(out.join("atlas_00.png")).unwrap().to_rgb8();
    let dark = atlas
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c < 250))
        .count();
    assert_eq!(dark, 0, "{dark} texels below white");
    clean(&dir);
}
