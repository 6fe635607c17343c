//! Every bake measures its own error, on what it writes, as a viewer would see it.
//!
//! The points are [`ERROR_SAMPLES`] stratified area-uniform points
//! ([`crate::shading::StratifiedPoints`], fixed seed) of the output mesh as the VRML and
//! the unlit glTF write it: the simplified triangles, their `f32` positions and atlas UVs. The
//! baked value at a point is a bilinear, clamp-to-edge lookup of the 8-bit atlas as written
//! (rounded display values) at the UV interpolated barycentrically on its triangle — what a
//! viewer shows. The reference is the tone-mapped quantity computed exactly from the input
//! ([`crate::shading`]) at the matching input point: the nearest point, in space, of the input
//! triangles of the output triangle's chart (the chart is what that triangle simplifies, which
//! also keeps the two sides of a thin object apart). The chart's plane only indexes the search
//! ([`ChartGrid`]). It must not choose the point: the point with the same plane coordinates is
//! where the atlas took its value from, so matching through the plane measures the bake against
//! its own assumption. Where a simplified triangle lies off a curved chart, that point slides
//! along the surface by the offset times the tangent of the surface's angle to the chart's
//! direction, so fine texture and shadow detail shows displaced, and only the nearest point
//! sees it. `samples/gallery.glb` at the default 1 mm (2026-12-15): the plane's point lies up
//! to 2 mm (0.3 mm at the 99th percentile) from the nearest one, and the bake measures 47.36 dB
//! through the plane, 46.81 dB at the nearest point (an independent nearest-point measurement,
//! `scripts/crosscheck.py`: 46.75 dB). How far the points lie from the input is reported.
//!
//! Its own chart is not always what a viewer sees behind an output point: where the simplified
//! surface has come nearer to another part of the input (a crease, a layer under a thin
//! coating), the point shows its chart's texture in front of that part. So a point off its
//! chart's input (by more than [`ON_INPUT_M`]) is matched to the nearest input triangle
//! anywhere that faces within 60° of its own triangle ([`SurfaceIndex`]) when that is nearer,
//! and such points are reported on their own ([`GeometricError`]), so that the simplification
//! can keep their charts whole ([`ErrorMeter::charts_off`]).
//!
//! An xatlas chart has no plane: there the point its atlas UV shows starts a search
//! (`locate_under`) for the input point under the output point (along the normal of the input
//! triangle found), so what the simplified triangles' linear UVs distort is measured; its
//! distance in space is reported with the others.
//!
//! Errors are in display levels (0–255, per channel): RMSE over all channels, PSNR with peak
//! 255, and the 99th / 99.9th percentiles and maximum of each point's largest channel error.
//! The relative error is in linear units, where the reference exceeds 1 % of white.

use std::collections::HashMap;

use glam::{DVec2, DVec3, Vec2, Vec3};
use rayon::prelude::*;

use crate::charts::{self, Chart, Projection};
use crate::layout::Layout;
use crate::output::OutputMesh;
use crate::raster::plane_of_atlas_uv;
use crate::scene::Scene;
use crate::shading::{luma, quantity, Quantity, StratifiedPoints};
use crate::surface_index::SurfaceIndex;
use crate::tonemap::ToneMap;

/// Points at which the error is measured.
pub const ERROR_SAMPLES: usize = 1_000_000;
/// Seed of the measuring points.
const ERROR_SEED: u64 = 0x5eed_e440;
/// PSNR reported for an exact bake, dB.
pub const MAX_PSNR_DB: f64 = 99.0;
/// Charts with fewer points than this are not ranked among the worst.
pub const MIN_POINTS_PER_RANKED_CHART: usize = 20;
/// A point is inside a triangle when no barycentric weight is below minus this (rounding).
const INSIDE_TOLERANCE: f64 = 1e-9;
/// A point this close to the input point its chart plane locates, metres, is measured there
/// without a search: no point of the chart can be nearer by more than this (the output's `f32`
/// positions round by about 10⁻⁷ m per metre from the scene's centre, so points on planar
/// charts mostly stop here).
const ON_INPUT_M: f64 = 1e-6;

/// Mip levels the meter measures beyond level 0 (as viewers build them: 2 × 2 means of the
/// 8-bit image, level by level).
pub const MIP_LEVELS_MEASURED: usize = 4;
/// One probe in this many (on a planar chart, matched on its own chart) is also measured at
/// the mip levels: 125,000 of the million, enough for a level's PSNR within about 0.2 dB.
const MIP_PROBE_STRIDE: usize = 8;
/// Reference samples per axis across a level's texel footprint.
const MIP_SAMPLES: usize = 3;

/// A probe measured at the mip levels too.
#[derive(Clone, Copy, Debug)]
struct MipProbe {
    uv: Vec2,
    /// Its level-0 reference (the probe's).
    reference0: Vec3,
    /// Per level 1..=[`MIP_LEVELS_MEASURED`]: the exact signal box-filtered over the level's
    /// texel (its footprint of 2^k × 2^k level-0 texels around the point, on the chart),
    /// display levels.
    reference: [Vec3; MIP_LEVELS_MEASURED],
    /// Bit k − 1: level k's footprint reaches past the chart's edge (a border point).
    border: u8,
}

/// One measuring point, with its reference.
#[derive(Clone, Copy, Debug)]
struct Probe {
    /// The atlas UV as written, interpolated on the output triangle.
    uv: Vec2,
    /// Display levels (0–255, not rounded).
    reference: Vec3,
    /// Luminance of the quantity itself (cd/m² or lux).
    reference_luma: f32,
    /// The reference point is not on the probe's own chart: the simplified surface came nearer
    /// to another part of the input.
    off_chart: bool,
}

/// Where a point lies on a chart's input surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Located {
    /// Scene triangle index.
    pub triangle: u32,
    /// Barycentric weights of the point (or of the triangle's closest point) in it.
    pub weights: DVec3,
    /// Distance from the point to the triangle, metres: in the plane for [`ChartGrid::locate`]
    /// (0 when the triangle contains it), in space for [`ChartGrid::nearest`].
    pub distance: f64,
}

/// A chart's input triangles in its plane, on a uniform grid of about one triangle per cell,
/// for point location in the plane and nearest points in space.
pub struct ChartGrid<'a> {
    triangles: &'a [u32],
    projection: &'a Projection,
    corners: Vec<[DVec2; 3]>,
    /// The same triangles' scene-local corners.
    corners_3d: Vec<[DVec3; 3]>,
    min: DVec2,
    cell: f64,
    columns: usize,
    rows: usize,
    /// Cell k (row-major) holds the triangles `items[start[k]..start[k + 1]]` (positions in
    /// `triangles`) whose bounding boxes overlap it.
    start: Vec<u32>,
    items: Vec<u32>,
}

impl<'a> ChartGrid<'a> {
    pub fn new(scene: &Scene, chart: &'a Chart) -> ChartGrid<'a> {
        let corners = charts::projected(scene, chart);
        let (mut min, mut max) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for c in corners.iter().flatten() {
            min = min.min(*c);
            max = max.max(*c);
        }
        let extent = (max - min).max(DVec2::splat(1e-12));
        let n = corners.len().max(1) as f64;
        // About n cells, and at most n + 1 along either side (a thin chart).
        let cell = (extent.x * extent.y / n)
            .sqrt()
            .max(extent.max_element() / n);
        let columns = (extent.x / cell).ceil().max(1.0) as usize;
        let rows = (extent.y / cell).ceil().max(1.0) as usize;
        let corners_3d = (chart.triangles.iter())
            .map(|&t| {
                let vertices = scene.triangles[t as usize].vertices;
                vertices.map(|v| scene.vertices.position[v as usize].as_dvec3())
            })
            .collect();
        let mut grid = ChartGrid {
            triangles: &chart.triangles,
            projection: &chart.projection,
            corners,
            corners_3d,
            min,
            cell,
            columns,
            rows,
            start: vec![0; columns * rows + 1],
            items: Vec::new(),
        };
        // Two passes: count per cell, then fill.
        for t in 0..grid.corners.len() {
            grid.cells_of(t).for_each(|k| grid.start[k + 1] += 1);
        }
        for k in 0..columns * rows {
            grid.start[k + 1] += grid.start[k];
        }
        let mut next = grid.start.clone();
        grid.items = vec![0; grid.start[columns * rows] as usize];
        for t in 0..grid.corners.len() {
            for k in grid.cells_of(t) {
                grid.items[next[k] as usize] = t as u32;
                next[k] += 1;
            }
        }
        grid
    }

    /// The cell of a plane point, clamped to the grid.
    fn cell_at(&self, q: DVec2) -> (usize, usize) {
        let c = ((q - self.min) / self.cell).floor();
        (
            (c.x.max(0.0) as usize).min(self.columns - 1),
            (c.y.max(0.0) as usize).min(self.rows - 1),
        )
    }

    /// The cells triangle `t`'s bounding box overlaps.
    fn cells_of(&self, t: usize) -> impl Iterator<Item = usize> {
        let [a, b, c] = self.corners[t];
        let (x0, y0) = self.cell_at(a.min(b).min(c));
        let (x1, y1) = self.cell_at(a.max(b).max(c));
        let columns = self.columns;
        (y0..=y1).flat_map(move |y| (x0..=x1).map(move |x| y * columns + x))
    }

    fn cell(&self, x: usize, y: usize) -> &[u32] {
        let k = y * self.columns + x;
        &self.items[self.start[k] as usize..self.start[k + 1] as usize]
    }

    /// The chart's input triangle containing plane point `q`, or else its nearest one.
    pub fn locate(&self, q: DVec2) -> Located {
        let (t, weights, distance) = self.locate_local(q);
        Located {
            triangle: self.triangles[t],
            weights,
            distance,
        }
    }

    /// [`Self::locate`] with the triangle's position in the chart's list.
    fn locate_local(&self, q: DVec2) -> (usize, DVec3, f64) {
        // Step 1 - the triangle of q's cell that q is deepest inside.
        let (cx, cy) = self.cell_at(q);
        let mut best: Option<(f64, usize, DVec3)> = None;
        for &t in self.cell(cx, cy) {
            let w = barycentric(&self.corners[t as usize], q);
            if best.is_none_or(|(depth, _, _)| w.min_element() > depth) {
                best = Some((w.min_element(), t as usize, w));
            }
        }
        if let Some((depth, t, w)) = best {
            if depth >= -INSIDE_TOLERANCE {
                let w = w.max(DVec3::ZERO);
                return (t, w / w.element_sum(), 0.0);
            }
        }
        // Step 2 - none contains q: the nearest triangle, ring by ring of cells around q's. A
        // triangle first met in ring r + 1 or later is at least r cells away.
        let mut nearest = (f64::INFINITY, 0usize, DVec3::ZERO);
        for r in 0..=self.columns.max(self.rows) {
            for (x, y) in ring(cx, cy, r, self.columns, self.rows) {
                for &t in self.cell(x, y) {
                    let (d, w) = closest_point(&self.corners[t as usize], q);
                    if d < nearest.0 {
                        nearest = (d, t as usize, w);
                    }
                }
            }
            if nearest.0 <= r as f64 * self.cell {
                break;
            }
        }
        (nearest.1, nearest.2, nearest.0)
    }

    /// The closest point to scene-local point `p` on the chart's input triangles, in space
    /// (`distance` is the 3D distance). The plane only indexes the search: the point of the
    /// plane at `p`'s projection, lifted back onto its triangle, bounds the distance by some
    /// d, and a triangle within d of `p` projects within d of `p`'s projection (a projection
    /// never lengthens), so only the cells within d are searched.
    pub fn nearest(&self, p: DVec3) -> Located {
        let q = self.projection.plane(p);
        // Step 1 - the bound: the lifted point of the plane location.
        let (k, w, _) = self.locate_local(q);
        let [a, b, c] = self.corners_3d[k];
        let bound = (a * w.x + b * w.y + c * w.z - p).length();
        if bound <= ON_INPUT_M {
            return Located {
                triangle: self.triangles[k],
                weights: w,
                distance: bound,
            };
        }
        let mut best = (bound * bound, k, w);
        // Step 2 - every triangle in the cells within the bound.
        let slack = DVec2::splat(bound * (1.0 + 1e-9) + 1e-12);
        let (x0, y0) = self.cell_at(q - slack);
        let (x1, y1) = self.cell_at(q + slack);
        for y in y0..=y1 {
            for x in x0..=x1 {
                for &t in self.cell(x, y) {
                    let (d2, w) = closest_point_3d(&self.corners_3d[t as usize], p);
                    if d2 < best.0 {
                        best = (d2, t as usize, w);
                    }
                }
            }
        }
        Located {
            triangle: self.triangles[best.1],
            weights: best.2,
            distance: best.0.sqrt(),
        }
    }
}

/// The cells at Chebyshev distance exactly `r` from cell (cx, cy), inside the grid.
fn ring(
    cx: usize,
    cy: usize,
    r: usize,
    columns: usize,
    rows: usize,
) -> impl Iterator<Item = (usize, usize)> {
    let (cx, cy, r) = (cx as i64, cy as i64, r as i64);
    (cy - r..=cy + r)
        .flat_map(move |y| (cx - r..=cx + r).map(move |x| (x, y)))
        .filter(move |&(x, y)| (x - cx).abs().max((y - cy).abs()) == r)
        .filter(move |&(x, y)| x >= 0 && y >= 0 && x < columns as i64 && y < rows as i64)
        .map(|(x, y)| (x as usize, y as usize))
}

/// Barycentric weights of `q` in a plane triangle (of either orientation).
fn barycentric(c: &[DVec2; 3], q: DVec2) -> DVec3 {
    let area = (c[1] - c[0]).perp_dot(c[2] - c[0]);
    let w1 = (q - c[0]).perp_dot(c[2] - c[0]) / area;
    let w2 = (c[1] - c[0]).perp_dot(q - c[0]) / area;
    DVec3::new(1.0 - w1 - w2, w1, w2)
}

/// Distance from `q` to a plane triangle and the barycentric weights of its closest point
/// (the clamped weights: q's own inside, a point of the nearest edge outside).
fn closest_point(c: &[DVec2; 3], q: DVec2) -> (f64, DVec3) {
    let w = barycentric(c, q);
    if w.min_element() >= 0.0 {
        return (0.0, w);
    }
    let mut best = (f64::INFINITY, DVec3::ZERO);
    for (i, j) in [(0, 1), (1, 2), (2, 0)] {
        let edge = c[j] - c[i];
        let s = ((q - c[i]).dot(edge) / edge.length_squared()).clamp(0.0, 1.0);
        let d = (c[i] + edge * s - q).length();
        if d < best.0 {
            let mut w = DVec3::ZERO;
            w[i] = 1.0 - s;
            w[j] = s;
            best = (d, w);
        }
    }
    best
}

/// Squared distance from `p` to a triangle in space and the barycentric weights of the
/// triangle's closest point (Ericson, Real-Time Collision Detection, 5.1.5).
pub(crate) fn closest_point_3d(c: &[DVec3; 3], p: DVec3) -> (f64, DVec3) {
    let [a, b, cc] = *c;
    let (ab, ac, ap) = (b - a, cc - a, p - a);
    let weights = 'region: {
        let (d1, d2) = (ab.dot(ap), ac.dot(ap));
        if d1 <= 0.0 && d2 <= 0.0 {
            break 'region DVec3::X;
        }
        let bp = p - b;
        let (d3, d4) = (ab.dot(bp), ac.dot(bp));
        if d3 >= 0.0 && d4 <= d3 {
            break 'region DVec3::Y;
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let v = d1 / (d1 - d3);
            break 'region DVec3::new(1.0 - v, v, 0.0);
        }
        let cp = p - cc;
        let (d5, d6) = (ab.dot(cp), ac.dot(cp));
        if d6 >= 0.0 && d5 <= d6 {
            break 'region DVec3::Z;
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let w = d2 / (d2 - d6);
            break 'region DVec3::new(1.0 - w, 0.0, w);
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            break 'region DVec3::new(0.0, 1.0 - w, w);
        }
        let scale = 1.0 / (va + vb + vc);
        let (v, w) = (vb * scale, vc * scale);
        DVec3::new(1.0 - v - w, v, w)
    };
    let on = a * weights.x + b * weights.y + cc * weights.z;
    ((on - p).length_squared(), weights)
}

/// The probes of one chart, all in one atlas.
struct ChartProbes {
    /// Index into the final chart list.
    chart: u32,
    atlas: u32,
    probes: Vec<Probe>,
    /// Those measured at the mip levels too.
    mip: Vec<MipProbe>,
    /// The sum and the largest of the probes' distances to their own chart's input, m.
    distance_sum_m: f64,
    distance_max_m: f64,
    /// The largest channel difference, display levels, between a probe's reference and what
    /// its own chart's nearest point would have given (0 where all are on their chart).
    geometric_max: f32,
}

/// The probes on the output mesh, chart by chart.
fn probes(
    scene: &Scene,
    index: &SurfaceIndex,
    charts: &[Chart],
    mesh: &OutputMesh,
    (layout, padding): (&Layout, u32),
    tonemap: &ToneMap,
    what: Quantity,
) -> Vec<ChartProbes> {
    // Each chart's placement and atlas size (xatlas charts start from the UV).
    let placed = layout.placements(charts.len());
    // Step 1 - the output triangles in chart order (so each chart's points are consecutive)
    // and their stratified points.
    let mut triangles: Vec<(u32, usize, usize)> = mesh
        .parts
        .iter()
        .enumerate()
        .flat_map(|(p, part)| {
            let charts = part.triangle_charts.iter();
            charts.enumerate().map(move |(t, c)| (c.0, p, t))
        })
        .collect();
    if triangles.is_empty() {
        return Vec::new();
    }
    triangles.sort_by_key(|&(chart, _, _)| chart);
    let corners = |(_, p, t): (u32, usize, usize)| {
        let part = &mesh.parts[p];
        part.triangles[t].map(|i| part.positions[i as usize].as_dvec3())
    };
    let areas = triangles.iter().map(|&k| {
        let [a, b, c] = corners(k);
        0.5 * (b - a).cross(c - a).length()
    });
    let strata = StratifiedPoints::new(areas, ERROR_SAMPLES, ERROR_SEED);
    let mut chart_of = vec![u32::MAX; scene.triangles.len()];
    for (c, chart) in charts.iter().enumerate() {
        for &t in &chart.triangles {
            chart_of[t as usize] = c as u32;
        }
    }

    // Step 2 - chart by chart in parallel: each point's UV as written, the nearest point of the
    // chart's input triangles (a grid of them in the chart plane) and the reference there.
    let runs: Vec<std::ops::Range<usize>> = triangles
        .chunk_by(|a, b| a.0 == b.0)
        .scan(0, |start, run| {
            *start += run.len();
            Some(*start - run.len()..*start)
        })
        .collect();
    runs.into_par_iter()
        .filter_map(|run| {
            let points = strata.of_triangles(run.clone());
            if points.is_empty() {
                return None;
            }
            let (chart, p, _) = triangles[run.start];
            let grid = ChartGrid::new(scene, &charts[chart as usize]);
            let under = charts[chart as usize].uvs.as_ref().map(|uvs| {
                let c = &charts[chart as usize];
                let (placed, size) = placed[chart as usize].expect("every chart is placed");
                let members: HashMap<u32, usize> = c
                    .triangles
                    .iter()
                    .enumerate()
                    .map(|(k, &t)| (t, k))
                    .collect();
                (c, placed, size, members, uvs)
            });
            let mut out = ChartProbes {
                chart,
                atlas: mesh.parts[p].atlas.0,
                probes: Vec::with_capacity(points.len()),
                mip: Vec::new(),
                distance_sum_m: 0.0,
                distance_max_m: 0.0,
                geometric_max: 0.0,
            };
            for i in points {
                let (k, w) = strata.point(i);
                let (_, p, t) = triangles[k as usize];
                let part = &mesh.parts[p];
                let [a, b, c] = corners(triangles[k as usize]);
                let [ua, ub, uc] = part.triangles[t].map(|v| part.uvs[v as usize].as_dvec2());
                let p = a * w.x + b * w.y + c * w.z;
                let at = match &under {
                    None => grid.nearest(p),
                    Some((chart, placed, size, members, uvs)) => {
                        let uv = ua * w.x + ub * w.y + uc * w.z;
                        let start = plane_of_atlas_uv(placed, chart, padding, *size, uv);
                        let mut at = locate_under(scene, &grid, members, uvs, p, start);
                        let [x, y, z] = scene.triangles[at.triangle as usize]
                            .vertices
                            .map(|v| scene.vertices.position[v as usize].as_dvec3());
                        let q = x * at.weights.x + y * at.weights.y + z * at.weights.z;
                        at.distance = (q - p).length();
                        at
                    }
                };
                out.distance_sum_m += at.distance;
                out.distance_max_m = out.distance_max_m.max(at.distance);
                let mut linear = quantity(scene, at.triangle, at.weights.as_vec3(), what);
                let mut reference = tonemap.display(linear);
                // Off its chart's input, the viewer sees this point in front of whatever input
                // surface is nearest, facing the same way: another part may be nearer.
                let other = (at.distance > ON_INPUT_M)
                    .then(|| {
                        let facing = (b - a).cross(c - a).normalize_or_zero();
                        let radius = at.distance - ON_INPUT_M;
                        index.nearest_facing(p, facing, radius, |t| chart_of[t as usize] != chart)
                    })
                    .flatten();
                if let Some(other) = other {
                    linear = quantity(scene, other.triangle, other.weights.as_vec3(), what);
                    let own = reference;
                    reference = tonemap.display(linear);
                    let moved = (reference - own).abs().max_element();
                    out.geometric_max = out.geometric_max.max(moved);
                }
                let uv = ua * w.x + ub * w.y + uc * w.z;
                if under.is_none() && other.is_none() && i % MIP_PROBE_STRIDE == 0 {
                    let chart = &charts[chart as usize];
                    let (placed, size) =
                        placed[chart.id.0 as usize].expect("every chart is placed");
                    let reference_here = reference;
                    let (reference, border) = mip_references(
                        scene,
                        (chart, &grid),
                        (placed, size, padding),
                        uv,
                        (tonemap, what),
                    );
                    out.mip.push(MipProbe {
                        uv: uv.as_vec2(),
                        reference0: reference_here,
                        reference,
                        border,
                    });
                }
                out.probes.push(Probe {
                    uv: uv.as_vec2(),
                    reference,
                    reference_luma: luma(linear),
                    off_chart: other.is_some(),
                });
            }
            Some(out)
        })
        .collect()
}

/// The exact signal box-filtered over each mip level's texel around atlas point `uv` of a
/// planar chart: the mean of [`MIP_SAMPLES`]² display values on a grid across the 2^k × 2^k
/// level-0 texels centred on it, those on the chart only; and which levels' footprints reach
/// past the chart's edge (bit k − 1).
fn mip_references(
    scene: &Scene,
    (chart, grid): (&Chart, &ChartGrid),
    (placed, size, padding): (&crate::layout::Placed, (u32, u32), u32),
    uv: DVec2,
    (tonemap, what): (&ToneMap, Quantity),
) -> ([Vec3; MIP_LEVELS_MEASURED], u8) {
    let t = crate::raster::texel_of_atlas_uv(placed, padding, size, uv);
    let frame = placed.frame();
    let mut reference = [Vec3::ZERO; MIP_LEVELS_MEASURED];
    let mut border = 0u8;
    for (k, out) in reference.iter_mut().enumerate() {
        let side = (2u32 << k) as f64;
        let (mut sum, mut n) = (Vec3::ZERO, 0u32);
        for a in 0..MIP_SAMPLES {
            for b in 0..MIP_SAMPLES {
                let step = |j: usize| ((j as f64 + 0.5) / MIP_SAMPLES as f64 - 0.5) * side;
                let q = frame.plane_of(chart, t + DVec2::new(step(a), step(b)));
                // Off the chart's rectangle, no triangle of it is there (and the grid's search
                // for the nearest one would cross every cell: 1.6 km off at 100 m texels).
                let inside = q.cmpge(chart.rect.min).all() && q.cmple(chart.rect.max).all();
                let at = inside
                    .then(|| grid.locate(q))
                    .filter(|at| at.distance == 0.0);
                let Some(at) = at else {
                    border |= 1 << k;
                    continue;
                };
                sum += tonemap.display(quantity(scene, at.triangle, at.weights.as_vec3(), what));
                n += 1;
            }
        }
        // A footprint off the chart but for its centre (a sliver): the point itself.
        *out = if n > 0 {
            sum / n as f32
        } else {
            let at = grid.locate(frame.plane_of(chart, t));
            tonemap.display(quantity(scene, at.triangle, at.weights.as_vec3(), what))
        };
    }
    (reference, border)
}

/// Adds the errors of the mip probes of `charts` at levels 1.. (`mips`, of the image whose
/// level 0 is `level0`) to `sums`, level by level.
fn add_mip_errors(
    charts: &[ChartProbes],
    level0: &image::RgbImage,
    mips: &[image::RgbImage],
    sums: &mut [MipSums; MIP_LEVELS_MEASURED],
) {
    for probe in charts.iter().flat_map(|c| &c.mip) {
        let at0 = lookup(level0, probe.uv) - probe.reference0;
        for (k, (mip, sums)) in mips.iter().zip(sums.iter_mut()).enumerate() {
            let diff = lookup(mip, probe.uv) - probe.reference[k];
            sums.add(diff, at0, probe.border & (1 << k) != 0);
        }
    }
}

/// The mip levels 1..=`levels` of an 8-bit image as viewers build them: each the 2 × 2 means
/// of the one before, rounded (a side of 1 stays 1).
fn mip_chain(display: &image::RgbImage, levels: usize) -> Vec<image::RgbImage> {
    let mut out: Vec<image::RgbImage> = Vec::with_capacity(levels);
    for _ in 0..levels {
        let prev = out.last().unwrap_or(display);
        let (w, h) = ((prev.width() / 2).max(1), (prev.height() / 2).max(1));
        let next = image::RgbImage::from_fn(w, h, |x, y| {
            let mut sum = [0u32; 3];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let px = (2 * x + dx).min(prev.width() - 1);
                let py = (2 * y + dy).min(prev.height() - 1);
                let p = prev.get_pixel(px, py).0;
                for c in 0..3 {
                    sum[c] += p[c] as u32;
                }
            }
            image::Rgb(sum.map(|s| ((s + 2) / 4) as u8))
        });
        out.push(next);
    }
    out
}

/// For a chart with per-triangle coordinates: the input point under `p`, from `start` (the
/// chart coordinates the texture shows at `p`): twice, `p` projected onto the plane of the
/// triangle found, its weights there mapped to chart coordinates and located again. On a flat
/// chart that is the plane projection; on a curved one the nearest input point along the
/// triangle's normal.
fn locate_under(
    scene: &Scene,
    grid: &ChartGrid,
    members: &HashMap<u32, usize>,
    uvs: &[[DVec2; 3]],
    p: DVec3,
    start: DVec2,
) -> Located {
    let mut at = grid.locate(start);
    for _ in 0..2 {
        let [a, b, c] = scene.triangles[at.triangle as usize]
            .vertices
            .map(|v| scene.vertices.position[v as usize].as_dvec3());
        let (e1, e2, d) = (b - a, c - a, p - a);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let det = d11 * d22 - d12 * d12;
        if det <= 0.0 {
            break;
        }
        let w1 = (d22 * d.dot(e1) - d12 * d.dot(e2)) / det;
        let w2 = (d11 * d.dot(e2) - d12 * d.dot(e1)) / det;
        let q = uvs[members[&at.triangle]];
        at = grid.locate(q[0] * (1.0 - w1 - w2) + q[1] * w1 + q[2] * w2);
    }
    at
}

/// Bilinear, clamp-to-edge lookup of the 8-bit display image (as written to the PNG).
fn lookup(display: &image::RgbImage, uv: Vec2) -> Vec3 {
    let (w, h) = (display.width() as i64, display.height() as i64);
    let x = uv.x * w as f32 - 0.5;
    let y = uv.y * h as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let texel = |dx: i64, dy: i64| {
        let cx = (x0 as i64 + dx).clamp(0, w - 1);
        let cy = (y0 as i64 + dy).clamp(0, h - 1);
        Vec3::from(display.get_pixel(cx as u32, cy as u32).0.map(f32::from))
    };
    let top = texel(0, 0).lerp(texel(1, 0), fx);
    let bottom = texel(0, 1).lerp(texel(1, 1), fx);
    top.lerp(bottom, fy)
}

/// Cells along an atlas's longer side in its error heat map.
pub const HEAT_CELLS: u32 = 128;

/// Where an atlas's displayed error is: per cell of a grid over it (row 0 at the top, as the
/// atlas), the largest channel error of the probes in the cell, display levels.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    pub width: u32,
    pub height: u32,
    /// `None` where no probe fell.
    pub levels: Vec<Option<f32>>,
}

impl HeatMap {
    fn new(atlas_width: u32, atlas_height: u32) -> HeatMap {
        let longer = atlas_width.max(atlas_height).max(1);
        let cells = |side: u32| ((side as u64 * HEAT_CELLS as u64).div_ceil(longer as u64)).max(1);
        let (width, height) = (cells(atlas_width) as u32, cells(atlas_height) as u32);
        HeatMap {
            width,
            height,
            levels: vec![None; (width * height) as usize],
        }
    }

    fn add(&mut self, uv: Vec2, levels: f32) {
        let x = ((uv.x * self.width as f32) as i64).clamp(0, self.width as i64 - 1) as usize;
        let y = ((uv.y * self.height as f32) as i64).clamp(0, self.height as i64 - 1) as usize;
        let cell = &mut self.levels[y * self.width as usize + x];
        *cell = Some(cell.map_or(levels, |l| l.max(levels)));
    }
}

/// Collects errors atlas by atlas.
pub struct ErrorMeter {
    /// Probes by chart, until their atlas is measured.
    pending: Vec<ChartProbes>,
    tonemap: ToneMap,
    squares: f64,
    /// Per measured probe: its largest channel error, levels.
    worst_channel: Vec<f32>,
    /// Sum of relative luminance errors, and their count.
    relative: (f64, usize),
    /// Per chart: summed squared channel errors, points, largest channel error, and the
    /// summed squared channel errors of its points matched off the chart.
    per_chart: Vec<(f64, usize, f32, f64)>,
    /// The probes' mean and largest distance to their reference points, metres.
    distance_mean_m: f64,
    distance_max_m: f64,
    /// Per atlas measured, its heat map.
    heat: Vec<HeatMap>,
    /// Summed squared channel errors and count of the probes matched off their chart.
    off_chart: (f64, usize),
    /// Per mip level 1..: summed squared channel errors and points, of the interior and of
    /// the border probes, and the largest channel error at a border probe.
    mip: [MipSums; MIP_LEVELS_MEASURED],
    /// Summed squared channel errors and points of [`SUBSETS`] interleaved subsets of the
    /// probes (every chart's k-th probe goes to subset k mod SUBSETS), for the PSNR's interval.
    subsets: [(f64, usize); SUBSETS],
    /// For GPU-compressed atlases: the same points on the texels a viewer transcodes them to.
    transcoded: Option<TranscodedSums>,
}

/// The meter's sums over the transcoded texels of GPU-compressed atlases.
#[derive(Clone, Debug, Default)]
struct TranscodedSums {
    squares: f64,
    worst_channel: Vec<f32>,
    /// Per mip level 1..: the file's own levels (chart-aware), as [`ErrorMeter::mip`].
    mip: [MipSums; MIP_LEVELS_MEASURED],
}

/// A chart whose simplified surface came nearer to another part of the input, whose
/// reference there differs from its own by more than this (display levels, largest channel),
/// is kept unsimplified: the output would show its texture on that part. Below it the parts
/// show nearly the same there (a smooth surface split into two charts).
pub const GEOMETRIC_KEEP_LEVELS: f32 = 4.0;

/// Subsets of the probes whose spread gives the PSNR's confidence interval.
const SUBSETS: usize = 20;
/// Student's t at 97.5 % for SUBSETS − 1 degrees of freedom: a 95 % interval.
const T_95: f64 = 2.093;

/// PSNR of a mean squared channel error, dB (at most [`MAX_PSNR_DB`]).
fn psnr_of(mse: f64) -> f64 {
    if mse > 0.0 {
        (10.0 * (255.0 * 255.0 / mse).log10()).min(MAX_PSNR_DB)
    } else {
        MAX_PSNR_DB
    }
}

impl ErrorMeter {
    /// Places the probes on `mesh`, the output mesh of `charts` as written, and computes their
    /// references from `scene`.
    /// `layout` and `padding` place the charts (as written); `index` is the scene's, for the
    /// points off their chart's input.
    pub fn new(
        (scene, index): (&Scene, &SurfaceIndex),
        charts: &[Chart],
        mesh: &OutputMesh,
        (layout, padding): (&Layout, u32),
        tonemap: &ToneMap,
        what: Quantity,
    ) -> ErrorMeter {
        let pending = probes(scene, index, charts, mesh, (layout, padding), tonemap, what);
        let points: usize = pending.iter().map(|c| c.probes.len()).sum();
        ErrorMeter {
            distance_mean_m: pending.iter().map(|c| c.distance_sum_m).sum::<f64>()
                / points.max(1) as f64,
            distance_max_m: pending.iter().map(|c| c.distance_max_m).fold(0.0, f64::max),
            pending,
            tonemap: *tonemap,
            squares: 0.0,
            worst_channel: Vec::with_capacity(points),
            relative: (0.0, 0),
            per_chart: vec![(0.0, 0, 0.0, 0.0); charts.len()],
            heat: Vec::new(),
            off_chart: (0.0, 0),
            mip: [MipSums::default(); MIP_LEVELS_MEASURED],
            subsets: [(0.0, 0); SUBSETS],
            transcoded: None,
        }
    }

    /// The largest distance of a probe from its reference point, the nearest point of its
    /// chart's input triangles, metres: a sampled one-sided Hausdorff distance of the output
    /// mesh from its charts' input surface (at least its distance from the input surface).
    pub fn surface_distance_max_m(&self) -> f64 {
        self.distance_max_m
    }

    /// The charts with a probe farther than `bound` (metres) from their input, or nearer to
    /// another part of the input whose reference differs from their own by more than
    /// [`GEOMETRIC_KEEP_LEVELS`].
    pub fn charts_off(&self, bound: f64) -> impl Iterator<Item = u32> + '_ {
        (self.pending.iter())
            .filter(move |c| c.distance_max_m > bound || c.geometric_max > GEOMETRIC_KEEP_LEVELS)
            .map(|c| c.chart)
    }

    /// Measures the probes that fall in atlas `atlas`, from its 8-bit display image, and, for
    /// a GPU-compressed atlas, from the texels a viewer transcodes it to: its levels 0, 1, …
    /// ([`crate::gpu_texture::Ktx2Atlas::transcoded`]).
    pub fn atlas(
        &mut self,
        atlas: u32,
        display: &image::RgbImage,
        transcoded: Option<&[image::RgbImage]>,
    ) {
        let (now, later): (Vec<ChartProbes>, _) = std::mem::take(&mut self.pending)
            .into_iter()
            .partition(|c| c.atlas == atlas);
        self.pending = later;
        // Chart by chart in parallel, summed in chart order (so the sums are reproducible).
        let threshold = 0.01 * self.tonemap.white;
        let tonemap = &self.tonemap;
        let measured: Vec<_> = now
            .par_iter()
            .map(|c| {
                let (mut squares, mut relative) = (0.0f64, (0.0f64, 0usize));
                let mut off_chart = (0.0f64, 0usize);
                let mut subsets = [(0.0f64, 0usize); SUBSETS];
                let mut worst = Vec::with_capacity(c.probes.len());
                for (i, probe) in c.probes.iter().enumerate() {
                    let baked = lookup(display, probe.uv);
                    let diff = baked - probe.reference;
                    let square = diff.length_squared() as f64;
                    squares += square;
                    if probe.off_chart {
                        off_chart.0 += square;
                        off_chart.1 += 1;
                    }
                    let subset = &mut subsets[i % SUBSETS];
                    subset.0 += square;
                    subset.1 += 1;
                    worst.push(diff.abs().max_element());
                    let reference = probe.reference_luma;
                    if reference > threshold {
                        let baked_linear = luma(tonemap.linear_of(baked));
                        relative.0 += ((baked_linear - reference).abs() / reference) as f64;
                        relative.1 += 1;
                    }
                }
                (c.chart, squares, worst, relative, subsets, off_chart)
            })
            .collect();
        // The mip levels, as a viewer's box-filtered mipmaps show them.
        if now.iter().any(|c| !c.mip.is_empty()) {
            let mips = mip_chain(display, MIP_LEVELS_MEASURED);
            add_mip_errors(&now, display, &mips, &mut self.mip);
        }
        if let Some(levels) = transcoded {
            let sums = self.transcoded.get_or_insert_with(Default::default);
            for probe in now.iter().flat_map(|c| &c.probes) {
                let diff = lookup(&levels[0], probe.uv) - probe.reference;
                sums.squares += diff.length_squared() as f64;
                sums.worst_channel.push(diff.abs().max_element());
            }
            add_mip_errors(&now, &levels[0], &levels[1..], &mut sums.mip);
        }
        if self.heat.len() <= atlas as usize {
            self.heat.resize(atlas as usize + 1, HeatMap::new(1, 1));
        }
        let mut heat = HeatMap::new(display.width(), display.height());
        for (c, (_, _, worst, _, _, _)) in now.iter().zip(&measured) {
            for (probe, &levels) in c.probes.iter().zip(worst) {
                heat.add(probe.uv, levels);
            }
        }
        self.heat[atlas as usize] = heat;
        for (chart, squares, worst, relative, subsets, off_chart) in measured {
            self.squares += squares;
            self.off_chart.0 += off_chart.0;
            self.off_chart.1 += off_chart.1;
            let max = worst.iter().copied().fold(0.0, f32::max);
            self.per_chart[chart as usize] = (squares, worst.len(), max, off_chart.0);
            self.worst_channel.extend(worst);
            self.relative.0 += relative.0;
            self.relative.1 += relative.1;
            for (total, part) in self.subsets.iter_mut().zip(subsets) {
                total.0 += part.0;
                total.1 += part.1;
            }
        }
    }

    /// The summary, with chart names and centres from the scene.
    pub fn finish(self, scene: &Scene, charts: &[Chart]) -> ErrorReport {
        let (squares, (relative, relative_count)) = (self.squares, self.relative);
        let mut worst_channel = self.worst_channel;
        let n = worst_channel.len();
        let rmse = if n > 0 {
            (squares / (3 * n) as f64).sqrt()
        } else {
            0.0
        };
        // A selection per percentile instead of sorting a million values.
        let mut percentile = |p: f64| percentile_of(&mut worst_channel, p);
        let per_chart: Vec<ChartError> = (self.per_chart.iter())
            .map(|&(squares, points, max, off)| ChartError {
                mse: squares / (3 * points.max(1)) as f64,
                points,
                max,
                mse_on_chart: (squares - off).max(0.0) / (3 * points.max(1)) as f64,
            })
            .collect();
        let mut ranked: Vec<(u32, f64, usize)> = (per_chart.iter().enumerate())
            .filter(|(_, e)| e.points >= MIN_POINTS_PER_RANKED_CHART)
            .map(|(c, e)| (c as u32, e.mse.sqrt(), e.points))
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let worst_charts = ranked
            .iter()
            .take(5)
            .map(|&(c, rmse, points)| {
                let chart = &charts[c as usize];
                let material = &scene.materials[chart.material.0 as usize];
                let centre: DVec3 = chart
                    .triangles
                    .iter()
                    .flat_map(|&t| scene.triangles[t as usize].vertices)
                    .map(|v| scene.world_position(v))
                    .sum::<DVec3>()
                    / (3 * chart.triangles.len()) as f64;
                WorstChart {
                    chart: c,
                    material: material
                        .name
                        .clone()
                        .unwrap_or_else(|| format!("{:?}", chart.material.0)),
                    centre: centre.to_array(),
                    rmse,
                    points,
                }
            })
            .collect();
        let transcoded = self.transcoded.map(|mut t| {
            let n = t.worst_channel.len();
            TranscodedError {
                target: crate::gpu_texture::TRANSCODE_TARGET,
                psnr_db: psnr_of(t.squares / (3 * n.max(1)) as f64),
                p99: percentile_of(&mut t.worst_channel, 0.99),
                p999: percentile_of(&mut t.worst_channel, 0.999),
                max: percentile_of(&mut t.worst_channel, 1.0),
                mip_levels: (t.mip.iter().enumerate())
                    .map(|(k, sums)| sums.report(k as u32 + 1))
                    .collect(),
            }
        });
        ErrorReport {
            samples: n,
            rmse,
            psnr: psnr_of(rmse * rmse),
            psnr_interval_db: psnr_interval(&self.subsets),
            p99: percentile(0.99),
            p999: percentile(0.999),
            max: percentile(1.0),
            rel_error_mean: if relative_count > 0 {
                relative / relative_count as f64
            } else {
                0.0
            },
            surface_distance_mean_m: self.distance_mean_m,
            surface_distance_max_m: self.distance_max_m,
            geometric: GeometricError {
                points: self.off_chart.1,
                share: if squares > 0.0 {
                    self.off_chart.0 / squares
                } else {
                    0.0
                },
            },
            worst_charts,
            mip_levels: (self.mip.iter().enumerate())
                .map(|(k, sums)| sums.report(k as u32 + 1))
                .collect(),
            transcoded,
            heat_maps: self.heat,
            charts: per_chart,
        }
    }
}

/// The error of GPU-compressed atlases as a viewer shows them (report.json
/// `error.transcoded`): the same points as `error`, on the texels of each KTX2 file transcoded
/// to `target` (BC7: what three.js picks on desktop GPUs for both codecs) and decoded.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TranscodedError {
    pub target: &'static str,
    /// dB, as `error.psnr`.
    pub psnr_db: f64,
    /// Of each point's largest channel error, display levels.
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    /// Per level 1..=4 of the file's own (chart-aware) mip chain, as `error.mip_levels`.
    pub mip_levels: Vec<MipLevelError>,
}

/// The `p` quantile of `values` (a selection, not a sort; 0 when empty).
fn percentile_of(values: &mut [f32], p: f64) -> f64 {
    let n = values.len();
    if n == 0 {
        return 0.0;
    }
    let k = ((p * n as f64).ceil() as usize).clamp(1, n) - 1;
    *values.select_nth_unstable_by(k, f32::total_cmp).1 as f64
}

/// The 95 % interval of the PSNR from the subsets' mean squared errors.
fn psnr_interval(subsets: &[(f64, usize); SUBSETS]) -> [f64; 2] {
    let mse: Vec<f64> = (subsets.iter())
        .filter(|(_, n)| *n > 0)
        .map(|(sq, n)| sq / (3 * n) as f64)
        .collect();
    let k = mse.len() as f64;
    let total: f64 = subsets.iter().map(|s| s.0).sum::<f64>();
    let points: usize = subsets.iter().map(|s| s.1).sum();
    let mean = total / (3 * points.max(1)) as f64;
    if mse.len() < 2 {
        return [psnr_of(mean); 2];
    }
    let variance = mse.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (k - 1.0);
    let half = T_95 * (variance / k).sqrt();
    [psnr_of(mean + half), psnr_of((mean - half).max(0.0))]
}

/// One of the worst charts.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WorstChart {
    pub chart: u32,
    pub material: String,
    /// Mean of its vertices, world metres.
    pub centre: [f64; 3],
    /// Display levels.
    pub rmse: f64,
    pub points: usize,
}

/// The error of a bake (report.json key `error`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct ErrorReport {
    /// Points measured.
    pub samples: usize,
    /// Display levels, over all channels.
    pub rmse: f64,
    /// dB, peak 255 (at most [`MAX_PSNR_DB`]).
    pub psnr: f64,
    /// The 95 % confidence interval of `psnr`, dB (low, high): from the spread of the mean
    /// squared error over 20 interleaved subsets of the points (Student's t), which the
    /// points' stratification can only narrow.
    pub psnr_interval_db: [f64; 2],
    /// Of each point's largest channel error, display levels.
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    /// Mean |baked − reference| / reference of luminance in linear units, where the reference
    /// exceeds 1 % of white.
    pub rel_error_mean: f64,
    /// Mean distance from a point to its reference point (the nearest point of its chart's
    /// input triangles), metres: how far the simplified output lies off the input surface.
    pub surface_distance_mean_m: f64,
    /// The largest such distance, metres.
    pub surface_distance_max_m: f64,
    /// The points whose matching input point is not on their own chart.
    pub geometric: GeometricError,
    pub worst_charts: Vec<WorstChart>,
    /// Per mip level 1..=4, the error a viewer's mipmaps show.
    pub mip_levels: Vec<MipLevelError>,
    /// For `--texture-format ktx2-*`: the error of the texels a viewer transcodes the KTX2
    /// atlases to (absent for PNG).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transcoded: Option<TranscodedError>,
    /// Per atlas, where its error is (for report.html; not in report.json).
    #[serde(skip)]
    pub heat_maps: Vec<HeatMap>,
    /// Per chart, in chart order (not in report.json).
    #[serde(skip)]
    pub charts: Vec<ChartError>,
}

/// The geometric part of a bake's error (report.json key `error.geometric`): where the
/// simplified mesh came nearer to another part of the input than to its own chart, so that a
/// viewer sees its chart's texture in front of that part.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct GeometricError {
    /// Points matched to another chart's input.
    pub points: usize,
    /// Their share of the summed squared error (0 to 1).
    pub share: f64,
}

/// Running sums of one mip level's errors.
#[derive(Clone, Copy, Debug, Default)]
struct MipSums {
    interior: (f64, usize),
    border: (f64, usize),
    border_max: f32,
    /// The border points' squared errors at level 0.
    border_level0: f64,
}

impl MipSums {
    fn add(&mut self, diff: Vec3, level0: Vec3, border: bool) {
        let square = diff.length_squared() as f64;
        let sums = if border {
            self.border_max = self.border_max.max(diff.abs().max_element());
            self.border_level0 += level0.length_squared() as f64;
            &mut self.border
        } else {
            &mut self.interior
        };
        sums.0 += square;
        sums.1 += 1;
    }

    fn report(&self, level: u32) -> MipLevelError {
        let psnr = |(sq, n): (f64, usize)| psnr_of(sq / (3 * n.max(1)) as f64);
        MipLevelError {
            level,
            points: self.interior.1 + self.border.1,
            psnr_db: psnr((
                self.interior.0 + self.border.0,
                self.interior.1 + self.border.1,
            )),
            interior_psnr_db: psnr(self.interior),
            border_points: self.border.1,
            border_psnr_db: psnr(self.border),
            border_level0_psnr_db: psnr((self.border_level0, self.border.1)),
            border_max: self.border_max,
        }
    }
}

/// The error at one mip level (report.json `error.mip_levels[]`): a bilinear lookup of the
/// level as viewers build it (2 × 2 means of the 8-bit image, level by level) against the exact
/// signal box-filtered over the level's texel, on its chart, at one in eight of the points (on
/// planar charts). Border points are those whose footprint reaches past their chart's edge:
/// where a viewer's mipmaps average a chart with its neighbour, they are worse than the
/// interior.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MipLevelError {
    pub level: u32,
    pub points: usize,
    pub psnr_db: f64,
    /// Of the points whose footprint lies on their chart: the level's own filtering error.
    pub interior_psnr_db: f64,
    pub border_points: usize,
    pub border_psnr_db: f64,
    /// The same border points at level 0: what their edges cost before any mipmap (a
    /// chart's border texels are the hardest to fit), so a level's border is bleeding only
    /// where it is worse than both this and the interior.
    pub border_level0_psnr_db: f64,
    /// The largest channel error at a border point, display levels.
    pub border_max: f32,
}

/// One chart's measured error.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChartError {
    /// Mean squared channel error, display levels², over its points (0 without points).
    pub mse: f64,
    pub points: usize,
    /// The largest channel error at any of its points, display levels.
    pub max: f32,
    /// `mse` without the points matched off the chart (what its texels can change), over
    /// all its points.
    pub mse_on_chart: f64,
}

impl ErrorReport {
    /// The terminal line.
    pub fn line(&self) -> String {
        format!(
            "measured: PSNR {:.1} dB, RMSE {:.2}, p99 {:.1}, p99.9 {:.1}, max {:.0} levels, mean relative {:.1} % ({} points on the output mesh, {:.3} mm from the input on average, up to {:.2} mm)",
            self.psnr,
            self.rmse,
            self.p99,
            self.p999,
            self.max,
            100.0 * self.rel_error_mean,
            self.samples,
            1000.0 * self.surface_distance_mean_m,
            1000.0 * self.surface_distance_max_m
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::quad;
    use crate::{settings::Settings, tonemap::White, Quiet};

    #[test]
    fn the_psnr_interval_follows_the_subsets_spread() {
        // Equal subsets: no spread, the interval is the PSNR itself (MSE 1: 48.13 dB).
        let even = [(3.0 * 100.0, 100); SUBSETS];
        let [lo, hi] = psnr_interval(&even);
        assert!((lo - 48.1308).abs() < 1e-3 && lo == hi, "{lo} {hi}");
        // Half the subsets at MSE 0.5, half at 1.5: mean 1, standard error 0.5/√20 · √(20/19),
        // so the interval is MSE 1 ± 2.093 · 0.1147 (0.76 to 1.24: 49.3 to 47.2 dB).
        let mut spread = even;
        for (k, s) in spread.iter_mut().enumerate() {
            s.0 = 3.0 * 100.0 * if k % 2 == 0 { 0.5 } else { 1.5 };
        }
        let [lo, hi] = psnr_interval(&spread);
        let half = T_95 * (0.25f64 * 20.0 / 19.0 / 20.0).sqrt();
        assert!((lo - psnr_of(1.0 + half)).abs() < 1e-9, "{lo}");
        assert!((hi - psnr_of(1.0 - half)).abs() < 1e-9, "{hi}");
        assert!(lo < 48.1308 && hi > 48.1308 && hi - lo > 1.5);
    }

    #[test]
    fn a_point_inside_finds_its_triangle_and_one_outside_the_nearest() {
        let scene = quad(|_| 100.0);
        let charts = charts::build(&scene, &Default::default(), &crate::Quiet);
        assert_eq!(charts.len(), 1);
        let chart = &charts[0];
        let grid = ChartGrid::new(&scene, chart);
        let world = |at: Located| -> DVec3 {
            let [a, b, c] = scene.triangles[at.triangle as usize]
                .vertices
                .map(|v| scene.vertices.position[v as usize].as_dvec3());
            a * at.weights.x + b * at.weights.y + c * at.weights.z
        };
        // Inside: the triangle (0, 2, 3) below the diagonal, at the point itself.
        let p = DVec3::new(0.25, 0.0, -0.75) - scene.origin;
        let at = grid.locate(chart.projection.plane(p));
        assert_eq!((at.triangle, at.distance), (1, 0.0));
        assert!((world(at) - p).length() < 1e-12, "{at:?}");
        // Half a metre past the edge x = 1: triangle (0, 1, 2), at the edge's closest point.
        let p = DVec3::new(1.5, 0.0, -0.25) - scene.origin;
        let at = grid.locate(chart.projection.plane(p));
        assert_eq!(at.triangle, 0);
        assert!((at.distance - 0.5).abs() < 1e-12, "{at:?}");
        let edge = DVec3::new(1.0, 0.0, -0.25) - scene.origin;
        assert!((world(at) - edge).length() < 1e-12, "{at:?}");
    }

    #[test]
    fn the_grid_finds_what_a_search_of_every_triangle_finds() {
        // A 1 × 1 m grid of 12 × 12 cells, each cut into two triangles, with a fan of slivers
        // along one side (long thin triangles reach across many grid cells).
        let n = 12;
        let mut p = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                p.push(DVec3::new(i as f64 / n as f64, 0.0, -(j as f64) / n as f64));
            }
        }
        let id = |i: u32, j: u32| j * (n + 1) + i;
        let mut triangles = Vec::new();
        for j in 0..n {
            for i in 0..n {
                triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let apex = p.len() as u32;
        p.push(DVec3::new(0.5, 0.0, 0.3));
        for i in 0..n {
            triangles.push([id(i + 1, 0), id(i, 0), apex]);
        }
        let scene = Scene::from_triangles(&p, &triangles, &vec![Vec3::ONE; p.len()]);
        let charts = charts::build(&scene, &Default::default(), &crate::Quiet);
        assert_eq!(charts.len(), 1);
        let chart = &charts[0];
        let grid = ChartGrid::new(&scene, chart);
        let corners = charts::projected(&scene, chart);
        let mut rng = 0x1234_5678_u64;
        let mut unit = || {
            rng = rng
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let (lo, size) = (chart.rect.min, chart.rect.size());
        let mut outside = 0;
        for _ in 0..5000 {
            let q = lo - size * 0.5 + DVec2::new(unit(), unit()) * size * 2.0;
            let at = grid.locate(q);
            let nearest = corners
                .iter()
                .map(|c| closest_point(c, q).0)
                .fold(f64::INFINITY, f64::min);
            assert!(
                (at.distance - nearest).abs() < 1e-12,
                "{q}: {at:?} vs {nearest}"
            );
            let c = &corners[chart
                .triangles
                .iter()
                .position(|&t| t == at.triangle)
                .unwrap()];
            let on = c[0] * at.weights.x + c[1] * at.weights.y + c[2] * at.weights.z;
            assert!(
                ((on - q).length() - at.distance).abs() < 1e-9,
                "{q}: {at:?}"
            );
            outside += (at.distance > 0.0) as usize;
        }
        assert!(outside > 2000 && outside < 4000, "{outside}");
    }

    #[test]
    fn closest_points_in_space_fall_in_each_region_of_a_triangle() {
        let c = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let cases = [
            // Above the inside, past a vertex, past an edge, past the long edge.
            (
                DVec3::new(0.25, 0.25, 1.0),
                1.0,
                DVec3::new(0.5, 0.25, 0.25),
            ),
            (DVec3::new(2.0, -1.0, 0.0), 2.0, DVec3::Y),
            (DVec3::new(0.5, -1.0, 0.5), 1.25, DVec3::new(0.5, 0.5, 0.0)),
            (DVec3::new(1.0, 1.0, 0.0), 0.5, DVec3::new(0.0, 0.5, 0.5)),
        ];
        for (p, squared, weights) in cases {
            let (d2, w) = closest_point_3d(&c, p);
            assert!((d2 - squared).abs() < 1e-12, "{p}: {d2}");
            assert!((w - weights).length() < 1e-12, "{p}: {w}");
        }
    }

    #[test]
    fn the_nearest_point_is_what_a_search_of_every_triangle_finds() {
        // Points up to 1 cm off a curved chart and past its ends and edges.
        let (scene, _) = striped_arc();
        let charts = charts::build(&scene, &Default::default(), &crate::Quiet);
        assert_eq!(charts.len(), 1);
        let chart = &charts[0];
        let grid = ChartGrid::new(&scene, chart);
        let corners: Vec<[DVec3; 3]> = (chart.triangles.iter())
            .map(|&t| {
                let vertices = scene.triangles[t as usize].vertices;
                vertices.map(|v| scene.vertices.position[v as usize].as_dvec3())
            })
            .collect();
        let mut rng = 0x2545_f491_4f6c_dd1d_u64;
        let mut unit = || {
            rng = rng
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..5000 {
            let phi = (45.0 + 90.0 * unit()).to_radians();
            let r = 0.99 + 0.02 * unit();
            let p = DVec3::new(r * phi.cos(), r * phi.sin(), 0.05 - 0.6 * unit()) - scene.origin;
            let at = grid.nearest(p);
            let nearest = (corners.iter())
                .map(|c| closest_point_3d(c, p).0)
                .fold(f64::INFINITY, f64::min)
                .sqrt();
            assert!(
                (at.distance - nearest).abs() < 1e-12,
                "{p}: {at:?} vs {nearest}"
            );
            let k = chart.triangles.iter().position(|&t| t == at.triangle);
            let [a, b, c] = corners[k.unwrap()];
            let on = a * at.weights.x + b * at.weights.y + c * at.weights.z;
            assert!(
                ((on - p).length() - at.distance).abs() < 1e-12,
                "{p}: {at:?}"
            );
        }
    }

    fn settings() -> Settings {
        let mut s = Settings::default();
        s.tonemap.white = White::Value(1000.0);
        s.texture.quantity = Quantity::Illuminance;
        s
    }

    /// Bakes `scene`, then measures `change(mesh, atlas width)` against the atlases as written.
    fn measure(scene: &Scene, change: impl Fn(&mut OutputMesh, u32)) -> (ErrorReport, ErrorReport) {
        let mut displays = Vec::new();
        let baked = crate::bake(scene, &settings(), &Quiet, &mut |_, atlas| {
            displays.push(atlas.display.clone());
            Ok(())
        })
        .unwrap();
        let mut mesh = baked.mesh.clone();
        change(&mut mesh, displays[0].width());
        let what = Quantity::Illuminance;
        let placing = (&baked.layout, baked.layout_padding);
        let index = SurfaceIndex::new(scene);
        let on = (scene, &index);
        let mut meter = ErrorMeter::new(on, &baked.charts, &mesh, placing, &baked.tonemap, what);
        for (a, display) in displays.iter().enumerate() {
            meter.atlas(a as u32, display, None);
        }
        (baked.error, meter.finish(scene, &baked.charts))
    }

    #[test]
    fn the_error_is_measured_on_the_mesh_as_written() {
        let scene = quad(|x| (200.0 + 800.0 * x) as f32);
        // As written: on the input (up to f32 rounding).
        let (written, again) = measure(&scene, |_, _| {});
        assert_eq!(written.rmse, again.rmse);
        assert!(written.surface_distance_max_m < 1e-6, "{written:?}");
        assert!(written.psnr > 45.0, "{written:?}");
        // UVs shifted by a texel and a half along both axes (the ramp may run along either):
        // the mesh's own UVs are what is looked up.
        let (_, shifted) = measure(&scene, |mesh, width| {
            for part in &mut mesh.parts {
                part.uvs.iter_mut().for_each(|uv| *uv += 1.5 / width as f32);
            }
        });
        assert!(
            shifted.rmse > 3.0 * written.rmse,
            "{shifted:?} vs {written:?}"
        );
        // A corner pulled 2 cm past the input: points there are measured at the nearest input
        // point, up to 2 cm away.
        let (_, past) = measure(&scene, |mesh, _| {
            for part in &mut mesh.parts {
                for p in &mut part.positions {
                    if p.x + scene.origin.x as f32 > 0.5 && p.z + (scene.origin.z as f32) < -0.5 {
                        p.x += 0.02;
                    }
                }
            }
        });
        assert!(past.surface_distance_max_m > 0.015, "{past:?}");
        assert!(past.surface_distance_max_m <= 0.02 + 1e-6, "{past:?}");
    }

    /// 80° of a cylinder of radius 1 m about the z axis (centred on +y), 0.5 m long, cut into
    /// 200 facets along its arc, with illuminance in stripes along the arc (period 10 cm): the
    /// scene, and its cross-section, a polyline of (x, y, lux) (scene-local metres).
    fn striped_arc() -> (Scene, Vec<DVec3>) {
        let (n, period) = (200, 0.1);
        let (mut p, mut e) = (Vec::new(), Vec::new());
        for i in 0..=n {
            let phi = (50.0 + 80.0 * i as f64 / n as f64).to_radians();
            let light = 500.0 + 400.0 * (phi * std::f64::consts::TAU / period).sin();
            for z in [0.0, -0.5] {
                p.push(DVec3::new(phi.cos(), phi.sin(), z));
                e.push(Vec3::splat(light as f32));
            }
        }
        // Vertex 2i lies at z = 0, 2i + 1 at z = -0.5; the triangles face outwards.
        let triangles: Vec<[u32; 3]> = (0..n as u32)
            .flat_map(|i| {
                [
                    [2 * i, 2 * i + 1, 2 * i + 2],
                    [2 * i + 2, 2 * i + 1, 2 * i + 3],
                ]
            })
            .collect();
        let scene = Scene::from_triangles(&p, &triangles, &e);
        let section = (0..=n)
            .map(|i| {
                let q = scene.vertices.position[2 * i].as_dvec3();
                DVec3::new(q.x, q.y, scene.vertices.illuminance[2 * i].x as f64)
            })
            .collect();
        (scene, section)
    }

    #[test]
    fn on_a_curved_simplified_chart_the_reference_is_the_nearest_input_point() {
        // Simplified by 5 mm, the output's chords cut up to 5 mm inside the arc, where the
        // facets lean up to 40° from the chart's direction. The test's own measurement: its own
        // area-uniform points on the output, the atlas as written there, against the input at
        // (a) the nearest point of the arc and (b) the point the chart direction projects onto
        // (what the chart plane locates).
        let (scene, section) = striped_arc();
        let mut s = settings();
        s.simplify.max_error_m = 0.005;
        let mut displays = Vec::new();
        let baked = crate::bake(&scene, &s, &Quiet, &mut |_, atlas| {
            displays.push(atlas.display.clone());
            Ok(())
        })
        .unwrap();
        assert_eq!(baked.charts.len(), 1);
        assert!(
            baked.mesh.triangle_count() < 100,
            "{}",
            baked.mesh.triangle_count()
        );
        let normal = baked.charts[0].projection.normal;
        assert!(normal.z.abs() < 1e-9, "{normal}");
        let across = DVec2::new(normal.y, -normal.x);
        // (lux, distance) of the nearest point of the cross-section to q, and the lux where the
        // line through q along the chart's direction meets it.
        let nearest = |q: DVec2| {
            let mut best = (0.0, f64::INFINITY);
            for pair in section.windows(2) {
                let (a, b) = (pair[0].truncate(), pair[1].truncate());
                let s = ((q - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                let d = (a + (b - a) * s - q).length();
                if d < best.1 {
                    best = (pair[0].z + (pair[1].z - pair[0].z) * s, d);
                }
            }
            best
        };
        let along = |q: DVec2| {
            let s = q.dot(across);
            section
                .windows(2)
                .find_map(|pair| {
                    let (a, b) = (
                        pair[0].truncate().dot(across),
                        pair[1].truncate().dot(across),
                    );
                    let t = (s - a) / (b - a);
                    (0.0..=1.0)
                        .contains(&t)
                        .then(|| pair[0].z + (pair[1].z - pair[0].z) * t)
                })
                .unwrap_or_else(|| nearest(q).0)
        };
        let mut rng = 0x9e37_79b9_7f4a_7c15_u64;
        let mut unit = || {
            rng = rng
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let part = &baked.mesh.parts[0];
        assert_eq!(baked.mesh.parts.len(), 1);
        let corners = |t: &[u32; 3]| t.map(|v| part.positions[v as usize].as_dvec3());
        let areas: Vec<f64> = (part.triangles.iter())
            .map(|t| {
                let [a, b, c] = corners(t);
                0.5 * (b - a).cross(c - a).length()
            })
            .collect();
        let total: f64 = areas.iter().sum();
        let (mut at_nearest, mut at_plane, mut farthest, n) = (0.0, 0.0, 0.0f64, 200_000);
        for _ in 0..n {
            let mut pick = unit() * total;
            let t = areas.iter().position(|&a| {
                pick -= a;
                pick <= 0.0
            });
            let t = &part.triangles[t.unwrap_or(areas.len() - 1)];
            let (mut u, mut v) = (unit(), unit());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let w = [1.0 - u - v, u, v];
            let [a, b, c] = corners(t);
            let q = (a * w[0] + b * w[1] + c * w[2]).truncate();
            let [ua, ub, uc] = t.map(|i| part.uvs[i as usize].as_dvec2());
            let uv = (ua * w[0] + ub * w[1] + uc * w[2]).as_vec2();
            let baked_value = lookup(&displays[part.atlas.0 as usize], uv);
            let display = |lux: f64| baked.tonemap.display(Vec3::splat(lux as f32));
            let (lux, distance) = nearest(q);
            farthest = farthest.max(distance);
            at_nearest += (baked_value - display(lux)).length_squared() as f64;
            at_plane += (baked_value - display(along(q))).length_squared() as f64;
        }
        let psnr = |squares: f64| 20.0 * (255.0 / (squares / (3 * n) as f64).sqrt()).log10();
        let (at_nearest, at_plane) = (psnr(at_nearest), psnr(at_plane));
        // The scene tells the two references apart, and the self-report is the nearest one.
        assert!(farthest > 0.002, "{farthest}");
        assert!(at_plane > at_nearest + 2.0, "{at_plane} vs {at_nearest}");
        assert!(
            (baked.error.psnr - at_nearest).abs() < 0.2,
            "self-report {:.2} dB, nearest {at_nearest:.2}, chart plane {at_plane:.2}",
            baked.error.psnr
        );
    }

    #[test]
    fn every_simplified_triangle_knows_its_chart() {
        let scene = crate::tests::room();
        let mut s = Settings::default();
        s.simplify.max_error_m = 0.01;
        let baked = crate::bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
        let pad = baked.layout_padding as f32;
        let mut checked = 0;
        for part in &baked.mesh.parts {
            let atlas = &baked.layout.atlases[part.atlas.0 as usize];
            let size = Vec2::new(atlas.width as f32, atlas.height as f32);
            for (t, chart) in part.triangles.iter().zip(&part.triangle_charts) {
                // Its chart is placed in the part's atlas, and every corner's UV lies in the
                // chart's rectangle there.
                let placed = atlas.charts.iter().find(|p| p.chart == chart.0 as usize);
                let placed = placed.expect("the triangle's chart is in the part's atlas");
                let (w, h) = if placed.placement.rotated {
                    (placed.height, placed.width)
                } else {
                    (placed.width, placed.height)
                };
                let min = Vec2::new(placed.placement.x as f32, placed.placement.y as f32) + pad;
                let max = min + Vec2::new(w as f32, h as f32);
                for &v in t {
                    let texel = part.uvs[v as usize] * size;
                    assert!(
                        texel.cmpge(min - 1e-2).all() && texel.cmple(max + 1e-2).all(),
                        "{texel} outside {min}..{max}"
                    );
                }
                checked += 1;
            }
        }
        assert_eq!(checked, baked.mesh.triangle_count());
    }
}
