//! Every bake measures its own error, on what it writes, as a viewer would see it.
//!
//! The points are [`ERROR_SAMPLES`] stratified area-uniform points
//! ([`crate::shading::StratifiedPoints`], fixed seed) of the output mesh as the VRML and
//! the unlit glTF write it: the simplified triangles, their `f32` positions and atlas UVs. The
//! baked value at a point is a bilinear, clamp-to-edge lookup of the 8-bit atlas as written
//! (rounded display values) at the UV interpolated barycentrically on its triangle — what a
//! viewer shows. The reference is the tone-mapped quantity computed exactly from the input
//! ([`crate::shading`]) at the matching input point: an output triangle belongs to one chart,
//! and the point's coordinates in that chart's plane locate the chart's input triangle that
//! contains it ([`ChartGrid`]; a chart's projection has no folds, so that triangle is unique up
//! to shared edges). An xatlas chart has no plane: there the point the atlas UV shows starts a
//! search ([`locate_under`]) for the input point under the output point (along the normal of
//! the input triangle found), so what the simplified triangles' linear UVs distort is measured.
//! Where none does — simplification straightened a chart border, so the
//! output reaches a little past the input there — the nearest triangle of the chart in the
//! plane serves, at its closest point; such points are counted.
//!
//! Errors are in display levels (0–255, per channel): RMSE over all channels, PSNR with peak
//! 255, and the 99th / 99.9th percentiles and maximum of each point's largest channel error.
//! The relative error is in linear units, where the reference exceeds 1 % of white.

use std::collections::HashMap;

use glam::{DVec2, DVec3, Vec2, Vec3};
use rayon::prelude::*;

use crate::charts::{self, Chart};
use crate::layout::{Layout, Placed};
use crate::output::OutputMesh;
use crate::raster::plane_of_atlas_uv;
use crate::scene::Scene;
use crate::shading::{luma, quantity, Quantity, StratifiedPoints};
use crate::tonemap::ToneMap;

/// Points at which the error is measured.
pub const ERROR_SAMPLES: usize = 1_000_000;
/// Seed of the measuring points.
const ERROR_SEED: u64 = 0x5eed_e440;
/// PSNR reported for an exact bake, dB.
pub const MAX_PSNR_DB: f64 = 99.0;
/// Charts with fewer points than this are not ranked among the worst.
const MIN_POINTS_PER_RANKED_CHART: usize = 20;
/// A point is inside a triangle when no barycentric weight is below minus this (rounding).
const INSIDE_TOLERANCE: f64 = 1e-9;

/// One measuring point, with its reference.
#[derive(Clone, Copy, Debug)]
struct Probe {
    /// The atlas UV as written, interpolated on the output triangle.
    uv: Vec2,
    /// Display levels (0–255, not rounded).
    reference: Vec3,
    /// Luminance of the quantity itself (cd/m² or lux).
    reference_luma: f32,
}

/// Where a chart-plane point lies on a chart's input surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Located {
    /// Scene triangle index.
    pub triangle: u32,
    /// Barycentric weights of the point (or of the triangle's closest point) in it.
    pub weights: DVec3,
    /// Plane distance from the point to the triangle, metres: 0 when the triangle contains it.
    pub distance: f64,
}

/// A chart's input triangles in its plane, on a uniform grid of about one triangle per cell,
/// for point location.
pub struct ChartGrid<'a> {
    triangles: &'a [u32],
    corners: Vec<[DVec2; 3]>,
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
        let mut grid = ChartGrid {
            triangles: &chart.triangles,
            corners,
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
                return Located {
                    triangle: self.triangles[t],
                    weights: w / w.element_sum(),
                    distance: 0.0,
                };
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
        Located {
            triangle: self.triangles[nearest.1],
            weights: nearest.2,
            distance: nearest.0,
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

/// The probes of one chart, all in one atlas.
struct ChartProbes {
    /// Index into the final chart list.
    chart: u32,
    atlas: u32,
    probes: Vec<Probe>,
    /// How many needed the nearest-triangle fallback, and their largest plane distance, m.
    fallback: usize,
    fallback_max_m: f64,
}

/// The probes on the output mesh, chart by chart.
fn probes(
    scene: &Scene,
    charts: &[Chart],
    mesh: &OutputMesh,
    (layout, padding): (&Layout, u32),
    tonemap: &ToneMap,
    what: Quantity,
) -> Vec<ChartProbes> {
    // Each chart's placement and atlas size (xatlas charts start from the UV).
    let mut placed: Vec<Option<(&Placed, (u32, u32))>> = vec![None; charts.len()];
    for atlas in &layout.atlases {
        for c in &atlas.charts {
            placed[c.chart] = Some((c, (atlas.width, atlas.height)));
        }
    }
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

    // Step 2 - chart by chart in parallel: each point's UV as written and its position in the
    // chart plane, the input triangle there (a grid of the chart's triangles) and the
    // reference.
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
            let projection = &charts[chart as usize].projection;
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
                fallback: 0,
                fallback_max_m: 0.0,
            };
            for i in points {
                let (k, w) = strata.point(i);
                let (_, p, t) = triangles[k as usize];
                let part = &mesh.parts[p];
                let [a, b, c] = corners(triangles[k as usize]);
                let [ua, ub, uc] = part.triangles[t].map(|v| part.uvs[v as usize].as_dvec2());
                let p = a * w.x + b * w.y + c * w.z;
                let at = match &under {
                    None => grid.locate(projection.plane(p)),
                    Some((chart, placed, size, members, uvs)) => {
                        let uv = ua * w.x + ub * w.y + uc * w.z;
                        let start = plane_of_atlas_uv(placed, chart, padding, *size, uv);
                        locate_under(scene, &grid, members, uvs, p, start)
                    }
                };
                if at.distance > 0.0 {
                    out.fallback += 1;
                    out.fallback_max_m = out.fallback_max_m.max(at.distance);
                }
                let linear = quantity(scene, at.triangle, at.weights.as_vec3(), what);
                out.probes.push(Probe {
                    uv: (ua * w.x + ub * w.y + uc * w.z).as_vec2(),
                    reference: tonemap.display(linear),
                    reference_luma: luma(linear),
                });
            }
            Some(out)
        })
        .collect()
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
    /// Per chart: squared errors and points.
    per_chart: Vec<(f64, usize)>,
    /// Probes measured against the nearest input triangle of their chart, none containing them.
    fallback: usize,
    /// Their largest distance to it in the chart plane, metres.
    fallback_max_m: f64,
}

impl ErrorMeter {
    /// Places the probes on `mesh`, the output mesh of `charts` as written, and computes their
    /// references from `scene`.
    /// `layout` and `padding` place the charts (as written).
    pub fn new(
        scene: &Scene,
        charts: &[Chart],
        mesh: &OutputMesh,
        (layout, padding): (&Layout, u32),
        tonemap: &ToneMap,
        what: Quantity,
    ) -> ErrorMeter {
        let pending = probes(scene, charts, mesh, (layout, padding), tonemap, what);
        let points = pending.iter().map(|c| c.probes.len()).sum();
        ErrorMeter {
            fallback: pending.iter().map(|c| c.fallback).sum(),
            fallback_max_m: pending.iter().map(|c| c.fallback_max_m).fold(0.0, f64::max),
            pending,
            tonemap: *tonemap,
            squares: 0.0,
            worst_channel: Vec::with_capacity(points),
            relative: (0.0, 0),
            per_chart: vec![(0.0, 0); charts.len()],
        }
    }

    /// Measures the probes that fall in atlas `atlas`, from its 8-bit display image.
    pub fn atlas(&mut self, atlas: u32, display: &image::RgbImage) {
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
                let mut worst = Vec::with_capacity(c.probes.len());
                for probe in &c.probes {
                    let baked = lookup(display, probe.uv);
                    let diff = baked - probe.reference;
                    squares += diff.length_squared() as f64;
                    worst.push(diff.abs().max_element());
                    let reference = probe.reference_luma;
                    if reference > threshold {
                        let baked_linear = luma(tonemap.linear_of(baked));
                        relative.0 += ((baked_linear - reference).abs() / reference) as f64;
                        relative.1 += 1;
                    }
                }
                (c.chart, squares, worst, relative)
            })
            .collect();
        for (chart, squares, worst, relative) in measured {
            self.squares += squares;
            self.per_chart[chart as usize] = (squares, worst.len());
            self.worst_channel.extend(worst);
            self.relative.0 += relative.0;
            self.relative.1 += relative.1;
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
        let mut percentile = |p: f64| -> f64 {
            if n == 0 {
                0.0
            } else {
                let k = ((p * n as f64).ceil() as usize).clamp(1, n) - 1;
                *worst_channel.select_nth_unstable_by(k, f32::total_cmp).1 as f64
            }
        };
        let mut ranked: Vec<(u32, f64, usize)> = (self.per_chart.into_iter().enumerate())
            .filter(|(_, (_, count))| *count >= MIN_POINTS_PER_RANKED_CHART)
            .map(|(c, (sq, count))| (c as u32, (sq / (3 * count) as f64).sqrt(), count))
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
        ErrorReport {
            samples: n,
            rmse,
            psnr: if rmse > 0.0 {
                (20.0 * (255.0 / rmse).log10()).min(MAX_PSNR_DB)
            } else {
                MAX_PSNR_DB
            },
            p99: percentile(0.99),
            p999: percentile(0.999),
            max: percentile(1.0),
            rel_error_mean: if relative_count > 0 {
                relative / relative_count as f64
            } else {
                0.0
            },
            fallback_points: self.fallback,
            fallback_max_m: self.fallback_max_m,
            worst_charts,
        }
    }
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
    /// Of each point's largest channel error, display levels.
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    /// Mean |baked − reference| / reference of luminance in linear units, where the reference
    /// exceeds 1 % of white.
    pub rel_error_mean: f64,
    /// Points no input triangle of their chart contains (simplification straightened its
    /// border), measured at the nearest one's closest point.
    pub fallback_points: usize,
    /// Their largest distance to it in the chart plane, metres.
    pub fallback_max_m: f64,
    pub worst_charts: Vec<WorstChart>,
}

impl ErrorReport {
    /// The terminal line.
    pub fn line(&self) -> String {
        format!(
            "error: PSNR {:.1} dB, RMSE {:.2}, p99 {:.1}, p99.9 {:.1}, max {:.0} levels, mean relative {:.1} % ({} points on the output mesh, {} outside the input by up to {:.2} mm)",
            self.psnr,
            self.rmse,
            self.p99,
            self.p999,
            self.max,
            100.0 * self.rel_error_mean,
            self.samples,
            self.fallback_points,
            1000.0 * self.fallback_max_m
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::quad;
    use crate::{settings::Settings, tonemap::White, Quiet};

    #[test]
    fn a_point_inside_finds_its_triangle_and_one_outside_the_nearest() {
        let scene = quad(|_| 100.0);
        let charts = charts::build(&scene, &Default::default());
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
        let charts = charts::build(&scene, &Default::default());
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
        let placing = (&baked.layout, settings().atlas.padding);
        let mut meter = ErrorMeter::new(scene, &baked.charts, &mesh, placing, &baked.tonemap, what);
        for (a, display) in displays.iter().enumerate() {
            meter.atlas(a as u32, display);
        }
        (baked.error, meter.finish(scene, &baked.charts))
    }

    #[test]
    fn the_error_is_measured_on_the_mesh_as_written() {
        let scene = quad(|x| (200.0 + 800.0 * x) as f32);
        // As written: nothing outside the input.
        let (written, again) = measure(&scene, |_, _| {});
        assert_eq!(written.rmse, again.rmse);
        assert_eq!(written.fallback_points, 0);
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
        // triangle and counted.
        let (_, past) = measure(&scene, |mesh, _| {
            for part in &mut mesh.parts {
                for p in &mut part.positions {
                    if p.x + scene.origin.x as f32 > 0.5 && p.z + (scene.origin.z as f32) < -0.5 {
                        p.x += 0.02;
                    }
                }
            }
        });
        assert!(past.fallback_points > 0, "{past:?}");
        assert!(past.fallback_max_m <= 0.02 + 1e-6, "{past:?}");
    }

    #[test]
    fn every_simplified_triangle_knows_its_chart() {
        let scene = crate::scene::load(
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/samples/room.glb")),
            &Default::default(),
        )
        .unwrap();
        let mut s = Settings::default();
        s.simplify.max_error_m = 0.01;
        let baked = crate::bake(&scene, &s, &Quiet, &mut |_, _| Ok(())).unwrap();
        let pad = s.atlas.padding as f32;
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
