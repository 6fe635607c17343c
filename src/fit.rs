//! Stage 5a — texel values fitted to what a viewer shows.
//!
//! A viewer reconstructs a baked chart by a bilinear lookup between texel centres, so a lookup
//! within a texel of the chart's border takes up to half its weight from texels the chart covers
//! only partly or not at all (its gutter). If those texels held the mean of the covered samples
//! only, or a copy of the border value, the lookup would bend towards them. Here every such
//! texel holds the chart's function *continued* past its border (steps 1–4), and then all of the
//! chart's texels, gutter included, are fitted by least squares to what the lookup should show
//! at the samples inside the chart (step 5, `fit/least_squares.rs`).
//!
//! # Pixel contract
//! A chart of `width × height` texels of `t` metres, with padding `p`, is fitted on its padded
//! rectangle of `(width + 2p) × (height + 2p)` texels. Padded texel (i, j), stored at
//! `j · (width + 2p) + i`, covers the plane square `[(i − p)·t, (i − p + 1)·t) ×
//! [(j − p)·t, (j − p + 1)·t)` from the chart rectangle's corner, so chart texel (x, y) is padded
//! texel (x + p, y + p) and its centre is the plane point `((x + 0.5)·t, (y + 0.5)·t)`.
//!
//! Its box value x₀ is the linear quantity box-filtered over that square: the mean of `jitter`
//! stratified samples ([`sample_offsets`]), each a lookup of the base colour prefiltered over the
//! sample's share of the square ([`Mipmaps`]). A sample inside a chart triangle takes the exact
//! value there; a sample outside all of them takes the continued function of the chart's
//! boundary triangle nearest the texel's centre: barycentric extrapolation of the illuminance
//! (clamped to ≥ 0) and of the base colour UV. A texel gets a value (`filled`) when a sample
//! falls inside the chart or its centre lies within `max(p + 1, 1.5)` texels of a chart
//! triangle (so every bilinear tap of a point inside the chart has one); the rest is left to
//! dilation.
//!
//! Its written value is the least-squares fit: the filled texels whose bilinear lookup (texel
//! centres at the square's centres, in the tone map's display values: sRGB-encoded 0–255, as the
//! 8-bit atlas is interpolated) best matches the exact display value at every sample inside the
//! chart, pulled slightly towards x₀; converted back to the linear quantity. A linear ramp then
//! comes out within 0.02 display levels anywhere in its chart, borders included (raster's
//! tests), where box values repeated into the gutter were off by 2.7.

use glam::{DVec2, Vec3, Vec3A};

use crate::chart_texture::{rasterise, sample_offsets};
use crate::charts::{self, Chart};
use crate::frame::{TexelFrame, Window};
use crate::mipmap::Mipmaps;
use crate::scene::Scene;
use crate::shading::{Quantity, Surface};
use crate::tonemap::{Tabulated, ToneMap};

mod least_squares;
use least_squares::{Grid, Samples};

/// A window of a chart's padded rectangle fitted (see the module's pixel contract): the whole
/// rectangle, or one tile of a large chart.
pub struct FittedChart {
    /// The window's first padded column and row.
    pub x: usize,
    pub y: usize,
    /// The window's width and height, texels.
    pub width: usize,
    pub height: usize,
    /// Linear quantity; zero where not `filled`.
    pub values: Vec<Vec3>,
    /// A chart triangle covers a sample of the texel and the texel lies in the chart's own
    /// rectangle (the padding excluded).
    pub covered: Vec<bool>,
    /// The texel holds a value.
    pub filled: Vec<bool>,
}

/// Side of the tiles a large chart is fitted in, texels: small enough that an atlas's work
/// spreads over every thread (one 2048² chart would otherwise hold one core), large enough that
/// the margin each tile recomputes costs a few percent.
pub const TILE: usize = 512;

/// Texels of context around a tile. The fit of a texel depends on the samples within a few
/// texels of it: its bilinear taps (1), the stencil of its row (1), and one more per conjugate-
/// gradient step; a tile fitted with this margin matches the whole-chart fit except for the
/// solver's step lengths, which are the tile's own.
const TILE_MARGIN: usize = least_squares::ITERATIONS + 3;

/// What fitting a chart needs of its triangles, gathered once for all of its tiles.
pub struct Prepared<'a> {
    scene: &'a Scene,
    /// Padded width and height, texels.
    pub width: usize,
    pub height: usize,
    padding: usize,
    jitter: usize,
    what: Quantity,
    mipmaps: &'a Mipmaps,
    tonemap: &'a ToneMap,
    /// Triangles in padded texel coordinates.
    corners: Vec<[DVec2; 3]>,
    /// Each triangle's base colour footprint level.
    lods: Vec<f32>,
    surfaces: Vec<Surface>,
    /// Local indices of the triangles on the chart's boundary.
    boundary: Vec<usize>,
}

impl<'a> Prepared<'a> {
    /// Step 1 - the chart's triangles in padded texel coordinates at a resolution with
    /// `padding` gutter texels per side, each with its base colour footprint; `tonemap` gives
    /// the display values the least-squares step fits.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scene: &'a Scene,
        chart: &Chart,
        resolution: &TexelFrame,
        padding: u32,
        jitter: u32,
        what: Quantity,
        mipmaps: &'a Mipmaps,
        tonemap: &'a ToneMap,
    ) -> Prepared<'a> {
        let n = jitter.max(1) as usize;
        let pad = padding as usize;
        let scale = 1.0 / resolution.texel;
        let shift = DVec2::splat(padding as f64);
        let corners: Vec<[DVec2; 3]> = charts::projected(scene, chart)
            .into_iter()
            .map(|c| c.map(|q| (q - chart.rect.min) * scale + shift))
            .collect();
        let lods = chart
            .triangles
            .iter()
            .zip(&corners)
            .map(|(&t, p)| footprint_lod(scene, t, p, n))
            .collect();
        let surfaces = chart
            .triangles
            .iter()
            .map(|&t| Surface::of(scene, t))
            .collect();
        Prepared {
            scene,
            width: resolution.width as usize + 2 * pad,
            height: resolution.height as usize + 2 * pad,
            padding: pad,
            jitter: n,
            what,
            mipmaps,
            tonemap,
            corners,
            lods,
            surfaces,
            boundary: boundary_triangles(scene, chart),
        }
    }

    /// The whole padded rectangle as one window, or tiles of [`TILE`]² when it is larger.
    pub fn windows(&self) -> Vec<Window> {
        let (w, h) = (self.width, self.height);
        if w * h <= TILE * TILE {
            return vec![Window::all(w, h)];
        }
        (0..h.div_ceil(TILE))
            .flat_map(|j| {
                (0..w.div_ceil(TILE)).map(move |i| Window {
                    x0: i * TILE,
                    y0: j * TILE,
                    x1: ((i + 1) * TILE).min(w),
                    y1: ((j + 1) * TILE).min(h),
                })
            })
            .collect()
    }

    /// Fits the texels of `window`, from the samples of the window and a margin around it.
    pub fn fit(&self, window: Window) -> FittedChart {
        let whole = Window::all(self.width, self.height);
        let area = if window == whole {
            whole
        } else {
            window.grown(TILE_MARGIN, self.width, self.height)
        };
        let mut fitted = self.fit_area(area);
        if area != window {
            fitted = crop(fitted, window);
        }
        fitted
    }

    /// Steps 2-5 on the texels of `area`.
    fn fit_area(&self, area: Window) -> FittedChart {
        let scene = self.scene;
        let n = self.jitter;
        let pad = self.padding;
        let (w, h) = (area.width(), area.height());
        let offsets = sample_offsets(n as u32);
        let corners = &self.corners;
        let value = |i: usize, b: Vec3| {
            let lod = self.lods[i];
            self.surfaces[i].quantity_with(b, self.what, |id, uv| {
                self.mipmaps.lookup(scene, id, uv, lod)
            })
        };
        // The area's texel of padded texel (x, y).
        let local = |x: usize, y: usize| (y - area.y0) * w + (x - area.x0);
        let overlaps = |p: &[DVec2; 3], reach: f64| {
            let lo = p[0].min(p[1]).min(p[2]) - DVec2::splat(reach);
            let hi = p[0].max(p[1]).max(p[2]) + DVec2::splat(reach);
            hi.x >= area.x0 as f64
                && hi.y >= area.y0 as f64
                && lo.x < area.x1 as f64
                && lo.y < area.y1 as f64
        };

        // Step 2 - samples inside the chart: exact values (a sample on a shared edge counts
        // once), summed per texel and, in display values, into the least-squares right-hand
        // side Bᵀf.
        let words = n.div_ceil(8);
        let mut sum = vec![Vec3::ZERO; w * h];
        let mut mask = vec![0u8; w * h * words];
        let grid = Grid { w, h };
        let taps = least_squares::taps(&offsets);
        let display = Tabulated::new(self.tonemap);
        let mut rhs = vec![Vec3A::ZERO; grid.cells()];
        for (i, p) in corners.iter().enumerate() {
            if !overlaps(p, 0.0) {
                continue;
            }
            rasterise(p, area, &offsets, |x, y, k, b| {
                let texel = local(x, y);
                let (word, bit) = (texel * words + k / 8, 1u8 << (k % 8));
                if mask[word] & bit == 0 {
                    mask[word] |= bit;
                    let v = value(i, b);
                    sum[texel] += v;
                    let (lx, ly) = (x - area.x0, y - area.y0);
                    if let Some(first) = grid.first_tap(lx, ly, &taps[k]) {
                        let d = Vec3A::from(display.display(v));
                        for (step, weight) in grid.tap_steps().into_iter().zip(taps[k].weights) {
                            rhs[first + step] += weight * d;
                        }
                    }
                }
            });
        }
        let hits: Vec<u8> = (0..w * h)
            .map(|texel| {
                mask[texel * words..(texel + 1) * words]
                    .iter()
                    .map(|m| m.count_ones() as u8)
                    .sum()
            })
            .collect();
        let full = |texel: usize| hits[texel] as usize == n;

        // Step 3 - per texel not fully inside, the nearest boundary triangle within reach. The
        // chart's nearest point to an outside point lies on a boundary edge, so only triangles
        // with one are candidates: the search costs the chart's perimeter, not its area.
        // At least √2: every bilinear tap of a point inside the chart gets a value.
        let reach = (pad as f64 + 1.0).max(1.5);
        let mut nearest = vec![(f32::INFINITY, u32::MAX); w * h];
        for &i in &self.boundary {
            let p = &corners[i];
            if !overlaps(p, reach) {
                continue;
            }
            let lo = p[0].min(p[1]).min(p[2]) - DVec2::splat(reach);
            let hi = p[0].max(p[1]).max(p[2]) + DVec2::splat(reach);
            let near = area.touched_by(lo, hi);
            for y in near.y0..near.y1 {
                for x in near.x0..near.x1 {
                    let texel = local(x, y);
                    if full(texel) {
                        continue;
                    }
                    let d = distance(DVec2::new(x as f64 + 0.5, y as f64 + 0.5), p);
                    if d <= reach && (d as f32) < nearest[texel].0 {
                        nearest[texel] = (d as f32, i as u32);
                    }
                }
            }
        }

        // Step 4 - values: samples outside take the nearest boundary triangle's continued
        // function.
        let mut fitted = FittedChart {
            x: area.x0,
            y: area.y0,
            width: w,
            height: h,
            values: vec![Vec3::ZERO; w * h],
            covered: vec![false; w * h],
            filled: vec![false; w * h],
        };
        let (pw, ph) = (self.width, self.height);
        for texel in 0..w * h {
            let inside = hits[texel] as usize;
            let (x, y) = (area.x0 + texel % w, area.y0 + texel / w);
            fitted.covered[texel] =
                inside > 0 && (pad..pw - pad).contains(&x) && (pad..ph - pad).contains(&y);
            let near = nearest[texel].1;
            if inside == n || (near == u32::MAX && inside > 0) {
                // Fully inside; or (never for a manifold chart) partly inside with no boundary
                // triangle near: the covered samples' mean.
                fitted.values[texel] = sum[texel] / inside as f32;
                fitted.filled[texel] = true;
            } else if near != u32::MAX {
                let i = near as usize;
                let mut total = sum[texel];
                for (k, o) in offsets.iter().enumerate() {
                    if mask[texel * words + k / 8] & (1u8 << (k % 8)) == 0 {
                        let s = DVec2::new(x as f64 + o.x, y as f64 + o.y);
                        // ρ ≥ 0, so clamping the quantity clamps the illuminance.
                        total += value(i, barycentric(&corners[i], s)).max(Vec3::ZERO);
                    }
                }
                fitted.values[texel] = total / n as f32;
                fitted.filled[texel] = true;
            }
        }
        drop((sum, nearest));

        // Step 5 - least squares under the bilinear lookup, in display values, from the box
        // values.
        let inside = |texel: usize, k: usize| mask[texel * words + k / 8] & (1u8 << (k % 8)) != 0;
        let full: Vec<bool> = (0..w * h).map(full).collect();
        let samples = Samples {
            taps: &taps,
            inside: &inside,
            full: &full,
        };
        let mut x = vec![Vec3A::ZERO; grid.cells()];
        let mut x0 = vec![Vec3::ZERO; w * h];
        for texel in 0..w * h {
            if fitted.filled[texel] {
                x0[texel] = display.display(fitted.values[texel]);
                x[grid.cell(texel % w, texel / w)] = x0[texel].into();
            }
        }
        least_squares::solve(&grid, &samples, &fitted.filled, &mut x, rhs);
        for texel in 0..w * h {
            if fitted.filled[texel] {
                let v = &mut fitted.values[texel];
                let solved = x[grid.cell(texel % w, texel / w)].into();
                *v = least_squares::to_linear(&display, *v, x0[texel], solved);
            }
        }
        fitted
    }
}

/// The texels of `window` out of a fit of a larger area.
fn crop(fitted: FittedChart, window: Window) -> FittedChart {
    let (w, h) = (window.width(), window.height());
    let mut out = FittedChart {
        x: window.x0,
        y: window.y0,
        width: w,
        height: h,
        values: Vec::with_capacity(w * h),
        covered: Vec::with_capacity(w * h),
        filled: Vec::with_capacity(w * h),
    };
    for y in window.y0..window.y1 {
        let from = (y - fitted.y) * fitted.width + window.x0 - fitted.x;
        out.values.extend_from_slice(&fitted.values[from..from + w]);
        out.covered
            .extend_from_slice(&fitted.covered[from..from + w]);
        out.filled.extend_from_slice(&fitted.filled[from..from + w]);
    }
    out
}

/// Fits one chart at a resolution with `padding` gutter texels per side, its whole padded
/// rectangle at once; `tonemap` gives the display values the least-squares step fits.
#[allow(clippy::too_many_arguments)]
pub fn fit_chart(
    scene: &Scene,
    chart: &Chart,
    resolution: &TexelFrame,
    padding: u32,
    jitter: u32,
    what: Quantity,
    mipmaps: &Mipmaps,
    tonemap: &ToneMap,
) -> FittedChart {
    let prepared = Prepared::new(
        scene, chart, resolution, padding, jitter, what, mipmaps, tonemap,
    );
    prepared.fit(Window::all(prepared.width, prepared.height))
}

/// Level of detail of a triangle's base colour footprint per sample, for an untextured material
/// 0. A sample stands for a square of side s (in texture texels; 1/√samples of an atlas texel,
/// mapped through the triangle's UVs, its larger side so nothing aliases); the exact function
/// there is the texture's bilinear reconstruction (a tent, variance 1/6 texel²), so the target
/// filter is a box of side s on top of it, variance s²/12 + 1/6. A trilinear lookup at level k
/// is a box of 2^k under a tent of 2^k, variance 4^k/4: equal when 4^k = (s² + 2)/3 — level 0
/// for s = 1, and about log2(s) − 0.8 for large s (the usual log2(s) blurs twice as wide).
fn footprint_lod(scene: &Scene, t: u32, p: &[DVec2; 3], samples: usize) -> f32 {
    let triangle = &scene.triangles[t as usize];
    let material = &scene.materials[triangle.material.0 as usize];
    let Some(texture) = material.base_color_texture else {
        return 0.0;
    };
    let (tw, th) = scene.textures[texture.texture.0 as usize]
        .image
        .dimensions();
    let size = DVec2::new(tw as f64, th as f64);
    let uv = triangle
        .vertices
        .map(|v| scene.vertices.uv[v as usize].as_dvec2() * size);
    let (dp1, dp2) = (p[1] - p[0], p[2] - p[0]);
    let det = dp1.perp_dot(dp2);
    if det == 0.0 {
        return 0.0;
    }
    // The affine map's columns d(uv)/dx and d(uv)/dy: [du1 du2] · [dp1 dp2]⁻¹.
    let (du1, du2) = (uv[1] - uv[0], uv[2] - uv[0]);
    let jx = (du1 * dp2.y - du2 * dp1.y) / det;
    let jy = (du2 * dp1.x - du1 * dp2.x) / det;
    let s = jx.length().max(jy.length()) / (samples as f64).sqrt();
    (0.5 * ((s * s + 2.0) / 3.0).log2()).max(0.0) as f32
}

/// Local indices of the chart's triangles with an edge no other member shares (edges matched
/// by their endpoints' positions, so unwelded duplicates still match).
fn boundary_triangles(scene: &Scene, chart: &Chart) -> Vec<usize> {
    let key = |v: u32| {
        scene.vertices.position[v as usize]
            .to_array()
            .map(f32::to_bits)
    };
    let mut edges: Vec<([[u32; 3]; 2], usize)> = Vec::with_capacity(3 * chart.triangles.len());
    for (i, &t) in chart.triangles.iter().enumerate() {
        let [a, b, c] = scene.triangles[t as usize].vertices.map(key);
        for (x, y) in [(a, b), (b, c), (c, a)] {
            edges.push((if x < y { [x, y] } else { [y, x] }, i));
        }
    }
    edges.sort_unstable_by_key(|e| e.0);
    let mut boundary: Vec<usize> = edges
        .chunk_by(|a, b| a.0 == b.0)
        .filter(|run| run.len() == 1)
        .map(|run| run[0].1)
        .collect();
    boundary.sort_unstable();
    boundary.dedup();
    boundary
}

/// Barycentric coordinates of `s` in triangle `p`, unclamped (outside, some are negative).
fn barycentric(p: &[DVec2; 3], s: DVec2) -> Vec3 {
    let area = (p[1] - p[0]).perp_dot(p[2] - p[0]);
    let b0 = (p[1] - s).perp_dot(p[2] - s) / area;
    let b1 = (p[2] - s).perp_dot(p[0] - s) / area;
    Vec3::new(b0 as f32, b1 as f32, (1.0 - b0 - b1) as f32)
}

/// Euclidean distance from `s` to the triangle `p` (0 inside).
fn distance(s: DVec2, p: &[DVec2; 3]) -> f64 {
    let b = barycentric(p, s);
    if b.min_element() >= 0.0 {
        return 0.0;
    }
    let segment = |a: DVec2, c: DVec2| {
        let e = c - a;
        let t = ((s - a).dot(e) / e.length_squared()).clamp(0.0, 1.0);
        (a + e * t - s).length()
    };
    segment(p[0], p[1])
        .min(segment(p[1], p[2]))
        .min(segment(p[2], p[0]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::charts::{build, ChartSettings};
    use crate::scene::{Material, MaterialId, Texture, TextureId, TextureRef, Wrap};
    use glam::DVec3;

    #[test]
    fn texture_detail_finer_than_a_texel_is_averaged_not_aliased() {
        // A 1 × 1 m quad at 1000 lux under a 64² texture of one-texel black and white stripes,
        // baked at 10 cm texels: 6.4 stripes per texel, s = 3.2 per sample, level 1.01. Levels 1
        // and coarser are all grey, so every texel is exactly ρ = 0.5: 1000 × 0.5 / π cd/m².
        let p = [
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, -1.0),
            DVec3::new(0.0, 0.0, -1.0),
        ];
        let mut scene =
            Scene::from_triangles(&p, &[[0, 1, 2], [0, 2, 3]], &[Vec3::splat(1000.0); 4]);
        for (v, q) in p.iter().enumerate() {
            scene.vertices.uv[v] = glam::Vec2::new(q.x as f32, -q.z as f32);
        }
        scene.textures.push(Texture {
            source_index: 0,
            image: image::RgbaImage::from_fn(64, 64, |x, _| {
                let c = if x % 2 == 0 { 255 } else { 0 };
                image::Rgba([c, c, c, 255])
            }),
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
        for t in &mut scene.triangles {
            t.material = MaterialId(1);
        }
        let chart = &build(&scene, &ChartSettings::default(), &crate::Quiet)[0];
        let resolution = TexelFrame {
            texel: DVec2::splat(0.1),
            width: 10,
            height: 10,
        };
        let want = 500.0 / std::f32::consts::PI;
        let worst = |mipmaps: &Mipmaps| {
            let fit = fit_chart(
                &scene,
                chart,
                &resolution,
                0,
                4,
                Quantity::Luminance,
                mipmaps,
                &ToneMap {
                    operator: crate::tonemap::Operator::Linear,
                    quantity: Quantity::Luminance,
                    white: 300.0,
                    log_average: None,
                },
            );
            fit.values
                .iter()
                .map(|v| (v.x / want - 1.0).abs())
                .fold(0.0f32, f32::max)
        };
        // Point samples of the (bilinearly reconstructed) stripes: texel means 0.55, 0.6, 0.5,
        // 0.4, 0.45, … along x, up to 20 % off the mean; prefiltered: none.
        assert!(worst(&Mipmaps::none()) > 0.19);
        assert!(worst(&Mipmaps::new(&scene)) < 1e-5);
    }

    #[test]
    fn a_large_chart_fitted_in_tiles_matches_the_whole_fit() {
        // A 0.9 × 0.7 m plane of 16 × 12 quads, lit by a bumpy function with a sharp step, at
        // 1 mm texels: 904 × 704 padded texels, four tiles with seams through the step. The
        // tiles differ from the whole fit only by their solver step lengths.
        let (nx, nz) = (16, 12);
        let mut p = Vec::new();
        let mut e = Vec::new();
        for j in 0..=nz {
            for i in 0..=nx {
                let (x, z) = (0.9 * i as f64 / nx as f64, 0.7 * j as f64 / nz as f64);
                p.push(DVec3::new(x, 0.0, -z));
                let step = if x > 0.5 { 800.0 } else { 100.0 };
                e.push(Vec3::new(step + 300.0 * (7.0 * z).sin() as f32, step, 50.0));
            }
        }
        let at = |i: u32, j: u32| j * (nx + 1) + i;
        let mut triangles = Vec::new();
        for j in 0..nz {
            for i in 0..nx {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        let scene = Scene::from_triangles(&p, &triangles, &e);
        let chart = &build(&scene, &ChartSettings::default(), &crate::Quiet)[0];
        let tonemap = ToneMap {
            operator: crate::tonemap::Operator::Linear,
            quantity: Quantity::Illuminance,
            white: 1000.0,
            log_average: None,
        };
        let mipmaps = Mipmaps::none();
        let frame = TexelFrame::isotropic(chart, 0.001);
        let prepared = Prepared::new(
            &scene,
            chart,
            &frame,
            2,
            4,
            Quantity::Illuminance,
            &mipmaps,
            &tonemap,
        );
        let windows = prepared.windows();
        assert_eq!(windows.len(), 4, "{windows:?}");
        let whole = prepared.fit(Window::all(prepared.width, prepared.height));
        let (mut worst, mut seen) = (0.0f32, 0);
        for window in windows {
            let tile = prepared.fit(window);
            for y in 0..tile.height {
                for x in 0..tile.width {
                    let k = y * tile.width + x;
                    let w = (tile.y + y) * whole.width + tile.x + x;
                    assert_eq!(tile.filled[k], whole.filled[w]);
                    assert_eq!(tile.covered[k], whole.covered[w]);
                    let d = tonemap.display(tile.values[k]) - tonemap.display(whole.values[w]);
                    worst = worst.max(d.abs().max_element());
                    seen += 1;
                }
            }
        }
        assert_eq!(seen, whole.width * whole.height);
        assert!(worst < 0.05, "{worst} display levels");
    }

    #[test]
    fn distance_and_barycentrics_by_hand() {
        let p = [DVec2::ZERO, DVec2::new(2.0, 0.0), DVec2::new(0.0, 2.0)];
        assert_eq!(distance(DVec2::new(0.5, 0.5), &p), 0.0);
        assert_eq!(distance(DVec2::new(1.0, -3.0), &p), 3.0);
        assert_eq!(distance(DVec2::new(-3.0, -4.0), &p), 5.0);
        assert!((distance(DVec2::new(2.0, 2.0), &p) - 2f64.sqrt()).abs() < 1e-12);
        // Continued past the edge x = 0: the weight of vertex 1 goes negative.
        assert_eq!(
            barycentric(&p, DVec2::new(-1.0, 1.0)),
            Vec3::new(1.0, -0.5, 0.5)
        );
    }
}
