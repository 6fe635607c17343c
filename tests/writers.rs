//! Golden-file tests of the writers on tiny scenes: one quad; two charts on two atlases, one
//! double-sided, far from the origin. A changed output fails with the new text written beside
//! the golden file (`tests/golden/NAME.new`, gitignored); `LUMATLAS_BLESS=1` makes the new
//! output the golden file.

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec2, Vec3};
use lumatlas::charts::ChartId;
use lumatlas::output::{OutputMesh, Part};
use lumatlas::AtlasId;

fn golden(name: &str, actual: &str) {
    let path: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    if std::env::var_os("LUMATLAS_BLESS").is_some() {
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let expected = std::fs::read_to_string(&path).unwrap_or_default();
    if expected != actual {
        let new = path.with_extension(format!(
            "{}.new",
            path.extension().unwrap().to_str().unwrap()
        ));
        std::fs::write(&new, actual).unwrap();
        panic!(
            "{} differs from the golden file; the new output is in {}",
            path.display(),
            new.display()
        );
    }
}

fn quad() -> OutputMesh {
    let parts = vec![Part {
        atlas: AtlasId(0),
        double_sided: false,
        material: None,
        source_uvs: Vec::new(),
        positions: vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(0.0, 0.0, -1.0),
        ],
        uvs: vec![
            Vec2::new(0.0625, 0.9375),
            Vec2::new(0.9375, 0.9375),
            Vec2::new(0.9375, 0.0625),
            Vec2::new(0.0625, 0.0625),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        triangle_charts: vec![ChartId(0); 2],
    }];
    OutputMesh {
        origin: DVec3::ZERO,
        views: lumatlas::output::views(&[], DVec3::ZERO, &parts),
        parts,
    }
}

fn two_charts() -> OutputMesh {
    let triangle = |x: f32| Part {
        atlas: AtlasId(x as u32),
        double_sided: x > 0.0,
        material: None,
        source_uvs: Vec::new(),
        positions: vec![
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(x + 0.5, 0.0, 0.0),
            Vec3::new(x, 0.5, 0.0),
        ],
        uvs: vec![
            Vec2::new(0.125, 0.875),
            Vec2::new(0.875, 0.875),
            Vec2::new(0.125, 0.125),
        ],
        triangles: vec![[0, 1, 2]],
        triangle_charts: vec![ChartId(x as u32)],
    };
    // Far from the world origin, with an input camera whose name needs escaping in VRML.
    let origin = DVec3::new(512345.125, 37.5, 6123456.25);
    let parts = vec![triangle(0.0), triangle(1.0)];
    let camera = lumatlas::scene::Camera {
        name: Some("front \"A\\B\"".to_string()),
        position: origin + DVec3::new(0.75, 0.25, 2.0),
        rotation: glam::DQuat::IDENTITY,
        yfov: 0.8,
    };
    OutputMesh {
        origin,
        views: lumatlas::output::views(&[camera], origin, &parts),
        parts,
    }
}

fn images() -> Vec<String> {
    vec!["atlas_00.png".to_string(), "atlas_01.png".to_string()]
}

fn vrml(mesh: &OutputMesh) -> String {
    let mut out = Vec::new();
    lumatlas::write::vrml::write_to(&mut out, mesh, &images()).unwrap();
    String::from_utf8(out).unwrap()
}

fn gltf(mesh: &OutputMesh, name: &str) -> String {
    let dir = std::env::temp_dir().join(format!("lumatlas-writers-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    lumatlas::write::gltf::write(
        &dir,
        mesh,
        lumatlas::write::gltf::Look::Unlit {
            atlases: &images(),
            ktx2: &[],
        },
        false,
    )
    .unwrap();
    let text = std::fs::read_to_string(dir.join("scene.gltf")).unwrap();
    let bin = std::fs::read(dir.join("scene.bin")).unwrap();
    format!(
        "{text}\n// scene.bin: {} bytes, checksum {:08x}\n",
        bin.len(),
        bin.iter().fold(0u32, |h, &b| h.rotate_left(5) ^ b as u32)
    )
}

#[test]
fn vrml_quad() {
    let text = vrml(&quad());
    // VRML's texture origin is the bottom-left: t = 1 − v.
    assert!(text.contains("0.0625000 0.0625000,"));
    assert!(!text.contains("Material"));
    golden("quad.wrl", &text);
}

#[test]
fn vrml_two_charts_on_two_atlases() {
    let text = vrml(&two_charts());
    assert!(text.contains("translation 512345.1250 37.5000 6123456.2500"));
    assert!(text.contains("url \"atlas_01.png\""));
    assert!(text.contains("solid FALSE"));
    // The input's camera comes first (the default), its name escaped; then inside and overview.
    let viewpoints: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("Viewpoint"))
        .collect();
    assert_eq!(viewpoints.len(), 3, "{text}");
    assert!(
        viewpoints[0].contains("position 512345.8750 37.7500 6123458.2500")
            && viewpoints[0].contains("description \"front \\\"A\\\\B\\\"\""),
        "{}",
        viewpoints[0]
    );
    assert!(viewpoints[1].contains("\"inside\"") && viewpoints[2].contains("\"overview\""));
    golden("two_charts.wrl", &text);
}

#[test]
fn gltf_quad() {
    golden("quad.gltf", &gltf(&quad(), "quad"));
}

#[test]
fn gltf_two_charts_on_two_atlases() {
    let text = gltf(&two_charts(), "two");
    // The origin keeps its f64 digits (f32 would round 6123456.25 to 6123456).
    assert!(text.contains("6123456.25"), "{text}");
    // Cameras in the same order, each on a node of the scene, positions in f64 too.
    let document = text.split("\n// scene.bin").next().unwrap();
    let json: serde_json::Value = serde_json::from_str(document).unwrap();
    let names: Vec<&str> = json["cameras"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["front \"A\\B\"", "inside", "overview"]);
    let first = json["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["camera"] == 0)
        .unwrap();
    assert_eq!(first["translation"][2], 6123458.25);
    golden("two_charts.gltf", &text);
}

#[test]
fn glb_holds_the_same_document_with_the_buffer_inside() {
    let dir = std::env::temp_dir().join(format!("lumatlas-writers-{}-glb", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    lumatlas::write::gltf::write(
        &dir,
        &two_charts(),
        lumatlas::write::gltf::Look::Unlit {
            atlases: &images(),
            ktx2: &[],
        },
        true,
    )
    .unwrap();
    let bytes = std::fs::read(dir.join("scene.glb")).unwrap();
    let glb = gltf::binary::Glb::from_slice(&bytes).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&glb.json).unwrap();
    assert!(json["buffers"][0].get("uri").is_none());
    assert_eq!(json["images"][1]["uri"], "atlas_01.png");
    // The BIN chunk is the buffer padded to four bytes.
    let (declared, chunk) = (
        json["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
        glb.bin.unwrap().len(),
    );
    assert!(
        declared <= chunk && chunk - declared < 4,
        "{declared} vs {chunk}"
    );
}
