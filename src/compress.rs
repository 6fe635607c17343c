//! Stage 3 — compression: halve a chart texture while every texel differs from its 2×2 block
//! mean by less than a threshold.
//!
//! The paper's rule, applied level by level: over all 2×2 blocks of covered texels, take each
//! block's mean; if every covered texel differs from its block's mean by less than `threshold`
//! display levels (of 255, per channel), the level's block means become the next, half-size
//! level, and the test repeats on it; stop when a test fails or when halving would take a side
//! below `min_size`. An unlit (constant) chart passes every test and falls to the minimum.
//! Odd sides round up: the last block of a row or column has one column or row.

use glam::Vec3;

use crate::chart_texture::ChartTexture;

/// Default of [`CompressSettings::threshold`].
pub const DEFAULT_THRESHOLD: f32 = 2.0;
/// Default of [`CompressSettings::min_size`].
pub const DEFAULT_MIN_SIZE: u32 = 16;

/// Options of stage 3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompressSettings {
    /// Largest allowed deviation from a block mean, display levels (0–255). Default: 2.
    pub threshold: f32,
    /// Smallest side a halving may produce, texels. Default: 16.
    pub min_size: u32,
}

impl Default for CompressSettings {
    fn default() -> Self {
        CompressSettings {
            threshold: DEFAULT_THRESHOLD,
            min_size: DEFAULT_MIN_SIZE,
        }
    }
}

/// A chart's size after compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Compressed {
    pub width: u32,
    pub height: u32,
    /// How many times both sides were halved.
    pub halvings: u32,
}

/// One level: values of covered texels (`None` where uncovered).
struct Level {
    width: u32,
    height: u32,
    texels: Vec<Option<Vec3>>,
}

/// Stage 3 for one chart texture.
pub fn measure(texture: &ChartTexture, settings: &CompressSettings) -> Compressed {
    let mut level = Level {
        width: texture.width,
        height: texture.height,
        texels: texture
            .texels
            .iter()
            .zip(&texture.covered)
            .map(|(t, &c)| c.then_some(*t))
            .collect(),
    };
    let mut halvings = 0;
    loop {
        let (w, h) = (level.width.div_ceil(2), level.height.div_ceil(2));
        if w < settings.min_size || h < settings.min_size {
            break;
        }
        match halve(&level, settings.threshold) {
            Some(next) => {
                level = next;
                halvings += 1;
            }
            None => break,
        }
    }
    Compressed {
        width: level.width,
        height: level.height,
        halvings,
    }
}

/// The half-size level of block means, if every covered texel is within the threshold of its
/// block's mean.
fn halve(level: &Level, threshold: f32) -> Option<Level> {
    let (w, h) = (level.width.div_ceil(2), level.height.div_ceil(2));
    let mut texels = Vec::with_capacity((w * h) as usize);
    for by in 0..h {
        for bx in 0..w {
            let mut members = [Vec3::ZERO; 4];
            let mut n = 0;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (x, y) = (2 * bx + dx, 2 * by + dy);
                if x < level.width && y < level.height {
                    if let Some(v) = level.texels[(y * level.width + x) as usize] {
                        members[n] = v;
                        n += 1;
                    }
                }
            }
            if n == 0 {
                texels.push(None);
                continue;
            }
            let mean = members[..n].iter().sum::<Vec3>() / n as f32;
            if members[..n]
                .iter()
                .any(|m| (*m - mean).abs().max_element() >= threshold)
            {
                return None;
            }
            texels.push(Some(mean));
        }
    }
    Some(Level {
        width: w,
        height: h,
        texels,
    })
}

/// Levels an axis curve extrapolates below stage 2's resolution at most.
pub const MAX_REFINEMENTS: u32 = 4;

/// What halving along one axis does to a chart's displayed error.
///
/// Level k is the stage-2 texture halved k times along this axis (block means of covered
/// texels), measured down to one texel whatever `--min-size` is (which bounds only the sides the
/// allocation may choose): a thin chart's short axis is measured like any other. `detail[k − 1]`
/// is the mean squared error (display levels², per channel, averaged over the chart's covered
/// area) of level k − 1 shown as a viewer shows level k: a linear lookup between level-k texel
/// centres, extrapolated linearly past the last covered texel of a row, as the fitted gutter
/// ([`crate::fit`]) continues the surface. `max[k − 1]` is the largest such error at a texel.
/// These per-level errors are the detail a halving throws away; they add up, nearly (the
/// pyramid's detail bands are close to orthogonal), to the error against stage 2.
///
/// Level 0 itself is not exact: `own` is stage 2's error against the exact surface along this
/// axis, from its jittered samples ([`crate::chart_texture::OwnError`]): mean squared and largest,
/// as `detail` and `max`. The curve starts from it, so the error of level k ≥ 0 is `own` plus
/// the detail of the halvings, and refinements (k < 0) divide `own` geometrically. `None` only
/// with one sample per texel; then level 0 is extrapolated from the finest halvings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AxisCurve {
    pub detail: Vec<f64>,
    pub max: Vec<f32>,
    pub own: Option<(f64, f32)>,
}

impl AxisCurve {
    /// The ratio by which one refinement divides the error: read off the two finest halvings
    /// (a smooth gradient loses about 16× per level, a sharp edge 2×), 1/4 when unknown; 1/2,
    /// the slowest, when stage 2 already lost more than its first halving adds (a feature
    /// finer than its texel, whose halvings only blur what is blurred).
    fn refinement_ratio(&self) -> f64 {
        let first = self.detail.first().copied().unwrap_or(0.0);
        if self.own.is_some_and(|(own, _)| own > first) {
            return 0.5;
        }
        self.refinement_ratio_of_halvings()
    }

    /// The ratio the halvings alone show: d1 / d2 (clamped), 1/4 when unknown.
    fn refinement_ratio_of_halvings(&self) -> f64 {
        match (self.detail.first(), self.detail.get(1)) {
            (Some(&d1), Some(&d2)) if d1 > 0.0 && d2 > 0.0 => (d1 / d2).clamp(1.0 / 16.0, 0.5),
            _ => 0.25,
        }
    }

    /// Level 0's mean squared and largest error against the exact surface: the larger of what
    /// stage 2's samples show (`own`) and what the finest halving extrapolates geometrically
    /// to. Either alone misleads: a feature finer than a stage-2 texel is blurred at every
    /// level, so the halvings see nothing of it (a lamp's ridge); and the samples of a fine
    /// texture see only what varies inside one texel, while a halving also sees what the
    /// fitted texels of the bake follow between them (the room's bricks at 1 × 2048²: 53.4 dB
    /// with `own` alone against 55.2 with the extrapolation).
    fn level0(&self) -> (f64, f64) {
        let q = self.refinement_ratio_of_halvings();
        let s = q.sqrt();
        let d1 = self.detail.first().copied().unwrap_or(0.0);
        let m1 = self.max.first().copied().unwrap_or(0.0) as f64;
        // Σ_{j ≤ 0} d1 · q^(1 − j) = d1 · q / (1 − q).
        let (mse, max) = (d1 * q / (1.0 - q), m1 * s / (1.0 - s));
        match self.own {
            Some((own, own_max)) => (mse.max(own), max.max(own_max as f64)),
            None => (mse, max),
        }
    }

    /// Mean squared error at level `k` (negative: finer than stage 2) against the exact
    /// surface: level 0's, divided by the refinement ratio per level finer, or plus the detail
    /// of every halving up to k.
    pub fn mse(&self, k: i32) -> f64 {
        let q = self.refinement_ratio();
        let (own, _) = self.level0();
        own * q.powi(-k.min(0)) + self.detail.iter().take(k.max(0) as usize).sum::<f64>()
    }

    /// The largest texel error at level `k`, bounded the same way (errors of levels added).
    pub fn max_error(&self, k: i32) -> f64 {
        let s = self.refinement_ratio().sqrt();
        let (_, own) = self.level0();
        own * s.powi(-k.min(0))
            + self
                .max
                .iter()
                .take(k.max(0) as usize)
                .map(|&m| m as f64)
                .sum::<f64>()
    }

    /// [`AxisCurve::mse`] between levels (a texture whose side is not a power-of-two fraction
    /// of stage 2's): interpolated geometrically between the two levels around `k`.
    /// Past the coarsest measured level L (a one-texel side, less than a halving away) the
    /// error is taken to grow as a smooth gradient's does: 4× per halving.
    pub fn mse_at(&self, k: f64) -> f64 {
        let last = self.levels() as f64;
        if k > last {
            return self.mse(self.levels() as i32) * 4f64.powf(k - last);
        }
        between(k, |k| self.mse(k))
    }

    /// [`AxisCurve::max_error`] between levels, interpolated the same way (2× per halving
    /// past the coarsest).
    pub fn max_error_at(&self, k: f64) -> f64 {
        let last = self.levels() as f64;
        if k > last {
            return self.max_error(self.levels() as i32) * 2f64.powf(k - last);
        }
        between(k, |k| self.max_error(k))
    }

    /// Halvings measured (the coarsest level).
    pub fn levels(&self) -> u32 {
        self.detail.len() as u32
    }
}

/// `f` at a fractional level: log-linear between the levels around it (errors fall about
/// geometrically with resolution), linear where one of them is zero.
fn between(k: f64, f: impl Fn(i32) -> f64) -> f64 {
    let (k0, t) = (k.floor(), k - k.floor());
    let a = f(k0 as i32);
    if t == 0.0 {
        return a;
    }
    let b = f(k0 as i32 + 1);
    if a > 0.0 && b > 0.0 {
        a * (b / a).powf(t)
    } else {
        a + (b - a) * t
    }
}

/// Stage 3's output for the error-driven allocation: a chart's error curves per axis.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorCurves {
    /// Stage-2 texture size, texels.
    pub width: u32,
    pub height: u32,
    /// Along the texture's x (the chart's u axis) and y (v).
    pub x: AxisCurve,
    pub y: AxisCurve,
    /// Covered texels over all texels at stage 2.
    pub coverage: f64,
}

impl ErrorCurves {
    /// Mean squared displayed error with `kx`, `ky` halvings (negative: refinements;
    /// fractional: sides between two levels).
    pub fn mse(&self, kx: f64, ky: f64) -> f64 {
        self.x.mse_at(kx) + self.y.mse_at(ky)
    }

    /// Bound on the largest texel error with `kx`, `ky` halvings, display levels.
    pub fn max_error(&self, kx: f64, ky: f64) -> f64 {
        self.x.max_error_at(kx) + self.y.max_error_at(ky)
    }

    /// The curves set to a measurement: at the size chosen they predicted `predicted` (mean
    /// squared, levels²) where the bake measured `measured`, and at most `max` levels. Curves
    /// that predicted some error are scaled (how the error falls with resolution is kept, its
    /// level is the measured one; the bound by the square root); curves that judged the chart
    /// exact start from the measured error as stage 2's own, half on each axis.
    pub fn corrected(&self, predicted: f64, measured: f64, max: f32) -> ErrorCurves {
        let mut out = self.clone();
        for axis in [&mut out.x, &mut out.y] {
            if predicted > 0.0 {
                let (f, s) = (measured / predicted, (measured / predicted).sqrt() as f32);
                axis.detail.iter_mut().for_each(|d| *d *= f);
                axis.max.iter_mut().for_each(|m| *m *= s);
                axis.own = axis.own.map(|(mse, m)| (mse * f, m * s));
            } else {
                axis.own = Some((0.5 * measured, 0.5 * max));
            }
        }
        out
    }
}

/// Stage 3 for the error-driven allocation: both axis curves of a chart texture, each axis
/// halved down to one texel and started from the texture's own error.
pub fn curves(texture: &ChartTexture) -> ErrorCurves {
    let covered = texture.covered.iter().filter(|&&c| c).count();
    let level = Axis::of(texture);
    let own = |axis: usize| texture.own_error.map(|e| (e.mse[axis], e.max[axis]));
    ErrorCurves {
        width: texture.width,
        height: texture.height,
        x: axis_curve(level.clone(), covered, own(0)),
        y: axis_curve(level.transposed(), covered, own(1)),
        coverage: covered as f64 / texture.texels.len().max(1) as f64,
    }
}

/// One level of an axis chain: rows of texels along the axis being halved; each texel holds
/// the mean of its covered level-0 texels and how many there are (0: uncovered).
#[derive(Clone)]
struct Axis {
    len: usize,
    rows: usize,
    value: Vec<Vec3>,
    count: Vec<u32>,
}

impl Axis {
    fn of(texture: &ChartTexture) -> Axis {
        Axis {
            len: texture.width as usize,
            rows: texture.height as usize,
            value: texture.texels.clone(),
            count: texture.covered.iter().map(|&c| c as u32).collect(),
        }
    }

    fn transposed(&self) -> Axis {
        let mut t = Axis {
            len: self.rows,
            rows: self.len,
            value: vec![Vec3::ZERO; self.value.len()],
            count: vec![0; self.count.len()],
        };
        for r in 0..self.rows {
            for i in 0..self.len {
                t.value[i * self.rows + r] = self.value[r * self.len + i];
                t.count[i * self.rows + r] = self.count[r * self.len + i];
            }
        }
        t
    }

    /// Block means of pairs along the axis.
    fn halved(&self) -> Axis {
        let len = self.len.div_ceil(2);
        let mut out = Axis {
            len,
            rows: self.rows,
            value: vec![Vec3::ZERO; len * self.rows],
            count: vec![0; len * self.rows],
        };
        for r in 0..self.rows {
            for i in 0..len {
                let (mut sum, mut n) = (Vec3::ZERO, 0);
                for f in [2 * i, 2 * i + 1] {
                    if f < self.len {
                        let c = self.count[r * self.len + f];
                        sum += self.value[r * self.len + f] * c as f32;
                        n += c;
                    }
                }
                out.value[r * len + i] = if n > 0 { sum / n as f32 } else { Vec3::ZERO };
                out.count[r * len + i] = n;
            }
        }
        out
    }
}

fn axis_curve(mut level: Axis, covered: usize, own: Option<(f64, f32)>) -> AxisCurve {
    let mut curve = AxisCurve {
        own,
        ..AxisCurve::default()
    };
    while level.len > 1 {
        let coarse = level.halved();
        let (sq, max) = reconstruction_error(&level, &coarse);
        curve.detail.push(sq / (3.0 * covered.max(1) as f64));
        curve.max.push(max);
        level = coarse;
    }
    curve
}

/// Squared error (summed over channels, weighted by level-0 texel counts) and the largest
/// channel error of `fine` reconstructed from `coarse` by linear lookup along the rows.
fn reconstruction_error(fine: &Axis, coarse: &Axis) -> (f64, f32) {
    let (mut sq, mut max) = (0.0f64, 0.0f32);
    let mut known: Vec<(f64, Vec3)> = Vec::with_capacity(coarse.len);
    for r in 0..fine.rows {
        // Coarse texel i's centre sits at fine coordinate 2i + 1.
        known.clear();
        known.extend(
            (0..coarse.len)
                .filter(|&i| coarse.count[r * coarse.len + i] > 0)
                .map(|i| ((2 * i + 1) as f64, coarse.value[r * coarse.len + i])),
        );
        if known.is_empty() {
            continue;
        }
        let mut k = 0;
        for f in 0..fine.len {
            let n = fine.count[r * fine.len + f];
            if n == 0 {
                continue;
            }
            let x = f as f64 + 0.5;
            while k + 2 < known.len() && known[k + 1].0 < x {
                k += 1;
            }
            let shown = if known.len() == 1 {
                known[0].1
            } else {
                // Between (or, past the ends, extrapolated from) the two nearest known
                // texels, as the fitted gutter continues the surface past its border.
                let (x0, v0) = known[k];
                let (x1, v1) = known[k + 1];
                v0.lerp(v1, ((x - x0) / (x1 - x0)) as f32)
            }
            .clamp(Vec3::ZERO, Vec3::splat(255.0));
            let e = shown - fine.value[r * fine.len + f];
            sq += n as f64 * e.length_squared() as f64;
            max = max.max(e.abs().max_element());
        }
    }
    (sq, max)
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn texture(w: u32, h: u32, f: impl Fn(u32, u32) -> Option<f32>) -> ChartTexture {
        let values: Vec<Option<f32>> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        ChartTexture {
            width: w,
            height: h,
            texels: values
                .iter()
                .map(|v| Vec3::splat(v.unwrap_or(0.0)))
                .collect(),
            covered: values.iter().map(Option::is_some).collect(),
            own_error: None,
        }
    }

    const DEFAULTS: CompressSettings = CompressSettings {
        threshold: 2.0,
        min_size: 16,
    };

    #[test]
    fn a_constant_chart_falls_to_the_minimum() {
        let c = measure(&texture(256, 256, |_, _| Some(100.0)), &DEFAULTS);
        assert_eq!(
            c,
            Compressed {
                width: 16,
                height: 16,
                halvings: 4
            }
        );
        // Non-square: stops when the short side reaches the minimum.
        let c = measure(&texture(512, 64, |_, _| Some(0.0)), &DEFAULTS);
        assert_eq!((c.width, c.height), (128, 16));
    }

    /// A ramp of g levels per texel deviates g/2 from each 2×2 mean, and g doubles each halving:
    /// with threshold 2, g = 1 allows deviations 0.5 and 1 (two halvings), not 2.
    #[test]
    fn a_ramp_compresses_exactly_as_far_as_the_rule_allows() {
        for (g, halvings) in [(1.0, 2), (0.5, 3), (2.0, 1), (3.9, 1), (4.0, 0), (0.2, 4)] {
            let c = measure(&texture(256, 256, |x, _| Some(x as f32 * g)), &DEFAULTS);
            assert_eq!(c.halvings, halvings, "g = {g}");
            assert_eq!(c.width, 256 >> halvings);
        }
    }

    #[test]
    fn a_shadow_edge_stops_compression() {
        // Lit at 200 levels, a sharp shadow at 20 starting at an odd column: a block straddles it.
        let c = measure(
            &texture(128, 128, |x, _| Some(if x < 65 { 200.0 } else { 20.0 })),
            &DEFAULTS,
        );
        assert_eq!(c.halvings, 0);
        // At an even column the edge is block-aligned at the first level; at the next level it
        // sits at column 33 and a block straddles it.
        let c = measure(
            &texture(128, 128, |x, _| Some(if x < 66 { 200.0 } else { 20.0 })),
            &DEFAULTS,
        );
        assert_eq!(c.halvings, 1);
    }

    #[test]
    fn uncovered_texels_do_not_count() {
        // A constant chart inside a triangle, with zeros outside: the zeros are not covered.
        let c = measure(
            &texture(128, 128, |x, y| (x + y < 128).then_some(80.0)),
            &DEFAULTS,
        );
        assert_eq!(c.halvings, 3);
    }
}

#[cfg(test)]
mod curve_tests {
    use super::tests::texture;
    use super::*;

    #[test]
    fn a_ramp_costs_nothing_to_halve_under_a_linear_lookup() {
        // Block means of a ramp sit on the ramp at the block centres, and a linear lookup
        // (extrapolated at the ends) gives it back exactly.
        let c = curves(&texture(256, 64, |x, _| Some(0.5 * x as f32)));
        // Every axis is measured down to one texel, whatever the minimum side.
        assert_eq!((c.x.levels(), c.y.levels()), (8, 6));
        // Down to two texels; the last halving, to one, shows the ramp's mean.
        let to_two = &c.x.detail[..7];
        assert!(to_two.iter().all(|&d| d < 1e-6), "{:?}", c.x.detail);
        assert!(c.x.max[..7].iter().all(|&m| m < 1e-3), "{:?}", c.x.max);
        assert!(c.x.detail[7] > 1000.0);
        assert_eq!(c.mse(4.0, 2.0), 0.0);
    }

    #[test]
    fn a_pattern_along_one_axis_halves_the_other_freely() {
        // Columns alternate 100 and 140: halving along x once shows their mean, 120, and each
        // texel is 20 levels off, so the first detail is 20² = 400 levels²; along y nothing.
        let c = curves(&texture(64, 64, |x, _| {
            Some(if x % 2 == 0 { 100.0 } else { 140.0 })
        }));
        assert!((c.x.detail[0] - 400.0).abs() < 1e-3, "{:?}", c.x.detail);
        assert!((c.x.max[0] - 20.0).abs() < 1e-3);
        assert!(c.y.detail.iter().all(|&d| d == 0.0));
        assert_eq!(c.y.max_error(2), 0.0);
        assert!(c.max_error(1.0, 0.0) >= 20.0);
        // Half a level lies between the levels around it.
        let half = c.x.mse_at(0.5);
        assert!(half > c.x.mse(0) && half < c.x.mse(1));
        // Finer than stage 2 the detail is extrapolated, and it falls.
        assert!(c.x.mse(-1) < c.x.mse(0) && c.x.mse(0) < c.x.mse(1));
    }

    #[test]
    fn a_thin_axis_is_measured_and_never_taken_for_exact() {
        // 8 texels across, 140 along: a band two texels wide at 250 on a floor of 40. The
        // short axis used to stop before its first halving (8 / 2 < 16) and read 0 error.
        let c = curves(&texture(8, 140, |x, _| {
            Some(if (3..5).contains(&x) { 250.0 } else { 40.0 })
        }));
        assert_eq!(c.x.levels(), 3);
        assert!(c.x.detail[0] > 100.0 && c.x.max[0] > 50.0, "{:?}", c.x);
        assert!(c.max_error(1.0, 0.0) > 50.0);
        // Stage 2 itself measured: the curves start from its own error, and refining divides
        // it by at most 2 a level when the halvings show less than stage 2 already lost.
        let mut t = texture(8, 140, |_, _| Some(100.0));
        t.own_error = Some(crate::chart_texture::OwnError {
            mse: [30.0, 0.5],
            max: [12.0, 1.0],
        });
        let c = curves(&t);
        assert_eq!(c.x.mse(0), 30.0);
        assert_eq!(c.x.mse(-1), 15.0);
        assert!(c.max_error(0.0, 0.0) >= 13.0);
    }

    #[test]
    fn uncovered_texels_carry_no_error() {
        // A constant triangle with garbage outside it: nothing to lose by halving.
        let c = curves(&texture(128, 128, |x, y| (x + y < 128).then_some(80.0)));
        assert!(c.x.detail.iter().chain(&c.y.detail).all(|&d| d < 1e-9));
        assert!((c.coverage - (128.0 * 129.0 / 2.0) / (128.0 * 128.0)).abs() < 1e-9);
    }
}
