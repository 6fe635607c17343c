//! The glTF 2.0 reader: `.gltf` (external `.bin`, `data:` URIs) and `.glb`, images PNG/JPEG from
//! files, `data:` URIs or buffer views. Flattens the node hierarchy into world-space triangles and
//! establishes the guarantees listed in the [`crate::scene`] module documentation.

use std::collections::hash_map::Entry;
use std::collections::HashMap;
use std::path::Path;

use glam::{DVec3, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use rayon::prelude::*;

use super::accessor::{
    check_count, dimensions_name, layout_name, read_floats, read_indices, read_scalars, Allowed,
};
use super::hierarchy::{node_transforms, placements};
use super::pose::{self, Influences, Pose, Target};
use super::texture::encoded_texture;
use super::{
    draco, meshopt, refinement, uri, Bounds, IlluminanceType, Material, MaterialId, Scene,
    SourceSummary, TextureId, TextureRef, Triangle, Vertices, Warnings,
};
use crate::error::{LoadError, MeshName, PrimitiveProblem};

/// Default name of the per-vertex illuminance attribute.
pub const DEFAULT_ATTRIBUTE: &str = "_ILLUMINANCE";

/// What to do with a triangle primitive that lacks the illuminance attribute.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum MissingIlluminance {
    /// Stop with an error naming mesh and primitive.
    #[default]
    Error,
    /// Read it as 0 lux (counted as a warning).
    Zero,
    /// Leave the primitive out (counted as a warning).
    Skip,
}

/// Options of the input stage.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// Name of the per-vertex illuminance attribute. Default: `_ILLUMINANCE`.
    pub attribute: String,
    /// Default: [`MissingIlluminance::Error`].
    pub missing_illuminance: MissingIlluminance,
    /// Most triangles the scene may hold after instancing, checked from the file's counts
    /// before any geometry is read. Default: [`DEFAULT_MAX_TRIANGLES`].
    pub max_triangles: u64,
    /// The memory the whole bake may use, checked against [`crate::memory`]'s estimate from the
    /// declared counts (after instancing) and image headers, before any geometry is read or
    /// image decoded. Default: `None`, no check.
    pub memory: Option<MemoryLimit>,
    /// Lux that an illuminance of 1.0 means where the data holds 0–1 of some unit: normalized
    /// integers, and a COLOR_n attribute of any type (glTF bounds a FLOAT colour to 0–1).
    /// Default: 1, which suits `--white auto`. Other FLOAT illuminance is lux as it is.
    pub illuminance_scale: f32,
}

/// What [`LoadOptions::memory`] checks against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryLimit {
    /// Bytes the process may use (for the command line, [`crate::memory::available`]).
    pub available: u64,
    /// Bytes the bake needs beside its scene ([`crate::memory::bake_bytes`]).
    pub reserved: u64,
}

impl MemoryLimit {
    /// Refuses a scene whose estimate, with the bake's own share, exceeds what is available.
    fn check(
        &self,
        path: &Path,
        triangles: u64,
        vertices: u64,
        texture_pixels: u64,
    ) -> Result<(), LoadError> {
        let needed = crate::memory::scene_bytes(triangles, vertices, texture_pixels)
            .saturating_add(self.reserved);
        if needed > self.available {
            return Err(LoadError::TooLarge {
                path: path.to_path_buf(),
                triangles,
                vertices,
                texture_pixels,
                needed,
                available: self.available,
            });
        }
        Ok(())
    }
}

/// Default of [`LoadOptions::max_triangles`]: 50 M, ten times the paper's largest scenes. A
/// small file that instances a mesh a hundred thousand times would otherwise fill memory.
pub const DEFAULT_MAX_TRIANGLES: u64 = 50_000_000;

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            attribute: DEFAULT_ATTRIBUTE.to_string(),
            missing_illuminance: MissingIlluminance::Error,
            max_triangles: DEFAULT_MAX_TRIANGLES,
            memory: None,
            illuminance_scale: 1.0,
        }
    }
}

/// Checks that `path` names a regular file, as [`load`] does first (the bake checks it before
/// touching the output folder).
pub fn check_input(path: &Path) -> Result<(), LoadError> {
    let io = |source| LoadError::Io {
        path: path.to_path_buf(),
        source,
    };
    if !std::fs::metadata(path).map_err(io)?.is_file() {
        let not_a_file =
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file");
        return Err(io(not_a_file));
    }
    Ok(())
}

/// Loads a glTF or GLB file into a [`Scene`].
pub fn load(path: &Path, options: &LoadOptions) -> Result<Scene, LoadError> {
    load_counting(path, options).map_err(|failed| failed.error)
}

/// A failed [`load_counting`]: the error, and the warnings counted before it.
#[derive(Debug)]
pub struct Failed {
    pub error: LoadError,
    pub warnings: Warnings,
}

/// [`load`], and on failure the warnings counted before it: a file whose only primitives are
/// lines fails with "no triangles", and the skipped lines are why. (Only that failure carries
/// them; any other error is about the file itself, and its warnings are empty.)
pub fn load_counting(path: &Path, options: &LoadOptions) -> Result<Scene, Box<Failed>> {
    let mut warnings = Warnings::default();
    load_into(path, options, &mut warnings).map_err(|error| Box::new(Failed { error, warnings }))
}

/// [`load`], leaving in `counted` what the scene's warnings were when it found no triangles.
fn load_into(
    path: &Path,
    options: &LoadOptions,
    counted: &mut Warnings,
) -> Result<Scene, LoadError> {
    // Step 1 - parse the document and resolve its buffers. Only a regular file: reading a
    // FIFO or a device would block or never end.
    check_input(path)?;
    let io = |source| LoadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let bytes = std::fs::read(path).map_err(io)?;
    let parse_error = |source| LoadError::Parse {
        path: path.to_path_buf(),
        source,
    };
    let json = raw_json(path, &bytes)?;
    check_required_extensions(path, &json)?;
    check_position_references(path, &json)?;
    let gltf = parse(&bytes).map_err(parse_error)?;
    let transforms = node_transforms(path, &json, gltf.document.nodes().len())?;
    let mut buffers = load_buffers(path, &json, &gltf.document, gltf.blob)?;
    // Before placements: instancing attributes may be compressed too.
    meshopt::decompress(path, &json, &mut buffers)?;

    // Step 2 - flatten the node hierarchy into (mesh, pose) placements, and check the triangles
    // they make against the limits before any geometry is read or decompressed (the accessor
    // counts a Draco primitive declares are its decoded counts).
    let (placed, cameras) = placements(path, &gltf.document, &transforms, &buffers)?;
    let declared = |per_primitive: fn(&gltf::Primitive) -> u64| {
        placed
            .iter()
            .map(|(mesh, _)| mesh.primitives().map(|p| per_primitive(&p)).sum::<u64>())
            .fold(0, u64::saturating_add)
    };
    let count = declared(declared_triangles);
    if count > options.max_triangles {
        return Err(LoadError::TooManyTriangles {
            path: path.to_path_buf(),
            count,
            max: options.max_triangles,
        });
    }
    let vertices = declared(declared_vertices);
    if let Some(limit) = &options.memory {
        limit.check(path, count, vertices, 0)?;
    }
    let decoded = draco::decompress(
        path,
        &json,
        &gltf.document,
        &mut buffers,
        &options.attribute,
    )?;
    let document = decoded.as_ref().unwrap_or(&gltf.document);
    // Placed again only where Draco rewrote the document.
    let (placements, cameras) = match &decoded {
        Some(decoded) => placements(path, decoded, &transforms, &buffers)?,
        None => (placed, cameras),
    };
    let generator = document.as_json().asset.generator.as_deref().unwrap_or("");

    // Step 3 - read each placed primitive into world space.
    let mut reader = Reader {
        path,
        options,
        buffers: &buffers,
        staging: Staging::default(),
        materials: HashMap::new(),
        scene_materials: Vec::new(),
        textures: HashMap::new(),
        texture_sources: Vec::new(),
        illuminance_types: Vec::new(),
        warnings: Warnings::default(),
        gltfpack: generator.starts_with("gltfpack"),
    };
    // Morph targets and skin weights are read only for meshes some placement deforms.
    let mut deformed: HashMap<usize, Deformed> = HashMap::new();
    for (mesh, pose) in &placements {
        let d = deformed.entry(mesh.index()).or_default();
        d.morphed |= pose.weights.iter().any(|&w| w != 0.0);
        d.skinned |= pose.joints.is_some();
    }
    let mut cache: HashMap<usize, Vec<Option<SourcePrimitive>>> = HashMap::new();
    for (mesh, pose) in &placements {
        if let Entry::Vacant(entry) = cache.entry(mesh.index()) {
            entry.insert(reader.read_mesh(mesh, deformed[&mesh.index()])?);
        }
        for (primitive, source) in mesh.primitives().zip(&cache[&mesh.index()]) {
            if let Some(source) = source {
                let material = reader.material(&primitive.material());
                (reader.place(source, pose, material))
                    .map_err(|problem| primitive_error(path, mesh, &primitive, problem))?;
            }
        }
    }

    // Step 4 - decode the textures the used materials need (in parallel: they are independent),
    // once their headers' sizes are within the memory limit.
    let encoded = reader
        .texture_sources
        .iter()
        .map(|texture| encoded_texture(path, document, &buffers, texture.texture))
        .collect::<Result<Vec<_>, _>>()?;
    let pixels = encoded
        .iter()
        .map(|e| e.pixels(path))
        .sum::<Result<u64, _>>()?;
    if let Some(limit) = &options.memory {
        limit.check(path, count, vertices, pixels)?;
    }
    let textures = encoded
        .par_iter()
        .map(|e| e.decode(path, options.memory.is_some()))
        .collect::<Result<Vec<_>, _>>()?;

    // Step 5 - recentre on the bounds, sanitise illuminance, check there is something to bake.
    let Reader {
        staging,
        scene_materials,
        illuminance_types,
        mut warnings,
        ..
    } = reader;
    if staging.triangles.is_empty() {
        *counted = warnings;
        return Err(LoadError::NoTriangles {
            path: path.to_path_buf(),
        });
    }
    warnings.ignored_extensions = (document.extensions_used())
        .filter(|name| !UNDERSTOOD.contains(name))
        .map(str::to_string)
        .collect();
    let mut vertices = staging.vertices;
    sanitise_illuminance(&mut vertices.illuminance, &mut warnings);
    // Only where a pipeline tool wrote the file: plain files do not pay for the edge map.
    if generator.starts_with("glTF-Transform") || generator.starts_with("gltfpack") {
        let corners = staging.triangles.iter().map(|t| t.vertices);
        warnings.simplified_after_lighting =
            refinement::simplified_after_lighting(&staging.world, &vertices.illuminance, corners)
                .map(|ratio| (ratio * 100.0).round() as u32);
    }
    let mut triangles = staging.triangles;
    drop_outliers(&staging.world, &vertices.uv, &mut triangles, &mut warnings);
    let mut bounds = Bounds::EMPTY;
    for t in &triangles {
        t.vertices
            .iter()
            .for_each(|&v| bounds.include(staging.world[v as usize]));
    }
    let origin = bounds.center();
    vertices.position = staging
        .world
        .iter()
        .map(|p| (*p - origin).as_vec3())
        .collect();
    // Step 6 - degeneracy again, in the precision the stages use: a triangle that is fine in f64
    // world coordinates may collapse in f32 relative to the origin (a 20 µm triangle 1 km away,
    // where f32 resolves 61 µm), and the stages would then divide by its zero area.
    let before = triangles.len();
    triangles.retain(|t| {
        let [a, b, c] = t.vertices.map(|v| vertices.position[v as usize].as_dvec3());
        !is_degenerate(a, b, c)
    });
    warnings.degenerate_triangles += before - triangles.len();
    if triangles.is_empty() {
        *counted = warnings;
        return Err(LoadError::NoTriangles {
            path: path.to_path_buf(),
        });
    }
    // The dropped triangles' vertices go too: an outlier's may not even be finite in f32.
    compact(&mut vertices, &mut triangles);

    let source = SourceSummary {
        meshes: document.meshes().len(),
        primitives: document.meshes().map(|m| m.primitives().len()).sum(),
        mesh_instances: placements.len(),
        attribute: options.attribute.clone(),
        illuminance_types,
    };
    Ok(Scene {
        origin,
        vertices,
        triangles,
        materials: scene_materials,
        textures,
        cameras,
        source,
        warnings,
    })
}

/// A vertex farther than this many times the scene's typical extent from its median (per axis)
/// is an outlier: the scene's bounds, its origin and the f32 precision of every position follow
/// it. The typical extent is the largest per-axis interquartile range of the vertices, at least
/// 1 m, so a 20 m building keeps whatever lies within 20 km of it.
pub const OUTLIER_FACTOR: f64 = 1000.0;

/// Largest world coordinate kept, metres: a vertex beyond it is an outlier whatever the rest of
/// the scene. Buildings and sites, even in geocentric coordinates, lie within 10⁷ m; beyond
/// 10¹⁰ m no scene is meant, and the stages' f32 squares of lengths (areas, the VRML viewpoint's
/// distance) stay finite only below about 1.8·10¹⁹ m (a 10³⁸ m grid wrote an infinite viewpoint).
pub const MAX_COORDINATE: f64 = 1e10;

/// Largest texture coordinate magnitude kept: beyond 2¹⁶, f32 steps are 1/128 or coarser, two
/// texels of a 256² texture, and a triangle there asks stage 2 for absurd resolutions.
pub const MAX_UV: f32 = 65536.0;

/// Keeps only the vertices the triangles use, in their order (nothing changes when all are).
fn compact(vertices: &mut Vertices, triangles: &mut [Triangle]) {
    let mut used = vec![false; vertices.len()];
    triangles
        .iter()
        .for_each(|t| t.vertices.iter().for_each(|&v| used[v as usize] = true));
    if used.iter().all(|&u| u) {
        return;
    }
    let mut remap = vec![u32::MAX; used.len()];
    for (kept, (v, _)) in used.iter().enumerate().filter(|(_, &u)| u).enumerate() {
        remap[v] = kept as u32;
    }
    triangles
        .iter_mut()
        .for_each(|t| t.vertices = t.vertices.map(|v| remap[v as usize]));
    fn keep<T: Copy>(values: &[T], used: &[bool]) -> Vec<T> {
        values
            .iter()
            .zip(used)
            .filter(|(_, &u)| u)
            .map(|(v, _)| *v)
            .collect()
    }
    vertices.position = keep(&vertices.position, &used);
    vertices.normal = keep(&vertices.normal, &used);
    vertices.illuminance = keep(&vertices.illuminance, &used);
    vertices.uv = keep(&vertices.uv, &used);
}

/// Drops the triangles with an outlier vertex position or texture coordinate, counting them.
fn drop_outliers(
    world: &[DVec3],
    uv: &[Vec2],
    triangles: &mut Vec<Triangle>,
    warnings: &mut Warnings,
) {
    let referenced: Vec<u32> = {
        let mut v: Vec<u32> = triangles.iter().flat_map(|t| t.vertices).collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    let quantile = |axis: usize, q: f64| -> f64 {
        let mut c: Vec<f64> = referenced
            .iter()
            .map(|&v| world[v as usize][axis])
            .collect();
        let k = ((c.len() - 1) as f64 * q).round() as usize;
        *c.select_nth_unstable_by(k, f64::total_cmp).1
    };
    if referenced.is_empty() {
        return;
    }
    let median = DVec3::from_array(std::array::from_fn(|a| quantile(a, 0.5)));
    let extent = (0..3)
        .map(|a| quantile(a, 0.75) - quantile(a, 0.25))
        .fold(1.0, f64::max);
    let reach = OUTLIER_FACTOR * extent;
    let far = |v: u32| {
        let p = world[v as usize];
        (p - median).abs().max_element() > reach || p.abs().max_element() > MAX_COORDINATE
    };
    let unaddressable = |v: u32| uv[v as usize].abs().max_element() > MAX_UV;
    triangles.retain(|t| {
        if t.vertices.iter().any(|&v| far(v)) {
            warnings.outlier_positions += 1;
            false
        } else if t.vertices.iter().any(|&v| unaddressable(v)) {
            warnings.outlier_uvs += 1;
            false
        } else {
            true
        }
    });
}

/// The document's JSON, parsed on its own: `gltf-json` reads node transforms as `f32` and
/// indexes one array unchecked during validation, so a few things are read or checked here first.
fn raw_json(path: &Path, bytes: &[u8]) -> Result<serde_json::Value, LoadError> {
    let parse_error = |source| LoadError::Parse {
        path: path.to_path_buf(),
        source,
    };
    let json_bytes = if bytes.starts_with(b"glTF") {
        // gltf 1.4 subtracts the 12-byte header from the declared length unchecked (an
        // overflow panic with debug assertions, found by fuzzing): a length shorter than the
        // header is refused here.
        let declared = bytes
            .get(8..12)
            .map(|l| u32::from_le_bytes(l.try_into().unwrap()));
        if let Some(length) = declared.filter(|&l| l < 12) {
            return Err(LoadError::GlbLength {
                path: path.to_path_buf(),
                length,
            });
        }
        gltf::binary::Glb::from_slice(bytes)
            .map_err(parse_error)?
            .json
            .into_owned()
    } else {
        bytes.to_vec()
    };
    serde_json::from_slice(&json_bytes).map_err(|e| parse_error(gltf::Error::Deserialize(e)))
}

/// Extensions the reader implements: used, they change nothing of what is baked, so they are
/// not reported as ignored.
const UNDERSTOOD: &[&str] = &[
    "EXT_mesh_gpu_instancing",
    "EXT_meshopt_compression",
    "EXT_texture_webp",
    "KHR_draco_mesh_compression",
    "KHR_mesh_quantization",
    "KHR_texture_basisu",
    "KHR_texture_transform",
];

/// Whether a file may require the extension: one the reader implements, or
/// KHR_materials_unlit, which changes nothing lumatlas reads (an unlit material's base colour
/// is still its base colour; it is named as ignored).
fn supported_required(name: &str) -> bool {
    UNDERSTOOD.contains(&name) || name == "KHR_materials_unlit"
}

/// The texture coordinate set a base colour texture reads: KHR_texture_transform's `texCoord`
/// overrides the texture info's own.
fn base_colour_set(info: &gltf::texture::Info) -> u32 {
    (info.texture_transform())
        .and_then(|t| t.tex_coord())
        .unwrap_or(info.tex_coord())
}

/// A texture coordinate under KHR_texture_transform: the matrix translation · rotation · scale
/// of the extension's specification applied to (u, v, 1), in `f64`.
fn transformed(t: &gltf::texture::TextureTransform, uv: Vec2) -> Vec2 {
    let ([ox, oy], r, [sx, sy]) = (t.offset(), t.rotation() as f64, t.scale());
    let (sin, cos) = r.sin_cos();
    let (u, v) = (uv.x as f64 * sx as f64, uv.y as f64 * sy as f64);
    Vec2::new(
        (ox as f64 + cos * u + sin * v) as f32,
        (oy as f64 - sin * u + cos * v) as f32,
    )
}

/// A file that requires an extension lumatlas does not implement cannot be read correctly
/// (glTF 2.0 §3.12): refused by name before parsing, which would otherwise report, say,
/// KHR_mesh_quantization's integer positions as an invalid file.
fn check_required_extensions(path: &Path, json: &serde_json::Value) -> Result<(), LoadError> {
    let required = json.get("extensionsRequired").and_then(|r| r.as_array());
    for name in required.into_iter().flatten().filter_map(|n| n.as_str()) {
        if !supported_required(name) {
            return Err(LoadError::RequiredExtension {
                path: path.to_path_buf(),
                name: name.to_string(),
            });
        }
    }
    Ok(())
}

/// The document, validated as `gltf` validates it, but for the required extensions, which
/// `gltf` 1.4 refuses unless it implements them itself (KHR_mesh_quantization is not among
/// them; [`check_required_extensions`] has checked them against what this reader supports),
/// and for the missing buffer views of a Draco file's accessors ([`draco::decompress`] gives
/// them one; an accessor left without is refused when read).
fn parse(bytes: &[u8]) -> Result<gltf::Gltf, gltf::Error> {
    use gltf::json::validation::Validate;
    let gltf = gltf::Gltf::from_slice_without_validation(bytes)?;
    let root = gltf.document.as_json();
    // Draco-compressed primitives' accessors have no buffer view until decoded.
    let draco = root.extensions_used.iter().any(|e| e == draco::EXTENSION);
    let mut errors = Vec::new();
    root.validate(root, gltf::json::Path::new, &mut |path, error| {
        let path = path();
        let undecoded = draco
            && path.as_str().starts_with("accessors[")
            && path.as_str().ends_with("].bufferView");
        if !path.as_str().starts_with("extensionsRequired") && !undecoded {
            errors.push((path, error));
        }
    });
    if errors.is_empty() {
        Ok(gltf)
    } else {
        Err(gltf::Error::Validation(errors))
    }
}

/// `gltf-json` 1.4 validates a primitive's POSITION accessor by indexing the accessor array
/// without a bounds check (a panic on a dangling index); refuse such files before it runs.
fn check_position_references(path: &Path, json: &serde_json::Value) -> Result<(), LoadError> {
    let accessors = json
        .get("accessors")
        .and_then(|a| a.as_array())
        .map_or(0, Vec::len);
    let meshes = json.get("meshes").and_then(|m| m.as_array());
    for (m, mesh) in meshes.into_iter().flatten().enumerate() {
        let primitives = mesh.get("primitives").and_then(|p| p.as_array());
        for (p, primitive) in primitives.into_iter().flatten().enumerate() {
            let position = primitive.get("attributes").and_then(|a| a.get("POSITION"));
            if let Some(index) = position {
                if index.as_u64().is_none_or(|i| i as usize >= accessors) {
                    return Err(LoadError::DanglingReference {
                        path: path.to_path_buf(),
                        pointer: format!("/meshes/{m}/primitives/{p}/attributes/POSITION"),
                        found: index.to_string(),
                        count: accessors,
                    });
                }
            }
        }
    }
    Ok(())
}

fn load_buffers(
    path: &Path,
    json: &serde_json::Value,
    document: &gltf::Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>, LoadError> {
    document
        .buffers()
        .map(|buffer| {
            if meshopt::is_fallback(json, buffer.index()) {
                // Filled by the decoded views; a fallback buffer with data is the uncompressed
                // copy for readers without the extension, not read.
                return meshopt::fallback(buffer.length()).ok_or(LoadError::Meshopt {
                    path: path.to_path_buf(),
                    view: None,
                    reason: format!(
                        "fallback buffer {} declares {} bytes, more than can be allocated",
                        buffer.index(),
                        buffer.length()
                    ),
                });
            }
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => {
                    blob.take().ok_or_else(|| LoadError::MissingBinChunk {
                        path: path.to_path_buf(),
                        buffer: buffer.index(),
                    })?
                }
                gltf::buffer::Source::Uri(u) => {
                    uri::read(path, &format!("buffer {}", buffer.index()), u)?
                }
            };
            if data.len() < buffer.length() {
                return Err(LoadError::BufferLength {
                    path: path.to_path_buf(),
                    buffer: buffer.index(),
                    expected: buffer.length(),
                    actual: data.len(),
                });
            }
            Ok(data)
        })
        .collect()
}

/// A primitive as read from its accessors, in mesh space, before placement.
struct SourcePrimitive {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    illuminance: Option<Vec<Vec3>>,
    triangles: Vec<[u32; 3]>,
    /// Read only where a placement gives a target a weight.
    targets: Vec<Target>,
    /// Read only where a placement skins the mesh.
    influences: Vec<Influences>,
}

/// Whether some placement of a mesh morphs it (a non-zero weight) or skins it.
#[derive(Clone, Copy, Debug, Default)]
struct Deformed {
    morphed: bool,
    skinned: bool,
}

fn primitive_error(
    path: &Path,
    mesh: &gltf::Mesh,
    primitive: &gltf::Primitive,
    problem: PrimitiveProblem,
) -> LoadError {
    LoadError::Primitive {
        path: path.to_path_buf(),
        mesh: MeshName {
            index: mesh.index(),
            name: mesh.name().map(str::to_string),
        },
        primitive: primitive.index(),
        problem,
    }
}

/// The scene as it grows, positions still in world `f64`.
#[derive(Default)]
struct Staging {
    world: Vec<DVec3>,
    vertices: Vertices,
    triangles: Vec<Triangle>,
}

/// A base colour texture to decode: glTF texture index.
struct TextureSource {
    texture: usize,
}

struct Reader<'a> {
    path: &'a Path,
    options: &'a LoadOptions,
    buffers: &'a [Vec<u8>],
    staging: Staging,
    materials: HashMap<Option<usize>, MaterialId>,
    scene_materials: Vec<Material>,
    textures: HashMap<usize, TextureId>,
    texture_sources: Vec<TextureSource>,
    illuminance_types: Vec<IlluminanceType>,
    warnings: Warnings,
    /// The file says gltfpack wrote it: a missing illuminance attribute is then explained.
    gltfpack: bool,
}

impl Reader<'_> {
    /// Reads every primitive of a mesh; `None` for those skipped (with their warning counted).
    fn read_mesh(
        &mut self,
        mesh: &gltf::Mesh,
        deformed: Deformed,
    ) -> Result<Vec<Option<SourcePrimitive>>, LoadError> {
        mesh.primitives()
            .map(|primitive| {
                self.read_primitive(&primitive, deformed)
                    .map_err(|problem| primitive_error(self.path, mesh, &primitive, problem))
            })
            .collect()
    }

    fn read_primitive(
        &mut self,
        primitive: &gltf::Primitive,
        deformed: Deformed,
    ) -> Result<Option<SourcePrimitive>, PrimitiveProblem> {
        if matches!(
            primitive.mode(),
            Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
        ) {
            self.warnings.non_triangle_primitives += 1;
            return Ok(None);
        }
        let illuminance_accessor = primitive
            .attributes()
            .find(|(semantic, _)| semantic.to_string() == self.options.attribute)
            .map(|(_, accessor)| accessor);
        // glTF defines a missing COLOR_0 as white (gltfpack drops a constant white one).
        let white = illuminance_accessor.is_none() && self.options.attribute == "COLOR_0";
        let illuminance = match &illuminance_accessor {
            Some(accessor) => Some(self.read_illuminance(accessor.clone())?),
            None if white => {
                self.warnings.missing_color_white += 1;
                None
            }
            None => match self.options.missing_illuminance {
                MissingIlluminance::Error => {
                    return Err(PrimitiveProblem::IlluminanceMissing {
                        attribute: self.options.attribute.clone(),
                        gltfpack: self.gltfpack,
                    })
                }
                MissingIlluminance::Skip => {
                    self.warnings.missing_illuminance_skipped += 1;
                    return Ok(None);
                }
                MissingIlluminance::Zero => {
                    self.warnings.missing_illuminance_zeroed += 1;
                    None
                }
            },
        };

        let position_accessor = primitive
            .get(&gltf::Semantic::Positions)
            .ok_or(PrimitiveProblem::NoPositions)?;
        let positions: Vec<Vec3> = read_floats::<3>(
            &position_accessor,
            self.buffers,
            "POSITION",
            Allowed::AnyQuantized,
        )?
        .into_iter()
        .map(Vec3::from)
        .collect();
        let count = positions.len();
        let illuminance = match white {
            true => Some(vec![Vec3::splat(self.options.illuminance_scale); count]),
            false => illuminance,
        };
        let check_count = |accessor: &gltf::Accessor, semantic: &str, found: usize| {
            check_count(accessor, semantic, count, found)
        };
        if let (Some(values), Some(accessor)) = (&illuminance, &illuminance_accessor) {
            check_count(accessor, &self.options.attribute, values.len())?;
        }

        // Normals that are neither FLOAT nor KHR_mesh_quantization's normalized BYTE / SHORT
        // VEC3 break the spec; they are recomputed rather than trusted.
        let normals = match primitive.get(&gltf::Semantic::Normals) {
            Some(a) => {
                match read_floats::<3>(&a, self.buffers, "NORMAL", Allowed::SignedNormalized) {
                    Ok(n) => {
                        check_count(&a, "NORMAL", n.len())?;
                        Some(n.into_iter().map(Vec3::from).collect())
                    }
                    Err(PrimitiveProblem::AttributeLayout { .. }) => None,
                    Err(other) => return Err(other),
                }
            }
            None => None,
        };

        let uvs = match primitive
            .material()
            .pbr_metallic_roughness()
            .base_color_texture()
        {
            Some(info) => {
                let transform = info.texture_transform();
                let set = base_colour_set(&info);
                let semantic = format!("TEXCOORD_{set}");
                let accessor = primitive
                    .get(&gltf::Semantic::TexCoords(set))
                    .ok_or_else(|| PrimitiveProblem::AccessorOutOfBounds {
                        accessor: usize::MAX,
                        semantic: semantic.clone(),
                    })?;
                let uvs: Vec<Vec2> =
                    read_floats::<2>(&accessor, self.buffers, &semantic, Allowed::AnyQuantized)?
                        .into_iter()
                        .map(|uv| {
                            let uv = Vec2::from(uv);
                            transform.as_ref().map_or(uv, |t| transformed(t, uv))
                        })
                        .collect();
                check_count(&accessor, &semantic, uvs.len())?;
                Some(uvs)
            }
            None => None,
        };

        let indices: Vec<u32> = match primitive.indices() {
            Some(accessor) => read_indices(&accessor, self.buffers)?,
            None => (0..count as u32).collect(),
        };
        if let Some(&index) = indices.iter().find(|&&i| i as usize >= count) {
            return Err(PrimitiveProblem::IndexOutOfRange {
                index,
                vertices: count,
            });
        }
        let targets = match deformed.morphed {
            true => pose::read_targets(primitive, self.buffers, count)?,
            false => Vec::new(),
        };
        let influences = match deformed.skinned {
            true => pose::read_influences(primitive, self.buffers, count)?,
            false => Vec::new(),
        };
        Ok(Some(SourcePrimitive {
            positions,
            normals,
            uvs,
            illuminance,
            triangles: triangulate(primitive.mode(), &indices),
            targets,
            influences,
        }))
    }

    /// The illuminance attribute in any type glTF allows for such data: FLOAT, or normalized
    /// UNSIGNED_BYTE / UNSIGNED_SHORT (0–1 of [`LoadOptions::illuminance_scale`] lux), as
    /// SCALAR (grey), VEC3 (RGB) or VEC4 (RGB; the alpha ignored, and counted).
    fn read_illuminance(
        &mut self,
        accessor: gltf::Accessor,
    ) -> Result<Vec<Vec3>, PrimitiveProblem> {
        let (data_type, dimensions) = (accessor.data_type(), accessor.dimensions());
        let normalized = accessor.normalized();
        let allowed = Allowed::UnsignedNormalized;
        let attribute = self.options.attribute.clone();
        let refused = || PrimitiveProblem::IlluminanceType {
            attribute: attribute.clone(),
            found: layout_name(&accessor),
        };
        let buffers = self.buffers;
        let values: Vec<Vec3> = match dimensions {
            Dimensions::Scalar => read_scalars(&accessor, buffers, &attribute, allowed)
                .map(|v| v.into_iter().map(Vec3::splat).collect()),
            Dimensions::Vec3 => read_floats::<3>(&accessor, buffers, &attribute, allowed)
                .map(|v| v.into_iter().map(Vec3::from).collect()),
            Dimensions::Vec4 => {
                self.warnings.illuminance_alpha_ignored += 1;
                read_floats::<4>(&accessor, buffers, &attribute, allowed).map(|v| {
                    v.into_iter()
                        .map(|[r, g, b, _]| Vec3::new(r, g, b))
                        .collect()
                })
            }
            _ => return Err(refused()),
        }
        .map_err(|e| match e {
            PrimitiveProblem::AttributeLayout { .. } => refused(),
            other => other,
        })?;
        let kind = IlluminanceType {
            component: if normalized {
                match data_type {
                    DataType::U8 => "normalized UNSIGNED_BYTE",
                    _ => "normalized UNSIGNED_SHORT",
                }
            } else {
                "FLOAT"
            },
            dimensions: dimensions_name(dimensions),
        };
        if !self.illuminance_types.contains(&kind) {
            self.illuminance_types.push(kind);
        }
        // 0–1 of some unit: normalized integers, and a vertex colour of any type (glTF bounds
        // a FLOAT COLOR_n to 0–1 as well).
        let scale = if normalized || self.options.attribute.starts_with("COLOR_") {
            self.options.illuminance_scale
        } else {
            1.0
        };
        Ok(if scale == 1.0 {
            values
        } else {
            values.into_iter().map(|e| e * scale).collect()
        })
    }

    /// The scene material for a glTF material, created on first use.
    fn material(&mut self, material: &gltf::Material) -> MaterialId {
        if let Some(id) = self.materials.get(&material.index()) {
            return *id;
        }
        let pbr = material.pbr_metallic_roughness();
        let base_color_texture = pbr.base_color_texture().map(|info| {
            let index = info.texture().index();
            let next = TextureId(self.texture_sources.len() as u32);
            let texture = *self.textures.entry(index).or_insert_with(|| {
                self.texture_sources.push(TextureSource { texture: index });
                next
            });
            TextureRef {
                texture,
                tex_coord: base_colour_set(&info),
            }
        });
        let id = MaterialId(self.scene_materials.len() as u32);
        self.scene_materials.push(Material {
            name: material.name().map(str::to_string),
            source_index: material.index(),
            base_color_factor: Vec4::from(pbr.base_color_factor()),
            base_color_texture,
            double_sided: material.double_sided(),
        });
        self.materials.insert(material.index(), id);
        id
    }

    /// Places one primitive into the scene with a world matrix: transforms positions and normals,
    /// drops degenerate triangles, computes missing normals, keeps only referenced vertices.
    fn place(
        &mut self,
        source: &SourcePrimitive,
        pose: &Pose,
        material: MaterialId,
    ) -> Result<(), PrimitiveProblem> {
        // Step 1 - morphed, then skinned or placed, to world space; a mirroring transform
        // reverses the winding (glTF 3.7.4).
        let posed = pose::pose(
            &source.positions,
            source.normals.as_deref(),
            &source.targets,
            &source.influences,
            pose,
        )?;
        let positions = posed.positions;

        // Step 2 - keep triangles with finite, non-degenerate geometry.
        let mut kept: Vec<[u32; 3]> = Vec::with_capacity(source.triangles.len());
        for &tri in &source.triangles {
            let [a, b, c] = tri.map(|v| positions[v as usize]);
            if !(a.is_finite() && b.is_finite() && c.is_finite()) {
                self.warnings.non_finite_positions += 1;
            } else if is_degenerate(a, b, c) {
                self.warnings.degenerate_triangles += 1;
            } else {
                let mirrored = tri.iter().filter(|&&v| posed.mirrored[v as usize]).count();
                kept.push(if mirrored >= 2 {
                    [tri[0], tri[2], tri[1]]
                } else {
                    tri
                });
            }
        }

        // Step 3 - normals: the file's, transformed, where valid; else area-weighted face normals.
        let mut normals: Vec<DVec3> = (posed.normals).unwrap_or(vec![DVec3::ZERO; positions.len()]);
        let invalid: Vec<bool> = normals
            .iter()
            .map(|n| !(n.is_finite() && n.length() > 0.5))
            .collect();
        if invalid.iter().any(|&b| b) {
            let mut sums = vec![DVec3::ZERO; positions.len()];
            for tri in &kept {
                let [a, b, c] = tri.map(|v| positions[v as usize]);
                let face = (b - a).cross(c - a);
                tri.iter().for_each(|&v| sums[v as usize] += face);
            }
            for (v, bad) in invalid.iter().enumerate() {
                if *bad {
                    normals[v] = sums[v].normalize_or(DVec3::Z);
                }
            }
        }

        // Step 4 - append referenced vertices only, remapping indices.
        let mut remap = vec![u32::MAX; positions.len()];
        let staging = &mut self.staging;
        for tri in &kept {
            let mut out = [0u32; 3];
            for (k, &v) in tri.iter().enumerate() {
                let v = v as usize;
                if remap[v] == u32::MAX {
                    remap[v] = staging.world.len() as u32;
                    staging.world.push(positions[v]);
                    staging.vertices.normal.push(normals[v].as_vec3());
                    if invalid[v] {
                        self.warnings.computed_normals += 1;
                    }
                    staging
                        .vertices
                        .illuminance
                        .push(source.illuminance.as_ref().map_or(Vec3::ZERO, |e| e[v]));
                    let uv = source.uvs.as_ref().map_or(Vec2::ZERO, |t| t[v]);
                    staging
                        .vertices
                        .uv
                        .push(if uv.is_finite() { uv } else { Vec2::ZERO });
                }
                out[k] = remap[v];
            }
            staging.triangles.push(Triangle {
                vertices: out,
                material,
            });
        }
        Ok(())
    }
}

/// A triangle is degenerate when its area is negligible against its edge lengths (a sliver whose
/// sine of the largest angle is below 1e-10, or repeated vertices).
fn is_degenerate(a: DVec3, b: DVec3, c: DVec3) -> bool {
    let twice_area = (b - a).cross(c - a).length();
    let longest_sq = (b - a)
        .length_squared()
        .max((c - a).length_squared())
        .max((c - b).length_squared());
    twice_area.is_nan() || twice_area <= 1e-10 * longest_sq
}

/// The triangles a primitive declares (before degenerate ones are dropped), from its accessor
/// counts alone.
/// The vertices a triangle primitive declares (its POSITION count); 0 for other modes, which
/// are skipped unread.
fn declared_vertices(primitive: &gltf::Primitive) -> u64 {
    match primitive.mode() {
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => primitive
            .get(&gltf::Semantic::Positions)
            .map_or(0, |p| p.count() as u64),
        _ => 0,
    }
}

fn declared_triangles(primitive: &gltf::Primitive) -> u64 {
    let vertices = match primitive.indices() {
        Some(indices) => indices.count(),
        None => primitive
            .get(&gltf::Semantic::Positions)
            .map_or(0, |p| p.count()),
    } as u64;
    match primitive.mode() {
        Mode::Triangles => vertices / 3,
        Mode::TriangleStrip | Mode::TriangleFan => vertices.saturating_sub(2),
        _ => 0,
    }
}

/// Triangle list from a triangle mode and its indices (glTF 2.0, 3.7.2.1).
pub(crate) fn triangulate(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    let n = indices.len();
    match mode {
        Mode::Triangles => indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i], indices[i + 1], indices[i + 2]]
                } else {
                    [indices[i], indices[i + 2], indices[i + 1]]
                }
            })
            .collect(),
        Mode::TriangleFan => (0..n.saturating_sub(2))
            .map(|i| [indices[i + 1], indices[i + 2], indices[0]])
            .collect(),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => Vec::new(),
    }
}

/// NaN, infinite and negative components become 0, each counted.
fn sanitise_illuminance(values: &mut [Vec3], warnings: &mut Warnings) {
    for v in values.iter_mut() {
        for c in v.as_mut() {
            if c.is_nan() {
                warnings.nan_illuminance += 1;
                *c = 0.0;
            } else if c.is_infinite() {
                warnings.inf_illuminance += 1;
                *c = 0.0;
            } else if *c < 0.0 {
                warnings.negative_illuminance += 1;
                *c = 0.0;
            } else if *c > MAX_ILLUMINANCE {
                warnings.clamped_illuminance += 1;
                *c = MAX_ILLUMINANCE;
            }
        }
    }
}

/// Largest illuminance kept, lux (sunlight is about 10⁵): the stages sum and weight values in
/// f32, and sums of values near f32's largest overflow to infinity (3.4·10³⁸ lux baked black
/// texels). Larger values are clamped and counted.
pub const MAX_ILLUMINANCE: f32 = 1e20;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_follow_the_spec() {
        let idx = [0, 1, 2, 3, 4];
        assert_eq!(
            triangulate(Mode::TriangleStrip, &idx),
            vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]
        );
        assert_eq!(
            triangulate(Mode::TriangleFan, &idx),
            vec![[1, 2, 0], [2, 3, 0], [3, 4, 0]]
        );
        assert_eq!(triangulate(Mode::Triangles, &idx), vec![[0, 1, 2]]);
    }

    #[test]
    fn illuminance_oddities_are_counted_and_zeroed() {
        let mut v = vec![
            Vec3::new(f32::NAN, f32::INFINITY, -1.0),
            Vec3::new(1.0, 2.0, 3.0),
        ];
        let mut w = Warnings::default();
        sanitise_illuminance(&mut v, &mut w);
        assert_eq!(v[0], Vec3::ZERO);
        assert_eq!(v[1], Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(
            (w.nan_illuminance, w.inf_illuminance, w.negative_illuminance),
            (1, 1, 1)
        );
    }

    #[test]
    fn slivers_are_degenerate() {
        let a = DVec3::ZERO;
        assert!(is_degenerate(a, DVec3::X, DVec3::X * 2.0));
        assert!(is_degenerate(a, a, DVec3::Y));
        assert!(!is_degenerate(a, DVec3::X * 1e-4, DVec3::Y * 1e-4));
    }
}
