//! Stage 5b — baking: each atlas rasterised again from the source data (not by resampling the
//! stage-2 textures), its charts fitted to what a viewer's bilinear lookup shows, then the rest
//! filled by dilation, then written.
//!
//! Each chart is fitted on its whole padded rectangle (a large one tile by tile) by
//! [`crate::fit::Prepared::fit`]: texels start
//! from the quantity box-filtered over their footprint, continued past the chart's border where
//! the footprint leaves it (partly covered texels and the gutter ring), and are then fitted by
//! least squares to what a bilinear lookup should show inside the chart, so a lookup near the
//! border sees the continued function rather than a repeated border value.
//!
//! # Pixel contract
//! Atlas texel (column, row), stored at `row · width + column`, row 0 at the top of the image,
//! holds linear quantity values until written; PNG output is 8-bit sRGB-encoded RGB after the
//! scene's tone map, EXR output is the linear quantity (f32 RGB). A placed chart's padded texel
//! (i, j) (see [`crate::fit`]; chart texel (x, y), plane axes u, v, is padded texel
//! (x + padding, y + padding)) lands at column `px + i`, row `py + j`, or transposed (column
//! `px + j`, row `py + i`) when its placement is rotated, so a chart writes only inside its own
//! padded rectangle of the layout. Its texel centre, the plane point
//! `((x + 0.5)·t, (y + 0.5)·t)` from the chart rectangle's corner, is the atlas point
//! `(column + 0.5, row + 0.5)`; atlas UVs follow glTF: origin at the top-left, texel centres at
//! `(column + 0.5) / width`. Texels no chart filled take the mean of their nearest filled
//! neighbours ([`dilate`]).

use std::path::Path;

use glam::{DVec2, Vec2, Vec3};
use rayon::prelude::*;

use crate::charts::Chart;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::fit::{FittedChart, Prepared};
use crate::frame::Window;
use crate::layout::{AtlasLayout, Placed};
use crate::mipmap::Mipmaps;
use crate::scene::Scene;
use crate::shading::Quantity;
use crate::tonemap::{Tabulated, ToneMap};
use crate::write::{atomic_write, WriteError};

/// A baked atlas in linear units.
pub struct AtlasImage {
    pub width: u32,
    pub height: u32,
    pub linear: Vec<Vec3>,
    /// Texels a chart triangle covers (before dilation).
    pub covered: Vec<bool>,
    /// Per texel, the chart (index into the bake's charts) whose value it holds: the texels its
    /// fit wrote (covered, and its continuation past its border) and, in a mip-safe layout, the
    /// rest of its grid blocks; [`NO_CHART`] where only the final dilation reached (between
    /// charts, free atlas space). The chart-aware mip chain averages by it.
    pub chart: Vec<u32>,
}

/// [`AtlasImage::chart`] of a texel no chart covers.
pub const NO_CHART: u32 = u32::MAX;

impl AtlasImage {
    /// Covered texels over all texels.
    pub fn useful(&self) -> f64 {
        self.covered.iter().filter(|&&c| c).count() as f64 / self.covered.len() as f64
    }
}

/// Where a chart's plane point lands in an atlas, as a glTF UV.
pub fn atlas_uv(
    placed: &Placed,
    chart: &Chart,
    padding: u32,
    atlas: (u32, u32),
    plane: DVec2,
) -> Vec2 {
    let t = placed.frame().texel_of(chart, plane);
    let (x, y) = if placed.placement.rotated {
        (t.y, t.x)
    } else {
        (t.x, t.y)
    };
    let column = (placed.placement.x + padding) as f64 + x;
    let row = (placed.placement.y + padding) as f64 + y;
    Vec2::new(
        (column / atlas.0 as f64) as f32,
        (row / atlas.1 as f64) as f32,
    )
}

/// The chart coordinates at an atlas UV: the inverse of [`atlas_uv`].
pub fn plane_of_atlas_uv(
    placed: &Placed,
    chart: &Chart,
    padding: u32,
    atlas: (u32, u32),
    uv: DVec2,
) -> DVec2 {
    placed
        .frame()
        .plane_of(chart, texel_of_atlas_uv(placed, padding, atlas, uv))
}

/// The chart texel coordinates (texels from its texture's corner, along its u and v) of atlas
/// point `uv` (the atlas `atlas` texels wide and high).
pub fn texel_of_atlas_uv(placed: &Placed, padding: u32, atlas: (u32, u32), uv: DVec2) -> DVec2 {
    let column = uv.x * atlas.0 as f64 - (placed.placement.x + padding) as f64;
    let row = uv.y * atlas.1 as f64 - (placed.placement.y + padding) as f64;
    if placed.placement.rotated {
        DVec2::new(row, column)
    } else {
        DVec2::new(column, row)
    }
}

/// The gutter ring a chart's fit continues its function into, texels: the layout's padding,
/// at most 2. A bilinear lookup inside the chart reaches one texel past it; farther out, the
/// mip-safe layout's wider gutters are dilated from that ring (a constant continuation), as a
/// linear one extrapolated 16 texels past a steep edge overshoots and the mip levels average
/// it in (room at `--mip-levels 4`: level 4's border points 32.4 dB against 44.1 inside).
pub fn fit_padding(padding: u32) -> u32 {
    padding.min(2)
}

/// An atlas's charts fitted, window by window, before they are written into its image: per
/// window, the index of its chart in the layout.
pub struct FittedAtlas(Vec<(usize, FittedChart)>);

/// Fits an atlas's charts in parallel at their final resolution ([`Prepared::fit`], large
/// charts tile by tile). `done` is called once per chart fitted (for progress).
#[allow(clippy::too_many_arguments)]
pub fn fit_atlas(
    scene: &Scene,
    charts: &[Chart],
    layout: &AtlasLayout,
    padding: u32,
    jitter: u32,
    what: Quantity,
    mipmaps: &Mipmaps,
    tonemap: &ToneMap,
    done: &(dyn Fn() + Sync),
) -> FittedAtlas {
    // Every chart prepared, then every window of every chart fitted, in one parallel pass: a
    // large chart's tiles spread over the threads like small charts do.
    let prepared: Vec<Prepared> = layout
        .charts
        .par_iter()
        .map(|placed| {
            let chart = &charts[placed.chart];
            let frame = placed.frame();
            Prepared::new(
                scene, chart, &frame, padding, jitter, what, mipmaps, tonemap,
            )
        })
        .collect();
    let windows: Vec<(usize, Window)> = prepared
        .iter()
        .enumerate()
        .flat_map(|(i, p)| p.windows().into_iter().map(move |window| (i, window)))
        .collect();
    // Windows left per chart, so progress counts a chart when its last window is done.
    let left: Vec<AtomicUsize> = prepared
        .iter()
        .map(|p| AtomicUsize::new(p.windows().len()))
        .collect();
    FittedAtlas(
        windows
            .into_par_iter()
            .map(|(i, window)| {
                let out = prepared[i].fit(window);
                if left[i].fetch_sub(1, Ordering::Relaxed) == 1 {
                    done();
                }
                (i, out)
            })
            .collect(),
    )
}

/// Writes each fitted chart into its own padded rectangle of the atlas (the gutter ring
/// included), then dilates the rest. On the mip-safe layout's grid of `block` texels (> 1),
/// each block a chart's texels fall in is first filled from that chart alone, so that a mip
/// texel over the block averages one chart; then the rest as before.
pub fn assemble(
    layout: &AtlasLayout,
    fitted: FittedAtlas,
    (padding, block): (u32, u32),
) -> AtlasImage {
    // The fits' padded rectangles start this far inside the layout's ([`fit_padding`]).
    let inset = (padding - fit_padding(padding)) as usize;
    let (w, h) = (layout.width as usize, layout.height as usize);
    let mut image = AtlasImage {
        width: layout.width,
        height: layout.height,
        linear: vec![Vec3::ZERO; w * h],
        covered: vec![false; w * h],
        chart: vec![NO_CHART; w * h],
    };
    let mut filled = vec![false; w * h];
    for (i, fit) in fitted.0 {
        let placed = &layout.charts[i];
        // The atlas texel of the fit's texel (0, 0), and the atlas steps of one texel along
        // the fit's rows and columns (transposed when the placement is rotated).
        let (x0, y0) = (
            placed.placement.x as usize + inset,
            placed.placement.y as usize + inset,
        );
        let (first, along, down) = if placed.placement.rotated {
            ((y0 + fit.x) * w + x0 + fit.y, w, 1)
        } else {
            ((y0 + fit.y) * w + x0 + fit.x, 1, w)
        };
        for y in 0..fit.height {
            let row = y * fit.width;
            for x in 0..fit.width {
                let k = row + x;
                if fit.filled[k] {
                    let i = first + y * down + x * along;
                    image.linear[i] = fit.values[k];
                    image.covered[i] = fit.covered[k];
                    image.chart[i] = placed.chart as u32;
                    filled[i] = true;
                }
            }
        }
    }
    if block > 1 {
        let owners = block_owners(&image, &filled, &image.chart, block);
        filled = dilate_within(&mut image, filled, Some(&owners));
        // What the dilation within a chart's blocks filled is that chart's continuation too.
        for ((chart, &f), &o) in image.chart.iter_mut().zip(&filled).zip(&owners) {
            if f && *chart == NO_CHART {
                *chart = o;
            }
        }
    }
    dilate(&mut image, filled);
    image
}

/// No chart (or two: the xatlas packer does not keep to the grid).
const NO_OWNER: u32 = NO_CHART;

/// Per texel, the chart whose written texels fall in its grid block, or [`NO_OWNER`].
fn block_owners(image: &AtlasImage, filled: &[bool], owner: &[u32], block: u32) -> Vec<u32> {
    let (w, h) = (image.width as usize, image.height as usize);
    let b = block as usize;
    let (bw, bh) = (w.div_ceil(b), h.div_ceil(b));
    // u32::MAX - 1: not yet claimed.
    let mut blocks = vec![NO_OWNER - 1; bw * bh];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if filled[i] {
                let k = (y / b) * bw + x / b;
                blocks[k] = match blocks[k] {
                    c if c == NO_OWNER - 1 || c == owner[i] => owner[i],
                    _ => NO_OWNER,
                };
            }
        }
    }
    let mut out = vec![NO_OWNER; w * h];
    for y in 0..h {
        for x in 0..w {
            let c = blocks[(y / b) * bw + x / b];
            if c != NO_OWNER - 1 {
                out[y * w + x] = c;
            }
        }
    }
    out
}

/// Fills every texel not yet `filled` from its nearest filled ones, ring by ring (each new texel
/// takes the mean of its already-filled 8-neighbours), so bilinear filtering and mipmaps never
/// pull in black; what lies beyond a chart's fitted gutter takes its outer colours, meeting a
/// neighbour's halfway.
pub fn dilate(image: &mut AtlasImage, filled: Vec<bool>) {
    dilate_within(image, filled, None);
}

/// [`dilate`], within regions where `regions` is given: a texel is filled only from
/// neighbours of its own region, and texels of no region ([`NO_OWNER`]) are left as they
/// are. Returns what is filled.
fn dilate_within(
    image: &mut AtlasImage,
    mut filled: Vec<bool>,
    regions: Option<&[u32]>,
) -> Vec<bool> {
    let (w, h) = (image.width as i64, image.height as i64);
    let region = |i: usize| regions.map_or(0, |r| r[i]);
    let neighbours = |i: usize| {
        let (x, y) = ((i as i64) % w, (i as i64) / w);
        let own = region(i);
        (-1..=1)
            .flat_map(move |dy| (-1..=1).map(move |dx| (x + dx, y + dy)))
            .filter(move |&(nx, ny)| (nx, ny) != (x, y) && nx >= 0 && ny >= 0 && nx < w && ny < h)
            .map(move |(nx, ny)| (ny * w + nx) as usize)
            .filter(move |&n| region(n) == own && own != NO_OWNER)
    };
    // Only filled texels beside an empty one can start a ring: "an empty texel in the 3 × 3
    // around" is a row pass then a column pass over the atlas (no per-texel neighbourhood).
    let (wu, hu) = (w as usize, h as usize);
    let mut across = vec![false; wu * hu];
    for (row, out) in filled.chunks_exact(wu).zip(across.chunks_exact_mut(wu)) {
        for x in 0..wu {
            let (a, b) = (x.saturating_sub(1), (x + 1).min(wu - 1));
            out[x] = !(row[a] && row[x] && row[b]);
        }
    }
    let mut frontier = Vec::new();
    for y in 0..hu {
        let (a, b) = (y.saturating_sub(1), (y + 1).min(hu - 1));
        for x in 0..wu {
            let beside_empty = across[a * wu + x] || across[y * wu + x] || across[b * wu + x];
            if filled[y * wu + x] && beside_empty {
                frontier.push(y * wu + x);
            }
        }
    }
    drop(across);
    let mut queued = filled.clone();
    while !frontier.is_empty() {
        let mut ring = Vec::new();
        for &i in &frontier {
            for n in neighbours(i) {
                if !queued[n] {
                    queued[n] = true;
                    ring.push(n);
                }
            }
        }
        let values: Vec<Vec3> = ring
            .iter()
            .map(|&i| {
                let (sum, count) = neighbours(i)
                    .filter(|&n| filled[n])
                    .fold((Vec3::ZERO, 0), |(s, c), n| (s + image.linear[n], c + 1));
                sum / count as f32
            })
            .collect();
        for (&i, v) in ring.iter().zip(values) {
            image.linear[i] = v;
            filled[i] = true;
        }
        frontier = ring;
    }
    filled
}

/// The atlas as its PNG holds it: the tone map's display values, 8-bit sRGB, rounded. The
/// error measurement reads the same image, so it sees what a viewer sees. The values come from
/// the tone map's tables, the same the fit solved in (within 0.005 levels of the exact curve).
pub fn display_rgb8(image: &AtlasImage, tonemap: &ToneMap) -> image::RgbImage {
    let display = Tabulated::new(tonemap);
    rgb8(image, |v| display.display(v))
}

/// The atlas as an 8-bit linear lightmap: texel value t ∈ [0, 1] means `t × scale` in the
/// quantity's units (no sRGB curve; README "Lightmap convention").
pub fn linear_rgb8(image: &AtlasImage, scale: f32) -> image::RgbImage {
    rgb8(image, |v| v / scale * 255.0)
}

/// The same lightmap with a shared exponent (`--lightmap-encoding rgbe`), unclipped: per
/// texel, [`rgbe`] of t = value / `scale`.
pub fn rgbe8(image: &AtlasImage, scale: f32) -> image::RgbaImage {
    let bytes = quantised(image, |v| rgbe(v / scale));
    image::RgbaImage::from_raw(image.width, image.height, bytes).expect("4 bytes per texel")
}

/// `t` (non-negative) as RGB mantissas m and an exponent byte E: t = m × 2^(E − 136), which is
/// Radiance's RGBE without its half-step offset (README, "Lightmap convention"); E = 0 is black.
/// The largest mantissa is 128–255, so adjacent values are at most 1/128 apart at every level,
/// and each comes back within half of that.
pub fn rgbe(t: Vec3) -> [u8; 4] {
    let max = t.max_element();
    // Below 2^-128 (and NaN) is black; the exponent byte holds e + 128 for 2^(e-1) ≤ max < 2^e.
    if max.is_nan() || max < 2f32.powi(-128) {
        return [0; 4];
    }
    let mut e = max.log2().floor() as i32 + 1;
    let mut f = 2f32.powi(8 - e);
    if (max * f).round() > 255.0 {
        e += 1;
        f *= 0.5;
    }
    if e + 128 > 255 {
        return [255; 4];
    }
    let [r, g, b] = (t * f)
        .to_array()
        .map(|c| c.round().clamp(0.0, 255.0) as u8);
    [r, g, b, (e + 128) as u8]
}

/// An 8-bit image of `f` (0–255 per channel) at every texel, rows in parallel.
fn rgb8(image: &AtlasImage, f: impl Fn(Vec3) -> Vec3 + Sync) -> image::RgbImage {
    let bytes = quantised(image, |v| {
        f(v).to_array().map(|c| c.round().clamp(0.0, 255.0) as u8)
    });
    image::RgbImage::from_raw(image.width, image.height, bytes).expect("3 bytes per texel")
}

/// The N samples `f` makes of every texel, in row order, rows in parallel.
fn quantised<const N: usize>(image: &AtlasImage, f: impl Fn(Vec3) -> [u8; N] + Sync) -> Vec<u8> {
    let w = image.width as usize;
    let mut samples = vec![0; N * image.linear.len()];
    samples
        .par_chunks_mut(N * w.max(1))
        .zip(image.linear.par_chunks(w.max(1)))
        .for_each(|(out, row)| {
            for (px, &v) in out.chunks_exact_mut(N).zip(row) {
                px.copy_from_slice(&f(v));
            }
        });
    samples
}

/// Writes the linear quantity as an OpenEXR file of f32 RGB (atomically).
pub fn write_exr(path: &Path, image: &AtlasImage) -> Result<(), WriteError> {
    let w = image.width as usize;
    let channels =
        exr::prelude::SpecificChannels::rgb(|exr::math::Vec2(x, y): exr::math::Vec2<usize>| {
            let v = image.linear[y * w + x];
            (v.x, v.y, v.z)
        });
    let exr_image = exr::prelude::Image::from_channels((w, image.height as usize), channels);
    atomic_write(path, |writer| {
        use exr::prelude::WritableImage;
        exr_image
            .write()
            .to_buffered(writer)
            .map_err(std::io::Error::other)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chart_texture::render_linear;
    use crate::charts::{build, ChartSettings};
    use crate::frame::TexelFrame;
    use crate::pack::Placement;
    use glam::DVec3;

    /// A 1.005 × 0.5 m quad facing +Y (x from 0 to 1.005, z from 0 to −0.5) with illuminance
    /// `light(x, z)` at its corners: at 1 cm texels its chart is 101 × 50 texels, the last column
    /// half covered.
    fn quad(light: impl Fn(f64, f64) -> f32) -> (Scene, Chart) {
        let p = [
            DVec3::ZERO,
            DVec3::new(1.005, 0.0, 0.0),
            DVec3::new(1.005, 0.0, -0.5),
            DVec3::new(0.0, 0.0, -0.5),
        ];
        let e: Vec<Vec3> = p.iter().map(|q| Vec3::splat(light(q.x, q.z))).collect();
        let scene = Scene::from_triangles(&p, &[[0, 1, 2], [0, 2, 3]], &e);
        let chart = build(&scene, &ChartSettings::default(), &crate::Quiet).remove(0);
        (scene, chart)
    }

    /// The chart alone in a 128² atlas at (3, 5), 1 cm texels, padding 2.
    fn layout_of(chart: &Chart, rotated: bool) -> AtlasLayout {
        let r = TexelFrame::isotropic(chart, 0.01);
        AtlasLayout {
            width: 128,
            height: 128,
            charts: vec![Placed {
                chart: 0,
                width: r.width,
                height: r.height,
                texel: DVec2::splat(0.01),
                placement: Placement {
                    x: 3,
                    y: 5,
                    rotated,
                },
            }],
            scale: 1.0,
        }
    }

    /// Linear tone map of illuminance, white 2000 lux.
    fn tonemap() -> ToneMap {
        ToneMap {
            operator: crate::tonemap::Operator::Linear,
            quantity: Quantity::Illuminance,
            white: 2000.0,
            log_average: None,
        }
    }

    /// A viewer's bilinear, clamp-to-edge lookup of the atlas's display values (as the error
    /// measurement does, before the 8-bit rounding).
    fn lookup(image: &AtlasImage, uv: Vec2) -> Vec3 {
        let (w, h) = (image.width as i64, image.height as i64);
        let (x, y) = (uv.x * w as f32 - 0.5, uv.y * h as f32 - 0.5);
        let (fx, fy) = (x - x.floor(), y - y.floor());
        let texel = |dx: i64, dy: i64| {
            let cx = (x.floor() as i64 + dx).clamp(0, w - 1);
            let cy = (y.floor() as i64 + dy).clamp(0, h - 1);
            tonemap().display(image.linear[(cy * w + cx) as usize])
        };
        let top = texel(0, 0).lerp(texel(1, 0), fx);
        let bottom = texel(0, 1).lerp(texel(1, 1), fx);
        top.lerp(bottom, fy)
    }

    /// The largest |lookup − exact| over a 201 × 201 grid of plane points spanning the whole
    /// chart rectangle, its borders included, in display levels.
    fn worst_lookup(
        image: &AtlasImage,
        scene: &Scene,
        chart: &Chart,
        layout: &AtlasLayout,
        light: impl Fn(f64, f64) -> f32,
    ) -> f32 {
        let mut worst = 0.0f32;
        for i in 0..=200 {
            for j in 0..=200 {
                let f = DVec2::new(i as f64, j as f64) / 200.0;
                let plane = chart.rect.min + f * chart.rect.size();
                let world = chart.projection.origin
                    + chart.projection.u * plane.x
                    + chart.projection.v * plane.y
                    + scene.origin;
                let uv = atlas_uv(&layout.charts[0], chart, 2, (128, 128), plane);
                let exact = tonemap().display(Vec3::splat(light(world.x, world.z)));
                worst = worst.max((lookup(image, uv).x - exact.x).abs());
            }
        }
        worst
    }

    /// Stage 5 as it was: each texel the mean of its covered samples, placed, then dilated.
    fn bake_by_covered_means(scene: &Scene, chart: &Chart, layout: &AtlasLayout) -> AtlasImage {
        let placed = &layout.charts[0];
        let r = placed.frame();
        let (mean, covered) = render_linear(scene, chart, &r, 4, Quantity::Illuminance);
        let mut image = AtlasImage {
            width: 128,
            height: 128,
            linear: vec![Vec3::ZERO; 128 * 128],
            covered: vec![false; 128 * 128],
            chart: vec![NO_CHART; 128 * 128],
        };
        for y in 0..r.height {
            for x in 0..r.width {
                let (column, row) = if placed.placement.rotated {
                    (placed.placement.x + 2 + y, placed.placement.y + 2 + x)
                } else {
                    (placed.placement.x + 2 + x, placed.placement.y + 2 + y)
                };
                let k = (y * r.width + x) as usize;
                image.linear[(row * 128 + column) as usize] = mean[k];
                image.covered[(row * 128 + column) as usize] = covered[k];
            }
        }
        let seeds = image.covered.clone();
        dilate(&mut image, seeds);
        image
    }

    fn bake(scene: &Scene, chart: &Chart, layout: &AtlasLayout) -> AtlasImage {
        let fitted = fit_atlas(
            scene,
            std::slice::from_ref(chart),
            layout,
            2,
            4,
            Quantity::Illuminance,
            &Mipmaps::none(),
            &tonemap(),
            &|| {},
        );
        assemble(layout, fitted, (2, 1))
    }

    #[test]
    fn a_linear_ramp_is_reproduced_by_a_bilinear_lookup_up_to_the_charts_borders() {
        // E = 100 + 1000 x − 400 z lux: 10 lux per texel along x, 4 along z; the chart's plane
        // axes are u = z + 0.5, v = x.
        let light = |x: f64, z: f64| (100.0 + 1000.0 * x - 400.0 * z) as f32;
        let (scene, chart) = quad(light);
        for rotated in [false, true] {
            let layout = layout_of(&chart, rotated);
            let placed = &layout.charts[0];
            assert_eq!(
                (
                    placed.width.max(placed.height),
                    placed.width.min(placed.height)
                ),
                (101, 50)
            );
            // Before: at the corner x = 0, z = 0 (100 lux) a lookup takes 3/4 of its weight from
            // the gutter, which repeats the first texels (107 lux at the corner texel's centre,
            // 112 and 109 beside it by dilation): 108.75 lux, 2.74 levels above the exact
            // 63.19 (sRGB of 100/2000).
            let before = bake_by_covered_means(&scene, &chart, &layout);
            let worst = worst_lookup(&before, &scene, &chart, &layout, light);
            assert!((worst - 2.74).abs() < 0.02, "before: {worst}");
            // After: the gutter continues the ramp and the least-squares step fits the sRGB
            // curve between texel centres, so the lookup follows the ramp everywhere.
            let image = bake(&scene, &chart, &layout);
            let worst = worst_lookup(&image, &scene, &chart, &layout, light);
            assert!(worst < 0.05, "after: {worst} levels");
        }
    }

    #[test]
    fn a_constant_chart_is_exact_in_its_texels_gutter_and_beyond() {
        let (scene, chart) = quad(|_, _| 400.0);
        for rotated in [false, true] {
            let layout = layout_of(&chart, rotated);
            let image = bake(&scene, &chart, &layout);
            // 400 up to the f32 rounding of extrapolated barycentrics (400.00003 in the gutter and
            // the half-covered row), which the 8-bit image never sees: its bytes are all equal.
            assert!(image
                .linear
                .iter()
                .all(|v| (*v - Vec3::splat(400.0)).abs().max_element() <= 1e-4));
            let byte = (crate::shading::linear_to_srgb(0.2) * 255.0).round() as u8;
            assert!(display_rgb8(&image, &tonemap())
                .pixels()
                .all(|p| p.0 == [byte; 3]));
            // Covered: the 101 × 50 chart texels, nothing of the gutter.
            assert_eq!(image.covered.iter().filter(|&&c| c).count(), 101 * 50);
        }
    }

    #[test]
    fn dilation_fills_everything_from_the_nearest_texels() {
        let mut image = AtlasImage {
            width: 8,
            height: 4,
            linear: vec![Vec3::ZERO; 32],
            covered: vec![false; 32],
            chart: vec![NO_CHART; 32],
        };
        image.linear[0] = Vec3::splat(10.0);
        image.covered[0] = true;
        image.linear[7] = Vec3::splat(30.0);
        image.covered[7] = true;
        let filled = image.covered.clone();
        dilate(&mut image, filled);
        assert_eq!(image.linear[1], Vec3::splat(10.0));
        assert_eq!(image.linear[6], Vec3::splat(30.0));
        assert_eq!(image.linear[3 * 8], Vec3::splat(10.0));
        assert!(image.linear.iter().all(|v| v.x >= 10.0 && v.x <= 30.0));
    }

    /// Issue 13's criterion for a lightmap: adjacent representable values at most 2 % apart
    /// wherever E is at least 1 % of white, i.e. every illuminance there comes back within 1 %.
    /// The RGBE twin keeps it far above white too; the 8-bit linear PNG does not.
    #[test]
    fn an_rgbe_lightmap_keeps_every_lit_level_within_half_a_percent_and_8_bits_do_not() {
        let white = 4396.0; // lux: the room's lightmap white
        let n = 4096;
        // E from 1 % to 10,000 % of white, geometrically spaced, on a warm colour.
        let lux: Vec<f32> = (0..n)
            .map(|i| white * 0.01f32 * 1e4f32.powf(i as f32 / (n - 1) as f32))
            .collect();
        let colour = Vec3::new(1.0, 0.8, 0.6);
        let image = AtlasImage {
            width: n as u32,
            height: 1,
            linear: lux.iter().map(|&e| colour * e).collect(),
            covered: vec![true; n],
            chart: vec![0; n],
        };
        let worst = |back: Vec<f32>, upto: f32| {
            lux.iter()
                .zip(back)
                .filter(|(&e, _)| e <= upto)
                .map(|(&e, b)| (b / e - 1.0).abs())
                .fold(0.0f32, f32::max)
        };
        let rgbe = rgbe8(&image, white);
        let decode = |p: &image::Rgba<u8>| p.0[0] as f32 * 2f32.powi(p.0[3] as i32 - 136) * white;
        let worst_rgbe = worst(rgbe.pixels().map(decode).collect(), f32::INFINITY);
        assert!(worst_rgbe <= 0.5 / 128.0 + 1e-6, "{worst_rgbe}");
        let png8 = linear_rgb8(&image, white);
        let worst8 = worst(
            png8.pixels()
                .map(|p| p.0[0] as f32 / 255.0 * white)
                .collect(),
            white,
        );
        assert!(worst8 > 0.1, "{worst8}");
        assert_eq!(rgbe_of(0.0), [0; 4]);
        assert_eq!(rgbe_of(f32::NAN), [0; 4]);
        // 1.0 is 128 × 2^(129 − 136); just below 2^k rounds up into the next exponent.
        assert_eq!(rgbe_of(1.0), [128, 128, 128, 129]);
        assert_eq!(rgbe_of(0.99999), [128, 128, 128, 129]);
    }

    fn rgbe_of(t: f32) -> [u8; 4] {
        rgbe(Vec3::splat(t))
    }
}
