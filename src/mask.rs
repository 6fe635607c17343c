//! Coverage masks: which texels of a chart's texture its triangles touch, as bit rows, so the
//! shape packer ([`crate::pack::pack_masks`]) can interlock charts instead of their rectangles.
//!
//! # Texel frame
//! [`TexelFrame`]'s: texel (x, y) is the square `[x, x+1] × [y, y+1]` in texel units, plane
//! coordinates measured from `chart.rect.min` and divided by the texel size per axis; its centre
//! is `(x + ½, y + ½)`.
//!
//! # What a mask guarantees
//! Distances are Chebyshev (the larger of |Δx| and |Δy|), in texels. With S the part of the
//! chart's projected triangles inside the `width × height` box:
//! - [`chart_mask`] sets exactly the texels whose closed square meets S, i.e. whose centre is
//!   within ½ of S (widened by [`COVER_EPS`] against rounding);
//! - `chart_mask(..).dilate(r)` (r ≥ 0) sets, in its `(width + 2r) × (height + 2r)` frame, every
//!   texel whose centre is within r + ½ of S and none whose centre is farther than
//!   r + ½ + [`COVER_EPS`].
//!
//! A bilinear lookup at a point q reads the texels whose centres lie less than 1 from q, so for
//! r ≥ 1 the dilated mask holds every texel any lookup on the chart reads. Two dilated masks that
//! do not overlap keep their undilated masks at least 2r + 1 texels apart (2r clear texels between
//! them, as two padded rectangles side by side), so for r ≥ 1 no texel is read by lookups on two
//! charts.

use glam::DVec2;

use crate::charts::{self, Chart};
use crate::frame::TexelFrame;
use crate::scene::Scene;

/// How far (texels) coverage is widened so that rounding in the projection never drops a texel
/// a triangle touches exactly at its edge.
pub const COVER_EPS: f64 = 1e-6;

/// A `width × height` bit image, row 0 at the top. Bit x of row y is bit `x % 64` of the row's
/// word `x / 64`; bits past `width` are always clear.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    pub width: u32,
    pub height: u32,
    /// Words per row.
    stride: usize,
    words: Vec<u64>,
}

impl Mask {
    /// An empty mask.
    pub fn new(width: u32, height: u32) -> Mask {
        let stride = (width as usize).div_ceil(64);
        Mask {
            width,
            height,
            stride,
            words: vec![0; stride * height as usize],
        }
    }

    /// A mask with every texel set.
    pub fn full(width: u32, height: u32) -> Mask {
        let mut mask = Mask::new(width, height);
        for y in 0..height {
            mask.set_span(y, 0, width);
        }
        mask
    }

    pub fn get(&self, x: u32, y: u32) -> bool {
        assert!(
            x < self.width && y < self.height,
            "({x}, {y}) outside the mask"
        );
        self.words[y as usize * self.stride + x as usize / 64] >> (x % 64) & 1 == 1
    }

    pub fn set(&mut self, x: u32, y: u32) {
        assert!(
            x < self.width && y < self.height,
            "({x}, {y}) outside the mask"
        );
        self.words[y as usize * self.stride + x as usize / 64] |= 1 << (x % 64);
    }

    /// Row y's words (bits past `width` clear).
    pub fn row(&self, y: u32) -> &[u64] {
        let start = y as usize * self.stride;
        &self.words[start..start + self.stride]
    }

    /// Set texels.
    pub fn count(&self) -> u64 {
        self.words.iter().map(|w| w.count_ones() as u64).sum()
    }

    /// Sets columns `x0..x1` of row y (`x1 ≤ width`).
    fn set_span(&mut self, y: u32, x0: u32, x1: u32) {
        let row = y as usize * self.stride;
        let mut x = x0;
        while x < x1 {
            let (word, bit) = (x as usize / 64, x % 64);
            let n = (64 - bit).min(x1 - x);
            let bits = if n == 64 {
                u64::MAX
            } else {
                ((1 << n) - 1) << bit
            };
            self.words[row + word] |= bits;
            x += n;
        }
    }

    /// The mask grown by r texels in all eight directions (chessboard dilation: a texel is set
    /// when one within r columns and r rows of it was). The result is `(width + 2r) × (height +
    /// 2r)` and its texel (x + r, y + r) is this mask's (x, y).
    pub fn dilate(&self, r: u32) -> Mask {
        let mut wide = Mask::new(self.width + 2 * r, self.height);
        // Step 1 - each row shifted right by r, then grown by one column per pass, r passes.
        for y in 0..self.height {
            shift_into(self.row(y), r, wide.row_mut(y));
            for _ in 0..r {
                grow_row(wide.row_mut(y));
            }
        }
        // Step 2 - each output row the union of the rows within r above and below it.
        let mut out = Mask::new(wide.width, self.height + 2 * r);
        for y in 0..out.height {
            for source in y.saturating_sub(2 * r)..(y + 1).min(self.height) {
                let (src, dst) = (wide.row(source), out.row_mut(y));
                dst.iter_mut().zip(src).for_each(|(d, s)| *d |= s);
            }
        }
        out
    }

    /// The mask on a grid of `block` texels: a block is set when any of its texels is (the
    /// mip-safe layout packs these, so that no grid block holds two charts).
    pub fn coarsen(&self, block: u32) -> Mask {
        if block <= 1 {
            return self.clone();
        }
        let mut out = Mask::new(self.width.div_ceil(block), self.height.div_ceil(block));
        for y in 0..self.height {
            for (k, &word) in self.row(y).iter().enumerate() {
                let mut bits = word;
                while bits != 0 {
                    let x = k as u32 * 64 + bits.trailing_zeros();
                    bits &= bits - 1;
                    out.set(x / block, y / block);
                }
            }
        }
        out
    }

    /// The mask mirrored on its diagonal: `transpose().get(y, x) == get(x, y)`. This is how a
    /// placement marked `rotated` lands in an atlas (see [`crate::raster`]). Done in 64 × 64
    /// blocks of words.
    pub fn transpose(&self) -> Mask {
        let mut out = Mask::new(self.height, self.width);
        for y0 in (0..self.height).step_by(64) {
            for k in 0..self.stride {
                let mut block = [0u64; 64];
                let rows = (self.height - y0).min(64) as usize;
                for (i, b) in block.iter_mut().enumerate().take(rows) {
                    *b = self.words[(y0 as usize + i) * self.stride + k];
                }
                transpose64(&mut block);
                let columns = (self.width as usize - 64 * k).min(64);
                for (j, &b) in block.iter().enumerate().take(columns) {
                    out.words[(64 * k + j) * out.stride + y0 as usize / 64] = b;
                }
            }
        }
        out
    }

    fn row_mut(&mut self, y: u32) -> &mut [u64] {
        let start = y as usize * self.stride;
        &mut self.words[start..start + self.stride]
    }

    /// Sets every texel whose closed square meets the triangle `p` (texel units), widened by
    /// [`COVER_EPS`]. Row by row: the triangle's part in the row's strip is convex, so its
    /// x-extent is reached at the strip-clipped ends of the three edges.
    pub(crate) fn cover_triangle(&mut self, p: &[DVec2; 3]) {
        let lo = p[0].y.min(p[1].y).min(p[2].y) - COVER_EPS;
        let hi = p[0].y.max(p[1].y).max(p[2].y) + COVER_EPS;
        let Some((y0, y1)) = touched(lo, hi, self.height) else {
            return;
        };
        for y in y0..y1 {
            let (s0, s1) = (y as f64 - COVER_EPS, (y + 1) as f64 + COVER_EPS);
            let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for (a, b) in [(p[0], p[1]), (p[1], p[2]), (p[2], p[0])] {
                let (a, b) = if a.y <= b.y { (a, b) } else { (b, a) };
                let (c0, c1) = (a.y.max(s0), b.y.min(s1));
                if c0 > c1 {
                    continue;
                }
                let (e0, e1) = if b.y == a.y {
                    (a.x, b.x)
                } else {
                    let at = |t: f64| a.x + (b.x - a.x) * (t - a.y) / (b.y - a.y);
                    (at(c0), at(c1))
                };
                x_lo = x_lo.min(e0.min(e1));
                x_hi = x_hi.max(e0.max(e1));
            }
            if let Some((x0, x1)) = touched(x_lo - COVER_EPS, x_hi + COVER_EPS, self.width) {
                self.set_span(y, x0, x1);
            }
        }
    }
}

/// Transposes a 64 × 64 bit matrix in place (row i's bit j becomes row j's bit i) by swapping
/// ever smaller off-diagonal blocks (Warren, "Hacker's Delight", 7-3).
fn transpose64(a: &mut [u64; 64]) {
    let (mut j, mut m) = (32, 0x0000_0000_ffff_ffffu64);
    while j != 0 {
        let mut k = 0;
        while k < 64 {
            let t = ((a[k] >> j) ^ a[k + j]) & m;
            a[k] ^= t << j;
            a[k + j] ^= t;
            k = (k + j + 1) & !j;
        }
        j >>= 1;
        m ^= m << j;
    }
}

/// The texels `i` in `0..n` whose closed interval `[i, i+1]` meets `[lo, hi]`, as a range.
fn touched(lo: f64, hi: f64, n: u32) -> Option<(u32, u32)> {
    if lo > hi || hi < 0.0 || lo > n as f64 {
        return None;
    }
    let first = (lo.ceil() - 1.0).max(0.0) as u32;
    let end = (hi.floor() + 1.0).min(n as f64) as u32;
    (first < end).then_some((first, end))
}

/// ORs `src` shifted towards higher columns by `shift` bits into `dst` (bits falling past the
/// end of `dst` are dropped; `dst`'s width leaves room for them by construction).
fn shift_into(src: &[u64], shift: u32, dst: &mut [u64]) {
    let (words, bits) = ((shift / 64) as usize, shift % 64);
    for (k, &w) in src.iter().enumerate() {
        if let Some(d) = dst.get_mut(k + words) {
            *d |= w << bits;
        }
        if bits > 0 {
            if let Some(d) = dst.get_mut(k + words + 1) {
                *d |= w >> (64 - bits);
            }
        }
    }
}

/// Sets the left and right neighbour of every set bit of a row, within the row's words. The
/// caller's frame has a clear margin on both sides, so nothing is lost past its width.
fn grow_row(row: &mut [u64]) {
    let old = row.to_vec();
    for k in 0..row.len() {
        let from_left = old[k] << 1 | if k > 0 { old[k - 1] >> 63 } else { 0 };
        let from_right = old[k] >> 1 | old.get(k + 1).map_or(0, |w| w << 63);
        row[k] |= from_left | from_right;
    }
}

/// The coverage mask of a chart's triangles in its texel frame (the module's texel frame and
/// guarantees). Triangles reaching outside the box (a tile's
/// neighbours) are cut at it.
pub fn chart_mask(scene: &Scene, chart: &Chart, frame: &TexelFrame) -> Mask {
    let mut mask = Mask::new(frame.width, frame.height);
    for corners in charts::projected(scene, chart) {
        mask.cover_triangle(&corners.map(|c| frame.texel_of(chart, c)));
    }
    mask
}

/// A chart's triangles in its texel frame (texel units), cut to the frame's box and fanned:
/// what [`chart_mask`] covers, as triangles, for xatlas's packer.
pub fn chart_triangles(scene: &Scene, chart: &Chart, frame: &TexelFrame) -> Vec<[DVec2; 3]> {
    let frame_box = charts::Rect {
        min: DVec2::ZERO,
        max: DVec2::new(frame.width as f64, frame.height as f64),
    };
    let mut out = Vec::new();
    for corners in charts::projected(scene, chart) {
        let texel = corners.map(|c| frame.texel_of(chart, c));
        let inside = texel
            .iter()
            .all(|t| t.x >= 0.0 && t.y >= 0.0 && t.x <= frame_box.max.x && t.y <= frame_box.max.y);
        if inside {
            out.push(texel);
            continue;
        }
        let polygon = charts::clip_to_rect(&texel, &frame_box);
        for k in 1..polygon.len().saturating_sub(1) {
            out.push([polygon[0], polygon[k], polygon[k + 1]]);
        }
    }
    out
}

#[cfg(test)]
mod tests {

    #[test]
    fn a_coarsened_mask_sets_every_block_a_texel_of_it_is_in() {
        let mut m = Mask::new(70, 9);
        m.set(0, 0);
        m.set(69, 8);
        m.set(8, 3);
        let c = m.coarsen(8);
        assert_eq!((c.width, c.height), (9, 2));
        let set: Vec<(u32, u32)> = (0..c.height)
            .flat_map(|y| (0..c.width).map(move |x| (x, y)))
            .filter(|&(x, y)| c.get(x, y))
            .collect();
        assert_eq!(set, [(0, 0), (1, 0), (8, 1)]);
        assert_eq!(m.coarsen(1), m);
    }

    use super::*;
    use crate::charts::{build, clip_to_rect, ChartSettings, Rect};
    use glam::{DVec3, Vec3};

    fn texels(m: &Mask) -> Vec<(u32, u32)> {
        (0..m.height)
            .flat_map(|y| (0..m.width).map(move |x| (x, y)))
            .filter(|&(x, y)| m.get(x, y))
            .collect()
    }

    #[test]
    fn set_get_and_spans_across_words() {
        let mut m = Mask::new(130, 2);
        m.set_span(1, 60, 129);
        m.set(0, 0);
        assert_eq!(m.count(), 70);
        assert!(m.get(0, 0) && m.get(60, 1) && m.get(63, 1) && m.get(64, 1) && m.get(128, 1));
        assert!(!m.get(59, 1) && !m.get(129, 1) && !m.get(1, 0));
        assert_eq!(m.row(1).len(), 3);
    }

    #[test]
    fn dilation_grows_a_texel_into_a_square_and_shifts_the_frame() {
        let mut one = Mask::new(1, 1);
        one.set(0, 0);
        let d = one.dilate(2);
        assert_eq!((d.width, d.height, d.count()), (5, 5, 25));
        // Across a word boundary: texel (63, 1) of 100 × 3 becomes columns 63..=65 (shifted
        // by 1, grown by 1) in rows 1..=3 of 102 × 5.
        let mut m = Mask::new(100, 3);
        m.set(63, 1);
        let d = m.dilate(1);
        assert_eq!((d.width, d.height), (102, 5));
        let want: Vec<(u32, u32)> = (1..=3)
            .flat_map(|y| (63..=65).map(move |x| (x, y)))
            .collect();
        assert_eq!(texels(&d), want);
        assert_eq!(m.dilate(0), m);
    }

    #[test]
    fn transpose_mirrors_on_the_diagonal() {
        // An L: a column of 3 and a foot to the right.
        let mut l = Mask::new(2, 3);
        for (x, y) in [(0, 0), (0, 1), (0, 2), (1, 2)] {
            l.set(x, y);
        }
        let t = l.transpose();
        assert_eq!((t.width, t.height), (3, 2));
        assert_eq!(texels(&t), vec![(0, 0), (1, 0), (2, 0), (2, 1)]);
        assert_eq!(t.transpose(), l);
    }

    #[test]
    fn transpose_crosses_word_and_block_boundaries() {
        let mut m = Mask::new(130, 70);
        for (x, y) in [(0, 0), (63, 1), (64, 2), (129, 69), (70, 64), (5, 63)] {
            m.set(x, y);
        }
        let t = m.transpose();
        assert_eq!((t.width, t.height), (70, 130));
        let mut want: Vec<(u32, u32)> = texels(&m).iter().map(|&(x, y)| (y, x)).collect();
        want.sort();
        let mut got = texels(&t);
        got.sort();
        assert_eq!(got, want);
    }

    #[test]
    fn a_half_square_covers_the_texels_it_touches() {
        // (0,0) (4,0) (0,4): the closed square of texel (x, y) meets it iff x + y ≤ 4, so
        // 5 + 4 + 3 + 2 + 1 = 15 texels (those on the diagonal touch at a corner).
        let mut m = Mask::new(6, 6);
        m.cover_triangle(&[DVec2::ZERO, DVec2::new(4.0, 0.0), DVec2::new(0.0, 4.0)]);
        assert_eq!(m.count(), 15);
        assert!(texels(&m).iter().all(|&(x, y)| x + y <= 4));
        // Dilated by 1 into 8 × 8: (X, Y) is set iff max(0, X − 2) + max(0, Y − 2) ≤ 4,
        // 39 texels (21 + 6 + 5 + 4 + 3 by the column's max(0, X − 2)).
        let d = m.dilate(1);
        assert_eq!(d.count(), 39);
        let inside = |x: u32, y: u32| x.saturating_sub(2) + y.saturating_sub(2) <= 4;
        assert!(texels(&d).iter().all(|&(x, y)| inside(x, y)));
        // Off the grid: (0.5,0.5) (3.5,0.5) (0.5,3.5) meets 4 + 4 + 3 + 2 = 13 texels.
        let mut m = Mask::new(6, 6);
        m.cover_triangle(&[
            DVec2::splat(0.5),
            DVec2::new(3.5, 0.5),
            DVec2::new(0.5, 3.5),
        ]);
        assert_eq!(m.count(), 13);
    }

    /// Whether the square of half-side `half` centred at `c` meets the triangle `p`.
    fn meets(p: &[DVec2; 3], c: DVec2, half: f64) -> bool {
        let square = Rect {
            min: c - DVec2::splat(half),
            max: c + DVec2::splat(half),
        };
        !clip_to_rect(p, &square).is_empty()
    }

    /// A slanted triangle of a few centimetres as a one-chart scene, and its plane corners in
    /// texel units at `texel_m`.
    fn triangle_chart(texel_m: f64) -> (Scene, Chart, [DVec2; 3]) {
        let p = [
            DVec3::ZERO,
            DVec3::new(0.137, 0.021, 0.0),
            DVec3::new(0.03, 0.095, 0.01),
        ];
        let scene = Scene::from_triangles(&p, &[[0, 1, 2]], &[Vec3::ONE; 3]);
        let chart = build(&scene, &ChartSettings::default(), &crate::Quiet).remove(0);
        let corners = charts::projected(&scene, &chart)[0].map(|c| (c - chart.rect.min) / texel_m);
        (scene, chart, corners)
    }

    /// The module's guarantees against an independent test (polygon clipping), with a margin of
    /// 10⁻⁴ texel either way.
    #[test]
    fn chart_masks_hold_exactly_the_texels_within_r_plus_a_half() {
        let texel_m = 0.01;
        let (scene, chart, p) = triangle_chart(texel_m);
        let r = TexelFrame::isotropic(&chart, texel_m);
        let mask = chart_mask(&scene, &chart, &r);
        assert!(mask.count() > 0);
        for pad in 0..3 {
            let d = mask.dilate(pad);
            for y in 0..d.height {
                for x in 0..d.width {
                    let c = DVec2::new(x as f64 + 0.5, y as f64 + 0.5) - pad as f64;
                    let reach = pad as f64 + 0.5;
                    if meets(&p, c, reach - 1e-4) {
                        assert!(d.get(x, y), "r = {pad}: ({x}, {y}) must be set");
                    }
                    if d.get(x, y) {
                        assert!(meets(&p, c, reach + 1e-4), "r = {pad}: ({x}, {y}) too far");
                    }
                }
            }
        }
    }

    /// What the layout relies on: every texel a bilinear lookup on the chart reads is in the
    /// mask dilated by 1.
    #[test]
    fn bilinear_lookups_on_the_chart_stay_inside_the_mask_dilated_by_one() {
        let texel_m = 0.01;
        let (scene, chart, p) = triangle_chart(texel_m);
        let r = TexelFrame::isotropic(&chart, texel_m);
        let d = chart_mask(&scene, &chart, &r).dilate(1);
        let n = 200;
        for i in 0..=n {
            for j in 0..=n - i {
                let (a, b) = (i as f64 / n as f64, j as f64 / n as f64);
                let q = p[0] + (p[1] - p[0]) * a + (p[2] - p[0]) * b;
                // The 2 × 2 texels around q, shifted into the dilated frame.
                let (x0, y0) = ((q.x - 0.5).floor() + 1.0, (q.y - 0.5).floor() + 1.0);
                for (x, y) in [
                    (x0, y0),
                    (x0 + 1.0, y0),
                    (x0, y0 + 1.0),
                    (x0 + 1.0, y0 + 1.0),
                ] {
                    assert!(d.get(x as u32, y as u32), "{q} reads ({x}, {y})");
                }
            }
        }
    }
}
