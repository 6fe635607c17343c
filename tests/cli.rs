//! The `lumatlas` binary: `inspect` and `sample` as a user runs them.

use std::path::{Path, PathBuf};

mod common;
use common::{lumatlas, repo};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lumatlas-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Bakes a committed sample into a fresh folder with extra options; returns the folder and the
/// parsed report (the run must succeed).
fn bake_ok(sample: &str, folder: &str, options: &[&str]) -> (PathBuf, serde_json::Value) {
    let dir = temp(folder);
    let input = repo(&format!("samples/{sample}.glb"));
    let mut args = vec!["bake", input.to_str().unwrap(), "-o", dir.to_str().unwrap()];
    args.extend_from_slice(options);
    let out = lumatlas(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (dir.clone(), read_json(&dir.join("report.json")))
}

/// report.json's `files`.
fn files_of(report: &serde_json::Value) -> Vec<&str> {
    let files = report["files"].as_array().unwrap();
    files.iter().map(|f| f.as_str().unwrap()).collect()
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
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
fn unknown_sample_is_a_bad_command_line() {
    let out = lumatlas(&[
        "sample",
        "castle",
        "-o",
        temp("castle.glb").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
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
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn committed_samples_are_what_sample_writes() {
    for name in ["cornell", "room", "gallery"] {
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

#[test]
fn bake_prints_its_stages_and_writes_the_report() {
    let dir = temp("room-bake");
    let out = lumatlas(&[
        "bake",
        repo("samples/room.glb").to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "-v",
        "--hdr",
    ]);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "{stderr}");
    for stage in [
        "load:",
        "charts:",
        "tonemap:",
        "chart textures:",
        "compress:",
        "report:",
    ] {
        assert!(
            stderr.lines().any(|l| l.starts_with(stage)),
            "no {stage:?} line in\n{stderr}"
        );
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    for key in [
        "triangles_in",
        "charts",
        "texels_full",
        "texels_compressed",
        "chart_sizes",
        "tonemap",
        "timings_s",
        "peak_rss_bytes",
    ] {
        assert!(report.get(key).is_some(), "report.json lacks {key}");
    }
    assert_eq!(report["triangles_in"], 100_867);
    assert!(report["charts"].as_u64().unwrap() >= 40);
    // The error allocation may refine charts past stage 2, within its budget.
    let allocation = &report["allocation"];
    assert!(allocation["texels"].as_u64() <= allocation["budget_texels"].as_u64());
    assert_eq!(report["tonemap"]["operator"], "linear");
    for stage in ["load", "charts", "tonemap", "chart_textures", "compress"] {
        assert!(
            report["timings_s"][stage].as_f64().is_some(),
            "no timing for {stage}"
        );
    }
    // The output mesh is far coarser than the input at the default 1 mm.
    let (tin, tout) = (
        report["triangles_in"].as_u64().unwrap(),
        report["triangles_out"].as_u64().unwrap(),
    );
    assert!(tout > 0 && tout * 5 <= tin, "{tout} triangles out of {tin}");
    for file in ["scene.wrl", "scene.gltf", "scene.bin"] {
        assert!(dir.join(file).exists(), "no {file}");
    }
    // The default budget holds the room at full (compressed) resolution in the atlases it needs.
    assert_eq!(report["scale_factor"], 1.0);
    let atlases = report["atlases"].as_array().unwrap();
    assert!(!atlases.is_empty() && atlases.len() < 16);
    for a in atlases {
        for key in [
            "file",
            "width",
            "height",
            "charts",
            "efficiency",
            "useful",
            "texel_size_m",
        ] {
            assert!(a.get(key).is_some(), "atlas lacks {key}");
        }
        let file = a["file"].as_str().unwrap();
        let png = image::open(dir.join(file)).unwrap();
        assert_eq!(png.color(), image::ColorType::Rgb8);
        assert_eq!(
            (png.width() as u64, png.height() as u64),
            (a["width"].as_u64().unwrap(), a["height"].as_u64().unwrap())
        );
        assert!(png.width().is_power_of_two() && png.height().is_power_of_two());
        assert!(
            dir.join(file.replace(".png", ".exr")).exists(),
            "--hdr writes {file} as EXR too"
        );
    }
    // The input's camera is the default view of both outputs, then one inside and an overview.
    let input = gltf::Gltf::open(repo("samples/room.glb")).unwrap();
    let node = input.nodes().find(|n| n.camera().is_some()).unwrap();
    let (t, r, _) = node.transform().decomposed();
    let wrl = std::fs::read_to_string(dir.join("scene.wrl")).unwrap();
    let viewpoints: Vec<&str> = wrl.lines().filter(|l| l.starts_with("Viewpoint")).collect();
    assert_eq!(viewpoints.len(), 3, "{wrl}");
    let position = format!("position {:.4} {:.4} {:.4} ", t[0], t[1], t[2]);
    assert!(
        viewpoints[0].contains(&position),
        "{position} in {}",
        viewpoints[0]
    );
    assert!(viewpoints[1].contains("description \"inside\""));
    let scene = read_json(&dir.join("scene.gltf"));
    let cameras: Vec<&str> = scene["cameras"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(cameras, ["Camera", "inside", "overview"]);
    let first = scene["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["camera"] == 0)
        .unwrap();
    for k in 0..4 {
        let q = first["rotation"][k].as_f64().unwrap();
        assert!((q - r[k] as f64).abs() < 1e-6, "{first} against {r:?}");
    }
    // Our own views keep the horizon level: their x axis stays horizontal (no roll).
    for node in scene["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| n["camera"].as_u64() > Some(0))
    {
        let q: Vec<f64> = (0..4)
            .map(|k| node["rotation"][k].as_f64().unwrap())
            .collect();
        let x = glam::DQuat::from_xyzw(q[0], q[1], q[2], q[3]) * glam::DVec3::X;
        assert!(x.y.abs() < 1e-6, "{node} rolls: x axis {x}");
    }
    let buckets: u64 = report["chart_sizes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["charts"].as_u64().unwrap())
        .sum();
    assert_eq!(Some(buckets), report["charts"].as_u64());
}

#[test]
fn bake_refuses_bad_options_before_reading() {
    let out = lumatlas(&[
        "bake",
        "nothing.glb",
        "-o",
        temp("x").to_str().unwrap(),
        "--atlas-size",
        "1000",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8(out.stderr)
        .unwrap()
        .contains("--atlas-size must be a power of two"));
    let out = lumatlas(&[
        "bake",
        "nothing.glb",
        "-o",
        temp("x").to_str().unwrap(),
        "--white",
        "bright",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_small_budget_fits_the_room_into_two_small_atlases() {
    let (_, report) = bake_ok(
        "room",
        "room-small",
        // With 2-texel gutters: the mip-safe layout's 8-texel ones take a fifth of 512² atlases
        // (useful 0.82 and 0.57 at the default --mip-levels 3, 46.0 → 44.9 dB).
        &["--atlases", "2", "--atlas-size", "512", "--mip-levels", "0"],
    );
    // The multiplier takes texels where they buy the least error.
    assert!(report["allocation"]["lambda"].as_f64().unwrap() > 0.0);
    let atlases = report["atlases"].as_array().unwrap();
    assert!(atlases.len() <= 2);
    for a in atlases {
        assert!(a["width"].as_u64().unwrap() <= 512 && a["height"].as_u64().unwrap() <= 512);
    }
    // Shapes fill the atlases in turn: every one but the last is mostly surface, and so is the
    // budget as a whole.
    let useful: Vec<f64> = atlases
        .iter()
        .map(|a| a["useful"].as_f64().unwrap())
        .collect();
    assert!(
        useful[..useful.len() - 1].iter().all(|&u| u >= 0.75),
        "{useful:?}"
    );
    assert!(useful.iter().sum::<f64>() / 2.0 >= 0.75, "{useful:?}");
}

#[test]
fn an_impossible_budget_fails_with_the_numbers() {
    let dir = temp("room-tiny");
    let out = lumatlas(&[
        "bake",
        repo("samples/room.glb").to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--atlases",
        "1",
        "--atlas-size",
        "64",
    ]);
    assert_eq!(out.status.code(), Some(3));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("1 atlas of 64×64 cannot hold the")
            && stderr.contains("texels with padding"),
        "{stderr}"
    );
}

#[test]
fn lightmap_mode_keeps_the_input_materials_and_adds_an_illuminance_atlas() {
    let (dir, report) = bake_ok("cornell", "cornell-lightmap", &["--gltf-mode", "lightmap"]);
    // The report's live view says that X_ITE shows this glTF without its lightmap.
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("glTF without its lightmap"));
    let gltf = read_json(&dir.join("scene.gltf"));
    let materials = gltf["materials"].as_array().unwrap();
    assert!(materials
        .iter()
        .any(|m| m["name"] == "FloorTiles"
            && m["pbrMetallicRoughness"]["baseColorTexture"].is_object()));
    for m in materials {
        let lightmap = &m["extensions"]["MOZ_lightmap"];
        assert_eq!(lightmap["texCoord"], 1);
        assert!(lightmap["intensity"].as_f64().unwrap() > 0.0);
        let image = &gltf["images"][gltf["textures"][lightmap["index"].as_u64().unwrap() as usize]
            ["source"]
            .as_u64()
            .unwrap() as usize];
        assert!(image["uri"].as_str().unwrap().starts_with("lightmap_"));
    }
    for mesh in gltf["meshes"].as_array().unwrap() {
        let attributes = &mesh["primitives"][0]["attributes"];
        assert!(attributes.get("TEXCOORD_0").is_some() && attributes.get("TEXCOORD_1").is_some());
    }
    // The floor's repeating texture is exported beside the scene.
    assert!(dir.join("texture_00.png").exists() && dir.join("lightmap_00.png").exists());
    assert!(report["lightmap"]["scale_lux"].as_f64().unwrap() > 0.0);
    // By default the 8-bit linear lightmap has a shared-exponent twin (issue 13): an RGBA PNG
    // of the same size, on the same texture through LUMATLAS_texture_rgbe, listed in the report.
    assert_eq!(report["lightmap"]["encoding"], "rgbe");
    assert_eq!(
        report["lightmap"]["rgbe_files"][0].as_str(),
        Some("lightmap_00_rgbe.png")
    );
    let png = image::open(dir.join("lightmap_00.png")).unwrap();
    let twin = image::open(dir.join("lightmap_00_rgbe.png")).unwrap();
    assert_eq!(png.color(), image::ColorType::Rgb8);
    assert_eq!(twin.color(), image::ColorType::Rgba8);
    assert_eq!((png.width(), png.height()), (twin.width(), twin.height()));
    assert_eq!(
        gltf["extensionsUsed"],
        serde_json::json!(["LUMATLAS_texture_rgbe", "MOZ_lightmap"])
    );
    let texture = &gltf["textures"][materials[0]["extensions"]["MOZ_lightmap"]["index"]
        .as_u64()
        .unwrap() as usize];
    let twin_image = texture["extensions"]["LUMATLAS_texture_rgbe"]["source"]
        .as_u64()
        .unwrap() as usize;
    assert!(gltf["images"][twin_image]["uri"]
        .as_str()
        .unwrap()
        .ends_with("_rgbe.png"));
}

#[test]
fn lightmap_linear_writes_no_twin_and_hdr_adds_lightmap_exr_in_lux() {
    let options = [
        "--gltf-mode",
        "lightmap",
        "--lightmap-encoding",
        "linear",
        "--hdr",
    ];
    let (dir, report) = bake_ok("cornell", "cornell-lightmap-linear", &options);
    assert_eq!(report["lightmap"]["encoding"], "linear");
    assert_eq!(report["lightmap"]["rgbe_files"], serde_json::json!([]));
    assert!(!dir.join("lightmap_00_rgbe.png").exists());
    let gltf = read_json(&dir.join("scene.gltf"));
    assert_eq!(gltf["extensionsUsed"], serde_json::json!(["MOZ_lightmap"]));
    let png = image::open(dir.join("lightmap_00.png")).unwrap();
    let scale = report["lightmap"]["scale_lux"].as_f64().unwrap() as f32;
    let exr = exr::prelude::read_first_rgba_layer_from_file(
        dir.join("lightmap_00.exr"),
        |size, _| (size, vec![[0.0f32; 3]; size.area()]),
        |(size, texels), position, (r, g, b, _): (f32, f32, f32, f32)| {
            texels[position.y() * size.width() + position.x()] = [r, g, b];
        },
    )
    .unwrap();
    let (size, texels) = &exr.layer_data.channel_data.pixels;
    let png = png.to_rgb8();
    assert_eq!(
        (size.width() as u32, size.height() as u32),
        png.dimensions()
    );
    let brightest = texels.iter().map(|t| t[0]).fold(0.0f32, f32::max);
    assert!(brightest >= scale, "{brightest} < {scale}");
    for (e, p) in texels.iter().zip(png.pixels()).step_by(97) {
        let byte = (e[1] / scale * 255.0).round().clamp(0.0, 255.0) as u8;
        assert_eq!(byte, p.0[1]);
    }
    let files = files_of(&report);
    assert!(files.contains(&"lightmap_00.exr") && files.contains(&"atlas_00.exr"));
}

#[test]
fn the_input_folder_is_refused_as_output() {
    let dir = temp("own-folder");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(repo("samples/cornell.glb"), dir.join("scene.glb")).unwrap();
    let out = lumatlas(&[
        "bake",
        dir.join("scene.glb").to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--glb",
    ]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8(out.stderr)
        .unwrap()
        .contains("is the input's folder"));
    assert_eq!(
        std::fs::read(dir.join("scene.glb")).unwrap(),
        std::fs::read(repo("samples/cornell.glb")).unwrap()
    );
}

/// Runs `lumatlas bake ROOM -o DIR ARGS…` with `env`, for the manners tests.
fn bake_room(folder: &str, args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let dir = temp(folder);
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_lumatlas"));
    command
        .args(["bake", repo("samples/room.glb").to_str().unwrap(), "-o"])
        .arg(&dir)
        .arg("--force")
        .args(args);
    for (k, v) in env {
        command.env(k, v);
    }
    command.output().expect("runs")
}

#[test]
fn xatlas_charts_report_their_progress_in_percent() {
    let out = bake_room(
        "xatlas-progress",
        &[
            "--charts",
            "xatlas",
            "--atlases",
            "2",
            "--atlas-size",
            "512",
        ],
        &[("LUMATLAS_PROGRESS_S", "0")],
    );
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "{stderr}");
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("charts (xatlas's charts): "))
        .collect();
    assert!(lines.len() > 2, "{stderr}");
    assert!(lines.iter().all(|l| l.contains(" % (")), "{stderr}");
}

#[test]
fn every_command_line_error_is_one_line_with_exit_2() {
    // Clap's own errors (malformed values, unknown options, a missing -o) and ours (values out
    // of range, negative numbers taken as values and then judged) read alike.
    let cases: &[(&[&str], &str)] = &[
        (&["--white", "0"], "--white"),
        (&["--white=-5"], "\"-5\" is neither"),
        (&["--white", "nan"], "--white"),
        (
            &["--texel", "0"],
            "--texel must be a positive number of metres",
        ),
        (
            &["--texel", "-1"],
            "--texel must be a positive number of metres",
        ),
        (&["--atlases", "0"], "--atlases must be at least 1"),
        (&["--atlases", "-1"], "--atlases"),
        (
            &["--atlas-size", "1000"],
            "--atlas-size must be a power of two",
        ),
        (
            &["--normal-angle", "0"],
            "more than 0 and less than 90 degrees",
        ),
        (
            &["--normal-angle", "90"],
            "more than 0 and less than 90 degrees",
        ),
        (
            &["--illuminance-scale", "0"],
            "\"0\" is not a positive number",
        ),
        (
            &["--illuminance-scale", "-3"],
            "\"-3\" is not a positive number",
        ),
        (&["--bogus"], "unexpected argument '--bogus'"),
        (&["-v", "-q"], "cannot be used with"),
    ];
    for (args, says) in cases {
        let out = bake_room("manners", args, &[]);
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("lumatlas: error: "),
            "{args:?}: {stderr}"
        );
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!stderr.contains("use '-- "), "{args:?}: {stderr}");
    }
    let out = lumatlas(&["bake", repo("samples/room.glb").to_str().unwrap()]);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr.trim_end(),
        "lumatlas: error: the following required arguments were not provided: --output <OUTPUT>"
    );
}

#[test]
fn a_closed_pipe_ends_quietly() {
    // The reading end is closed before inspect writes (it reads the room first).
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_lumatlas"))
        .args(["inspect", repo("samples/room.glb").to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_bake_says_one_line_quietly_nothing_and_warns_when_poor() {
    // Off a terminal and with no progress line due (the interval is a day), a bake prints one
    // line, its summary, on standard output.
    let out = bake_room("summary", &[], &[("LUMATLAS_PROGRESS_S", "86400")]);
    let (stdout, stderr) = (
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    );
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    for part in [
        "atlases (",
        "scene.wrl",
        "scene.gltf",
        "report.json",
        "PSNR",
        " dB (",
    ] {
        assert!(stdout.contains(part), "{part:?} not in {stdout}");
    }
    // Progress lines every 0 s: one per chart of each long stage, with its counts.
    let out = bake_room("progress", &[], &[("LUMATLAS_PROGRESS_S", "0")]);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "{stderr}");
    for stage in ["chart textures: ", "bake: "] {
        let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with(stage)).collect();
        assert!(lines.len() > 10, "{stage}: {stderr}");
        assert!(lines.iter().all(|l| l.contains(" charts (")), "{stderr}");
    }
    // The charts stage counts the vertices it welds, then the triangles its charts take.
    for unit in [" vertices welded (", " triangles grown ("] {
        assert!(
            stderr
                .lines()
                .any(|l| l.starts_with("charts: ") && l.contains(unit)),
            "{unit}: {stderr}"
        );
    }
    // -q: nothing at all, even with progress lines due.
    let out = bake_room("quiet", &["-q"], &[("LUMATLAS_PROGRESS_S", "0")]);
    assert!(out.status.success());
    assert!(out.stdout.is_empty() && out.stderr.is_empty());
    // 100 m texels, none finer: a bake that succeeds but shows badly warns (unless -q).
    // (--texel alone is now an upper bound: the charts' mesh spacing sets stage 2's texel.)
    let out = bake_room("poor", &["--texel", "100", "--finest-texel", "100"], &[]);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("lumatlas: warning: poor bake: PSNR"),
        "{stderr}"
    );
    // 20 cm texels, none finer, and no texture to refine for: 34.7 dB, but every atlas is
    // coarse (without --finest-texel the allocation refines the 20 cm stage-2 texels, whose
    // own error it now measures: 53.9 dB).
    let out = bake_room(
        "coarse",
        &[
            "--texel",
            "0.2",
            "--finest-texel",
            "0.2",
            "--quantity",
            "illuminance",
        ],
        &[],
    );
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("poor bake: PSNR"), "{stderr}");
    assert!(
        stderr.contains("every atlas average coarser than 10 cm"),
        "{stderr}"
    );
    let out = bake_room(
        "poor-quiet",
        &["--texel", "100", "--finest-texel", "100", "-q"],
        &[],
    );
    assert!(out.stderr.is_empty() && out.stdout.is_empty());
    // -v: a line per stage, none of them reads like an error.
    let out = bake_room("verbose", &["-v"], &[]);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.lines().any(|l| l.starts_with("measured: PSNR")),
        "{stderr}"
    );
    assert!(!stderr.contains("error:"), "{stderr}");
    assert!(
        !stderr.contains("1 charts") && !stderr.contains("1 atlases"),
        "{stderr}"
    );
}

#[test]
fn help_says_what_each_option_does() {
    let out = lumatlas(&["bake", "--help"]);
    let help = String::from_utf8(out.stdout).unwrap();
    assert!(out.status.success());
    assert!(!help.contains("later:"), "{help}");
    for says in [
        "report.json",
        "scene.wrl",
        "a budget",
        "Print nothing but errors",
    ] {
        assert!(help.contains(says), "{says:?} not in {help}");
    }
}

#[test]
fn sample_writes_gltf_and_bin_when_asked_and_checks_its_output_first() {
    let gltf = temp("sample-split/cornell.gltf");
    std::fs::create_dir_all(gltf.parent().unwrap()).unwrap();
    let out = lumatlas(&["sample", "cornell", "-o", gltf.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = read_json(&gltf);
    assert_eq!(json["buffers"][0]["uri"], "cornell.bin");
    let bin = std::fs::metadata(gltf.with_file_name("cornell.bin")).unwrap();
    assert_eq!(Some(bin.len()), json["buffers"][0]["byteLength"].as_u64());
    // The same scene as the GLB: inspect reads both alike.
    let glb = temp("sample-split/cornell.glb");
    assert!(
        lumatlas(&["sample", "cornell", "-o", glb.to_str().unwrap()])
            .status
            .success()
    );
    let summary = |path: &Path| {
        let text =
            String::from_utf8(lumatlas(&["inspect", path.to_str().unwrap()]).stdout).unwrap();
        text.lines().skip(1).collect::<Vec<_>>().join("\n")
    };
    assert_eq!(summary(&gltf), summary(&glb));
    // An unwritable output fails before the 3M cabin is generated (about 40 s).
    let start = std::time::Instant::now();
    let out = lumatlas(&[
        "sample",
        "cabin",
        "--triangles",
        "3000000",
        "-o",
        "/nonexistent-folder/cabin.glb",
    ]);
    assert_eq!(out.status.code(), Some(3));
    assert!(
        start.elapsed().as_secs_f64() < 10.0,
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn a_bake_writes_report_html_with_its_pictures_unless_asked_not_to() {
    let (dir, report) = bake_ok("room", "html", &[]);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let psnr = format!("{:.1} dB", report["error"]["psnr"].as_f64().unwrap());
    assert!(html.contains(&psnr), "{psnr} not in report.html");
    // The room's output lies on its own charts: nothing is seen in front of another part.
    let geometric = &report["error"]["geometric"];
    assert_eq!(geometric["points"].as_u64(), Some(0), "{geometric}");
    assert_eq!(geometric["share"].as_f64(), Some(0.0), "{geometric}");
    let atlases = report["atlases"].as_array().unwrap();
    // Every picture it shows is there and listed in report.json, one pair per atlas: the
    // thumbnail (at most 512 px) and the heat map (128 cells along the longer side).
    let shown: Vec<&str> = html
        .split("src=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .collect();
    let worst_shown = shown
        .iter()
        .filter(|s| s.starts_with("report_worst_"))
        .count();
    assert_eq!(shown.len() - worst_shown, 2 * atlases.len(), "{shown:?}");
    let files = files_of(&report);
    for (i, a) in atlases.iter().enumerate() {
        let thumbnail = format!("report_atlas_{i:02}.png");
        let heat = format!("report_error_{i:02}.png");
        assert!(shown.contains(&thumbnail.as_str()) && shown.contains(&heat.as_str()));
        assert!(files.contains(&thumbnail.as_str()) && files.contains(&heat.as_str()));
        let t = image::open(dir.join(&thumbnail)).unwrap();
        let longer = a["width"]
            .as_u64()
            .unwrap()
            .max(a["height"].as_u64().unwrap());
        assert_eq!(t.width().max(t.height()) as u64, longer.min(512));
        let h = image::open(dir.join(&heat)).unwrap();
        assert_eq!(h.width().max(h.height()), 128);
    }
    assert!(files.contains(&"report.html"));
    // The options: every setting, as the library holds them (the defaults here).
    assert!(
        html.contains("AtlasSettings { atlases: 16, atlas_size: 2048, padding: 2"),
        "no options in report.html"
    );
    // The live view offers the VRML97 and the glTF scene the bake wrote, in that order.
    let scenes = html
        .split("data-scenes=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .expect("the live view's scene list");
    let scenes: serde_json::Value = serde_json::from_str(&scenes.replace("&quot;", "\"")).unwrap();
    let offered: Vec<&str> = scenes
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["file"].as_str().unwrap())
        .collect();
    assert_eq!(offered, ["scene.wrl", "scene.gltf"]);
    // The worst charts: as written beside the reference at the same texels. Halves that show
    // different texels (a wrong offset, transposition or atlas) differ in their mean colour.
    let worst = report["error"]["worst_charts"].as_array().unwrap();
    assert!(!worst.is_empty());
    for k in 0..worst.len() {
        let name = format!("report_worst_{k}.png");
        assert!(shown.contains(&name.as_str()), "{name} not shown");
        assert!(files.contains(&name.as_str()), "{name}");
        let picture = image::open(dir.join(&name)).unwrap().to_rgb8();
        let (w, h) = picture.dimensions();
        let half = |from: u32| {
            let mut sum = [0.0f64; 3];
            for y in 0..h {
                for x in from..from + w / 2 - 1 {
                    let p = picture.get_pixel(x, y);
                    (0..3).for_each(|c| sum[c] += p[c] as f64);
                }
            }
            sum.map(|s| s / ((w / 2 - 1) * h) as f64)
        };
        let (written, reference) = (half(0), half(w - w / 2 + 1));
        for c in 0..3 {
            assert!(
                (written[c] - reference[c]).abs() < 3.0,
                "{name}: {written:?} against {reference:?}"
            );
        }
    }
    let (dir, report) = bake_ok("room", "no-html", &["--no-html"]);
    assert!(!dir.join("report.html").exists());
    assert!(files_of(&report).iter().all(|f| !f.starts_with("report_")));
}

#[test]
fn report_json_names_the_extensions_a_bake_ignored_even_when_quiet() {
    // The quad with a texture transform (read) and a light (ignored: the illuminance is baked).
    let dir = temp("ignored");
    std::fs::create_dir_all(&dir).unwrap();
    for file in ["quad_external.bin", "checker.png"] {
        std::fs::copy(repo(&format!("tests/data/{file}")), dir.join(file)).unwrap();
    }
    let mut json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(repo("tests/data/quad_external.gltf")).unwrap())
            .unwrap();
    json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
        serde_json::json!({"KHR_texture_transform": {"scale": [2.0, 2.0]}});
    json["extensionsUsed"] = serde_json::json!(["KHR_texture_transform", "KHR_lights_punctual"]);
    let input = dir.join("quad.gltf");
    std::fs::write(&input, serde_json::to_vec(&json).unwrap()).unwrap();
    let out_dir = dir.join("out");
    let out = lumatlas(&[
        "bake",
        input.to_str().unwrap(),
        "-o",
        out_dir.to_str().unwrap(),
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(
        report["warnings"]["ignored_extensions"],
        serde_json::json!(["KHR_lights_punctual"]),
        "{}",
        report["warnings"]
    );
    // report.html shows them too.
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert!(
        html.contains("ignored_extensions: KHR_lights_punctual"),
        "no ignored extensions in report.html"
    );
}
