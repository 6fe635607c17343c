//! Every bake measures its own error, as a viewer would see it.
//!
//! At [`ERROR_SAMPLES`] area-uniform points of the input surface (fixed seed), the reference is
//! the tone-mapped quantity computed exactly from the input ([`crate::shading`]); the baked value
//! is a bilinear, clamp-to-edge lookup of the 8-bit atlas as written (rounded display values) at
//! the point's atlas UV — what a viewer shows. Errors are in display levels (0–255, per
//! channel): RMSE over all channels, PSNR with peak 255, and the 99th / 99.9th percentiles and
//! maximum of each point's largest channel error. The relative error is in linear units, where
//! the reference exceeds 1 % of white.

use std::collections::BTreeMap;

use glam::{DVec3, Vec2, Vec3};

use crate::charts::Chart;
use crate::layout::Layout;
use crate::raster::atlas_uv;
use crate::scene::Scene;
use crate::shading::{luma, quantity, Quantity};
use crate::tonemap::ToneMap;

/// Points at which the error is measured.
pub const ERROR_SAMPLES: usize = 200_000;
/// PSNR reported for an exact bake, dB.
pub const MAX_PSNR_DB: f64 = 99.0;
/// Charts with fewer points than this are not ranked among the worst.
const MIN_POINTS_PER_RANKED_CHART: usize = 20;

/// One measuring point.
#[derive(Clone, Copy, Debug)]
pub struct Probe {
    /// Index into the final chart list.
    pub chart: u32,
    pub atlas: u32,
    pub uv: Vec2,
    /// Display levels (0–255, not rounded).
    pub reference: Vec3,
    /// The quantity itself (cd/m² or lux).
    pub reference_linear: Vec3,
}

/// Places the probes: area-uniform points, each found in its chart (or tile) and atlas.
pub fn probes(
    scene: &Scene,
    charts: &[Chart],
    layout: &Layout,
    padding: u32,
    tonemap: &ToneMap,
    what: Quantity,
) -> Vec<Probe> {
    // Charts holding each triangle (several for a triangle crossing tile borders).
    let mut of_triangle: Vec<Vec<u32>> = vec![Vec::new(); scene.triangles.len()];
    for (c, chart) in charts.iter().enumerate() {
        for &t in &chart.triangles {
            of_triangle[t as usize].push(c as u32);
        }
    }
    let mut placement = vec![None; charts.len()];
    for (a, atlas) in layout.atlases.iter().enumerate() {
        for placed in &atlas.charts {
            placement[placed.chart] = Some((a as u32, *placed, (atlas.width, atlas.height)));
        }
    }
    let mut out = Vec::with_capacity(ERROR_SAMPLES);
    for (t, b) in crate::shading::area_uniform_points(scene, ERROR_SAMPLES, 0x5eed_e440) {
        let t = t as usize;
        let [p0, p1, p2] = scene.triangles[t]
            .vertices
            .map(|v| scene.vertices.position[v as usize].as_dvec3());
        let point: DVec3 = p0 * b.x as f64 + p1 * b.y as f64 + p2 * b.z as f64;
        let Some((chart, plane)) = of_triangle[t].iter().find_map(|&c| {
            let chart = &charts[c as usize];
            let q = chart.projection.plane(point);
            let r = chart.rect;
            let inside = q.x >= r.min.x && q.x <= r.max.x && q.y >= r.min.y && q.y <= r.max.y;
            inside.then_some((c, q))
        }) else {
            continue;
        };
        let Some((atlas, placed, size)) = placement[chart as usize] else {
            continue;
        };
        let linear = quantity(scene, t as u32, b, what);
        out.push(Probe {
            chart,
            atlas,
            uv: atlas_uv(&placed, &charts[chart as usize], padding, size, plane),
            reference: tonemap.display(linear),
            reference_linear: linear,
        });
    }
    out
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
    probes: Vec<Probe>,
    /// Per probe: the baked display value, once its atlas was seen.
    baked: Vec<Option<Vec3>>,
}

impl ErrorMeter {
    pub fn new(probes: Vec<Probe>) -> ErrorMeter {
        let baked = vec![None; probes.len()];
        ErrorMeter { probes, baked }
    }

    /// Measures the probes that fall in atlas `atlas`, from its 8-bit display image.
    pub fn atlas(&mut self, atlas: u32, display: &image::RgbImage) {
        for (probe, baked) in self.probes.iter().zip(&mut self.baked) {
            if probe.atlas == atlas {
                *baked = Some(lookup(display, probe.uv));
            }
        }
    }

    /// The summary, with chart names and centres from the scene.
    pub fn finish(&self, scene: &Scene, charts: &[Chart], tonemap: &ToneMap) -> ErrorReport {
        let mut squares = 0.0f64;
        let mut worst_channel: Vec<f32> = Vec::with_capacity(self.probes.len());
        let (mut relative, mut relative_count) = (0.0f64, 0usize);
        let mut per_chart: BTreeMap<u32, (f64, usize)> = BTreeMap::new();
        let threshold = 0.01 * tonemap.white;
        for (probe, baked) in self.probes.iter().zip(&self.baked) {
            let Some(baked) = baked else { continue };
            let diff = *baked - probe.reference;
            let sq = diff.length_squared() as f64;
            squares += sq;
            worst_channel.push(diff.abs().max_element());
            let entry = per_chart.entry(probe.chart).or_insert((0.0, 0));
            entry.0 += sq;
            entry.1 += 1;
            let reference = luma(probe.reference_linear);
            if reference > threshold {
                let baked_linear = luma(tonemap.linear_of(*baked));
                relative += ((baked_linear - reference).abs() / reference) as f64;
                relative_count += 1;
            }
        }
        let n = worst_channel.len();
        let rmse = if n > 0 {
            (squares / (3 * n) as f64).sqrt()
        } else {
            0.0
        };
        worst_channel.sort_by(f32::total_cmp);
        let percentile = |p: f64| -> f64 {
            if n == 0 {
                0.0
            } else {
                worst_channel[((p * n as f64).ceil() as usize).clamp(1, n) - 1] as f64
            }
        };
        let mut ranked: Vec<(u32, f64, usize)> = per_chart
            .iter()
            .filter(|(_, (_, count))| *count >= MIN_POINTS_PER_RANKED_CHART)
            .map(|(&c, &(sq, count))| (c, (sq / (3 * count) as f64).sqrt(), count))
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
    pub worst_charts: Vec<WorstChart>,
}

impl ErrorReport {
    /// The terminal line.
    pub fn line(&self) -> String {
        format!(
            "error: PSNR {:.1} dB, RMSE {:.2}, p99 {:.1}, p99.9 {:.1}, max {:.0} levels, mean relative {:.1} % ({} points)",
            self.psnr,
            self.rmse,
            self.p99,
            self.p999,
            self.max,
            100.0 * self.rel_error_mean,
            self.samples
        )
    }
}
