//! `--texture-format ktx2-uastc|ktx2-etc1s`: the KTX2 atlases as written, checked against the
//! rules of the KTX 2.0 specification and of glTF's KHR_texture_basisu that the Khronos
//! validator (`ktx validate --gltf-basisu`) applies to such files (no registry packages that
//! validator, so its rules are written out here), then read back by the transcoder; the glTF
//! that names them; the report's GPU memory and error after transcoding.

use std::path::{Path, PathBuf};

mod common;
use common::{lumatlas, repo};

fn bake(format: &str, extra: &[&str]) -> (PathBuf, serde_json::Value) {
    // One folder per test's bake (the tests run in parallel).
    let name = format!("{format}{}", extra.join(""));
    let dir = std::env::temp_dir().join(format!("lumatlas-ktx2-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let input = repo("samples/cornell.glb");
    let mut args = vec![
        "bake",
        input.to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--no-html",
        "--texture-format",
        format,
    ];
    args.extend_from_slice(extra);
    let out = lumatlas(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    (dir, report)
}

fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}

fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}

/// The KTX 2.0 / KHR_texture_basisu rules our files must keep, as `ktx validate
/// --gltf-basisu` checks them; `etc1s` says which codec. Returns the level count.
fn check_ktx2(file: &[u8], etc1s: bool) -> Result<u32, String> {
    const ID: [u8; 12] = [
        0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
    ];
    let fail = |what: &str| Err(what.to_string());
    if file.len() < 80 || file[..12] != ID {
        return fail("not a KTX2 file");
    }
    let (vk_format, type_size) = (u32_at(file, 12), u32_at(file, 16));
    let (w, h, depth, layers, faces) = (
        u32_at(file, 20),
        u32_at(file, 24),
        u32_at(file, 28),
        u32_at(file, 32),
        u32_at(file, 36),
    );
    let (levels, scheme) = (u32_at(file, 40), u32_at(file, 44));
    if vk_format != 0 || type_size != 1 {
        return fail("a Basis Universal file has vkFormat UNDEFINED and typeSize 1");
    }
    if w == 0 || h == 0 || w % 4 != 0 || h % 4 != 0 {
        return Err(format!(
            "KHR_texture_basisu needs sides multiple of 4: {w}x{h}"
        ));
    }
    if depth != 0 || layers != 0 || faces != 1 {
        return fail("not one 2D image");
    }
    let full = 32 - w.max(h).leading_zeros();
    if levels != full {
        return Err(format!("{levels} levels, the full chain has {full}"));
    }
    match (etc1s, scheme) {
        (true, 1) | (false, 0) | (false, 2) => {}
        _ => return Err(format!("supercompression {scheme} for etc1s = {etc1s}")),
    }
    // The index.
    let index_end = 80 + 24 * levels as usize;
    let (dfd_at, dfd_len) = (u32_at(file, 48) as usize, u32_at(file, 52) as usize);
    let (kvd_at, kvd_len) = (u32_at(file, 56) as usize, u32_at(file, 60) as usize);
    let (sgd_at, sgd_len) = (u64_at(file, 64) as usize, u64_at(file, 72) as usize);
    if dfd_at != index_end || dfd_at + dfd_len > file.len() {
        return fail("the DFD does not follow the level index");
    }
    // The data format descriptor: one basic block, one sample.
    let dfd = &file[dfd_at..dfd_at + dfd_len];
    if u32_at(dfd, 0) as usize != dfd_len || dfd_len != 44 {
        return fail("dfdTotalSize");
    }
    if u32_at(dfd, 4) != 0 || u32_at(dfd, 8) != 2 | (40 << 16) {
        return fail("not a basic descriptor block of version 2 with one sample");
    }
    let (model, primaries, transfer) = (dfd[12], dfd[13], dfd[14]);
    if model != if etc1s { 163 } else { 166 } {
        return Err(format!("colour model {model}"));
    }
    // KHR_texture_basisu: BT.709 with sRGB, or unspecified with linear.
    if !matches!((primaries, transfer), (1, 2) | (0, 1)) {
        return Err(format!("primaries {primaries} with transfer {transfer}"));
    }
    if dfd[16..20] != [3, 3, 0, 0] {
        return fail("texel blocks are not 4x4");
    }
    // The key/value data: sorted keys, each entry padded to 4, a KTXwriter.
    if kvd_at != dfd_at + dfd_len || kvd_at + kvd_len > file.len() {
        return fail("the key/value data does not follow the DFD");
    }
    let (mut at, mut keys) = (kvd_at, Vec::new());
    while at < kvd_at + kvd_len {
        let n = u32_at(file, at) as usize;
        let entry = &file[at + 4..at + 4 + n];
        let key_end = entry
            .iter()
            .position(|&b| b == 0)
            .ok_or("a key without NUL")?;
        keys.push(String::from_utf8_lossy(&entry[..key_end]).to_string());
        at += (4 + n).div_ceil(4) * 4;
    }
    if !keys.windows(2).all(|k| k[0] < k[1]) || !keys.iter().any(|k| k == "KTXwriter") {
        return Err(format!("keys {keys:?}"));
    }
    // Global data: BasisLZ's codebooks for ETC1S, none for UASTC.
    let data_start = if etc1s {
        if sgd_len < 20 + 20 * levels as usize || sgd_at % 8 != 0 || sgd_at < kvd_at + kvd_len {
            return fail("BasisLZ global data");
        }
        let (endpoints, selectors, tables) = (
            u32_at(file, sgd_at + 4) as usize,
            u32_at(file, sgd_at + 8) as usize,
            u32_at(file, sgd_at + 12) as usize,
        );
        let extended = u32_at(file, sgd_at + 16) as usize;
        if sgd_len != 20 + 20 * levels as usize + endpoints + selectors + tables + extended {
            return fail("BasisLZ global data length");
        }
        sgd_at + sgd_len
    } else {
        if sgd_at != 0 || sgd_len != 0 {
            return fail("UASTC has no global data");
        }
        kvd_at + kvd_len
    };
    // Levels: inside the file, after the metadata, smallest first; UASTC's uncompressed
    // lengths are its 16-byte blocks.
    let mut previous_at = usize::MAX;
    for level in 0..levels as usize {
        let o = 80 + 24 * level;
        let (at, len, raw) = (
            u64_at(file, o) as usize,
            u64_at(file, o + 8) as usize,
            u64_at(file, o + 16) as usize,
        );
        if at < data_start || at + len > file.len() || len == 0 {
            return Err(format!("level {level} lies outside the level data"));
        }
        if level > 0 && at + len > previous_at {
            return Err(format!(
                "level {level} is not stored before level {}",
                level - 1
            ));
        }
        previous_at = at;
        let (lw, lh) = ((w >> level).max(1), (h >> level).max(1));
        let blocks = lw.div_ceil(4) as usize * lh.div_ceil(4) as usize;
        let want = if etc1s { 0 } else { 16 * blocks };
        if raw != want {
            return Err(format!(
                "level {level}: uncompressedByteLength {raw}, want {want}"
            ));
        }
        if scheme == 0 && at % 16 != 0 {
            return Err(format!("level {level} is not aligned to 16 bytes"));
        }
    }
    Ok(levels)
}

/// The glTF's atlas textures: each names the KTX2 file through KHR_texture_basisu and its PNG
/// as `source`; the extension is used, not required.
fn check_gltf(dir: &Path) -> Vec<String> {
    let gltf: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("scene.gltf")).unwrap()).unwrap();
    let used: Vec<&str> = gltf["extensionsUsed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    assert!(used.contains(&"KHR_texture_basisu"), "{used:?}");
    assert!(gltf.get("extensionsRequired").is_none());
    let images = gltf["images"].as_array().unwrap();
    let mut files = Vec::new();
    for texture in gltf["textures"].as_array().unwrap() {
        let png = &images[texture["source"].as_u64().unwrap() as usize];
        let ktx2 = &images[texture["extensions"]["KHR_texture_basisu"]["source"]
            .as_u64()
            .unwrap() as usize];
        assert_eq!(ktx2["mimeType"], "image/ktx2");
        let (png, ktx2) = (png["uri"].as_str().unwrap(), ktx2["uri"].as_str().unwrap());
        assert!(png.ends_with(".png") && ktx2 == png.replace(".png", ".ktx2"));
        let sampler = &gltf["samplers"][texture["sampler"].as_u64().unwrap() as usize];
        assert_eq!(
            sampler["minFilter"], 9987,
            "LINEAR_MIPMAP_LINEAR: use the file's chain"
        );
        files.push(ktx2.to_string());
    }
    assert!(!files.is_empty());
    files
}

#[test]
fn ktx2_atlases_keep_the_rules_and_read_back_near_their_pngs() {
    for (format, etc1s, min_psnr) in [("ktx2-uastc", false, 45.0), ("ktx2-etc1s", true, 30.0)] {
        let (dir, report) = bake(format, &[]);
        for file in check_gltf(&dir) {
            let bytes = std::fs::read(dir.join(&file)).unwrap();
            let levels = check_ktx2(&bytes, etc1s).unwrap_or_else(|e| panic!("{file}: {e}"));
            let png = image::open(dir.join(file.replace(".ktx2", ".png")))
                .unwrap()
                .to_rgb8();
            let back = lumatlas::gpu_texture::transcode_bc7(&bytes, levels as usize).unwrap();
            assert_eq!(back.len(), levels as usize);
            assert_eq!(back[0].dimensions(), png.dimensions());
            assert_eq!(back.last().unwrap().dimensions(), (1, 1));
            // Level 0 is the PNG's texels, block-compressed.
            let mse = (png.as_raw().iter().zip(back[0].as_raw()))
                .map(|(&a, &b)| (a as f64 - b as f64).powi(2))
                .sum::<f64>()
                / png.as_raw().len() as f64;
            let psnr = 10.0 * (255.0f64.powi(2) / mse.max(1e-9)).log10();
            assert!(
                psnr > min_psnr,
                "{format} {file}: {psnr:.1} dB against the PNG"
            );
        }
        let memory = &report["gpu_memory"];
        assert_eq!(memory["format"], format);
        assert_eq!(memory["shipped_as"], "bc7");
        let ratio =
            memory["rgba8_bytes"].as_f64().unwrap() / memory["shipped_bytes"].as_f64().unwrap();
        assert!((3.99..=4.0).contains(&ratio), "{ratio}");
        let error = &report["error"];
        let transcoded = &error["transcoded"];
        assert_eq!(transcoded["target"], "bc7");
        let (png, ktx2) = (
            error["psnr"].as_f64().unwrap(),
            transcoded["psnr_db"].as_f64().unwrap(),
        );
        assert!(
            ktx2 > min_psnr && ktx2 < png + 0.1,
            "{format}: {ktx2} against {png}"
        );
        assert_eq!(transcoded["mip_levels"].as_array().unwrap().len(), 4);
    }
}

#[test]
fn a_png_bake_reports_rgba8_memory_and_no_transcoded_error() {
    let (dir, report) = bake("png", &[]);
    assert!(!dir.join("atlas_00.ktx2").exists());
    let memory = &report["gpu_memory"];
    assert_eq!(memory["shipped_as"], "rgba8");
    assert_eq!(memory["rgba8_bytes"], memory["shipped_bytes"]);
    assert!(report["error"].get("transcoded").is_none());
}

#[test]
fn ktx2_in_lightmap_mode_is_a_usage_error() {
    let input = repo("samples/cornell.glb");
    let dir = std::env::temp_dir().join(format!("lumatlas-ktx2-lm-{}", std::process::id()));
    let out = lumatlas(&[
        "bake",
        input.to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--gltf-mode",
        "lightmap",
        "--texture-format",
        "ktx2-uastc",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--texture-format"), "{stderr}");
    assert!(!dir.exists());
}

/// The checker fails on what it is there to catch.
#[test]
fn the_checker_refuses_broken_files() {
    let (dir, _) = bake("ktx2-uastc", &["--atlases", "1"]);
    let good = std::fs::read(dir.join("atlas_00.ktx2")).unwrap();
    assert!(check_ktx2(&good, false).is_ok());
    assert!(check_ktx2(&good, true).is_err(), "the wrong codec");
    let mut primaries = good.clone();
    let dfd = u32_at(&good, 48) as usize;
    primaries[dfd + 13] = 0; // sRGB transfer without BT.709
    assert!(check_ktx2(&primaries, false)
        .unwrap_err()
        .contains("primaries"));
    let mut order = good.clone();
    // Level 0's offset moved before level 1's data.
    order[80..88].copy_from_slice(&(u64_at(&good, 104)).to_le_bytes());
    assert!(check_ktx2(&order, false).is_err());
    let mut raw = good.clone();
    raw[96] ^= 1; // level 0's uncompressedByteLength
    assert!(check_ktx2(&raw, false)
        .unwrap_err()
        .contains("uncompressedByteLength"));
}
