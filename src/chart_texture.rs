//! Stage 2 — chart textures: per chart, a texture at a physical resolution holding the
//! tone-mapped quantity, each texel the average over stratified samples of the exact quantity.
//!
//! # Resolution
//! A chart's texel is `--texel` metres, or, for luminance, finer where its base colour texture
//! is denser (so baked textures don't blur; illuminance alone has no texture detail to keep): the area-weighted mean texture density of its triangles, from the
//! texture's size and each triangle's UV-to-surface scale, followed down to
//! [`DENSITY_FLOOR`] × `--finest-texel` and no further, so the stage's work follows the
//! surface's area, not its texture coordinates; and never coarser than a quarter of the chart's
//! shorter side (so stage 3 can halve every axis twice) or than its input mesh's spacing
//! ([`mesh_spacing`]), down to `--finest-texel`. Two rules keep the work bounded when that
//! still asks for absurd resolutions (a texture repeated ten times per metre):
//! 1. no chart beyond one atlas: a chart larger than an atlas side is cut into tiles (see
//!    `bake` and [`crate::charts::tile`]), so no texture exceeds `atlas_size²` texels;
//! 2. the scene's stage-2 texels at most [`BUDGET_MULTIPLE`] times the total atlas budget
//!    (`atlases × atlas_size²`): the finest charts are coarsened to a common floor texel size,
//!    found by bisection, until the sum fits. Stage 4 would scale them down anyway.
//!
//! # Pixel contract
//! Texels lie on the chart's plane as [`TexelFrame`] says (stage 2's frames are square); a
//! texel's samples sit at stratified positions inside its footprint ([`sample_offsets`]). Values are display values:
//! sRGB-encoded, 0–255 per channel, not rounded. A texel no triangle covers is marked uncovered;
//! a partly covered texel averages its covered samples only.

use glam::{DVec2, Vec3};
use rayon::prelude::*;

use crate::charts::{self, Chart};
use crate::frame::{TexelFrame, Window};
use crate::scene::Scene;
use crate::search;
use crate::shading::{texture_lookup, Quantity, Surface};
use crate::tonemap::{Tabulated, ToneMap};

/// Default of [`TextureSettings::texel_m`].
pub const DEFAULT_TEXEL_M: f64 = 0.01;
/// Default of [`TextureSettings::jitter`].
pub const DEFAULT_JITTER: u32 = 4;
/// Stage-2 texels may total this many times the atlas budget.
pub const BUDGET_MULTIPLE: f64 = 4.0;

/// The finest stage-2 texel a base colour texture's density may ask for, as a share of the
/// finest texel (`--finest-texel`): 0.25 mm by default, so a textured square metre costs at most
/// 16 M stage-2 texels. Textures finer than the finest texel still pay: the allocation may keep
/// a chart at its stage-2 texel (at the finest texel itself the room lost 0.09 dB and the
/// gallery 0.19 dB); at a quarter of it every sample bakes byte-identically.
pub const DENSITY_FLOOR: f64 = 0.25;

/// Options of stage 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureSettings {
    /// Texel size, metres. Default: 0.01.
    pub texel_m: f64,
    /// Stratified samples per texel. Default: 4.
    pub jitter: u32,
    /// Default: luminance.
    pub quantity: Quantity,
}

impl Default for TextureSettings {
    fn default() -> Self {
        TextureSettings {
            texel_m: DEFAULT_TEXEL_M,
            jitter: DEFAULT_JITTER,
            quantity: Quantity::Luminance,
        }
    }
}

/// When the resolution cap applied.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CapReport {
    /// The scene's stage-2 texel limit (BUDGET_MULTIPLE × atlas budget).
    pub scene_limit_texels: u64,
    /// The floor texel size the limit imposed, metres (absent when it did not apply).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub floor_texel_m: Option<f64>,
    /// Charts coarsened by that floor.
    pub charts_floored: usize,
}

/// Stage-2 resolutions for all charts, and how the scene cap applied.
pub fn resolutions(
    scene: &Scene,
    charts: &[Chart],
    settings: &TextureSettings,
    finest_m: f64,
    atlas_size: u32,
    atlases: u32,
) -> (Vec<TexelFrame>, CapReport) {
    let wanted: Vec<f64> = charts
        .iter()
        .map(|chart| {
            // Illuminance carries no texture detail: only luminance follows the texture density.
            let density = match settings.quantity {
                Quantity::Luminance => texture_texel(scene, chart),
                Quantity::Illuminance => None,
            };
            // A texture is followed down to DENSITY_FLOOR × the finest texel only: one
            // repeated 60,000 times across a metre would otherwise ask for nanometre texels,
            // and the stage's time would follow the texture coordinates, not the surface.
            let density = density.map(|t| t.max(finest_m * DENSITY_FLOOR));
            // Stage 3 measures what halving loses: every axis gets two halvings at least, and
            // a texel no coarser than the spacing the simulation refined its mesh to.
            let short = chart.rect.size().min_element() / MIN_TEXELS_ACROSS;
            let hint = short.min(mesh_spacing(scene, chart)).max(finest_m);
            settings
                .texel_m
                .min(density.unwrap_or(f64::INFINITY))
                .min(hint)
        })
        .collect();
    // The scene total is capped by raising a common floor under the finest charts.
    let limit = (BUDGET_MULTIPLE * atlas_size as f64 * atlas_size as f64 * atlases as f64) as u64;
    // The search reads only each chart's size: gathered once, it stays in cache (a `Chart` is
    // hundreds of bytes; a million charts made this search seconds long).
    let sizes: Vec<(DVec2, f64)> = charts
        .iter()
        .zip(&wanted)
        .map(|(c, &t)| (c.rect.size(), t))
        .collect();
    let total = |floor: f64| -> u64 {
        sizes
            .par_iter()
            .map(|&(size, t)| TexelFrame::covering(size, DVec2::splat(t.max(floor))).texels())
            .sum()
    };
    let mut floor = None;
    if total(0.0) > limit {
        let lo = wanted
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .max(f64::MIN_POSITIVE);
        // Every chart keeps at least one texel: at a floor of the largest chart side each has
        // exactly one, the smallest total there is. More charts than the limit fit under no
        // floor; every chart then takes its minimum and stage 4 reports the scene over the
        // atlas budget (without this, the doubling below never ended).
        let largest = sizes
            .iter()
            .map(|(size, _)| size.max_element())
            .fold(0.0f64, f64::max)
            .max(lo);
        floor = Some(if charts.len() as u64 > limit {
            largest
        } else {
            // Ends by `largest` at the latest, where the total is the chart count.
            let mut hi = lo;
            while hi < largest && total(hi) > limit {
                hi *= 2.0;
            }
            let hi = if total(hi) > limit { largest } else { hi };
            // `lo` fails: a floor under every chart's texel changes nothing.
            search::bisect(
                lo,
                (hi, ()),
                search::Split::Linear,
                60,
                // A millionth of the floor moves no chart by more than a texel in a million.
                search::relative(1e-6),
                |f| (total(f) <= limit).then_some(()),
            )
            .at
        });
    }
    let f = floor.unwrap_or(0.0);
    let resolutions = charts
        .iter()
        .zip(&wanted)
        .map(|(c, &t)| TexelFrame::isotropic(c, t.max(f)))
        .collect();
    let report = CapReport {
        scene_limit_texels: limit,
        floor_texel_m: floor,
        charts_floored: wanted.iter().filter(|&&t| t < f).count(),
    };
    (resolutions, report)
}

/// Texels across a chart's shorter side at least, at stage 2: two halvings to measure.
pub const MIN_TEXELS_ACROSS: f64 = 4.0;

/// The spacing of a chart's input mesh, metres: the area-weighted median over its triangles of
/// each one's smallest height (twice its area over its longest edge). A simulation refines its
/// mesh where illuminance changes, so this is a free hint of the detail stage 2 must see: the
/// housing faces of `sample classroom` are meshed 4–10 mm across, their walls 7 cm.
pub fn mesh_spacing(scene: &Scene, chart: &Chart) -> f64 {
    let mut heights: Vec<(f64, f64)> = (chart.triangles.iter())
        .map(|&t| {
            let tri = &scene.triangles[t as usize];
            let [a, b, c] = tri
                .vertices
                .map(|v| scene.vertices.position[v as usize].as_dvec3());
            let longest = (b - a).length().max((c - b).length()).max((a - c).length());
            let area = scene.triangle_area(tri);
            (2.0 * area / longest.max(f64::MIN_POSITIVE), area)
        })
        .collect();
    heights.sort_by(|x, y| x.0.total_cmp(&y.0));
    let half = 0.5 * heights.iter().map(|h| h.1).sum::<f64>();
    let mut below = 0.0;
    for (height, area) in &heights {
        below += area;
        if below >= half {
            return *height;
        }
    }
    f64::INFINITY
}

/// Metres per texel of the chart's base colour texture: the inverse of the area-weighted mean
/// texels per metre over its triangles; `None` for an untextured material.
pub fn texture_texel(scene: &Scene, chart: &Chart) -> Option<f64> {
    let material = &scene.materials[chart.material.0 as usize];
    let texture = &scene.textures[material.base_color_texture?.texture.0 as usize];
    let (w, h) = texture.image.dimensions();
    let (mut weighted, mut area) = (0.0, 0.0);
    for &t in &chart.triangles {
        let tri = &scene.triangles[t as usize];
        let [a, b, c] = tri
            .vertices
            .map(|v| scene.vertices.uv[v as usize].as_dvec2());
        let uv_texels = 0.5 * (b - a).perp_dot(c - a).abs() * w as f64 * h as f64;
        let surface = scene.triangle_area(tri);
        weighted += surface * (uv_texels / surface).sqrt();
        area += surface;
    }
    (weighted > 0.0).then(|| area / weighted)
}

/// A rendered chart texture (see the module's pixel contract).
#[derive(Clone, Debug, PartialEq)]
pub struct ChartTexture {
    pub width: u32,
    pub height: u32,
    /// Display values, sRGB-encoded 0–255; uncovered texels hold zero.
    pub texels: Vec<Vec3>,
    pub covered: Vec<bool>,
    /// How far the texture itself is from the exact surface, read off its own samples (`None`
    /// with one sample per texel, which cannot tell).
    pub own_error: Option<OwnError>,
}

/// The error of a stage-2 texture itself, split by axis: what its jittered samples vary about
/// the texel's value beyond what a bilinear lookup between texel centres follows. Stage 3's
/// curves start from it, so a chart whose detail stage 2 already blurs (a ridge narrower than a
/// texel) is not taken for exact.
///
/// Per covered texel, the samples' grey display values d (the display of the mean of the three
/// channels: one table lookup a sample, where three added half of stage 2's time) are compared with the plane m + g · δ through their mean m, with the gradient g of
/// the texel means of its neighbours (central differences; δ the sample's offset from the
/// texel's centre): a ramp, which the lookup reproduces, costs nothing; a ridge or edge inside
/// the texel costs what it departs from that plane. Partly covered texels, whose samples are not
/// the full set, are compared with their mean alone. The squared departure is split between the
/// axes by how far the texel's mean is from its neighbours' along each (a texel's own samples
/// cannot tell: each axis sees them all at distinct positions); evenly where both agree.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OwnError {
    /// Mean squared error along x (u) and y (v), display levels² per channel, averaged over the
    /// covered texels; the two add up to the texture's.
    pub mse: [f64; 2],
    /// The largest texel error along each axis, display levels: the root mean square of a
    /// texel's samples' departure times the axis's share, as the curves' `max` measures a texel
    /// (a texel's mean against the lookup), not a single sample.
    pub max: [f32; 2],
}

/// Per texel, the moments of its samples' grey display values that [`OwnError`] needs:
/// Σd, Σd², Σd·δx, Σd·δy.
#[derive(Clone, Copy, Default)]
struct Moments {
    sum: f64,
    squares: f64,
    x: f32,
    y: f32,
}

impl OwnError {
    /// From each texel's sample count and moments; `offsets` is the full sample set.
    fn measure(
        (w, h): (usize, usize),
        count: &[u32],
        moments: &[Moments],
        offsets: &[DVec2],
    ) -> Option<OwnError> {
        let n_full = offsets.len() as u32;
        if n_full < 2 {
            return None;
        }
        // The full set's offset moments (about the texel centre).
        let (mut ax, mut ay, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for o in offsets {
            let d = *o - 0.5;
            (ax, ay) = (ax + d.x, ay + d.y);
            (sxx, syy, sxy) = (sxx + d.x * d.x, syy + d.y * d.y, sxy + d.x * d.y);
        }
        let mean: Vec<Option<f64>> = count
            .iter()
            .zip(moments)
            .map(|(&n, m)| (n > 0).then(|| m.sum / n as f64))
            .collect();
        // Along one axis: the central difference of the neighbours' means (one-sided at a
        // border, 0 alone), and how far the neighbours' means are from the texel's.
        let along = |i: usize, stride: usize, at: usize, len: usize| -> (f64, f64) {
            let before = (at > 0).then(|| mean[i - stride]).flatten();
            let after = (at + 1 < len).then(|| mean[i + stride]).flatten();
            let m = mean[i].unwrap_or(0.0);
            let apart =
                before.map_or(0.0, |b| (b - m).powi(2)) + after.map_or(0.0, |a| (a - m).powi(2));
            let slope = match (before, after) {
                (Some(b), Some(a)) => 0.5 * (a - b),
                (Some(b), None) => m - b,
                (None, Some(a)) => a - m,
                _ => 0.0,
            };
            (slope, apart)
        };
        let mut out = OwnError::default();
        let mut covered = 0usize;
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let (n, mo) = (count[i], moments[i]);
                let Some(m) = mean[i] else { continue };
                covered += 1;
                // Σ(d − m)², and Σ(d − m)·δ along each axis.
                let spread = (mo.squares - mo.sum * m).max(0.0);
                let (cx, cy) = (mo.x as f64 - m * ax, mo.y as f64 - m * ay);
                let ((gx, apart_x), (gy, apart_y)) = (along(i, 1, x, w), along(i, w, y, h));
                let departure = if n == n_full {
                    let e = spread - 2.0 * (gx * cx + gy * cy)
                        + gx * gx * sxx
                        + 2.0 * gx * gy * sxy
                        + gy * gy * syy;
                    e.max(0.0)
                } else {
                    spread
                };
                let share_x = if apart_x + apart_y > 0.0 {
                    apart_x / (apart_x + apart_y)
                } else {
                    0.5
                };
                for (axis, share) in [(0, share_x), (1, 1.0 - share_x)] {
                    out.mse[axis] += departure * share / n as f64;
                    let rms = (departure * share / n as f64).sqrt() as f32;
                    out.max[axis] = out.max[axis].max(rms);
                }
            }
        }
        for mse in &mut out.mse {
            *mse /= covered.max(1) as f64;
        }
        Some(out)
    }
}

/// `n` stratified sample offsets inside the unit square: a Hammersley set, one per column
/// stratum and in van der Corput order across rows.
pub fn sample_offsets(n: u32) -> Vec<DVec2> {
    (0..n)
        .map(|k| {
            let x = (k as f64 + 0.5) / n as f64;
            let y = (k.reverse_bits() as f64 / 4_294_967_296.0 + 0.5 / n as f64).fract();
            DVec2::new(x, y)
        })
        .collect()
}

/// Calls `f(texel, offset index, quantity)` for every stratified sample (`offsets`) of the
/// texels of `frame` that falls on the chart (the exact linear quantity there).
fn for_each_sample(
    scene: &Scene,
    chart: &Chart,
    frame: &TexelFrame,
    offsets: &[DVec2],
    what: Quantity,
    mut f: impl FnMut(usize, usize, Vec3),
) {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let scale = 1.0 / frame.texel;
    for (&t, corners) in chart.triangles.iter().zip(charts::projected(scene, chart)) {
        let p = corners.map(|c| (c - chart.rect.min) * scale);
        let surface = Surface::of(scene, t);
        let textures = &scene.textures;
        rasterise(&p, Window::all(w, h), offsets, |x, y, k, b| {
            let q = surface.quantity_with(b, what, |id, uv| {
                texture_lookup(&textures[id.0 as usize], uv)
            });
            f(y * w + x, k, q);
        });
    }
}

/// The mean linear quantity per texel of a chart at a resolution, and whether any sample hit it
/// (same pixel contract as [`ChartTexture`], but linear values). Stage 5 bakes with it too.
pub fn render_linear(
    scene: &Scene,
    chart: &Chart,
    frame: &TexelFrame,
    jitter: u32,
    what: Quantity,
) -> (Vec<Vec3>, Vec<bool>) {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let mut sum = vec![Vec3::ZERO; w * h];
    let mut count = vec![0u32; w * h];
    let offsets = sample_offsets(jitter.max(1));
    for_each_sample(scene, chart, frame, &offsets, what, |texel, _, q| {
        sum[texel] += q;
        count[texel] += 1;
    });
    let mean = sum
        .iter()
        .zip(&count)
        .map(|(s, &n)| if n > 0 { *s / n as f32 } else { Vec3::ZERO })
        .collect();
    (mean, count.iter().map(|&n| n > 0).collect())
}

/// Renders one chart's stage-2 texture.
pub fn render(
    scene: &Scene,
    chart: &Chart,
    frame: &TexelFrame,
    tonemap: &ToneMap,
    settings: &TextureSettings,
) -> ChartTexture {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let display = Tabulated::new(tonemap);
    let mut sum = vec![Vec3::ZERO; w * h];
    let mut count = vec![0u32; w * h];
    let mut moments = vec![Moments::default(); w * h];
    let offsets = sample_offsets(settings.jitter.max(1));
    let centred: Vec<DVec2> = offsets.iter().map(|o| *o - 0.5).collect();
    for_each_sample(
        scene,
        chart,
        frame,
        &offsets,
        settings.quantity,
        |texel, k, q| {
            sum[texel] += q;
            count[texel] += 1;
            let d = display.display_grey(q.element_sum() / 3.0);
            let m = &mut moments[texel];
            m.sum += d as f64;
            m.squares += (d * d) as f64;
            m.x += d * centred[k].x as f32;
            m.y += d * centred[k].y as f32;
        },
    );
    let own_error = OwnError::measure((w, h), &count, &moments, &offsets);
    let texels = sum
        .iter()
        .zip(&count)
        .map(|(s, &n)| {
            if n > 0 {
                display.display(*s / n as f32)
            } else {
                Vec3::ZERO
            }
        })
        .collect();
    ChartTexture {
        width: frame.width,
        height: frame.height,
        texels,
        covered: count.iter().map(|&n| n > 0).collect(),
        own_error,
    }
}

/// Calls `hit(column, row, offset index, barycentrics)` for every sample (texel corner + offset,
/// in texel units) of the texels of `window` inside the triangle `p`, edges inclusive (both
/// neighbours of an edge then see the same continuous value there). Row by row over each
/// offset's span of columns, with the edge functions stepped: no division per sample, and no
/// sample outside the triangle's span is tested.
pub fn rasterise(
    p: &[DVec2; 3],
    window: Window,
    offsets: &[DVec2],
    mut hit: impl FnMut(usize, usize, usize, Vec3),
) {
    let area = (p[1] - p[0]).perp_dot(p[2] - p[0]);
    if area == 0.0 {
        return;
    }
    // Edge functions relative to p₀ (small numbers), signed so that the inside is positive:
    // e(s) = c + g · (s − p₀), e₀ and e₁ the barycentric weights of vertices 0 and 1 times |area|.
    let sign = area.signum();
    let q = [DVec2::ZERO, p[1] - p[0], p[2] - p[0]];
    let edge = |a: DVec2, b: DVec2| {
        let (c, g) = (a.perp_dot(b), DVec2::new(a.y - b.y, b.x - a.x));
        (sign * c, sign * g)
    };
    let edges = [edge(q[1], q[2]), edge(q[2], q[0]), edge(q[0], q[1])];
    // Where an edge's function crosses zero along a row, through its reciprocal slope (one
    // division per edge, not per row and offset).
    let reciprocal = edges.map(|(_, g)| if g.x != 0.0 { 1.0 / g.x } else { 0.0 });
    let inverse = 1.0 / area.abs();
    let eps = -1e-9 * area.abs();
    let lo = p[0].min(p[1]).min(p[2]);
    let hi = p[0].max(p[1]).max(p[2]);
    let Window { x0, y0, x1, y1 } = window.touched_by(lo, hi);
    for y in y0..y1 {
        for (k, o) in offsets.iter().enumerate() {
            let sy = y as f64 + o.y - p[0].y;
            // The span of sample columns every edge admits, widened by a texel against rounding.
            let (mut from, mut to) = (x0 as f64, x1 as f64 - 1.0);
            for ((c, g), r) in edges.iter().zip(reciprocal) {
                let rest = c + g.y * sy;
                if g.x > 0.0 {
                    from = from.max(((eps - rest) * r + p[0].x - o.x).floor() - 1.0);
                } else if g.x < 0.0 {
                    to = to.min(((eps - rest) * r + p[0].x - o.x).ceil() + 1.0);
                } else if rest < eps {
                    to = -1.0;
                }
            }
            if to < from {
                continue;
            }
            let first = from.max(x0 as f64) as usize;
            // The edge functions at the span's first sample, then stepped by a column.
            let sx = first as f64 + o.x - p[0].x;
            let mut e = edges.map(|(c, g)| c + g.x * sx + g.y * sy);
            for x in first..=(to.min(x1 as f64 - 1.0) as usize) {
                if e[0] >= eps && e[1] >= eps && e[2] >= eps {
                    let (b0, b1) = (e[0] * inverse, e[1] * inverse);
                    hit(
                        x,
                        y,
                        k,
                        Vec3::new(b0 as f32, b1 as f32, (1.0 - b0 - b1) as f32),
                    );
                }
                for (e, (_, g)) in e.iter_mut().zip(&edges) {
                    *e += g.x;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::charts::{build, ChartSettings};
    use crate::scene::{Material, MaterialId, Texture, TextureId, TextureRef, Wrap};
    use glam::{DVec3, Vec2};

    /// The stage-2 texture at 1 cm of a 1 m × 10 cm strip along x whose illuminance follows
    /// `light` at vertex columns `xs` (linear between them).
    fn strip_texture(xs: &[f64], light: impl Fn(f64) -> f32) -> ChartTexture {
        let mut p = Vec::new();
        let mut e = Vec::new();
        for &x in xs {
            for z in [0.0, -0.1] {
                p.push(DVec3::new(x, 0.0, z));
                e.push(Vec3::splat(light(x)));
            }
        }
        let t: Vec<[u32; 3]> = (0..xs.len() as u32 - 1)
            .flat_map(|i| [[2 * i, 2 * i + 2, 2 * i + 3], [2 * i, 2 * i + 3, 2 * i + 1]])
            .collect();
        let scene = Scene::from_triangles(&p, &t, &e);
        let charts = build(&scene, &ChartSettings::default(), &crate::Quiet);
        assert_eq!(charts.len(), 1);
        let tonemap = ToneMap {
            operator: crate::tonemap::Operator::Linear,
            quantity: Quantity::Illuminance,
            white: 1000.0,
            log_average: None,
        };
        let settings = TextureSettings {
            quantity: Quantity::Illuminance,
            ..TextureSettings::default()
        };
        let frame = TexelFrame::isotropic(&charts[0], 0.01);
        render(&scene, &charts[0], &frame, &tonemap, &settings)
    }

    #[test]
    fn stage_2_knows_its_own_error_and_along_which_axis() {
        // A ramp: what a bilinear lookup between texel centres follows, so no error of its own
        // (about 0.9 levels a texel; the sRGB curve bends it by hundredths of a level).
        let ramp = strip_texture(&[0.0, 1.0], |x| (100.0 + 800.0 * x) as f32);
        let own = ramp.own_error.unwrap();
        assert!(own.mse[0] + own.mse[1] < 1e-3, "{own:?}");
        // A peak inside one texel (column 50, from 0.50 to 0.51 m): 100 lux, 900 at 0.505 m,
        // 100 again; the texel's samples see it, the texel means hide it. The x axis (the
        // strip's length, the chart's longer side) carries it, the other nothing.
        let peak = strip_texture(&[0.0, 0.5, 0.505, 0.51, 1.0], |x| {
            if x == 0.505 {
                900.0
            } else {
                100.0
            }
        });
        let own = peak.own_error.unwrap();
        let (along, across) = if peak.width > peak.height {
            (0, 1)
        } else {
            (1, 0)
        };
        assert!(own.max[along] > 20.0, "{own:?}");
        assert!(own.mse[along] > 20.0 * own.mse[across], "{own:?}");
        // One sample per texel cannot tell.
        assert_eq!(
            OwnError::measure((1, 1), &[1], &[Moments::default()], &sample_offsets(1)),
            None
        );
    }

    /// A textured 10 × 10 m floor (1024² texture repeated `repeats` times per metre) and an
    /// untextured 1 m² wall.
    fn floor_and_wall(repeats: f32) -> Scene {
        let p = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(10.0, 0.0, 0.0),
            DVec3::new(10.0, 0.0, -10.0),
            DVec3::new(0.0, 0.0, -10.0),
            DVec3::new(0.0, 0.0, -12.0),
            DVec3::new(1.0, 0.0, -12.0),
            DVec3::new(1.0, 1.0, -12.0),
            DVec3::new(0.0, 1.0, -12.0),
        ];
        let mut scene = Scene::from_triangles(
            &p,
            &[[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]],
            &[Vec3::ONE; 8],
        );
        for (v, uv) in [
            (1, Vec2::new(10.0, 0.0)),
            (2, Vec2::new(10.0, 10.0)),
            (3, Vec2::new(0.0, 10.0)),
        ] {
            scene.vertices.uv[v] = uv * repeats;
        }
        scene.textures.push(Texture {
            source_index: 0,
            image: image::RgbaImage::new(1024, 1024),
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
        });
        scene.materials.push(Material {
            base_color_texture: Some(TextureRef {
                texture: TextureId(0),
                tex_coord: 0,
            }),
            ..Material::gltf_default()
        });
        scene.triangles[0].material = MaterialId(1);
        scene.triangles[1].material = MaterialId(1);
        scene
    }

    #[test]
    fn more_charts_than_the_limit_take_their_minimum_and_the_search_ends() {
        // 100 separate 1 m triangles, limit 4 × 4² = 64 texels: no floor fits (each chart
        // keeps a texel), which the search used to look for forever.
        let mut p = Vec::new();
        let mut t = Vec::new();
        for i in 0..100u32 {
            let x = 2.0 * i as f64;
            p.extend([
                DVec3::new(x, 0.0, 0.0),
                DVec3::new(x + 1.0, 0.0, 0.0),
                DVec3::new(x, 0.0, -1.0),
            ]);
            t.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        let scene = Scene::from_triangles(&p, &t, &vec![glam::Vec3::ONE; p.len()]);
        let charts = build(&scene, &ChartSettings::default(), &crate::Quiet);
        assert_eq!(charts.len(), 100);
        let (r, cap) = resolutions(&scene, &charts, &TextureSettings::default(), 0.0, 4, 1);
        assert!(r.iter().all(|f| f.texels() == 1));
        assert_eq!(cap.charts_floored, 100);
        // Within the limit (256 texels), the floor found fits.
        let (r, _) = resolutions(&scene, &charts, &TextureSettings::default(), 0.0, 8, 1);
        assert!(r.iter().map(TexelFrame::texels).sum::<u64>() <= 256);
    }

    #[test]
    fn texture_density_sets_the_texel_unless_the_scene_cap_applies() {
        // Once per metre: 1024 texels per metre, finer than the 1 cm default.
        let scene = floor_and_wall(1.0);
        let charts = build(&scene, &ChartSettings::default(), &crate::Quiet);
        let (r, cap) = resolutions(&scene, &charts, &TextureSettings::default(), 0.0, 2048, 16);
        let floor = charts
            .iter()
            .position(|c| c.material == MaterialId(1))
            .unwrap();
        assert!((r[floor].texel.x - 1.0 / 1024.0).abs() < 1e-9);
        assert_eq!((r[floor].width, r[floor].height), (10240, 10240));
        assert_eq!(cap.floor_texel_m, None);
        // Ten times per metre asks for 10^10 texels: the floor rises until the scene holds
        // 4 × 16 × 2048² texels, the floor's texel sqrt(100 m² / 268M) ≈ 0.61 mm.
        let scene = floor_and_wall(10.0);
        let charts = build(&scene, &ChartSettings::default(), &crate::Quiet);
        let (r, cap) = resolutions(&scene, &charts, &TextureSettings::default(), 0.0, 2048, 16);
        let total: u64 = r.iter().map(TexelFrame::texels).sum();
        assert!(
            total <= cap.scene_limit_texels && total > cap.scene_limit_texels * 99 / 100,
            "{total}"
        );
        let floor_texel = cap.floor_texel_m.unwrap();
        assert!(
            (floor_texel - (100.0 / 268_435_456.0f64).sqrt()).abs() < 2e-6,
            "{floor_texel}"
        );
        assert_eq!(cap.charts_floored, 1);
        // The wall keeps its 1 cm.
        let wall = charts
            .iter()
            .position(|c| c.material == MaterialId(0))
            .unwrap();
        assert_eq!(r[wall].texel, DVec2::splat(0.01));
    }

    #[test]
    fn texture_density_is_followed_only_down_to_its_floor() {
        // Ten repeats per metre of a 1024² texture ask for 0.098 mm; a finest texel of 4 mm
        // stops it at 1 mm, so the floor's 100 m² take 10⁸ texels and no cap.
        let scene = floor_and_wall(10.0);
        let charts = build(&scene, &ChartSettings::default(), &crate::Quiet);
        let (r, cap) = resolutions(
            &scene,
            &charts,
            &TextureSettings::default(),
            0.004,
            2048,
            16,
        );
        let floor = charts
            .iter()
            .position(|c| c.material == MaterialId(1))
            .unwrap();
        assert_eq!(r[floor].texel, DVec2::splat(0.001));
        assert_eq!((r[floor].width, r[floor].height), (10000, 10000));
        assert_eq!(cap.floor_texel_m, None);
        // An explicit --texel finer than that is the caller's choice and stays (within a
        // budget that holds its 4·10⁸ texels).
        let fine = TextureSettings {
            texel_m: 0.0005,
            ..TextureSettings::default()
        };
        let (r, _) = resolutions(&scene, &charts, &fine, 0.004, 2048, 64);
        assert_eq!(r[floor].texel, DVec2::splat(0.0005));
    }

    #[test]
    fn a_constant_quad_renders_its_value_in_every_texel() {
        let p = [
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, -1.0),
            DVec3::new(0.0, 0.0, -1.0),
        ];
        let mut scene =
            Scene::from_triangles(&p, &[[0, 1, 2], [0, 2, 3]], &[Vec3::splat(500.0); 4]);
        scene.materials[0].base_color_factor = glam::Vec4::new(0.5, 0.5, 0.5, 1.0);
        let chart = &build(&scene, &ChartSettings::default(), &crate::Quiet)[0];
        for (quantity, linear) in [
            (Quantity::Illuminance, 0.5),
            (
                Quantity::Luminance,
                0.5 * 500.0 / std::f32::consts::PI / 1000.0,
            ),
        ] {
            let settings = TextureSettings {
                quantity,
                ..TextureSettings::default()
            };
            let tonemap = ToneMap {
                operator: crate::tonemap::Operator::Linear,
                quantity,
                white: 1000.0,
                log_average: None,
            };
            let r = TexelFrame::isotropic(chart, 0.01);
            assert_eq!((r.width, r.height), (100, 100));
            let t = render(&scene, chart, &r, &tonemap, &settings);
            let want = crate::shading::linear_to_srgb(linear) * 255.0;
            assert!(t.covered.iter().all(|&c| c));
            assert!(
                t.texels.iter().all(|v| (v.x - want).abs() < 1e-3),
                "want {want}"
            );
        }
    }

    #[test]
    fn hammersley_offsets_are_stratified() {
        let o = sample_offsets(4);
        let xs: Vec<f64> = o.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![0.125, 0.375, 0.625, 0.875]);
        let mut ys: Vec<f64> = o.iter().map(|p| p.y).collect();
        ys.sort_by(f64::total_cmp);
        assert_eq!(ys, vec![0.125, 0.375, 0.625, 0.875]);
    }

    /// The reference for [`rasterise`]: calls `hit(texel index, barycentrics)` for every sample (texel corner + offset, in texel
    /// units) inside the triangle `p`. Samples on an edge count as inside (both neighbours then
    /// average the same continuous value there).
    fn every_sample(
        p: &[DVec2; 3],
        w: usize,
        h: usize,
        offsets: &[DVec2],
        mut hit: impl FnMut(usize, Vec3),
    ) {
        let area = (p[1] - p[0]).perp_dot(p[2] - p[0]);
        if area == 0.0 {
            return;
        }
        let lo = p[0].min(p[1]).min(p[2]);
        let hi = p[0].max(p[1]).max(p[2]);
        let x0 = (lo.x.floor().max(0.0)) as usize;
        let y0 = (lo.y.floor().max(0.0)) as usize;
        let x1 = (hi.x.ceil() as usize).min(w);
        let y1 = (hi.y.ceil() as usize).min(h);
        let eps = -1e-9 * area.abs();
        for y in y0..y1 {
            for x in x0..x1 {
                for o in offsets {
                    let s = DVec2::new(x as f64 + o.x, y as f64 + o.y);
                    let b0 = (p[1] - s).perp_dot(p[2] - s) / area;
                    let b1 = (p[2] - s).perp_dot(p[0] - s) / area;
                    let b2 = 1.0 - b0 - b1;
                    if b0 * area.abs() >= eps && b1 * area.abs() >= eps && b2 * area.abs() >= eps {
                        hit(y * w + x, Vec3::new(b0 as f32, b1 as f32, b2 as f32));
                    }
                }
            }
        }
    }

    #[test]
    fn rasterise_finds_the_samples_barycentrics_find() {
        // Triangles of all orientations and sizes, some reaching past the texture: the same
        // samples as a barycentric test of every sample of the bounding box (told apart by
        // texel and by the position their barycentrics give), with the same barycentrics.
        let offsets = sample_offsets(4);
        let mut seed = 7u64;
        let mut unit = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut total = 0;
        for case in 0..200 {
            let scale = [0.3, 3.0, 40.0][case % 3];
            let mut point = || DVec2::new(unit() * 30.0 - 5.0, unit() * 30.0 - 5.0);
            let a = point();
            let p = [
                a,
                a + (point() - a) * scale / 30.0,
                a + (point() - a) * scale / 30.0,
            ];
            // (texel, position in 1/1000 texel, barycentrics)
            let key = |texel: usize, b: Vec3| {
                let s = p[0] * b.x as f64 + p[1] * b.y as f64 + p[2] * b.z as f64;
                (
                    texel,
                    (s.x * 1000.0).round() as i64,
                    (s.y * 1000.0).round() as i64,
                )
            };
            let (mut want, mut got) = (Vec::new(), Vec::new());
            every_sample(&p, 20, 20, &offsets, |texel, b| {
                want.push((key(texel, b), b))
            });
            rasterise(&p, Window::all(20, 20), &offsets, |x, y, _, b| {
                got.push((key(y * 20 + x, b), b))
            });
            want.sort_by_key(|s| s.0);
            got.sort_by_key(|s| s.0);
            assert_eq!(want.len(), got.len(), "case {case}: {p:?}");
            total += want.len();
            for (a, b) in want.iter().zip(&got) {
                assert_eq!(a.0, b.0);
                assert!((a.1 - b.1).abs().max_element() < 1e-5, "{a:?} {b:?}");
            }
        }
        assert!(total > 10_000, "{total}");
    }

    #[test]
    fn rasterise_covers_a_half_square_by_half() {
        // The triangle (0,0) (4,0) (0,4) covers half of a 4×4 texel square.
        let p = [DVec2::ZERO, DVec2::new(4.0, 0.0), DVec2::new(0.0, 4.0)];
        let offsets = sample_offsets(16);
        let mut hits = 0;
        let mut max_b = 0.0f32;
        rasterise(&p, Window::all(4, 4), &offsets, |_, _, _, b| {
            hits += 1;
            assert!((b.x + b.y + b.z - 1.0).abs() < 1e-6);
            max_b = max_b.max(b.y);
        });
        let fraction = hits as f64 / (16.0 * 16.0);
        assert!((fraction - 0.5).abs() < 0.05, "{fraction}");
        assert!(max_b > 0.8);
    }
}
