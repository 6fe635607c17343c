//! The scene model every stage reads: world-space triangles with per-vertex illuminance.
//!
//! # Coordinates
//! Positions are stored as `f32` **relative to [`Scene::origin`]** (an `f64` point, the centre of
//! the scene's world bounds). Node transforms are composed in `f64` from the file's JSON numbers,
//! so a building placed at site coordinates (1e5–1e6 m) keeps sub-millimetre precision: `f32`
//! near the origin resolves about 60 µm at 1 km. Writers add `origin` back on output.
//!
//! # Guarantees after [`read::load`] returns
//! Later stages rely on these and never re-check them:
//! - every position, normal, texture coordinate and illuminance value is finite, and every world
//!   position lies within ±[`read::MAX_COORDINATE`] of the world origin;
//! - every normal has unit length;
//! - illuminance is non-negative and at most [`read::MAX_ILLUMINANCE`] (lux, RGB; a SCALAR
//!   input is copied to all three channels);
//! - every triangle's indices are in range, its three vertices are distinct, its area is not
//!   degenerate, and its winding is counter-clockwise seen from its front (the glTF rule, with
//!   mirroring node transforms already compensated);
//! - every triangle's material id and every material's texture id are in range;
//! - `uv` holds, per vertex, the texture coordinate set its material's base colour texture uses
//!   (zero when the material has no texture);
//! - the scene holds at least one triangle.
//!
//! What the input had that broke these rules is counted in [`Warnings`], never silently fixed.

mod accessor;
mod draco;
mod hierarchy;
mod ktx2;
mod meshopt;
mod pose;
pub mod read;
mod refinement;
mod texture;
mod uri;

use glam::{DVec3, Vec2, Vec3, Vec4};

pub use read::{load, LoadOptions, MemoryLimit, MissingIlluminance};

/// Index into [`Scene::materials`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MaterialId(pub u32);

/// Index into [`Scene::textures`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TextureId(pub u32);

/// A loaded scene. See the module documentation for the guarantees it makes.
#[derive(Clone, Debug)]
pub struct Scene {
    /// World position of the local origin, metres. `world = origin + position`.
    pub origin: DVec3,
    /// Per-vertex data, all the same length.
    pub vertices: Vertices,
    pub triangles: Vec<Triangle>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    /// The cameras of the loaded glTF scene, in node order (the first is the file's default view).
    pub cameras: Vec<Camera>,
    /// What the file held, for `inspect` and the report.
    pub source: SourceSummary,
    pub warnings: Warnings,
}

/// A glTF perspective camera placed by its node: it looks down its local −Z with +Y up.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// The camera's or else its node's name.
    pub name: Option<String>,
    /// World position, metres.
    pub position: DVec3,
    /// World orientation (the node's scale left out).
    pub rotation: glam::DQuat,
    /// Vertical field of view, radians.
    pub yfov: f64,
}

/// Per-vertex attributes (structure of arrays: stages read one attribute at a time).
#[derive(Clone, Debug, Default)]
pub struct Vertices {
    /// Local position (relative to [`Scene::origin`]), metres.
    pub position: Vec<Vec3>,
    /// World-space unit normal.
    pub normal: Vec<Vec3>,
    /// Illuminance, lux, linear RGB.
    pub illuminance: Vec<Vec3>,
    /// Base colour texture coordinate, glTF convention (origin at the image's top-left).
    pub uv: Vec<Vec2>,
}

impl Vertices {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub vertices: [u32; 3],
    pub material: MaterialId,
}

/// The part of a glTF material a bake needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: Option<String>,
    /// Index of the glTF material, `None` for the glTF default material.
    pub source_index: Option<usize>,
    /// Linear RGBA base colour factor. Default: (1, 1, 1, 1).
    pub base_color_factor: Vec4,
    pub base_color_texture: Option<TextureRef>,
    pub double_sided: bool,
}

impl Material {
    /// The glTF default material (spec 3.9.6): white, single-sided, untextured.
    pub fn gltf_default() -> Material {
        Material {
            name: None,
            source_index: None,
            base_color_factor: Vec4::ONE,
            base_color_texture: None,
            double_sided: false,
        }
    }
}

/// A base colour texture as a material uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    pub texture: TextureId,
    /// The glTF `texCoord` set the file names; [`Vertices::uv`] already holds that set.
    pub tex_coord: u32,
}

/// A decoded base colour texture with its sampler.
#[derive(Clone, Debug)]
pub struct Texture {
    /// Index of the glTF texture it came from.
    pub source_index: usize,
    /// 8-bit sRGB-encoded RGBA, row 0 at the top (glTF's UV origin).
    pub image: image::RgbaImage,
    pub wrap_s: Wrap,
    pub wrap_t: Wrap,
}

/// Texture wrap mode (glTF sampler `wrapS` / `wrapT`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    Repeat,
    ClampToEdge,
    MirroredRepeat,
}

/// The input attribute's declared type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IlluminanceType {
    /// "FLOAT", "normalized UNSIGNED_BYTE" or "normalized UNSIGNED_SHORT".
    pub component: &'static str,
    /// "SCALAR", "VEC3" or "VEC4".
    pub dimensions: &'static str,
}

impl std::fmt::Display for IlluminanceType {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{} {}", self.component, self.dimensions)
    }
}

/// What the file held, before flattening.
#[derive(Clone, Debug, Default)]
pub struct SourceSummary {
    pub meshes: usize,
    /// Primitives of all meshes in the file (each counted once, however often it is placed).
    pub primitives: usize,
    /// Mesh placements (node → mesh) in the scene that was loaded.
    pub mesh_instances: usize,
    /// Name of the illuminance attribute read.
    pub attribute: String,
    /// Types of the illuminance attribute seen, each listed once.
    pub illuminance_types: Vec<IlluminanceType>,
}

/// Counts of recoverable oddities in the input. Each is counted, reported and handled as its doc
/// says; none stops loading.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Warnings {
    /// Zero-area triangles (including repeated indices); dropped.
    pub degenerate_triangles: usize,
    /// Triangles with a non-finite vertex position; dropped.
    pub non_finite_positions: usize,
    /// Triangles with a vertex far outside the rest of the scene (see
    /// [`read::OUTLIER_FACTOR`]) or beyond ±[`read::MAX_COORDINATE`]; dropped, so one stray
    /// vertex cannot inflate the extent, and no length overflows f32.
    pub outlier_positions: usize,
    /// Triangles with a texture coordinate beyond ±[`read::MAX_UV`], where f32 cannot address
    /// a texel; dropped.
    pub outlier_uvs: usize,
    /// NaN illuminance components; set to 0.
    pub nan_illuminance: usize,
    /// Infinite illuminance components; set to 0.
    pub inf_illuminance: usize,
    /// Negative illuminance components; set to 0.
    pub negative_illuminance: usize,
    /// Illuminance components above [`read::MAX_ILLUMINANCE`]; clamped to it.
    pub clamped_illuminance: usize,
    /// Vertex normals missing, zero or non-finite, computed from the triangles instead.
    pub computed_normals: usize,
    /// Primitives of points or lines; skipped.
    pub non_triangle_primitives: usize,
    /// Primitives without the illuminance attribute, read as zero (`--missing-illuminance zero`).
    pub missing_illuminance_zeroed: usize,
    /// Primitives without the illuminance attribute, skipped (`--missing-illuminance skip`).
    pub missing_illuminance_skipped: usize,
    /// Primitives whose illuminance is VEC4: the alpha is ignored.
    pub illuminance_alpha_ignored: usize,
    /// Primitives without COLOR_0 under `--attribute COLOR_0`: white, as glTF defines it
    /// (1.0 of `--illuminance-scale` lux).
    pub missing_color_white: usize,
    /// Names of extensions the file uses that lumatlas ignores.
    pub ignored_extensions: Vec<String>,
    /// A file from gltf-transform or gltfpack whose mesh looks simplified after it was lit
    /// (`refinement.rs`): how many times longer than the typical edge the edges are across
    /// which the illuminance jumps, in hundredths.
    pub simplified_after_lighting: Option<u32>,
}

impl Warnings {
    /// Human-readable lines, one per non-zero count.
    pub fn lines(&self) -> Vec<String> {
        let counts = [
            (self.degenerate_triangles, "degenerate triangles dropped"),
            (
                self.non_finite_positions,
                "triangles with non-finite positions dropped",
            ),
            (
                self.outlier_positions,
                "triangles with a vertex far outside the rest of the scene (or beyond ±1e10 m) dropped",
            ),
            (
                self.outlier_uvs,
                "triangles with texture coordinates beyond ±65536 dropped",
            ),
            (self.nan_illuminance, "NaN illuminance values set to 0"),
            (self.inf_illuminance, "infinite illuminance values set to 0"),
            (
                self.negative_illuminance,
                "negative illuminance values set to 0",
            ),
            (
                self.clamped_illuminance,
                "illuminance values above 1e20 lux clamped",
            ),
            (
                self.computed_normals,
                "vertex normals computed (missing or invalid)",
            ),
            (
                self.illuminance_alpha_ignored,
                "primitives with VEC4 illuminance: the alpha ignored",
            ),
            (
                self.non_triangle_primitives,
                "point/line primitives skipped",
            ),
            (
                self.missing_illuminance_zeroed,
                "primitives without illuminance read as 0",
            ),
            (
                self.missing_illuminance_skipped,
                "primitives without illuminance skipped",
            ),
            (
                self.missing_color_white,
                "primitives without COLOR_0 read as white (glTF's default)",
            ),
        ];
        let mut lines: Vec<String> = counts
            .iter()
            .filter(|(n, _)| *n > 0)
            .map(|(n, what)| format!("{n} {what}"))
            .collect();
        if let Some(ratio) = self.simplified_after_lighting {
            lines.push(format!(
                "the mesh looks simplified after lighting: its illuminance jumps sit on edges {:.1} × longer than the typical edge, where a lighting mesh is refined (a file from gltf-transform optimize: run it with --simplify false)",
                ratio as f64 / 100.0
            ));
        }
        if !self.ignored_extensions.is_empty() {
            lines.push(format!(
                "extensions ignored: {}",
                self.ignored_extensions.join(", ")
            ));
        }
        lines
    }
}

/// Axis-aligned bounds in `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: DVec3,
    pub max: DVec3,
}

impl Bounds {
    pub const EMPTY: Bounds = Bounds {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    pub fn include(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub fn center(&self) -> DVec3 {
        (self.min + self.max) * 0.5
    }

    pub fn size(&self) -> DVec3 {
        self.max - self.min
    }
}

impl Scene {
    /// World-space bounds of all vertices.
    pub fn world_bounds(&self) -> Bounds {
        let mut b = Bounds::EMPTY;
        for p in &self.vertices.position {
            b.include(self.origin + p.as_dvec3());
        }
        b
    }

    /// World position of vertex `v`, in `f64`.
    pub fn world_position(&self, v: u32) -> DVec3 {
        self.origin + self.vertices.position[v as usize].as_dvec3()
    }

    /// Area of one triangle, m².
    pub fn triangle_area(&self, t: &Triangle) -> f64 {
        let [a, b, c] = t
            .vertices
            .map(|v| self.vertices.position[v as usize].as_dvec3());
        0.5 * (b - a).cross(c - a).length()
    }

    /// Total surface area, m².
    pub fn surface_area(&self) -> f64 {
        self.triangles.iter().map(|t| self.triangle_area(t)).sum()
    }
}

#[cfg(test)]
impl Scene {
    /// A scene of one default material from world-space triangles, for tests. Vertices are
    /// shared as `triangles` index them; normals are the mean of the adjacent face normals.
    pub(crate) fn from_triangles(
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        illuminance: &[Vec3],
    ) -> Scene {
        let mut bounds = Bounds::EMPTY;
        positions.iter().for_each(|p| bounds.include(*p));
        let origin = bounds.center();
        let mut normal = vec![DVec3::ZERO; positions.len()];
        for t in triangles {
            let [a, b, c] = t.map(|v| positions[v as usize]);
            let face = (b - a).cross(c - a);
            t.iter().for_each(|&v| normal[v as usize] += face);
        }
        Scene {
            origin,
            vertices: Vertices {
                position: positions.iter().map(|p| (*p - origin).as_vec3()).collect(),
                normal: normal.iter().map(|n| n.normalize().as_vec3()).collect(),
                illuminance: illuminance.to_vec(),
                uv: vec![Vec2::ZERO; positions.len()],
            },
            triangles: triangles
                .iter()
                .map(|&vertices| Triangle {
                    vertices,
                    material: MaterialId(0),
                })
                .collect(),
            materials: vec![Material::gltf_default()],
            textures: Vec::new(),
            cameras: Vec::new(),
            source: SourceSummary::default(),
            warnings: Warnings::default(),
        }
    }
}
