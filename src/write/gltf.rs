//! The baked-texture glTF writer: `scene.gltf` + `scene.bin` (or `scene.glb` with `--glb`),
//! referencing the atlas PNGs (not copying them: the VRML output shares them).
//!
//! One mesh per output part (an atlas and a double-sidedness), POSITION and TEXCOORD_0 (atlas
//! UVs) with u16 indices where a primitive's vertex count allows, else u32; a material per part
//! with `KHR_materials_unlit` and the atlas as `baseColorTexture`, sampled linearly with
//! clamp-to-edge. Every glTF viewer then shows the baked result as it is. Positions are local;
//! each node's translation restores the scene's origin, written with full `f64` precision (the
//! `gltf-json` node type holds `f32`, so the number is patched into the JSON after serialising).
//! The mesh's views ([`OutputMesh::views`]) follow as perspective cameras on nodes of their own,
//! their positions patched the same way.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use gltf::json;
use json::validation::{Checked::Valid, USize64};

use crate::output::OutputMesh;
use crate::scene::{Scene, Wrap};
use crate::write::{atomic_write, WriteError};

/// How parts look.
#[derive(Clone, Copy, Debug)]
pub enum Look<'a> {
    /// `--gltf-mode unlit`: `KHR_materials_unlit`, the atlas (`atlases[atlas]` names its file) as
    /// base colour texture; with its KTX2 file `ktx2[atlas]` (when `ktx2` is not empty)
    /// through `KHR_texture_basisu`, the PNG its fallback `source`.
    Unlit {
        atlases: &'a [String],
        ktx2: &'a [String],
    },
    /// `--gltf-mode lightmap`: each part's input material with its base colour texture
    /// (`textures[texture]` names the exported file) on TEXCOORD_0, and the illuminance atlas
    /// (`lightmaps[atlas]`) on TEXCOORD_1 through `MOZ_lightmap` with `intensity`; its
    /// shared-exponent twin `rgbe[atlas]` (when `rgbe` is not empty) on the same texture
    /// through `LUMATLAS_texture_rgbe`.
    Lightmap {
        scene: &'a Scene,
        textures: &'a [String],
        lightmaps: &'a [String],
        rgbe: &'a [String],
        intensity: f32,
    },
}

/// The texture extension naming a lightmap's shared-exponent twin (README, "Lightmap
/// convention"): `{ "source": image }`, an RGBA PNG of RGBE texels, read instead of the
/// texture's own 8-bit linear `source` by loaders that know it.
const RGBE: &str = "LUMATLAS_texture_rgbe";

/// The texture extension naming a KTX2 / Basis Universal image (`{ "source": image }`).
const BASISU: &str = "KHR_texture_basisu";

/// Near plane of the cameras written, metres: 1 cm sees a wall from a step away without
/// clipping it, and keeps depth precision over a building.
const CAMERA_ZNEAR_M: f32 = 0.01;

/// Writes `scene.gltf` and `scene.bin` into `dir`, or `scene.glb` when `glb` is set (its
/// images stay external files).
pub fn write(dir: &Path, mesh: &OutputMesh, look: Look, glb: bool) -> Result<(), WriteError> {
    let (root, bin) = document(mesh, look, (!glb).then_some("scene.bin"));
    let mut value = serde_json::to_value(&root).map_err(|e| WriteError::Encode(e.to_string()))?;
    // Full-precision origin and camera positions (see the module documentation).
    if let Some(nodes) = value.get_mut("nodes").and_then(|n| n.as_array_mut()) {
        for node in nodes {
            let at = match node.get("camera").and_then(|c| c.as_u64()) {
                Some(camera) => mesh.views[camera as usize].position,
                None => mesh.origin,
            };
            node["translation"] = serde_json::json!(at.to_array());
        }
    }
    let encode = |e: serde_json::Error| WriteError::Encode(e.to_string());
    if glb {
        let json = serde_json::to_vec(&value).map_err(encode)?;
        let bytes = crate::write::glb_bytes(&json, bin);
        return atomic_write(&dir.join("scene.glb"), |w| w.write_all(&bytes));
    }
    let text = serde_json::to_string_pretty(&value).map_err(encode)?;
    atomic_write(&dir.join("scene.bin"), |w| w.write_all(&bin))?;
    atomic_write(&dir.join("scene.gltf"), |w| w.write_all(text.as_bytes()))
}

/// The glTF document and its binary buffer (external as `bin_uri`, or the GLB's BIN chunk).
pub fn document(mesh: &OutputMesh, look: Look, bin_uri: Option<&str>) -> (json::Root, Vec<u8>) {
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some(concat!("lumatlas ", env!("CARGO_PKG_VERSION")).to_string()),
            ..Default::default()
        },
        extensions_used: match look {
            Look::Unlit { ktx2, .. } if !ktx2.is_empty() => {
                vec![BASISU.to_string(), "KHR_materials_unlit".to_string()]
            }
            Look::Unlit { .. } => vec!["KHR_materials_unlit".to_string()],
            Look::Lightmap { rgbe, .. } if !rgbe.is_empty() => {
                vec![RGBE.to_string(), "MOZ_lightmap".to_string()]
            }
            Look::Lightmap { .. } => vec!["MOZ_lightmap".to_string()],
        },
        ..Default::default()
    };
    let mut bin: Vec<u8> = Vec::new();
    let buffer = root.push(json::Buffer {
        byte_length: USize64(0),
        name: None,
        uri: bin_uri.map(str::to_string),
        extensions: None,
        extras: Default::default(),
    });
    let clamped = root.push(sampler(
        json::texture::WrappingMode::ClampToEdge,
        json::texture::WrappingMode::ClampToEdge,
    ));
    // A KTX2 atlas carries its chart-aware mip chain: viewers should use it (and a viewer
    // on the PNG fallback builds mipmaps, safe to the layout's levels).
    let mipmapped = match look {
        Look::Unlit { ktx2, .. } if !ktx2.is_empty() => root.push(json::texture::Sampler {
            min_filter: Some(Valid(json::texture::MinFilter::LinearMipmapLinear)),
            ..sampler(
                json::texture::WrappingMode::ClampToEdge,
                json::texture::WrappingMode::ClampToEdge,
            )
        }),
        _ => clamped,
    };
    // Textures by file, made on first use.
    let mut textures: BTreeMap<String, json::Index<json::Texture>> = BTreeMap::new();
    let mut texture =
        |root: &mut json::Root, file: &str, sampler: json::Index<json::texture::Sampler>| {
            *textures.entry(file.to_string()).or_insert_with(|| {
                let image = root.push(json::Image {
                    buffer_view: None,
                    mime_type: None,
                    name: None,
                    uri: Some(file.to_string()),
                    extensions: None,
                    extras: Default::default(),
                });
                root.push(json::Texture {
                    name: None,
                    sampler: Some(sampler),
                    source: image,
                    extensions: None,
                    extras: Default::default(),
                })
            })
        };
    let info = |index| json::texture::Info {
        index,
        tex_coord: 0,
        extensions: None,
        extras: Default::default(),
    };
    let mut nodes = Vec::new();
    for part in &mesh.parts {
        let material = match look {
            Look::Unlit { atlases, ktx2 } => {
                let a = part.atlas.0 as usize;
                let atlas = texture(&mut root, &atlases[a], mipmapped);
                if let Some(file) = ktx2.get(a) {
                    add_source(&mut root, atlas, BASISU, file, "image/ktx2");
                }
                root.push(json::Material {
                    name: Some(format!(
                        "atlas_{:02}{}",
                        part.atlas.0,
                        if part.double_sided {
                            "_double_sided"
                        } else {
                            ""
                        }
                    )),
                    double_sided: part.double_sided,
                    pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                        base_color_texture: Some(info(atlas)),
                        metallic_factor: json::material::StrengthFactor(0.0),
                        ..Default::default()
                    },
                    extensions: Some(json::extensions::material::Material {
                        unlit: Some(json::extensions::material::Unlit {}),
                        ..Default::default()
                    }),
                    ..Default::default()
                })
            }
            Look::Lightmap {
                scene,
                textures: files,
                lightmaps,
                rgbe,
                intensity,
            } => {
                let source = &scene.materials[part
                    .material
                    .expect("lightmap parts are split by material")
                    .0 as usize];
                let base = source.base_color_texture.map(|t| {
                    let tex = &scene.textures[t.texture.0 as usize];
                    let s = root.push(sampler(wrap(tex.wrap_s), wrap(tex.wrap_t)));
                    info(texture(&mut root, &files[t.texture.0 as usize], s))
                });
                let atlas = part.atlas.0 as usize;
                let lightmap = texture(&mut root, &lightmaps[atlas], clamped);
                if let Some(twin) = rgbe.get(atlas) {
                    add_source(&mut root, lightmap, RGBE, twin, "image/png");
                }
                let mut others = serde_json::Map::new();
                others.insert(
                    "MOZ_lightmap".to_string(),
                    serde_json::json!({ "index": lightmap.value(), "texCoord": 1, "intensity": intensity }),
                );
                root.push(json::Material {
                    name: source.name.clone(),
                    double_sided: source.double_sided,
                    pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                        base_color_factor: json::material::PbrBaseColorFactor(
                            source.base_color_factor.to_array(),
                        ),
                        base_color_texture: base,
                        metallic_factor: json::material::StrengthFactor(0.0),
                        ..Default::default()
                    },
                    extensions: Some(json::extensions::material::Material {
                        others,
                        ..Default::default()
                    }),
                    ..Default::default()
                })
            }
        };
        let positions: Vec<f32> = part.positions.iter().flat_map(|p| p.to_array()).collect();
        let (min, max) = part.positions.iter().fold(
            ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
            |(lo, hi), p| {
                let a = p.to_array();
                (
                    std::array::from_fn(|k| lo[k].min(a[k])),
                    std::array::from_fn(|k| hi[k].max(a[k])),
                )
            },
        );
        let position = accessor(
            &mut root,
            &mut bin,
            buffer,
            &f32_bytes(&positions),
            part.positions.len(),
            json::accessor::Type::Vec3,
            json::accessor::ComponentType::F32,
            Some((min.to_vec(), max.to_vec())),
            Some(json::buffer::Target::ArrayBuffer),
        );
        let uvs: Vec<f32> = part.uvs.iter().flat_map(|t| t.to_array()).collect();
        let uv = accessor(
            &mut root,
            &mut bin,
            buffer,
            &f32_bytes(&uvs),
            part.uvs.len(),
            json::accessor::Type::Vec2,
            json::accessor::ComponentType::F32,
            None,
            Some(json::buffer::Target::ArrayBuffer),
        );
        let flat: Vec<u32> = part.triangles.iter().flatten().copied().collect();
        // u16 when every index fits below the restart value 65535.
        let (bytes, component) = if part.positions.len() <= u16::MAX as usize {
            (
                flat.iter()
                    .flat_map(|&i| (i as u16).to_le_bytes())
                    .collect::<Vec<u8>>(),
                json::accessor::ComponentType::U16,
            )
        } else {
            (
                flat.iter().flat_map(|&i| i.to_le_bytes()).collect(),
                json::accessor::ComponentType::U32,
            )
        };
        let indices = accessor(
            &mut root,
            &mut bin,
            buffer,
            &bytes,
            flat.len(),
            json::accessor::Type::Scalar,
            component,
            None,
            Some(json::buffer::Target::ElementArrayBuffer),
        );
        let mut attributes = BTreeMap::new();
        attributes.insert(Valid(json::mesh::Semantic::Positions), position);
        if let Look::Lightmap { .. } = look {
            // The input's UVs stay on set 0, the atlas moves to set 1.
            let source: Vec<f32> = part.source_uvs.iter().flat_map(|t| t.to_array()).collect();
            let source = accessor(
                &mut root,
                &mut bin,
                buffer,
                &f32_bytes(&source),
                part.source_uvs.len(),
                json::accessor::Type::Vec2,
                json::accessor::ComponentType::F32,
                None,
                Some(json::buffer::Target::ArrayBuffer),
            );
            attributes.insert(Valid(json::mesh::Semantic::TexCoords(0)), source);
            attributes.insert(Valid(json::mesh::Semantic::TexCoords(1)), uv);
        } else {
            attributes.insert(Valid(json::mesh::Semantic::TexCoords(0)), uv);
        }
        let mesh_index = root.push(json::Mesh {
            name: Some(format!("atlas_{:02}", part.atlas.0)),
            primitives: vec![json::mesh::Primitive {
                attributes,
                extensions: None,
                extras: Default::default(),
                indices: Some(indices),
                material: Some(material),
                mode: Valid(json::mesh::Mode::Triangles),
                targets: None,
            }],
            weights: None,
            extensions: None,
            extras: Default::default(),
        });
        nodes.push(root.push(json::Node {
            mesh: Some(mesh_index),
            name: Some(format!("atlas_{:02}", part.atlas.0)),
            translation: Some(mesh.origin.as_vec3().to_array()),
            ..Default::default()
        }));
    }
    root.buffers[buffer.value()].byte_length = USize64(bin.len() as u64);
    // The views as cameras (viewers take the first as the default), each on a node of its own;
    // their positions are rewritten in f64 like the meshes' translation.
    for view in &mesh.views {
        let camera = root.push(json::Camera {
            name: Some(view.name.clone()),
            orthographic: None,
            perspective: Some(json::camera::Perspective {
                aspect_ratio: None,
                yfov: view.yfov as f32,
                zfar: None,
                znear: CAMERA_ZNEAR_M,
                extensions: None,
                extras: Default::default(),
            }),
            type_: Valid(json::camera::Type::Perspective),
            extensions: None,
            extras: Default::default(),
        });
        let q = view.rotation.normalize().as_quat();
        nodes.push(root.push(json::Node {
            camera: Some(camera),
            name: Some(view.name.clone()),
            rotation: Some(json::scene::UnitQuaternion([q.x, q.y, q.z, q.w])),
            translation: Some(view.position.as_vec3().to_array()),
            ..Default::default()
        }));
    }
    let scene = root.push(json::Scene {
        nodes,
        name: None,
        extensions: None,
        extras: Default::default(),
    });
    root.scene = Some(scene);
    (root, bin)
}

/// Gives `texture` (once: a texture shared by parts gets it from the first) a second image,
/// `uri` of `mime`, through the texture extension `extension` (`{ "source": image }`), read
/// instead of its own `source` by loaders that know the extension.
fn add_source(
    root: &mut json::Root,
    texture: json::Index<json::Texture>,
    extension: &str,
    uri: &str,
    mime: &str,
) {
    if root.textures[texture.value()].extensions.is_some() {
        return;
    }
    let image = root.push(json::Image {
        buffer_view: None,
        mime_type: Some(json::image::MimeType(mime.to_string())),
        name: None,
        uri: Some(uri.to_string()),
        extensions: None,
        extras: Default::default(),
    });
    let mut others = serde_json::Map::new();
    others.insert(
        extension.to_string(),
        serde_json::json!({ "source": image.value() }),
    );
    root.textures[texture.value()].extensions = Some(json::extensions::texture::Texture { others });
}

fn sampler(
    s: json::texture::WrappingMode,
    t: json::texture::WrappingMode,
) -> json::texture::Sampler {
    json::texture::Sampler {
        mag_filter: Some(Valid(json::texture::MagFilter::Linear)),
        min_filter: Some(Valid(json::texture::MinFilter::Linear)),
        wrap_s: Valid(s),
        wrap_t: Valid(t),
        ..Default::default()
    }
}

fn wrap(mode: Wrap) -> json::texture::WrappingMode {
    match mode {
        Wrap::Repeat => json::texture::WrappingMode::Repeat,
        Wrap::ClampToEdge => json::texture::WrappingMode::ClampToEdge,
        Wrap::MirroredRepeat => json::texture::WrappingMode::MirroredRepeat,
    }
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|f| f.to_le_bytes()).collect()
}

#[allow(clippy::too_many_arguments)]
fn accessor(
    root: &mut json::Root,
    bin: &mut Vec<u8>,
    buffer: json::Index<json::Buffer>,
    bytes: &[u8],
    count: usize,
    kind: json::accessor::Type,
    component: json::accessor::ComponentType,
    bounds: Option<(Vec<f32>, Vec<f32>)>,
    target: Option<json::buffer::Target>,
) -> json::Index<json::Accessor> {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let view = root.push(json::buffer::View {
        buffer,
        byte_length: USize64(bytes.len() as u64),
        byte_offset: Some(USize64(bin.len() as u64)),
        byte_stride: None,
        name: None,
        target: target.map(Valid),
        extensions: None,
        extras: Default::default(),
    });
    bin.extend_from_slice(bytes);
    root.push(json::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64(count as u64),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: Default::default(),
        type_: Valid(kind),
        min: bounds.as_ref().map(|(lo, _)| serde_json::json!(lo)),
        max: bounds.map(|(_, hi)| serde_json::json!(hi)),
        name: None,
        normalized: false,
        sparse: None,
    })
}
