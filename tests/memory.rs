//! The memory limit (issue 10, "limits are checked before anything is allocated"): a small
//! file that declares more than the machine holds is refused from its counts and image
//! headers, with exit 5 and the numbers, before anything is read or decoded.

mod common;

use std::path::{Path, PathBuf};

use common::{lumatlas, repo};
use lumatlas::scene::{load, LoadOptions, MemoryLimit};
use lumatlas::{ErrorKind, LoadError};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lumatlas_memory_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// CRC-32 (ISO 3309, as PNG uses), bit by bit: the test needs a few chunks only.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A PNG whose header says `side`² RGBA pixels, followed by a few bytes of image data: a few
/// hundred bytes that decode to `4 · side²` bytes (the decoder would fail only after
/// allocating them).
fn png_header(side: u32) -> Vec<u8> {
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        c.extend_from_slice(kind);
        c.extend_from_slice(data);
        let crc = crc32(&c[4..]);
        c.extend_from_slice(&crc.to_be_bytes());
        c
    };
    let mut ihdr = side.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&side.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    png.extend(chunk(b"IDAT", &[0x78, 0x9c, 0x63, 0, 0, 0, 1, 0, 1]));
    png.extend(chunk(b"IEND", &[]));
    png
}

/// The reference quad (1 m², lit) textured with `texture.png`, as `quad.gltf` + `quad.bin`.
fn textured_quad(dir: &Path, png: &[u8]) -> PathBuf {
    let mut bin = Vec::new();
    let floats: [f32; 24] = [
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, // POSITION
        0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, // TEXCOORD_0
        100.0, 100.0, 100.0, 100.0, // _ILLUMINANCE
    ];
    for f in floats {
        bin.extend_from_slice(&f.to_le_bytes());
    }
    for i in [0u16, 2, 1, 0, 3, 2] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    std::fs::write(dir.join("quad.bin"), &bin).unwrap();
    std::fs::write(dir.join("texture.png"), png).unwrap();
    let gltf = serde_json::json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{
            "attributes": { "POSITION": 0, "TEXCOORD_0": 1, "_ILLUMINANCE": 2 },
            "indices": 3,
            "material": 0
        }] }],
        "materials": [{ "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }],
        "textures": [{ "source": 0 }],
        "images": [{ "uri": "texture.png" }],
        "buffers": [{ "uri": "quad.bin", "byteLength": bin.len() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 48, "byteLength": 32 },
            { "buffer": 0, "byteOffset": 80, "byteLength": 16 },
            { "buffer": 0, "byteOffset": 96, "byteLength": 12 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [0.0, 0.0, 0.0], "max": [1.0, 0.0, 1.0] },
            { "bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2" },
            { "bufferView": 2, "componentType": 5126, "count": 4, "type": "SCALAR" },
            { "bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR" }
        ]
    });
    let path = dir.join("quad.gltf");
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    path
}

/// A 60,000² texture header (14.4 GB as RGBA, 72 GB by the estimate) in a 300-byte file.
#[test]
fn a_texture_larger_than_memory_is_refused_from_its_header() {
    let dir = temp("png_bomb");
    let input = textured_quad(&dir, &png_header(60_000));
    let out = lumatlas(&[
        "bake",
        input.to_str().unwrap(),
        "-o",
        dir.join("out").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(5), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("lumatlas: error: ")
            && stderr.contains("3600000000 texture pixels")
            && stderr.contains("available"),
        "{stderr}"
    );
    assert!(!dir.join("out").exists());
    // The same header at a size that fits is decoded, and its broken data then reported.
    let input = textured_quad(&dir, &png_header(64));
    let error = load(&input, &limit(u64::MAX)).unwrap_err();
    assert!(matches!(error, LoadError::ImageDecode { .. }), "{error}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn limit(available: u64) -> LoadOptions {
    LoadOptions {
        memory: Some(MemoryLimit {
            available,
            reserved: 0,
        }),
        ..LoadOptions::default()
    }
}

/// The geometry is counted after instancing, before it is read; the textures from their
/// headers, before they are decoded.
#[test]
fn a_scene_larger_than_the_limit_is_refused_with_its_counts() {
    let room = repo("samples/room.glb");
    let scene = load(&room, &LoadOptions::default()).unwrap();
    let pixels: u64 = scene
        .textures
        .iter()
        .map(|t| t.image.width() as u64 * t.image.height() as u64)
        .sum();
    let too_large = |available: u64| match load(&room, &limit(available)) {
        Err(LoadError::TooLarge {
            triangles,
            texture_pixels,
            needed,
            ..
        }) => Some((triangles, texture_pixels, needed)),
        Err(e) => panic!("{e}"),
        Ok(_) => None,
    };
    // 1 MB holds not even the geometry: refused before the textures are looked at.
    let (triangles, none, geometry) = too_large(1_000_000).unwrap();
    assert!(triangles >= scene.triangles.len() as u64);
    assert_eq!(none, 0);
    assert_eq!(
        load(&room, &limit(1_000_000)).unwrap_err().kind(),
        ErrorKind::Unsupported
    );
    // Enough for the geometry: refused at the textures' headers, which hold the room's pixels.
    let (_, counted, needed) = too_large(geometry).unwrap();
    assert_eq!(counted, pixels);
    assert!(needed > geometry);
    // Its whole estimate is enough.
    assert_eq!(too_large(needed), None);
}
