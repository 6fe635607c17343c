//! Deterministic lit sample scenes with the character of optical-simulation output: a mesh
//! refined adaptively where illuminance changes fast (and, on curved pieces, where the surface
//! bends), per-vertex illuminance from ray-cast area lights, spot lights and suns with soft
//! shadows plus an ambient term, procedural diffuse textures (some on repeating UVs) embedded in
//! the GLB.
//!
//! Light-emitting panels (lamps, window panes) carry the illuminance that makes their luminance
//! ρE/π equal their emitted luminance, so a baked view shows them at their real brightness.

mod curved;
mod gallery;
mod glb;
mod light;
mod raycast;
mod refine;
mod scenes;
mod surface;
mod texture;

use std::path::Path;

use glam::Vec3;
use rayon::prelude::*;

use crate::error::SampleError;
use glb::{GlbCamera, GlbMaterial, GlbMesh, GlbPrimitive};
use light::{Lighting, RectLight, SpotLight, Sun};
use refine::RefineParams;
use surface::Piece;
use texture::Pattern;

/// Default triangle target of `cabin`.
pub const DEFAULT_CABIN_TRIANGLES: usize = 1_000_000;
/// The smallest and largest cabin triangle targets accepted.
pub const CABIN_TRIANGLES: std::ops::RangeInclusive<usize> = 20_000..=20_000_000;

/// Which sample to make.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleName {
    /// Cornell-style box: two blocks, an area light, coloured walls, a tiled floor.
    Cornell,
    /// A room: a window with a sun patch, a door in a frame, a table, a brick wall.
    Room,
    /// An aircraft-cabin-like interior whose size follows the triangle target.
    Cabin { triangles: usize },
    /// A gallery of curved, textured objects under spot lights and area lights.
    Gallery,
    /// A classroom under trough luminaires: sharp ridges across charts 8 cm wide.
    Classroom,
}

impl SampleName {
    /// Parses a sample name; `triangles` applies to `cabin` only.
    pub fn parse(name: &str, triangles: Option<usize>) -> Result<SampleName, SampleError> {
        let sample = match name {
            "cornell" => SampleName::Cornell,
            "room" => SampleName::Room,
            "gallery" => SampleName::Gallery,
            "classroom" => SampleName::Classroom,
            "cabin" => {
                let n = triangles.unwrap_or(DEFAULT_CABIN_TRIANGLES);
                if !CABIN_TRIANGLES.contains(&n) {
                    return Err(SampleError::TriangleCount(
                        n,
                        "cabin takes 20,000 to 20,000,000",
                    ));
                }
                SampleName::Cabin { triangles: n }
            }
            other => return Err(SampleError::UnknownSample(other.to_string())),
        };
        if triangles.is_some() && !matches!(sample, SampleName::Cabin { .. }) {
            return Err(SampleError::TriangleCount(
                triangles.unwrap_or(0),
                "--triangles applies to cabin only",
            ));
        }
        Ok(sample)
    }
}

/// What was written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleStats {
    pub triangles: usize,
    pub vertices: usize,
    pub materials: usize,
    /// Planar pieces the scene is built of (box faces, wall pieces, panels).
    pub surfaces: usize,
    /// Curved pieces (sphere faces, surfaces of revolution, cloth).
    pub curved: usize,
    pub bytes: usize,
}

/// A material of a sample scene.
pub(crate) struct SampleMaterial {
    name: &'static str,
    /// Linear RGB base colour factor.
    color: Vec3,
    pattern: Option<Pattern>,
    double_sided: bool,
}

/// Everything a sample scene is made of, before meshing and lighting.
#[derive(Default)]
pub(crate) struct Blueprint {
    materials: Vec<SampleMaterial>,
    objects: Vec<String>,
    builder: surface::Builder,
    lights: Vec<RectLight>,
    spots: Vec<SpotLight>,
    suns: Vec<Sun>,
    /// Share of the interreflected light the ambient term keeps (see [`ambient`]): a uniform term
    /// cannot know that corners, openings and furniture lose most of it.
    indirect: f32,
    refine: Option<RefineParams>,
    camera: Option<GlbCamera>,
}

impl SampleMaterial {
    /// Mean linear reflectance: the factor times the texture's mean (sRGB-decoded).
    fn reflectance(&self) -> Vec3 {
        let Some(pattern) = self.pattern else {
            return self.color;
        };
        let image = pattern.image();
        let decode = crate::shading::srgb8_to_linear;
        let sum = image.pixels().fold(Vec3::ZERO, |acc, p| {
            acc + Vec3::new(decode(p[0]), decode(p[1]), decode(p[2]))
        });
        self.color * sum / (image.width() * image.height()) as f32
    }
}

/// The classic ambient estimate of progressive radiosity (Cohen et al. 1988): the area-weighted
/// mean of reflected direct light, multiplied out over all bounces, 1 / (1 − ρ̄). Direct light is
/// sampled on a small grid per piece.
fn ambient(pieces: &[&dyn Piece], reflectance: &[Vec3], lighting: &Lighting) -> Vec3 {
    let per_surface: Vec<(Vec3, f32, Vec3)> = pieces
        .par_iter()
        .filter(|s| s.emission().is_none())
        .map(|s| {
            let area = s.area();
            let n = (area.sqrt().ceil() as usize).clamp(1, 4);
            let mut e = Vec3::ZERO;
            for i in 0..n {
                for j in 0..n {
                    let (a, b) = ((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                    e += lighting.direct(s.point(a, b), s.normal(a, b));
                }
            }
            let rho = reflectance[s.paint().material];
            (rho * e / (n * n) as f32 * area, area, rho * area)
        })
        .collect();
    let (reflected, area, rho) = per_surface
        .iter()
        .fold((Vec3::ZERO, 0.0, Vec3::ZERO), |(r, a, p), (r1, a1, p1)| {
            (r + *r1, a + a1, p + *p1)
        });
    let mean_rho = (rho / area).min(Vec3::splat(0.95));
    reflected / area / (Vec3::ONE - mean_rho)
}

impl Blueprint {
    fn material(&mut self, name: &'static str, color: Vec3, pattern: Option<Pattern>) -> usize {
        self.materials.push(SampleMaterial {
            name,
            color,
            pattern,
            double_sided: false,
        });
        self.materials.len() - 1
    }

    fn object(&mut self, name: impl Into<String>) -> usize {
        self.objects.push(name.into());
        self.objects.len() - 1
    }
}

/// Generates a sample and returns its GLB bytes.
pub fn generate(sample: &SampleName) -> Result<(Vec<u8>, SampleStats), SampleError> {
    let blueprint = match *sample {
        SampleName::Cornell => scenes::cornell(),
        SampleName::Room => scenes::room(),
        SampleName::Cabin { triangles } => scenes::cabin(triangles),
        SampleName::Gallery => gallery::gallery(),
        SampleName::Classroom => scenes::classroom(),
    };
    build(blueprint)
}

/// Generates a sample and writes it to `path` (atomically: a partial file never has its name):
/// GLB, or for a `.gltf` path the JSON there and its buffer beside it as `NAME.bin`. The file
/// is created before the scene is generated (a large cabin takes seconds), so an unwritable
/// path fails at once.
pub fn write(sample: &SampleName, path: &Path) -> Result<SampleStats, SampleError> {
    let gltf = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
    let mut outcome = None;
    let written = crate::write::atomic_write(path, |w| {
        let (bytes, stats) = match generate(sample) {
            Ok(generated) => generated,
            Err(e) => {
                outcome = Some(Err(e));
                return Err(std::io::Error::other("not generated"));
            }
        };
        let bytes = if gltf {
            match separate_buffer(&bytes, path) {
                Ok(json) => json,
                Err(e) => {
                    outcome = Some(Err(e));
                    return Err(std::io::Error::other("not written"));
                }
            }
        } else {
            bytes
        };
        outcome = Some(Ok(stats));
        std::io::Write::write_all(w, &bytes)
    });
    match (written, outcome) {
        (_, Some(Err(e))) => Err(e),
        (Err(e), _) => Err(write_error(e)),
        (Ok(()), Some(Ok(stats))) => Ok(stats),
        (Ok(()), None) => Err(SampleError::Encode("nothing generated".to_string())),
    }
}

fn write_error(e: crate::write::WriteError) -> SampleError {
    match e {
        crate::write::WriteError::Io { path, source } => SampleError::Write { path, source },
        crate::write::WriteError::Encode(message) => SampleError::Encode(message),
    }
}

/// A GLB's JSON with its buffer moved to `NAME.bin` beside `gltf` (written here): the JSON
/// bytes to write to `gltf`.
fn separate_buffer(glb: &[u8], gltf: &Path) -> Result<Vec<u8>, SampleError> {
    let internal = |what: &str| SampleError::Encode(format!("GLB split: {what}"));
    let word = |at: usize| -> Result<usize, SampleError> {
        glb.get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
            .ok_or_else(|| internal("truncated"))
    };
    // Header (12 bytes), then the JSON chunk and the BIN chunk, each length + type + data.
    let json_len = word(12)?;
    let json = glb
        .get(20..20 + json_len)
        .ok_or_else(|| internal("JSON chunk"))?;
    let bin_at = 20 + json_len;
    let bin_len = word(bin_at)?;
    let bin = glb
        .get(bin_at + 8..bin_at + 8 + bin_len)
        .ok_or_else(|| internal("BIN chunk"))?;
    let mut document: serde_json::Value =
        serde_json::from_slice(json).map_err(|e| internal(&e.to_string()))?;
    let buffer = &mut document["buffers"][0];
    let byte_length = buffer["byteLength"]
        .as_u64()
        .ok_or_else(|| internal("buffer length"))? as usize;
    let stem = gltf
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".to_string());
    let name = format!("{stem}.bin");
    buffer["uri"] = serde_json::Value::String(name.clone());
    let bin = bin
        .get(..byte_length)
        .ok_or_else(|| internal("buffer longer than its chunk"))?;
    crate::write::atomic_write(&gltf.with_file_name(&name), |w| {
        std::io::Write::write_all(w, bin)
    })
    .map_err(write_error)?;
    serde_json::to_vec(&document).map_err(|e| internal(&e.to_string()))
}

fn build(blueprint: Blueprint) -> Result<(Vec<u8>, SampleStats), SampleError> {
    let Blueprint {
        materials,
        objects,
        builder,
        lights,
        spots,
        suns,
        indirect,
        refine,
        camera,
    } = blueprint;
    let surface::Builder { surfaces, curved } = builder;
    // Planar pieces first, so that scenes without curved ones keep their order.
    let pieces: Vec<&dyn Piece> = surfaces
        .iter()
        .map(|s| s as &dyn Piece)
        .chain(curved.iter().map(|c| c as &dyn Piece))
        .collect();
    let internal = |what: &str| SampleError::Encode(what.to_string());
    let refine = refine.ok_or_else(|| internal("no refinement parameters"))?;
    let camera = camera.ok_or_else(|| internal("no camera"))?;

    // Step 1 - light: occluders are all pieces but the emitting ones.
    let occluders: Vec<[Vec3; 3]> = pieces
        .par_iter()
        .filter(|s| s.emission().is_none())
        .flat_map_iter(|s| s.occluder_triangles())
        .collect();
    let mut lighting = Lighting::new(lights, spots, suns, raycast::Occluders::new(&occluders));
    let reflectance: Vec<Vec3> = materials.iter().map(SampleMaterial::reflectance).collect();
    lighting.set_ambient(ambient(&pieces, &reflectance, &lighting) * indirect);
    let emitted: Vec<Option<Vec3>> = pieces
        .iter()
        .map(|s| {
            let rho = reflectance[s.paint().material].max(Vec3::splat(1e-3));
            s.emission().map(|l| l * std::f32::consts::PI / rho)
        })
        .collect();

    // Step 2 - mesh adaptively.
    let meshed = refine::mesh(&pieces, &emitted, &lighting, &refine);

    // Step 3 - group by object and material, in order of first appearance.
    let mut meshes: Vec<GlbMesh> = objects
        .iter()
        .map(|name| GlbMesh {
            name: name.clone(),
            primitives: Vec::new(),
        })
        .collect();
    let (mut triangles, mut vertices) = (0, 0);
    for (piece, m) in pieces.iter().zip(meshed) {
        let paint = piece.paint();
        let textured = materials[paint.material].pattern.is_some();
        let mesh = &mut meshes[paint.object];
        let primitive = match mesh
            .primitives
            .iter()
            .position(|p| p.material == paint.material)
        {
            Some(k) => &mut mesh.primitives[k],
            None => {
                mesh.primitives.push(GlbPrimitive {
                    material: paint.material,
                    positions: Vec::new(),
                    normals: Vec::new(),
                    tex_coords: textured.then(Vec::new),
                    illuminance: Vec::new(),
                    triangles: Vec::new(),
                });
                mesh.primitives.last_mut().expect("just pushed")
            }
        };
        let offset = primitive.positions.len() as u32;
        triangles += m.triangles.len();
        vertices += m.positions.len();
        primitive.normals.extend(m.normals);
        primitive.positions.extend(m.positions);
        primitive.illuminance.extend(m.illuminance);
        if let Some(t) = &mut primitive.tex_coords {
            t.extend(m.tex_coords);
        }
        primitive
            .triangles
            .extend(m.triangles.iter().map(|t| t.map(|i| i + offset)));
    }
    meshes.retain(|m| !m.primitives.is_empty());

    // Step 4 - textures and the container.
    let glb_materials: Vec<GlbMaterial> = materials
        .iter()
        .map(|m| {
            let texture_png = m
                .pattern
                .map(|p| {
                    let mut png = Vec::new();
                    p.image()
                        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                        .map(|_| png)
                        .map_err(|e| internal(&e.to_string()))
                })
                .transpose()?;
            Ok(GlbMaterial {
                name: m.name.to_string(),
                base_color: [m.color.x, m.color.y, m.color.z, 1.0],
                texture_png,
                double_sided: m.double_sided,
            })
        })
        .collect::<Result<_, SampleError>>()?;
    let bytes = glb::encode(&glb_materials, &meshes, &camera, "lumatlas sample");
    let stats = SampleStats {
        triangles,
        vertices,
        materials: glb_materials.len(),
        surfaces: surfaces.len(),
        curved: curved.len(),
        bytes: bytes.len(),
    };
    Ok((bytes, stats))
}
