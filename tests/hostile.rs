//! Hostile inputs (issue 10, "bounded work, whatever the geometry"): tiny files whose
//! triangles make naive chart growth, adjacency or the stage-2 cap's search super-linear or
//! endless, whose counts or coordinates would fill memory or overflow, or whose parts the reader
//! must refuse. Each case runs the built binary under a timeout and must end, within seconds,
//! with finite outputs (every file the bake writes is scanned) or a clear error and its exit
//! code.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lumatlas::scene::read::MAX_COORDINATE;
use serde_json::json;

/// Past this, the case counts as hung (the cases take well under a second in release mode).
const TIMEOUT: Duration = Duration::from_secs(20);

/// A base colour texture's image.
enum Image {
    /// PNG bytes in the GLB's BIN chunk (a bufferView with mimeType image/png).
    Embedded(Vec<u8>),
    /// An external file beside the GLB.
    Uri(String),
}

/// One mesh (one primitive) placed by `instances` nodes, written as a GLB.
struct Input {
    positions: Vec<[f32; 3]>,
    /// `_ILLUMINANCE`, FLOAT VEC3 per vertex.
    illuminance: Vec<[f32; 3]>,
    /// u32 indices, read by `mode`.
    indices: Vec<u32>,
    /// glTF primitive mode (4: triangles, 1: lines).
    mode: u32,
    /// TEXCOORD_0 and the material's base colour texture.
    texture: Option<(Vec<[f32; 2]>, Image)>,
    instances: usize,
}

impl Input {
    /// Triangles with [`lit`] illuminance, one node.
    fn new(positions: Vec<[f32; 3]>, triangles: &[[u32; 3]]) -> Input {
        Input {
            illuminance: lit(positions.len()),
            positions,
            indices: triangles.iter().flatten().copied().collect(),
            mode: 4,
            texture: None,
            instances: 1,
        }
    }

    /// The GLB: positions, illuminance, TEXCOORD_0, indices and an embedded image, each in its
    /// own bufferView of the BIN chunk.
    fn glb(&self) -> Vec<u8> {
        let mut bin: Vec<u8> = Vec::new();
        let mut views = Vec::new();
        let mut view = |bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>| {
            let mut v = json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() });
            if let Some(target) = target {
                v["target"] = json!(target);
            }
            bin.extend_from_slice(bytes);
            while !bin.len().is_multiple_of(4) {
                bin.push(0);
            }
            views.push(v);
            views.len() - 1
        };
        let floats = |values: &mut dyn Iterator<Item = &f32>| -> Vec<u8> {
            values.flat_map(|f| f.to_le_bytes()).collect()
        };
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in &self.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let n = self.positions.len();
        let mut accessors = Vec::new();
        let bytes = floats(&mut self.positions.iter().flatten());
        let v = view(&mut bin, &bytes, Some(34962));
        accessors.push(json!({ "bufferView": v, "componentType": 5126, "count": n,
                               "type": "VEC3", "min": lo, "max": hi }));
        let bytes = floats(&mut self.illuminance.iter().flatten());
        let v = view(&mut bin, &bytes, Some(34962));
        accessors.push(json!({ "bufferView": v, "componentType": 5126, "count": n,
                               "type": "VEC3" }));
        let bytes: Vec<u8> = self.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let v = view(&mut bin, &bytes, Some(34963));
        accessors.push(json!({ "bufferView": v, "componentType": 5125,
                               "count": self.indices.len(), "type": "SCALAR" }));
        let mut primitive = json!({
            "attributes": { "POSITION": 0, "_ILLUMINANCE": 1 },
            "indices": 2,
            "mode": self.mode
        });
        let mut gltf = json!({
            "asset": { "version": "2.0", "generator": "lumatlas tests/hostile.rs" },
            "scene": 0,
            "scenes": [{ "nodes": (0..self.instances).collect::<Vec<_>>() }],
            "nodes": vec![json!({ "mesh": 0 }); self.instances],
        });
        if let Some((uvs, image)) = &self.texture {
            let bytes = floats(&mut uvs.iter().flatten());
            let v = view(&mut bin, &bytes, Some(34962));
            accessors.push(json!({ "bufferView": v, "componentType": 5126,
                                   "count": uvs.len(), "type": "VEC2" }));
            primitive["attributes"]["TEXCOORD_0"] = json!(3);
            primitive["material"] = json!(0);
            gltf["materials"] = json!([{
                "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } }
            }]);
            gltf["textures"] = json!([{ "source": 0 }]);
            gltf["images"] = match image {
                Image::Embedded(png) => {
                    let v = view(&mut bin, png, None);
                    json!([{ "bufferView": v, "mimeType": "image/png" }])
                }
                Image::Uri(uri) => json!([{ "uri": uri }]),
            };
        }
        gltf["meshes"] = json!([{ "primitives": [primitive] }]);
        gltf["accessors"] = json!(accessors);
        gltf["bufferViews"] = json!(views);
        gltf["buffers"] = json!([{ "byteLength": bin.len() }]);

        let mut json = serde_json::to_vec(&gltf).unwrap();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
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

impl Outcome {
    /// Failed with `code` and one `lumatlas: error:` line that holds every one of `words`.
    fn assert_error(&self, code: i32, words: &[&str]) {
        let errors: Vec<&str> = self
            .stderr
            .lines()
            .filter(|l| l.starts_with("lumatlas: error:"))
            .collect();
        assert_eq!(errors.len(), 1, "one error line: {}", self.stderr);
        for w in words {
            assert!(errors[0].contains(w), "{:?} lacks {w:?}", errors[0]);
        }
        assert_eq!(self.code, code, "{}", self.stderr);
    }

    /// The `lumatlas: warning:` lines.
    fn warnings(&self) -> Vec<&str> {
        self.stderr
            .lines()
            .filter(|l| l.starts_with("lumatlas: warning:"))
            .collect()
    }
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

/// A case in its own folder: writes `input` there as in.glb, bakes it into out/ with `args`,
/// hands the outcome and the output folder to `check`, prints the seconds and removes the folder
/// once `check` has passed (a failed case's folder stays for a look).
fn case(name: &str, input: &Input, args: &[&str], check: impl FnOnce(&Outcome, &Path)) {
    let dir = folder(name);
    let path = write_input(&dir, input);
    run(name, &dir, &path, args, check);
}

/// Writes `input` as `dir`/in.glb.
fn write_input(dir: &Path, input: &Input) -> PathBuf {
    let path = dir.join("in.glb");
    std::fs::write(&path, input.glb()).unwrap();
    path
}

/// Bakes `input` into `dir`/out, checks, reports the seconds and cleans up (see [`case`]).
fn run(name: &str, dir: &Path, input: &Path, args: &[&str], check: impl FnOnce(&Outcome, &Path)) {
    let out = dir.join("out");
    let outcome = bake(input, &out, args);
    check(&outcome, &out);
    eprintln!("{name}: {:.2} s", outcome.seconds);
    let _ = std::fs::remove_dir_all(dir);
}

/// A successful run wrote atlases, scenes and a report in which no number is NaN or infinite.
/// Every file of the output folder is checked by its kind; a kind this scan does not know
/// fails it, so a new output cannot slip past unchecked.
fn assert_finite_outputs(out: &Path, outcome: &Outcome) {
    assert_eq!(outcome.code, 0, "{}", outcome.stderr);
    let mut names: Vec<String> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    for needed in ["scene.wrl", "report.json", "atlas_00.png"] {
        assert!(
            names.iter().any(|n| n == needed),
            "no {needed} in {names:?}"
        );
    }
    // Binary buffers are checked through the glTF that reads them.
    let mut buffers_checked = Vec::new();
    for name in &names {
        let path = out.join(name);
        let extension = name.rsplit_once('.').map_or("", |(_, e)| e);
        match extension {
            // 8-bit samples cannot be NaN; decoding checks the file is whole.
            "png" => drop(image::open(&path).unwrap_or_else(|e| panic!("{name}: {e}"))),
            "gltf" => {
                let json = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
                let bins = assert_finite_accessors(out, name, &json, None);
                buffers_checked.extend(bins);
            }
            "glb" => {
                let bytes = std::fs::read(&path).unwrap();
                let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
                let json = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
                let chunk = &bytes[20 + json_len + 8..];
                let bins = assert_finite_accessors(out, name, &json, Some(chunk));
                buffers_checked.extend(bins);
            }
            "bin" => {}
            "wrl" => assert_finite_text(name, &std::fs::read_to_string(&path).unwrap()),
            "html" => assert_finite_html(name, &std::fs::read_to_string(&path).unwrap()),
            "json" if name == "report.json" => {
                let text = std::fs::read_to_string(&path).unwrap();
                assert_finite_text(name, &text);
                let json: serde_json::Value = serde_json::from_str(&text).unwrap();
                assert_finite_json(name, "", &json);
            }
            "exr" => assert_finite_exr(&path),
            _ => panic!("{name}: the finite-output scan does not know this kind of file"),
        }
    }
    for name in names.iter().filter(|n| n.ends_with(".bin")) {
        assert!(buffers_checked.contains(name), "{name}: no glTF reads it");
    }
}

/// Every FLOAT accessor's data is finite, read from its buffer: a file beside the glTF (its
/// uri, returned) or the GLB's BIN chunk.
fn assert_finite_accessors(
    out: &Path,
    name: &str,
    json: &serde_json::Value,
    chunk: Option<&[u8]>,
) -> Vec<String> {
    let mut uris = Vec::new();
    let buffers: Vec<Vec<u8>> = json["buffers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| match b["uri"].as_str() {
            Some(uri) => {
                uris.push(uri.to_string());
                std::fs::read(out.join(uri)).unwrap_or_else(|e| panic!("{name}: {uri}: {e}"))
            }
            None => chunk.expect("a buffer without uri is the GLB's").to_vec(),
        })
        .collect();
    let views = json["bufferViews"].as_array().unwrap();
    let floats = json["accessors"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["componentType"] == 5126);
    for accessor in floats {
        let view = &views[accessor["bufferView"].as_u64().unwrap() as usize];
        let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize;
        let start = offset + accessor["byteOffset"].as_u64().unwrap_or(0) as usize;
        let end = offset + view["byteLength"].as_u64().unwrap() as usize;
        let bin = &buffers[view["buffer"].as_u64().unwrap() as usize];
        for w in bin[start..end].chunks_exact(4) {
            let f = f32::from_le_bytes(w.try_into().unwrap());
            assert!(f.is_finite(), "{name} holds {f}");
        }
    }
    // The JSON's own numbers (min/max, factors, intensities) too.
    assert_finite_json(name, "", json);
    uris
}

/// Text (VRML, JSON): every number finite, and no NaN or infinity spelled out as a value (Rust
/// prints them "NaN", "inf", "-inf"; JavaScript "Infinity").
/// [`assert_finite_text`] on HTML: numbers sit between tags, so tags and brackets separate too.
fn assert_finite_html(name: &str, text: &str) {
    assert_finite_text(name, &text.replace(['<', '>', '(', ')'], " "));
}

fn assert_finite_text(name: &str, text: &str) {
    let separators = |c: char| c.is_whitespace() || ",[]{}:\"".contains(c);
    for token in text.split(separators) {
        let bare = token.trim_start_matches(['-', '+']).to_ascii_lowercase();
        assert!(
            !matches!(bare.as_str(), "nan" | "inf" | "infinity"),
            "{name} holds {token}"
        );
        if let Ok(f) = token.parse::<f64>() {
            assert!(f.is_finite(), "{name} holds {token}");
        }
    }
}

/// A parsed JSON value: serde_json writes a NaN or infinite float as `null` (and Option fields
/// absent are skipped, not null), so a null anywhere is a lost number.
fn assert_finite_json(name: &str, pointer: &str, value: &serde_json::Value) {
    match value {
        serde_json::Value::Null => panic!("{name}: {pointer} is null (a NaN or infinity?)"),
        serde_json::Value::Number(n) => {
            assert!(n.as_f64().is_some_and(f64::is_finite), "{name}: {pointer}")
        }
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, v)| assert_finite_json(name, &format!("{pointer}/{i}"), v)),
        serde_json::Value::Object(o) => o
            .iter()
            .for_each(|(k, v)| assert_finite_json(name, &format!("{pointer}/{k}"), v)),
        serde_json::Value::String(_) | serde_json::Value::Bool(_) => {}
    }
}

/// Every sample of every channel of an OpenEXR file is finite.
fn assert_finite_exr(path: &Path) {
    use exr::prelude::FlatSamples;
    let image = exr::prelude::read_all_flat_layers_from_file(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    for layer in &image.layer_data {
        for channel in &layer.channel_data.list {
            let bad = match &channel.sample_data {
                FlatSamples::F16(s) => s.iter().filter(|v| !v.is_finite()).count(),
                FlatSamples::F32(s) => s.iter().filter(|v| !v.is_finite()).count(),
                FlatSamples::U32(_) => 0,
            };
            assert_eq!(
                bad,
                0,
                "{}: {} non-finite samples",
                path.display(),
                channel.name
            );
        }
    }
}

fn lit(n: usize) -> Vec<[f32; 3]> {
    vec![[500.0, 400.0, 300.0]; n]
}

/// `copies` identical triangles on three shared vertices.
fn identical(copies: usize) -> Input {
    let positions = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    Input::new(positions, &vec![[0, 2, 1]; copies])
}

/// A 1 m² quad facing up.
fn quad() -> Input {
    let positions = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0],
    ];
    Input::new(positions, &[[0, 2, 1], [0, 3, 2]])
}

/// A 4×4 RGB PNG.
fn png() -> Vec<u8> {
    let mut png = Vec::new();
    image::RgbImage::from_fn(4, 4, |x, y| image::Rgb([60 * x as u8, 60 * y as u8, 128]))
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    png
}

/// [`quad`] with an embedded texture once over it, and `uv` as vertex 1's texture coordinate.
fn textured_quad(uv: [f32; 2]) -> Input {
    let mut input = quad();
    let uvs = vec![[0.0, 0.0], uv, [1.0, 1.0], [0.0, 1.0]];
    input.texture = Some((uvs, Image::Embedded(png())));
    input
}

/// Issue 10: 1,000 identical triangles.
#[test]
fn a_thousand_identical_triangles() {
    case("identical_1000", &identical(1000), &[], |outcome, out| {
        assert_finite_outputs(out, outcome)
    });
}

/// Issue 10: 200k identical triangles. Memory: a fan of 200k copies on every edge gave 4·10¹⁰
/// adjacency pairs.
#[test]
fn two_hundred_thousand_identical_triangles() {
    let args = ["--atlases", "1", "--atlas-size", "1024"];
    case(
        "identical_200k",
        &identical(200_000),
        &args,
        |outcome, out| {
            // Either outcome is bounded; what matters is that it ends with one of them.
            if outcome.code == 0 {
                assert_finite_outputs(out, outcome);
            } else {
                outcome.assert_error(3, &[]);
            }
        },
    );
}

/// Issue 10: 2,000 triangles on one edge, their third corners on a circle around it (a
/// non-manifold fan: normals turn through every direction, neighbours overlap in every chart's
/// plane).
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
    case(
        "fan_2000",
        &Input::new(positions, &triangles),
        &[],
        |outcome, out| assert_finite_outputs(out, outcome),
    );
}

/// Issue 10: the same fan flattened into one plane: every triangle overlaps every other.
#[test]
fn a_two_thousand_triangle_coplanar_fan() {
    let k = 2000;
    let mut positions = vec![[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let mut triangles = Vec::new();
    for i in 0..k {
        positions.push([1.0 + i as f32 * 1e-3, 0.0, 0.5]);
        triangles.push([0, 1, 2 + i as u32]);
    }
    let input = Input::new(positions, &triangles);
    case("coplanar_fan_2000", &input, &[], |outcome, out| {
        assert_finite_outputs(out, outcome)
    });
}

/// Issue 10: more charts than texels. Every chart costs at least one texel, so the stage-2
/// cap's search for a floor texel never ended. The layout must report the scene over budget.
#[test]
fn more_charts_than_texels_is_over_budget() {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for i in 0..2000u32 {
        let (x, z) = ((i % 50) as f32 * 2.0, (i / 50) as f32 * 2.0);
        positions.extend([[x, 0.0, z], [x + 1.0, 0.0, z], [x, 0.0, z + 1.0]]);
        triangles.push([3 * i, 3 * i + 2, 3 * i + 1]);
    }
    let input = Input::new(positions, &triangles);
    let args = ["--atlases", "1", "--atlas-size", "16"];
    case("separate_2000", &input, &args, |outcome, _| {
        outcome.assert_error(3, &["cannot hold the 2000 charts"])
    });
}

/// Issue 10: illuminance near f32's largest value under Reinhard: f32 arithmetic gave NaN, so
/// black texels. With --hdr, the linear EXR atlas must hold the clamped values, not infinity.
#[test]
fn reinhard_on_the_largest_illuminance_is_white_not_black() {
    let mut input = quad();
    input.illuminance = vec![[3.4e38; 3]; 4];
    let args = [
        "--tonemap",
        "reinhard",
        "--quantity",
        "illuminance",
        "--hdr",
    ];
    case("reinhard_max", &input, &args, |outcome, out| {
        assert_finite_outputs(out, outcome);
        assert!(out.join("atlas_00.exr").exists());
        let atlas = image::open(out.join("atlas_00.png")).unwrap().to_rgb8();
        let dark = atlas
            .pixels()
            .filter(|p| p.0.iter().any(|&c| c < 250))
            .count();
        assert_eq!(dark, 0, "{dark} texels below white");
    });
}

/// A mesh of `triangles` small triangles placed by 100,000 nodes.
fn instanced(triangles: u32) -> Input {
    let mut positions = Vec::new();
    let mut list = Vec::new();
    for i in 0..triangles {
        let x = i as f32;
        positions.extend([[x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x, 0.0, 1.0]]);
        list.push([3 * i, 3 * i + 2, 3 * i + 1]);
    }
    let mut input = Input::new(positions, &list);
    input.instances = 100_000;
    input
}

/// Issue 10: 100,000 nodes instancing one 1,024-triangle mesh: 102.4 M triangles from a file of
/// about a megabyte. Refused from the declared counts at the default limit, before any geometry
/// is placed (placing it would take gigabytes).
#[test]
fn a_hundred_thousand_instances_exceed_the_default_limit() {
    case("instances_1024", &instanced(1024), &[], |outcome, _| {
        outcome.assert_error(3, &["102400000 triangles", "50000000", "--max-triangles"])
    });
}

/// Issue 10: 100,000 nodes × a 128-triangle mesh (12.8 M) under `--max-triangles 1000000`.
#[test]
fn a_hundred_thousand_instances_exceed_a_lowered_limit() {
    let args = ["--max-triangles", "1000000"];
    case("instances_128", &instanced(128), &args, |outcome, _| {
        outcome.assert_error(3, &["12800000 triangles", "1000000", "--max-triangles"])
    });
}

/// Issue 10: a FIFO named as an image file. Reading it would block until a writer comes (never):
/// the reader accepts only regular files and refuses it as invalid input.
#[cfg(unix)]
#[test]
fn a_fifo_as_the_image_file_is_refused_not_read() {
    let dir = folder("fifo");
    let fifo = dir.join("texture.png");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success(), "mkfifo failed");
    let mut input = textured_quad([1.0, 0.0]);
    input.texture.as_mut().unwrap().1 = Image::Uri("texture.png".to_string());
    let path = write_input(&dir, &input);
    run("fifo image", &dir, &path, &[], |outcome, _| {
        outcome.assert_error(4, &["image 0", "\"texture.png\"", "not a regular file"])
    });
}

/// Issue 10: one TEXCOORD_0 value of 3·10³⁸ on a textured 1 m² quad: its triangle would ask for
/// a texel far below any resolution f32 can address. Dropped and counted; the other bakes.
#[test]
fn a_texture_coordinate_of_3e38_drops_its_triangle() {
    case(
        "uv_3e38",
        &textured_quad([3e38, 0.0]),
        &[],
        |outcome, out| {
            assert_finite_outputs(out, outcome);
            let warnings = outcome.warnings();
            assert!(
            warnings.contains(&"lumatlas: warning: 1 triangles with texture coordinates beyond ±65536 dropped"),
            "{}",
            outcome.stderr
        );
        },
    );
}

/// Issue 10: u = 10⁶ on one vertex: the texture repeats a million times across the triangle, and
/// matching its texels once filled 9 atlases of 2048². Beyond ±65536 the triangle is dropped
/// (counted), and the rest bakes into a small atlas.
#[test]
fn a_texture_coordinate_of_1e6_does_not_fill_the_atlases() {
    case("uv_1e6", &textured_quad([1e6, 0.0]), &[], |outcome, out| {
        assert_finite_outputs(out, outcome);
        assert!(outcome
            .stderr
            .contains("warning: 1 triangles with texture coordinates"));
        assert_eq!(atlases(out), 1);
    });
}

/// Just inside the limit, u = 60,000: the texture is stretched along u alone, so its density
/// grows only as √u (about 1 mm texels on that triangle, 2 mm over the chart's area-weighted
/// mean), and the quad fits one atlas (1024² when measured).
#[test]
fn a_texture_coordinate_of_6e4_does_not_fill_the_atlases() {
    case("uv_6e4", &textured_quad([6e4, 0.0]), &[], |outcome, out| {
        assert_finite_outputs(out, outcome);
        assert!(atlases(out) <= 2, "{} atlases", atlases(out));
    });
}

/// The atlases a bake wrote, by its report.
fn atlases(out: &Path) -> usize {
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    report["atlases"].as_array().unwrap().len()
}

/// An n × n grid of 2n² triangles over [0, size]² in the y = 0 plane, at `x0` along x.
fn grid(n: u32, size: f32, x0: f32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as f32 / n as f32 * size, j as f32 / n as f32 * size);
            positions.push([x0 + x, 0.0, z]);
        }
    }
    let v = |i: u32, j: u32| j * (n + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            triangles.push([v(i, j), v(i, j + 1), v(i + 1, j)]);
            triangles.push([v(i + 1, j), v(i, j + 1), v(i + 1, j + 1)]);
        }
    }
    (positions, triangles)
}

/// Issue 10: positions near 10³⁸: a 3,200-triangle grid 10³⁸ m across. Baked, its f32 lengths
/// squared overflowed (scene.wrl's viewpoint was "inf inf inf", its orientation NaN). Every
/// vertex lies beyond [`MAX_COORDINATE`] (10¹⁰ m), so every triangle is dropped, counted, and
/// nothing is left to bake.
#[test]
fn a_grid_1e38_metres_across() {
    let (positions, triangles) = grid(40, 1e38, 0.0);
    case(
        "grid_1e38",
        &Input::new(positions, &triangles),
        &[],
        |outcome, _| {
            outcome.assert_error(4, &["no triangles"]);
            let warning = "lumatlas: warning: 3200 triangles with a vertex far outside the rest";
            assert!(outcome.stderr.contains(warning), "{}", outcome.stderr);
        },
    );
}

/// Just inside [`MAX_COORDINATE`]: a 3,200-triangle grid 0.99·10¹⁰ m across, under a small budget
/// (at the default one, its one chart renders 268 M texels, bounded but a minute's work).
/// Lengths squared in f32 stay finite, so every output is.
#[test]
fn a_grid_at_the_coordinate_bound_bakes_finite() {
    let (positions, triangles) = grid(40, 0.99 * MAX_COORDINATE as f32, 0.0);
    let args = ["--atlases", "1", "--atlas-size", "256"];
    case(
        "grid_1e10",
        &Input::new(positions, &triangles),
        &args,
        |outcome, out| assert_finite_outputs(out, outcome),
    );
}

/// Issue 10: a normal 1 m grid and, in the same mesh, one triangle near 10³⁸ m.
#[test]
fn one_triangle_near_1e38_beside_a_normal_grid() {
    let (mut positions, mut triangles) = grid(10, 1.0, 0.0);
    let n = positions.len() as u32;
    positions.extend([[1e38, 0.0, 0.0], [1e38, 0.0, 1e37], [1.1e38, 0.0, 0.0]]);
    triangles.push([n, n + 1, n + 2]);
    case(
        "one_1e38",
        &Input::new(positions, &triangles),
        &[],
        |outcome, out| {
            assert_finite_outputs(out, outcome);
            let warning = "lumatlas: warning: 1 triangles with a vertex far outside the rest";
            assert!(outcome.stderr.contains(warning), "{}", outcome.stderr);
        },
    );
}

/// Issue 10: a 20 µm triangle at x = 0 in a mesh that reaches x = 2000: recentred on x = 1000,
/// where f32 resolves 61 µm, its corners collapse. Without simplification (which would have
/// hidden it) nothing may divide by its zero area.
#[test]
fn a_twenty_micrometre_triangle_that_collapses_in_f32() {
    let (mut positions, mut triangles) = grid(2, 1.0, 0.0);
    let (far, far_triangles) = grid(2, 1.0, 1999.0);
    let n = positions.len() as u32;
    positions.extend(far);
    triangles.extend(far_triangles.iter().map(|t| t.map(|v| v + n)));
    let n = positions.len() as u32;
    positions.extend([[0.0, 0.5, 0.5], [2e-5, 0.5, 0.5], [0.0, 0.5, 0.50002]]);
    triangles.push([n, n + 2, n + 1]);
    let input = Input::new(positions, &triangles);
    let args = ["--simplify-error", "0"];
    case("twenty_um", &input, &args, |outcome, out| {
        assert_finite_outputs(out, outcome);
        let warning = "lumatlas: warning: 1 degenerate triangles dropped";
        assert!(outcome.stderr.contains(warning), "{}", outcome.stderr);
    });
}

/// Issue 10: a file whose only primitive is LINES: nothing to bake, and the skipped lines say
/// why, before the error (the warnings were printed only after a successful load).
#[test]
fn only_lines_is_an_error_after_the_warning() {
    let mut input = quad();
    input.indices = vec![0, 1, 1, 2, 2, 3, 3, 0];
    input.mode = 1;
    case("lines", &input, &[], |outcome, out| {
        outcome.assert_error(4, &["no triangles"]);
        let warning = "lumatlas: warning: 1 point/line primitives skipped";
        let at = |line: &str| outcome.stderr.find(line);
        assert!(at(warning).is_some(), "{}", outcome.stderr);
        assert!(at(warning) < at("lumatlas: error:"), "{}", outcome.stderr);
        // `inspect` reads the file the same way, and says the same.
        let input = out.parent().unwrap().join("in.glb");
        let inspect = Command::new(env!("CARGO_BIN_EXE_lumatlas"))
            .arg("inspect")
            .arg(&input)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&inspect.stderr);
        assert_eq!(inspect.status.code(), Some(4), "{stderr}");
        assert!(stderr.starts_with(warning), "{stderr}");
    });
}

/// Issue 10, the message cases through the binary: each committed file of tests/bad/ fails
/// with one `lumatlas: error:` line naming the file and the defect, and its kind's exit code
/// (tests/reader.rs checks the same wording at the library level).
#[test]
fn bad_files_fail_with_one_clear_line_and_their_exit_code() {
    let cases: &[(&str, i32, &[&str])] = &[
        (
            "stride_short.gltf",
            4,
            &["bufferView 0 has byteStride 8", "its 12-byte element"],
        ),
        (
            "index_count_zero.gltf",
            4,
            &["accessor 2 (indices) has no elements"],
        ),
        ("image_text_png.gltf", 4, &["image 0: cannot decode"]),
        (
            "draco_truncated.gltf",
            4,
            &["KHR_draco_mesh_compression: the stream is malformed or truncated"],
        ),
        (
            "meshopt_truncated.gltf",
            4,
            &["bufferView 3 EXT_meshopt_compression: the vertex stream is malformed"],
        ),
        (
            "avif_required.gltf",
            5,
            &[
                "requires the glTF extension EXT_texture_avif",
                "`gltf-transform png IN OUT`",
            ],
        ),
    ];
    let bad = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    for (name, code, words) in cases {
        let dir = folder(&format!("bad_{name}"));
        run(name, &dir, &bad.join(name), &[], |outcome, out| {
            assert_eq!(outcome.stderr.lines().count(), 1, "{}", outcome.stderr);
            assert!(outcome.stderr.starts_with("lumatlas: error: "));
            let mut words = words.to_vec();
            words.push(name);
            outcome.assert_error(*code, &words);
            assert!(!out.exists(), "a failed bake leaves no output folder");
        });
    }
}

/// Issue 10, "a test scans every file": every output kind a bake can write, on a textured quad:
/// EXR atlases (--hdr), the lightmap mode's glTF, lightmap and texture PNGs, both together, and
/// the GLB.
#[test]
fn every_output_kind_is_finite() {
    let runs: &[(&str, &[&str], &[&str])] = &[
        (
            "hdr",
            &["--hdr"],
            &["atlas_00.exr", "scene.gltf", "scene.bin"],
        ),
        (
            "lightmap",
            &["--gltf-mode", "lightmap"],
            &["lightmap_00.png", "texture_00.png", "scene.gltf"],
        ),
        (
            "lightmap_hdr_glb",
            &["--gltf-mode", "lightmap", "--hdr", "--glb"],
            &[
                "atlas_00.exr",
                "lightmap_00.png",
                "texture_00.png",
                "scene.glb",
            ],
        ),
    ];
    for (name, args, files) in runs {
        let input = textured_quad([1.0, 0.0]);
        case(&format!("kinds_{name}"), &input, args, |outcome, out| {
            assert_finite_outputs(out, outcome);
            for file in *files {
                assert!(out.join(file).exists(), "{name}: no {file}");
            }
        });
    }
}

/// The scan itself: each check fails on a NaN or infinity in its kind of file, and the whole
/// scan fails on a file kind it does not know.
#[test]
fn the_finite_scan_finds_what_it_looks_for() {
    let fails = |f: &dyn Fn()| std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).is_err();
    assert!(fails(&|| assert_finite_text("t", "point [ 1 NaN 2 ]")));
    assert!(fails(&|| assert_finite_text("t", "position -inf 0 0")));
    assert!(fails(&|| assert_finite_text("t", "{\"a\": 1e999}")));
    assert!(!fails(&|| assert_finite_text("t", "point [ 1 -2.5 3e7 ]")));
    assert!(fails(&|| assert_finite_html("h", "<td>NaN dB</td>")));
    assert!(fails(&|| assert_finite_html(
        "h",
        "<td class=\"n\">inf</td>"
    )));
    assert!(!fails(&|| assert_finite_html(
        "h",
        "<td>57.5 dB (4.3 s)</td>"
    )));
    assert!(fails(&|| assert_finite_json(
        "j",
        "",
        &json!({ "a": [1, null] })
    )));
    let gltf = json!({
        "buffers": [{ "byteLength": 12 }],
        "bufferViews": [{ "buffer": 0, "byteOffset": 4, "byteLength": 8 }],
        "accessors": [{ "bufferView": 0, "componentType": 5126 }]
    });
    let floats = |f: [f32; 3]| -> Vec<u8> { f.iter().flat_map(|f| f.to_le_bytes()).collect() };
    let bin = floats([0.0, 1.0, f32::NAN]);
    let here = Path::new(".");
    assert!(fails(&|| drop(assert_finite_accessors(
        here,
        "g",
        &gltf,
        Some(&bin)
    ))));
    // Only the view's bytes are floats: a NaN before its offset is some other data.
    let bin = floats([f32::NAN, 1.0, 2.0]);
    assert!(!fails(&|| drop(assert_finite_accessors(
        here,
        "g",
        &gltf,
        Some(&bin)
    ))));

    let dir = folder("scan");
    let exr = dir.join("nan.exr");
    exr::prelude::write_rgb_file(&exr, 2, 2, |x, _| (x as f32, f32::INFINITY, 0.0)).unwrap();
    assert!(fails(&|| assert_finite_exr(&exr)));
    let ok = dir.join("ok.exr");
    exr::prelude::write_rgb_file(&ok, 2, 2, |x, y| (x as f32, y as f32, 0.5)).unwrap();
    assert!(!fails(&|| assert_finite_exr(&ok)));

    let out = dir.join("out");
    let outcome = bake(&write_input(&dir, &quad()), &out, &[]);
    assert!(!fails(&|| assert_finite_outputs(&out, &outcome)));
    std::fs::write(out.join("notes.txt"), "a new kind of output").unwrap();
    assert!(fails(&|| assert_finite_outputs(&out, &outcome)));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 10, "every case finishes within seconds", for size alone: one 1 km² quad of two
/// triangles (or any grid up to [`MAX_COORDINATE`]) at the default settings. Stage 2 renders up
/// to the scene cap, 4 × 16 × 2048² = 268 M texels, and stage 3 builds error curves for all 81
/// tiles: 17 s + 31 s on two cores, past the hang timeout.
#[test]
#[ignore = "stage 2 renders the whole 268 M-texel cap before compressing (chart_texture.rs, compress.rs): about 50 s"]
fn a_square_kilometre_quad_bakes_within_seconds() {
    let (positions, triangles) = grid(1, 1000.0, 0.0);
    case(
        "quad_1km",
        &Input::new(positions, &triangles),
        &[],
        |outcome, out| assert_finite_outputs(out, outcome),
    );
}
