//! Step 5 of the fit: the texels a viewer's bilinear lookup reproduces the surface best from.
//!
//! The box-filtered values x₀ are what a nearest-texel lookup wants; a bilinear lookup blurs
//! them once more (a tent over the box), so texture detail and shadow edges come out soft. Here
//! the chart's texels x minimise
//!
//! Σ over inside samples s (bilinear lookup of x at s − the exact display value at s)²
//!   + λ Σ over texels (x − x₀)²,
//!
//! in display units (the 8-bit sRGB values the lookup interpolates), with the gutter texels as
//! unknowns too — the least-squares lightmap fitting of Iwanicki (*Lighting technology of The
//! Last of Us*, SIGGRAPH 2013) and Sylvan (*Fixing texture seams with linear least-squares*,
//! 2015), here against the stage's own samples rather than only along seams. The samples are
//! the box filter's: `jitter` per texel, equally weighted. The normal equations
//! (BᵀB + λI) x = Bᵀf + λx₀ couple each texel with its 8 neighbours; they are solved by a few
//! Jacobi-preconditioned conjugate-gradient steps from x₀, which is close: [`ITERATIONS`] steps
//! give nearly all of the gain (measured on the samples; more change the error by < 0.1 dB).
//!
//! The matrix is kept as one 3 × 3 stencil for the chart's interior (every texel there sees the
//! same sample pattern) and a stencil per texel only near its border, so memory and time follow
//! the texel count with a small constant.

use glam::{DVec2, DVec3, Vec3, Vec3A};

use crate::tonemap::Tabulated;

/// Weight of the pull towards the box-filtered values, relative to one sample's squared weights
/// (a fully covered texel's diagonal is about 1.1 at 4 samples). Between 0.02 and 0.3 the error
/// changes by < 0.1 dB; it keeps texels no sample sees at their box values.
pub const LAMBDA: f32 = 0.1;
/// Conjugate-gradient steps.
pub const ITERATIONS: usize = 2;
/// Display-level changes below this are solver noise: the box value is kept (so a constant stays
/// exact).
const NOISE_LEVELS: f32 = 1e-3;

/// A sample's bilinear lookup: the grid step from its texel to its top-left tap, and the weights
/// of the taps (0, 0), (1, 0), (0, 1), (1, 1) from there.
#[derive(Clone, Copy, Debug)]
pub struct Taps {
    pub dx: i32,
    pub dy: i32,
    pub weights: [f32; 4],
}

/// Per sample offset: a sample at (x + o.x, y + o.y) lies between the centres of texels x − 1
/// and x when o.x < 0.5, of x and x + 1 otherwise (likewise in y).
pub fn taps(offsets: &[DVec2]) -> Vec<Taps> {
    offsets
        .iter()
        .map(|o| {
            let (dx, fx) = if o.x < 0.5 {
                (-1, o.x + 0.5)
            } else {
                (0, o.x - 0.5)
            };
            let (dy, fy) = if o.y < 0.5 {
                (-1, o.y + 0.5)
            } else {
                (0, o.y - 0.5)
            };
            let (fx, fy) = (fx as f32, fy as f32);
            Taps {
                dx,
                dy,
                weights: [
                    (1.0 - fx) * (1.0 - fy),
                    fx * (1.0 - fy),
                    (1.0 - fx) * fy,
                    fx * fy,
                ],
            }
        })
        .collect()
}

/// The chart's padded rectangle grown by one texel of zeros, so every stencil tap has an index.
pub struct Grid {
    pub w: usize,
    pub h: usize,
}

impl Grid {
    fn stride(&self) -> usize {
        self.w + 2
    }

    pub fn cells(&self) -> usize {
        (self.w + 2) * (self.h + 2)
    }

    /// The cell of padded texel (x, y).
    pub fn cell(&self, x: usize, y: usize) -> usize {
        (y + 1) * self.stride() + x + 1
    }

    /// The cell of a sample's top-left tap, if all four taps lie in the padded rectangle.
    pub fn first_tap(&self, x: usize, y: usize, taps: &Taps) -> Option<usize> {
        let (tx, ty) = (x as i64 + taps.dx as i64, y as i64 + taps.dy as i64);
        let inside = tx >= 0 && ty >= 0 && tx + 1 < self.w as i64 && ty + 1 < self.h as i64;
        inside.then(|| self.cell(tx as usize, ty as usize))
    }

    /// Grid steps of a sample's four taps from its top-left one.
    pub fn tap_steps(&self) -> [usize; 4] {
        let s = self.stride();
        [0, 1, s, s + 1]
    }
}

/// Which samples lie inside the chart: `inside(texel, k)`.
pub struct Samples<'a> {
    pub taps: &'a [Taps],
    pub inside: &'a dyn Fn(usize, usize) -> bool,
    /// Texels whose every sample lies inside.
    pub full: &'a [bool],
}

/// The normal equations' matrix, BᵀB + λI, as 3 × 3 stencils (index `dy · 3 + dx` for the
/// neighbour (dx − 1, dy − 1)).
struct Stencils {
    /// Per cell: 0 the interior stencil, 1 an empty row (not an unknown), else 2 + its row.
    index: Vec<u32>,
    rows: Vec<[f32; 9]>,
}

const INTERIOR: u32 = 0;
const EMPTY: u32 = 1;

impl Stencils {
    fn new(grid: &Grid, samples: &Samples, filled: &[bool]) -> Stencils {
        let (w, h) = (grid.w, grid.h);
        let mut interior = [0.0f32; 9];
        interior[4] = LAMBDA;
        for taps in samples.taps {
            // The sample in each of the 3 × 3 texels around a texel, when it taps that texel.
            for (ux, uy) in (-1..=1).flat_map(|y| (-1..=1).map(move |x| (x, y))) {
                add_row(&mut interior, taps, ux, uy);
            }
        }
        let mut stencils = Stencils {
            index: vec![EMPTY; grid.cells()],
            rows: vec![interior, [0.0; 9]],
        };
        for y in 0..h {
            for x in 0..w {
                if !filled[y * w + x] {
                    continue;
                }
                let c = grid.cell(x, y);
                let regular = x >= 2
                    && y >= 2
                    && x + 2 < w
                    && y + 2 < h
                    && (y - 1..=y + 1).all(|v| (x - 1..=x + 1).all(|u| samples.full[v * w + u]));
                if regular {
                    stencils.index[c] = INTERIOR;
                    continue;
                }
                let mut row = [0.0f32; 9];
                row[4] = LAMBDA;
                for (ux, uy) in (-1..=1).flat_map(|v| (-1..=1).map(move |u| (u, v))) {
                    let (sx, sy) = (x as i64 + ux, y as i64 + uy);
                    if sx < 0 || sy < 0 || sx >= w as i64 || sy >= h as i64 {
                        continue;
                    }
                    let (sx, sy) = (sx as usize, sy as usize);
                    for (k, taps) in samples.taps.iter().enumerate() {
                        if (samples.inside)(sy * w + sx, k)
                            && grid.first_tap(sx, sy, taps).is_some()
                        {
                            add_row(&mut row, taps, ux, uy);
                        }
                    }
                }
                stencils.index[c] = stencils.rows.len() as u32;
                stencils.rows.push(row);
            }
        }
        stencils
    }

    fn row(&self, cell: usize) -> &[f32; 9] {
        match self.index[cell] {
            INTERIOR => &self.rows[0],
            i => &self.rows[i as usize],
        }
    }
}

/// Adds to a texel's row the products of one sample's weights, for a sample in the texel
/// (ux, uy) away (its top-left tap at (ux + dx, uy + dy) from the texel), if it taps the texel.
fn add_row(row: &mut [f32; 9], taps: &Taps, ux: i64, uy: i64) {
    let corners = [(0, 0), (1, 0), (0, 1), (1, 1)];
    let (fx, fy) = (ux + taps.dx as i64, uy + taps.dy as i64);
    let Some(a) = corners
        .iter()
        .position(|&(cx, cy)| fx + cx == 0 && fy + cy == 0)
    else {
        return;
    };
    for (b, &(cx, cy)) in corners.iter().enumerate() {
        let (nx, ny) = (fx + cx, fy + cy);
        row[((ny + 1) * 3 + nx + 1) as usize] += taps.weights[a] * taps.weights[b];
    }
}

/// Solves for the display values of the filled texels. `x` holds x₀ (display values, grid
/// layout) and receives the solution; `rhs` holds Bᵀf (grid layout). The channels share the
/// matrix and are solved together, each with its own step lengths (three independent
/// conjugate-gradient runs, one pass over the stencils per step), on SIMD lanes (`Vec3A`: the
/// same arithmetic per channel as `Vec3`, a third of the instructions).
pub fn solve(grid: &Grid, samples: &Samples, filled: &[bool], x: &mut [Vec3A], rhs: Vec<Vec3A>) {
    let stencils = Stencils::new(grid, samples, filled);
    let s = grid.stride() as isize;
    let steps: [isize; 9] = [-s - 1, -s, -s + 1, -1, 0, 1, s - 1, s, s + 1];
    let cells = grid.cells();
    let inverse_diagonal: Vec<f32> = (0..cells)
        .map(|c| match stencils.index[c] {
            EMPTY => 0.0,
            _ => 1.0 / stencils.row(c)[4],
        })
        .collect();
    // out = A v and returns Σ v·out per channel, over the unknowns (rows 1..=h, columns 1..=w
    // of the grid).
    let apply = |v: &[Vec3A], out: &mut [Vec3A]| -> DVec3 {
        let mut total = DVec3::ZERO;
        for y in 1..=grid.h {
            let mut row_total = Vec3A::ZERO;
            for c in y * s as usize + 1..=y * s as usize + grid.w {
                if stencils.index[c] == EMPTY {
                    continue;
                }
                let a = stencils.row(c);
                let mut sum = Vec3A::ZERO;
                for (&coefficient, step) in a.iter().zip(steps) {
                    sum += coefficient * v[(c as isize + step) as usize];
                }
                out[c] = sum;
                row_total += v[c] * sum;
            }
            total += Vec3::from(row_total).as_dvec3();
        }
        total
    };
    let mut q = vec![Vec3A::ZERO; cells];
    // r = b − A x₀ with b = Bᵀf + λx₀; p = z = D⁻¹r.
    apply(x, &mut q);
    let mut r = rhs;
    let mut rz = DVec3::ZERO;
    for c in 0..cells {
        r[c] = if stencils.index[c] == EMPTY {
            Vec3A::ZERO
        } else {
            r[c] + LAMBDA * x[c] - q[c]
        };
        rz += Vec3::from(r[c] * r[c] * inverse_diagonal[c]).as_dvec3();
    }
    let mut p: Vec<Vec3A> = r
        .iter()
        .zip(&inverse_diagonal)
        .map(|(r, d)| *r * *d)
        .collect();
    for _ in 0..ITERATIONS {
        let pq = apply(&p, &mut q);
        // A channel that has converged (or has nothing to solve) stops moving.
        let live = |a: f64, b: f64| a > 0.0 && b > 0.0;
        let alpha = Vec3A::new(
            if live(pq.x, rz.x) {
                (rz.x / pq.x) as f32
            } else {
                0.0
            },
            if live(pq.y, rz.y) {
                (rz.y / pq.y) as f32
            } else {
                0.0
            },
            if live(pq.z, rz.z) {
                (rz.z / pq.z) as f32
            } else {
                0.0
            },
        );
        let mut rz_next = DVec3::ZERO;
        for c in 0..cells {
            x[c] += alpha * p[c];
            r[c] -= alpha * q[c];
            rz_next += Vec3::from(r[c] * r[c] * inverse_diagonal[c]).as_dvec3();
        }
        let ratio = |a: f64, b: f64| if b > 0.0 { (a / b) as f32 } else { 0.0 };
        let beta = Vec3A::new(
            ratio(rz_next.x, rz.x),
            ratio(rz_next.y, rz.y),
            ratio(rz_next.z, rz.z),
        );
        for c in 0..cells {
            p[c] = r[c] * inverse_diagonal[c] + beta * p[c];
        }
        rz = rz_next;
    }
}

/// The solved display value back to the quantity: the box value where the solver did not move
/// it (beyond noise), else the tabulated inverse of the display, clamped to displayable values.
pub fn to_linear(display: &Tabulated, box_linear: Vec3, x0: Vec3, x: Vec3) -> Vec3 {
    if (x - x0).abs().max_element() < NOISE_LEVELS {
        box_linear
    } else {
        display.linear_of(x.clamp(Vec3::ZERO, Vec3::splat(255.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chart_texture::sample_offsets;

    #[test]
    fn the_interior_stencil_sums_to_the_samples_per_texel() {
        // Each sample's weights sum to 1, so the products over all its tap pairs sum to 1: the
        // interior row (minus λ) sums to the 4 samples per texel. Hammersley's x offsets 1/8,
        // 3/8, 5/8, 7/8 put two samples left of the centre and two right, mirrored, so the row
        // is symmetric left to right.
        let taps = taps(&sample_offsets(4));
        let grid = Grid { w: 5, h: 5 };
        let full = vec![true; 25];
        let inside = |_: usize, _: usize| true;
        let samples = Samples {
            taps: &taps,
            inside: &inside,
            full: &full,
        };
        let stencils = Stencils::new(&grid, &samples, &full);
        assert_eq!(stencils.index[grid.cell(2, 2)], INTERIOR);
        let row = stencils.rows[0];
        let sum: f32 = row.iter().sum();
        assert!((sum - LAMBDA - 4.0).abs() < 1e-5, "{row:?}");
        for y in 0..3 {
            assert!((row[y * 3] - row[y * 3 + 2]).abs() < 1e-6, "{row:?}");
        }
        // A border texel's own row sees fewer samples (those whose taps leave the rectangle).
        let corner = stencils.row(grid.cell(0, 0));
        assert!(corner.iter().sum::<f32>() < sum);
    }
}
