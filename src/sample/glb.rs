//! Writes a sample scene as a self-contained GLB: one node and mesh per object, one primitive
//! per material, textures as PNG in buffer views, illuminance in `_ILLUMINANCE` (FLOAT VEC3).

use glam::{Mat3, Quat, Vec2, Vec3};
use serde_json::{json, Value};

pub struct GlbMaterial {
    pub name: String,
    /// Linear RGBA.
    pub base_color: [f32; 4],
    /// PNG bytes of the base colour texture, sampled with REPEAT wrapping.
    pub texture_png: Option<Vec<u8>>,
    pub double_sided: bool,
}

pub struct GlbPrimitive {
    pub material: usize,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// Present exactly when the material has a texture.
    pub tex_coords: Option<Vec<Vec2>>,
    pub illuminance: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

pub struct GlbMesh {
    pub name: String,
    pub primitives: Vec<GlbPrimitive>,
}

/// A perspective camera at `eye` looking at `target`.
pub struct GlbCamera {
    pub eye: Vec3,
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub yfov: f32,
}

#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        let mut view =
            json!({ "buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.data.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    fn floats(&mut self, values: &[f32], count: usize, kind: &str, bounds: bool) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(34962));
        let mut accessor =
            json!({ "bufferView": view, "componentType": 5126, "count": count, "type": kind });
        if bounds {
            let n = values.len() / count;
            let mut min = vec![f32::INFINITY; n];
            let mut max = vec![f32::NEG_INFINITY; n];
            for chunk in values.chunks_exact(n) {
                for k in 0..n {
                    min[k] = min[k].min(chunk[k]);
                    max[k] = max[k].max(chunk[k]);
                }
            }
            accessor["min"] = json!(min);
            accessor["max"] = json!(max);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    fn indices(&mut self, triangles: &[[u32; 3]], vertices: usize) -> usize {
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let (bytes, component): (Vec<u8>, u32) = if vertices <= u16::MAX as usize {
            (
                flat.iter()
                    .flat_map(|&i| (i as u16).to_le_bytes())
                    .collect(),
                5123,
            )
        } else {
            (flat.iter().flat_map(|&i| i.to_le_bytes()).collect(), 5125)
        };
        let view = self.view(&bytes, Some(34963));
        self.accessors.push(json!({ "bufferView": view, "componentType": component, "count": flat.len(), "type": "SCALAR" }));
        self.accessors.len() - 1
    }
}

fn flat3(v: &[Vec3]) -> Vec<f32> {
    v.iter().flat_map(|p| p.to_array()).collect()
}

/// Encodes the scene as GLB bytes.
pub fn encode(
    materials: &[GlbMaterial],
    meshes: &[GlbMesh],
    camera: &GlbCamera,
    generator: &str,
) -> Vec<u8> {
    let mut bin = Bin::default();
    let mut images = Vec::new();
    let mut textures = Vec::new();
    let json_materials: Vec<Value> = materials
        .iter()
        .map(|m| {
            let mut pbr = json!({ "baseColorFactor": m.base_color, "metallicFactor": 0.0, "roughnessFactor": 1.0 });
            if let Some(png) = &m.texture_png {
                let view = bin.view(png, None);
                images.push(json!({ "bufferView": view, "mimeType": "image/png" }));
                textures.push(json!({ "sampler": 0, "source": images.len() - 1 }));
                pbr["baseColorTexture"] = json!({ "index": textures.len() - 1 });
            }
            json!({ "name": m.name, "pbrMetallicRoughness": pbr, "doubleSided": m.double_sided })
        })
        .collect();
    let json_meshes: Vec<Value> = meshes
        .iter()
        .map(|mesh| {
            let primitives: Vec<Value> = mesh
                .primitives
                .iter()
                .map(|p| {
                    let n = p.positions.len();
                    let mut attributes = json!({
                        "POSITION": bin.floats(&flat3(&p.positions), n, "VEC3", true),
                        "NORMAL": bin.floats(&flat3(&p.normals), n, "VEC3", false),
                        "_ILLUMINANCE": bin.floats(&flat3(&p.illuminance), n, "VEC3", false),
                    });
                    if let Some(uv) = &p.tex_coords {
                        let flat: Vec<f32> = uv.iter().flat_map(|t| t.to_array()).collect();
                        attributes["TEXCOORD_0"] = json!(bin.floats(&flat, n, "VEC2", false));
                    }
                    json!({ "attributes": attributes, "indices": bin.indices(&p.triangles, n), "material": p.material, "mode": 4 })
                })
                .collect();
            json!({ "name": mesh.name, "primitives": primitives })
        })
        .collect();
    let mut nodes: Vec<Value> = meshes
        .iter()
        .enumerate()
        .map(|(i, m)| json!({ "name": m.name, "mesh": i }))
        .collect();
    nodes.push(camera_node(camera));
    let mut root = json!({
        "asset": { "version": "2.0", "generator": generator },
        "scene": 0,
        "scenes": [{ "nodes": (0..nodes.len()).collect::<Vec<_>>() }],
        "nodes": nodes,
        "cameras": [{ "type": "perspective", "perspective": { "yfov": camera.yfov, "znear": 0.05, "zfar": 500.0, "aspectRatio": 1.5 } }],
        "meshes": json_meshes,
        "materials": json_materials,
        "accessors": bin.accessors,
        "bufferViews": bin.views,
        "buffers": [{ "byteLength": bin.data.len() }],
    });
    if !images.is_empty() {
        root["images"] = json!(images);
        root["textures"] = json!(textures);
        root["samplers"] =
            json!([{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }]);
    }
    crate::write::glb_bytes(
        &serde_json::to_vec(&root).expect("JSON values serialise"),
        bin.data,
    )
}

fn camera_node(camera: &GlbCamera) -> Value {
    // glTF cameras look down −Z with +Y up.
    let back = (camera.eye - camera.target).normalize();
    let right = Vec3::Y.cross(back).normalize();
    let up = back.cross(right);
    let q = Quat::from_mat3(&Mat3::from_cols(right, up, back)).normalize();
    json!({ "name": "Camera", "camera": 0, "translation": camera.eye.to_array(), "rotation": q.to_array() })
}
