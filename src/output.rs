//! The mesh the writers write: per atlas (and per double-sidedness, which VRML and glTF set per
//! shape or material), the charts' triangles with their atlas texture coordinates.
//!
//! Every chart gets its own vertices, so chart borders are texture seams. A vertex's texture
//! coordinates come from its chart coordinates ([`charts::projected`]: the plane's, or an
//! xatlas chart's per-triangle ones, where a scene vertex takes one pair per chart). A tile's
//! triangles are clipped to the tile's rectangle in chart coordinates and re-triangulated as
//! fans; the clipped points take positions by barycentric interpolation, exact because chart
//! coordinates are linear in position on each triangle. Texture coordinates follow glTF (origin
//! at the image's top-left).

use std::collections::HashMap;

use glam::{DQuat, DVec2, DVec3, Vec2, Vec3};

use crate::charts::{self, Chart, ChartId};
use crate::layout::{Layout, Placed};
use crate::raster::atlas_uv;
use crate::scene::{Camera, MaterialId, Scene};
use crate::AtlasId;

/// The writers' input.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputMesh {
    /// World position of the local origin, metres (as [`Scene::origin`]).
    pub origin: DVec3,
    pub parts: Vec<Part>,
    /// The viewpoints to write ([`views`]), the default first.
    pub views: Vec<View>,
}

/// A viewpoint the writers write (a VRML `Viewpoint`, a glTF camera).
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    pub name: String,
    /// World position, metres.
    pub position: DVec3,
    /// World orientation: the view looks down its −Z with +Y up (as VRML and glTF cameras do).
    pub rotation: DQuat,
    /// Vertical field of view, radians.
    pub yfov: f64,
}

/// Field of view of the viewpoints lumatlas adds, radians (about 52°).
const ADDED_YFOV: f64 = 0.9;
/// Eye height of the inside viewpoint above the floor (the bounds' lowest y), metres.
const EYE_HEIGHT_M: f64 = 1.6;

/// A view towards `direction` with a level horizon: yaw about +Y, then pitch about the view's
/// own x, and no roll. (A single rotation from −Z onto the direction rolls the camera: 6° on the
/// room, which view3dscene showed as written and X_ITE straightened.)
pub fn level_rotation(direction: DVec3) -> DQuat {
    let yaw = (-direction.x).atan2(-direction.z);
    let pitch = direction.y.atan2(direction.x.hypot(direction.z));
    DQuat::from_rotation_y(yaw) * DQuat::from_rotation_x(pitch)
}

/// The viewpoints of a mesh: the input's cameras (the first is the default), then one inside at
/// eye height near one end of the longest horizontal axis looking along it, then an overview
/// from outside the bounds' front-upper corner. None for an empty mesh.
pub fn views(cameras: &[Camera], origin: DVec3, parts: &[Part]) -> Vec<View> {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in parts.iter().flat_map(|p| &p.positions) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if !lo.is_finite() {
        return Vec::new();
    }
    let (lo, hi) = (lo.as_dvec3() + origin, hi.as_dvec3() + origin);
    let mut views: Vec<View> = cameras
        .iter()
        .enumerate()
        .map(|(i, c)| View {
            name: c.name.clone().unwrap_or_else(|| format!("camera {i}")),
            position: c.position,
            rotation: c.rotation,
            yfov: c.yfov,
        })
        .collect();
    let (centre, size) = ((lo + hi) * 0.5, hi - lo);
    // Inside: a tenth of the way along the longer horizontal side, at eye height (or 60 % of a
    // lower scene's height), looking towards the far end.
    let along = if size.x >= size.z { DVec3::X } else { DVec3::Z };
    let mut eye = centre - along * (0.4 * size.dot(along));
    eye.y = lo.y + EYE_HEIGHT_M.min(0.6 * size.y);
    views.push(View {
        name: "inside".to_string(),
        position: eye,
        rotation: level_rotation(along),
        yfov: ADDED_YFOV,
    });
    let radius = (size.length() * 0.5).max(1e-3);
    let eye = centre + DVec3::new(0.6, 0.5, 1.0).normalize() * radius * 2.2;
    views.push(View {
        name: "overview".to_string(),
        position: eye,
        rotation: level_rotation(centre - eye),
        yfov: ADDED_YFOV,
    });
    views
}

/// Triangles sharing one atlas and one double-sidedness.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    pub atlas: AtlasId,
    pub double_sided: bool,
    /// The input material of every triangle, when parts are split by material
    /// ([`Split::Material`]).
    pub material: Option<MaterialId>,
    /// Local positions (relative to [`OutputMesh::origin`]), metres.
    pub positions: Vec<Vec3>,
    /// Atlas texture coordinates, glTF convention.
    pub uvs: Vec<Vec2>,
    /// The input's base colour texture coordinates ([`Split::Material`] only; else empty).
    pub source_uvs: Vec<Vec2>,
    /// Counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
    /// The chart of each triangle (index into the bake's chart list, same order as
    /// `triangles`); the writers ignore it, the error measurement reads it.
    pub triangle_charts: Vec<ChartId>,
}

impl OutputMesh {
    pub fn triangle_count(&self) -> usize {
        self.parts.iter().map(|p| p.triangles.len()).sum()
    }
}

/// How triangles of one atlas are split into parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// By double-sidedness: the baked texture is all a viewer needs (VRML, unlit glTF).
    DoubleSided,
    /// By input material, keeping its base colour UVs (glTF lightmap mode).
    Material,
}

/// Builds the output mesh of a bake: `charts` placed by `layout` with `padding` gutter texels.
pub fn build(
    scene: &Scene,
    charts: &[Chart],
    layout: &Layout,
    padding: u32,
    split: Split,
) -> OutputMesh {
    let mut parts = Vec::new();
    for (a, atlas) in layout.atlases.iter().enumerate() {
        let size = (atlas.width, atlas.height);
        let keys: Vec<(bool, Option<MaterialId>)> = match split {
            Split::DoubleSided => vec![(false, None), (true, None)],
            Split::Material => (0..scene.materials.len() as u32)
                .map(|m| {
                    (
                        scene.materials[m as usize].double_sided,
                        Some(MaterialId(m)),
                    )
                })
                .collect(),
        };
        for (double_sided, material) in keys {
            let mut part = Part {
                atlas: AtlasId(a as u32),
                double_sided,
                material,
                positions: Vec::new(),
                uvs: Vec::new(),
                source_uvs: Vec::new(),
                triangles: Vec::new(),
                triangle_charts: Vec::new(),
            };
            for placed in &atlas.charts {
                let chart = &charts[placed.chart];
                let wanted = match material {
                    Some(m) => chart.material == m,
                    None => scene.materials[chart.material.0 as usize].double_sided == double_sided,
                };
                if wanted {
                    add_chart(scene, chart, placed, padding, size, &mut part);
                    let id = ChartId(placed.chart as u32);
                    part.triangle_charts.resize(part.triangles.len(), id);
                }
            }
            if !part.triangles.is_empty() {
                parts.push(part);
            }
        }
    }
    OutputMesh {
        origin: scene.origin,
        views: views(&scene.cameras, scene.origin, &parts),
        parts,
    }
}

fn add_chart(
    scene: &Scene,
    chart: &Chart,
    placed: &Placed,
    padding: u32,
    size: (u32, u32),
    part: &mut Part,
) {
    let uv = |plane: DVec2| atlas_uv(placed, chart, padding, size, plane);
    let projected = charts::projected(scene, chart);
    match chart.tile {
        None => {
            // Shared source vertices stay shared within the chart (where their chart
            // coordinates agree, as they do but across an xatlas cut).
            let mut index: HashMap<(u32, u64, u64), u32> = HashMap::new();
            for (&t, plane) in chart.triangles.iter().zip(&projected) {
                let vertices = scene.triangles[t as usize].vertices;
                let ids = [0, 1, 2].map(|k| {
                    let (v, q) = (vertices[k], plane[k]);
                    let key = (v, q.x.to_bits(), q.y.to_bits());
                    *index.entry(key).or_insert_with(|| {
                        part.positions.push(scene.vertices.position[v as usize]);
                        part.uvs.push(uv(q));
                        if part.material.is_some() {
                            part.source_uvs.push(scene.vertices.uv[v as usize]);
                        }
                        (part.positions.len() - 1) as u32
                    })
                });
                part.triangles.push(ids);
            }
        }
        Some(_) => {
            // Points are shared by plane position, to a millionth of the tile: clip points on an
            // edge two triangles share differ only by rounding.
            let scale = 1e-6 * chart.rect.size().max_element();
            let mut index: HashMap<(i64, i64), u32> = HashMap::new();
            for (&t, &plane) in chart.triangles.iter().zip(&projected) {
                let ids = scene.triangles[t as usize].vertices;
                let corners = ids.map(|v| scene.vertices.position[v as usize].as_dvec3());
                let source = ids.map(|v| scene.vertices.uv[v as usize]);
                let mut polygon = charts::clip_to_rect(&plane, &chart.rect);
                // A vertex on the border comes out twice: drop repeats (they make slivers).
                polygon.dedup_by(|a, b| (*a - *b).length() <= scale);
                while polygon.len() > 1
                    && (polygon[0] - polygon[polygon.len() - 1]).length() <= scale
                {
                    polygon.pop();
                }
                if polygon.len() < 3 {
                    continue;
                }
                let area = (plane[1] - plane[0]).perp_dot(plane[2] - plane[0]);
                let mut vertex = |q: DVec2, part: &mut Part| -> u32 {
                    let key = ((q.x / scale).round() as i64, (q.y / scale).round() as i64);
                    *index.entry(key).or_insert_with(|| {
                        // Barycentric coordinates of the point in the source triangle.
                        let b1 = (q - plane[0]).perp_dot(plane[2] - plane[0]) / area;
                        let b2 = (plane[1] - plane[0]).perp_dot(q - plane[0]) / area;
                        let p = corners[0]
                            + (corners[1] - corners[0]) * b1
                            + (corners[2] - corners[0]) * b2;
                        part.positions.push(p.as_vec3());
                        part.uvs.push(uv(q));
                        if part.material.is_some() {
                            let (b1, b2) = (b1 as f32, b2 as f32);
                            part.source_uvs.push(
                                source[0]
                                    + (source[1] - source[0]) * b1
                                    + (source[2] - source[0]) * b2,
                            );
                        }
                        (part.positions.len() - 1) as u32
                    })
                };
                let ids: Vec<u32> = polygon.iter().map(|&q| vertex(q, part)).collect();
                for k in 1..polygon.len() - 1 {
                    let fan = (polygon[k] - polygon[0]).perp_dot(polygon[k + 1] - polygon[0]);
                    if fan > scale * scale
                        && ids[0] != ids[k]
                        && ids[k] != ids[k + 1]
                        && ids[0] != ids[k + 1]
                    {
                        part.triangles.push([ids[0], ids[k], ids[k + 1]]);
                    }
                }
            }
        }
    }
}
