//! Stage 4a — allocation: every chart's resolution chosen to minimise the scene's displayed
//! error under the atlas budget.
//!
//! Each chart offers levels (kx, ky): its stage-2 texture halved kx times along u and ky times
//! along v, or refined (negative levels) down to the finest texel it may use, in steps of
//! [`STEPS_PER_LEVEL`]ths of a halving (sides need not be powers of two). Stage 3's curves
//! ([`crate::compress::ErrorCurves`]) give each level's mean squared displayed error; times the
//! chart's area that is its share of the scene's error, since the error is measured at
//! area-uniform points. A level costs the texels it takes in an atlas, padding included.
//!
//! Step 1 - the threshold is the "good enough" rule: a chart is never refined past the cheapest
//! level whose error bound stays under `--threshold` levels, so when every chart is good enough
//! the bake uses fewer or smaller atlases, as the paper's rule does.
//! Step 2 - per chart, the lower convex hull of its (cost, error) levels: the only levels a
//! Lagrange multiplier can choose, in order of cost.
//! Step 3 - one multiplier λ for the scene: every chart takes texels while they buy more error
//! reduction per texel than λ. The total cost falls as λ grows; λ is bisected
//! ([`crate::search`]) to the smallest value whose total fits the budget.
//! Step 4 - what that leaves of the budget goes to the best single steps that still fit.

use glam::DVec2;

use crate::compress::{ErrorCurves, MAX_REFINEMENTS};
use crate::frame::TexelFrame;
use crate::layout::ChartSize;
use crate::metrics::{ChartError, MIN_POINTS_PER_RANKED_CHART};
use crate::search::{self, Split};

/// Sizes offered per halving along an axis: 2 offers sides in steps of √2.
pub const STEPS_PER_LEVEL: i32 = 2;

/// What a chart brings to the allocation.
#[derive(Clone, Copy, Debug)]
pub struct Candidate<'a> {
    /// Its stage-2 frame (the curves' level 0).
    pub frame: TexelFrame,
    pub curves: &'a ErrorCurves,
    /// Surface area, m².
    pub area: f64,
    /// The finest texel it may use, metres (`--finest-texel`, or its base colour texture's
    /// texel when coarser: refining past the texture buys nothing).
    pub finest_m: f64,
}

/// The budget and the rules every chart obeys.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Texels all charts may take together, padding included.
    pub texels: u64,
    /// Largest texture side, texels (an atlas side less its padding).
    pub max_side: u32,
    pub padding: u32,
    /// No halving below this side (or the stage-2 side, if smaller).
    pub min_size: u32,
    /// Display levels: no chart is refined once its error bound is below this.
    pub threshold: f32,
    /// Charge only the covered share of a padded rectangle (a shape packer interlocks charts).
    pub charge_coverage: bool,
}

/// One level a chart may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level {
    /// Halvings along u and v (negative: refinements; fractional between levels).
    pub kx: f64,
    pub ky: f64,
    pub width: u32,
    pub height: u32,
    /// Texels charged.
    pub cost: f64,
    /// Area × mean squared displayed error, m² · levels².
    pub error: f64,
    /// The bound on its largest texel error, display levels.
    pub max_error: f64,
}

/// The allocation's outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocation {
    /// Per chart, in input order.
    pub levels: Vec<Level>,
    /// The multiplier, m² · levels² per texel (0: every chart is good enough within budget).
    pub lambda: f64,
    /// Texels charged in total.
    pub cost: f64,
    pub steps: u32,
}

impl Allocation {
    /// What the layout needs of each chart.
    pub fn sizes(&self, candidates: &[Candidate]) -> Vec<ChartSize> {
        self.levels
            .iter()
            .zip(candidates)
            .map(|(l, c)| ChartSize {
                width: l.width,
                height: l.height,
                texel: c.frame.texel * DVec2::new(2f64.powf(l.kx), 2f64.powf(l.ky)),
                area: c.area,
            })
            .collect()
    }
}

/// A side after `k` halvings (negative: refinements) of `side`.
fn side(side: u32, k: f64) -> u64 {
    ((side as f64 / 2f64.powf(k)) * (1.0 - 1e-12))
        .ceil()
        .max(1.0) as u64
}

/// Refinements an axis may take: texels no finer than `finest_m`, in steps.
fn refinements(texel_m: f64, finest_m: f64) -> i32 {
    (0..=MAX_REFINEMENTS as i32 * STEPS_PER_LEVEL)
        .take_while(|&r| {
            texel_m / 2f64.powf(r as f64 / STEPS_PER_LEVEL as f64) >= finest_m * (1.0 - 1e-9)
        })
        .last()
        .unwrap_or(0)
}

/// Whole halvings of `side` that keep it at least `min_size` (or the side itself, if smaller),
/// of the `measured` ones: the curves measure every axis down to one texel, the sides chosen
/// stop at the minimum.
pub fn allowed_halvings(measured: u32, side: u32, min_size: u32) -> u32 {
    let floor = min_size.min(side).max(1);
    (0..=measured)
        .take_while(|&k| side.div_ceil(1 << k.min(31)) >= floor)
        .last()
        .unwrap_or(0)
}

/// The levels of one axis, in halvings: from the finest refinement to the coarsest halving
/// allowed, then the level that takes the side to exactly its floor (`min_size`, or the side
/// itself), as the paper's common scale may.
fn axis_levels(
    texel_m: f64,
    finest_m: f64,
    measured: u32,
    side: u32,
    min_size: u32,
) -> impl Iterator<Item = f64> + Clone {
    let n = STEPS_PER_LEVEL;
    let floor_level = (side as f64 / min_size.min(side).max(1) as f64).log2();
    let halvings = allowed_halvings(measured, side, min_size);
    // Half-steps past the last whole halving would take the side below its floor.
    let last_step = (halvings as i32 * n).min((floor_level * n as f64 + 1e-9).floor() as i32);
    let steps = (-refinements(texel_m, finest_m)..=last_step).map(move |k| k as f64 / n as f64);
    let last = last_step as f64 / n as f64;
    steps.chain((floor_level > last + 1e-9).then_some(floor_level))
}

/// Steps 1 and 2 for one chart: its hull of levels, cheapest first.
pub fn levels(c: &Candidate, budget: &Budget) -> Vec<Level> {
    let (w, h) = (c.frame.width, c.frame.height);
    let p = budget.padding as f64;
    let m = budget.min_size;
    let kx_range = axis_levels(c.frame.texel.x, c.finest_m, c.curves.x.levels(), w, m);
    let ky_range = axis_levels(c.frame.texel.y, c.finest_m, c.curves.y.levels(), h, m);
    let mut all = Vec::new();
    for kx in kx_range {
        for ky in ky_range.clone() {
            let (sw, sh) = (side(w, kx), side(h, ky));
            if sw > budget.max_side as u64 || sh > budget.max_side as u64 {
                continue;
            }
            let padded = (sw as f64 + 2.0 * p) * (sh as f64 + 2.0 * p);
            let cost = if budget.charge_coverage {
                // The covered share of the texture plus its padding ring.
                c.curves.coverage * sw as f64 * sh as f64 + padded - (sw * sh) as f64
            } else {
                padded
            };
            all.push(Level {
                kx,
                ky,
                width: sw as u32,
                height: sh as u32,
                cost,
                error: c.area * c.curves.mse(kx, ky),
                max_error: c.curves.max_error(kx, ky),
            });
        }
    }
    if all.is_empty() {
        // Larger than an atlas at every level (stage 2 tiles such charts): its coarsest level.
        let (kx, ky) = (
            allowed_halvings(c.curves.x.levels(), w, m) as f64,
            allowed_halvings(c.curves.y.levels(), h, m) as f64,
        );
        let (sw, sh) = (side(w, kx) as u32, side(h, ky) as u32);
        return vec![Level {
            kx,
            ky,
            width: sw,
            height: sh,
            cost: (sw as f64 + 2.0 * p) * (sh as f64 + 2.0 * p),
            error: c.area * c.curves.mse(kx, ky),
            max_error: c.curves.max_error(kx, ky),
        }];
    }
    // Step 1 - nothing finer than the cheapest good-enough level, along either axis.
    let good = all
        .iter()
        .filter(|l| l.max_error < budget.threshold as f64)
        .min_by(|a, b| a.cost.total_cmp(&b.cost))
        .copied();
    let mut levels: Vec<Level> = all
        .into_iter()
        .filter(|l| good.is_none_or(|g| l.kx >= g.kx && l.ky >= g.ky))
        .collect();
    // Step 2 - the lower convex hull of (cost, error), cheapest first.
    levels.sort_by(|a, b| a.cost.total_cmp(&b.cost).then(a.error.total_cmp(&b.error)));
    let mut hull: Vec<Level> = Vec::new();
    for l in levels {
        if hull.last().is_some_and(|last| l.error >= last.error) {
            continue; // costs more and is no better
        }
        while hull.len() >= 2 {
            let (a, b) = (hull[hull.len() - 2], hull[hull.len() - 1]);
            // b lies on or above the segment a–l: λ never picks it.
            let cross =
                (b.cost - a.cost) * (l.error - a.error) - (b.error - a.error) * (l.cost - a.cost);
            if cross <= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(l);
    }
    hull
}

/// The hull level a chart takes at multiplier λ: it moves to the next level while the error it
/// buys per texel exceeds λ (the hull's slopes fall, so the first refusal is final).
fn choose(hull: &[Level], lambda: f64) -> usize {
    let mut i = 0;
    while i + 1 < hull.len() && slope(hull, i) > lambda {
        i += 1;
    }
    i
}

/// Error bought per texel by moving from hull level `i` to `i + 1`.
fn slope(hull: &[Level], i: usize) -> f64 {
    (hull[i].error - hull[i + 1].error) / (hull[i + 1].cost - hull[i].cost)
}

/// Step 4: the texels λ's bisection leaves (one more step of λ moves a large chart past the
/// budget) go to the single steps that buy the most error per texel and still fit.
fn fill(hulls: &[Vec<Level>], chosen: &mut [usize], mut left: f64) {
    #[derive(PartialEq)]
    struct Step(f64, usize);
    impl Eq for Step {}
    impl PartialOrd for Step {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Step {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            self.0.total_cmp(&o.0).then(o.1.cmp(&self.1))
        }
    }
    let next = |c: usize, i: usize| (i + 1 < hulls[c].len()).then(|| Step(slope(&hulls[c], i), c));
    let mut heap: std::collections::BinaryHeap<Step> = chosen
        .iter()
        .enumerate()
        .filter_map(|(c, &i)| next(c, i))
        .collect();
    while let Some(Step(_, c)) = heap.pop() {
        let (h, i) = (&hulls[c], chosen[c]);
        let extra = h[i + 1].cost - h[i].cost;
        if extra <= left {
            left -= extra;
            chosen[c] = i + 1;
            heap.extend(next(c, i + 1));
        }
    }
}

/// Step 3: the allocation for all charts.
pub fn allocate(candidates: &[Candidate], budget: &Budget) -> Allocation {
    let hulls: Vec<Vec<Level>> = candidates.iter().map(|c| levels(c, budget)).collect();
    let at = |lambda: f64| -> (Vec<usize>, f64) {
        let chosen: Vec<usize> = hulls.iter().map(|h| choose(h, lambda)).collect();
        let cost = chosen.iter().zip(&hulls).map(|(&i, h)| h[i].cost).sum();
        (chosen, cost)
    };
    let outcome = |chosen: Vec<usize>, lambda: f64, steps: u32| {
        let levels: Vec<Level> = chosen.iter().zip(&hulls).map(|(&i, h)| h[i]).collect();
        Allocation {
            cost: levels.iter().map(|l| l.cost).sum(),
            levels,
            lambda,
            steps,
        }
    };
    let limit = budget.texels as f64;
    let (finest, cost) = at(0.0);
    if cost <= limit {
        return outcome(finest, 0.0, 0);
    }
    // Above the steepest slope every chart takes its cheapest level; below the gentlest one
    // every chart its finest.
    let slopes = hulls
        .iter()
        .flat_map(|h| (0..h.len().saturating_sub(1)).map(|i| slope(h, i)));
    let (lo, hi) = slopes.fold((f64::INFINITY, 0.0f64), |(lo, hi), s| {
        (lo.min(s), hi.max(s))
    });
    let hi = 2.0 * hi.max(f64::MIN_POSITIVE);
    let cheapest = at(hi);
    if cheapest.1 > limit {
        // Even the cheapest levels exceed the budget: the layout scales them down further.
        return outcome(cheapest.0, hi, 0);
    }
    let found = search::bisect(
        0.5 * lo,
        (hi, cheapest),
        Split::Geometric,
        200,
        search::relative(1e-9),
        |lambda| {
            let (chosen, cost) = at(lambda);
            (cost <= limit).then_some((chosen, cost))
        },
    );
    let (mut chosen, cost) = found.value;
    fill(&hulls, &mut chosen, limit - cost);
    outcome(chosen, found.at, found.steps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compress::AxisCurve;

    /// Curves whose every halving adds `detail` (levels²) and `max` (levels) on both axes.
    fn curves(side: u32, detail: &[f64], max: &[f32]) -> ErrorCurves {
        let axis = AxisCurve {
            detail: detail.to_vec(),
            max: max.to_vec(),
            own: None,
        };
        ErrorCurves {
            width: side,
            height: side,
            x: axis.clone(),
            y: axis,
            coverage: 1.0,
        }
    }

    fn candidate(curves: &ErrorCurves, texel_m: f64) -> Candidate<'_> {
        Candidate {
            frame: TexelFrame {
                texel: DVec2::splat(texel_m),
                width: curves.width,
                height: curves.height,
            },
            curves,
            area: (curves.width as f64 * texel_m).powi(2),
            finest_m: 0.001,
        }
    }

    fn budget(texels: u64) -> Budget {
        Budget {
            texels,
            max_side: 2044,
            padding: 2,
            min_size: 16,
            threshold: 2.0,
            charge_coverage: false,
        }
    }

    #[test]
    fn the_hull_is_cheapest_first_and_convex() {
        let c = curves(256, &[4.0, 16.0, 64.0, 256.0], &[3.0, 6.0, 12.0, 24.0]);
        // A threshold nothing meets: every level is allowed.
        let strict = Budget {
            threshold: 1e-6,
            ..budget(u64::MAX)
        };
        let hull = levels(&candidate(&c, 0.01), &strict);
        assert!(hull.len() >= 3);
        for w in hull.windows(2) {
            assert!(w[0].cost < w[1].cost && w[0].error > w[1].error);
        }
        for w in hull.windows(3) {
            let s0 = (w[0].error - w[1].error) / (w[1].cost - w[0].cost);
            let s1 = (w[1].error - w[2].error) / (w[2].cost - w[1].cost);
            assert!(s0 >= s1, "slopes must fall: {s0} {s1}");
        }
        // 256 texels at 1 cm could refine 3 times before 1 mm, but 2048 exceeds the 2044 an
        // atlas side leaves: 2.5 times (1448 texels).
        assert_eq!(hull.last().map(|l| (l.kx, l.ky)), Some((-2.5, -2.5)));
    }

    #[test]
    fn a_chart_under_the_threshold_gets_no_more_texels_when_the_budget_grows() {
        // The first halving keeps every texel within 1.5 levels, the second does not: with the
        // refinements below stage 2 extrapolated, level (1, 1) is the cheapest good enough.
        let good = curves(128, &[0.01, 40.0], &[0.5, 20.0]);
        let bad = curves(128, &[100.0, 400.0], &[30.0, 60.0]);
        let cands = [candidate(&good, 0.01), candidate(&bad, 0.01)];
        let mut seen = Vec::new();
        for texels in [20_000, 100_000, 1_000_000, 100_000_000] {
            let a = allocate(&cands, &budget(texels));
            assert!(a.cost <= texels as f64 || a.lambda > 0.0);
            seen.push(a.levels[0]);
            let good_level = a.levels[0];
            assert!(
                good_level.kx >= 1.0 && good_level.ky >= 1.0,
                "{good_level:?}"
            );
        }
        // Once the budget allows it, the good chart sits at its good-enough level and stays.
        assert_eq!((seen[3].kx, seen[3].ky), (1.0, 1.0));
        assert_eq!(seen[2], seen[3]);
    }

    #[test]
    fn lambda_keeps_the_total_within_the_budget_and_error_falls_as_it_grows() {
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as f64 / (1u64 << 31) as f64
        };
        let all: Vec<ErrorCurves> = (0..200)
            .map(|_| {
                let side = 16 + (next() * 500.0) as u32;
                let d0 = 10f64.powf(4.0 * next() - 2.0);
                let detail: Vec<f64> = (0..6).map(|k| d0 * 4f64.powi(k)).collect();
                let max: Vec<f32> = detail.iter().map(|d| (3.0 * d.sqrt()) as f32).collect();
                curves(side, &detail, &max)
            })
            .collect();
        let cands: Vec<Candidate> = all.iter().map(|c| candidate(c, 0.01)).collect();
        let mut last_error = f64::INFINITY;
        for texels in [400_000u64, 1_000_000, 4_000_000, 16_000_000, 64_000_000] {
            let a = allocate(&cands, &budget(texels));
            assert!(a.cost <= texels as f64, "{} > {texels}", a.cost);
            let error: f64 = a.levels.iter().map(|l| l.error).sum();
            assert!(error <= last_error);
            last_error = error;
        }
    }

    #[test]
    fn the_closed_loop_takes_the_charts_measured_far_over_their_prediction() {
        let e = |mse: f64, points: usize| ChartError {
            mse,
            points,
            max: 3.0,
            mse_on_chart: mse,
        };
        let predicted = [0.1, 0.1, 0.1, 0.0, 0.1];
        let measured = [
            e(0.5, 100),
            // Under 2 × 0.1 + 0.25.
            e(0.44, 100),
            // Too few points to tell.
            e(5.0, 19),
            // Judged exact, and more than 8-bit rounding off.
            e(0.26, 100),
            // Off only where its points matched another chart: no texel changes that.
            ChartError {
                mse: 9.0,
                points: 100,
                max: 9.0,
                mse_on_chart: 0.3,
            },
        ];
        let under = underpredicted(&predicted, &measured);
        let charts: Vec<u32> = under.iter().map(|u| u.chart).collect();
        assert_eq!(charts, [0, 3]);
        assert_eq!(under[0].measured, 0.5);
    }

    #[test]
    fn corrected_curves_predict_what_was_measured_and_keep_their_shape() {
        let c = curves(64, &[0.01, 0.04, 0.16], &[0.3, 0.6, 1.2]);
        let (kx, ky) = (1.0, 0.5);
        let p = c.mse(kx, ky);
        let fixed = c.corrected(p, 10.0 * p, 5.0);
        assert!((fixed.mse(kx, ky) - 10.0 * p).abs() < 1e-9 * p);
        let ratio = |c: &ErrorCurves| c.mse(-1.0, -1.0) / c.mse(0.0, 0.0);
        assert!((ratio(&fixed) - ratio(&c)).abs() < 1e-9);
        assert!(fixed.max_error(kx, ky) > c.max_error(kx, ky));

        // Curves that saw nothing start from the measured error, and the allocation, which
        // kept the chart at its stage-2 size, now refines it.
        let exact = curves(64, &[0.0; 6], &[0.0; 6]);
        let fixed = exact.corrected(0.0, 0.6, 8.0);
        assert!((fixed.mse(0.0, 0.0) - 0.6).abs() < 1e-9);
        assert!(fixed.mse(-1.0, -1.0) < 0.6);
        let before = allocate(&[candidate(&exact, 0.01)], &budget(1_000_000));
        let after = allocate(&[candidate(&fixed, 0.01)], &budget(1_000_000));
        assert!(before.levels[0].kx >= 0.0, "{:?}", before.levels[0]);
        assert!(
            after.levels[0].kx < 0.0 && after.levels[0].ky < 0.0,
            "{:?}",
            after.levels[0]
        );
    }
}

/// The closed loop re-allocates a chart whose measured error is over this many times its
/// curves' prediction (plus [`CLOSED_LOOP_ROUNDING`]).
pub const CLOSED_LOOP_FACTOR: f64 = 2.0;

/// What 8-bit rounding alone may add to a chart's measured mean squared error, levels²: a
/// constant chart half a level off on every channel (its curves predict 0; the classroom's
/// unlit charts measure up to 0.15).
pub const CLOSED_LOOP_ROUNDING: f64 = 0.25;

/// A chart the closed loop re-allocates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Underpredicted {
    pub chart: u32,
    /// Mean squared error its curves predicted at the size chosen, levels².
    pub predicted: f64,
    /// What the bake measured on its own input (points matched off the chart left out: no
    /// texel changes them), levels².
    pub measured: f64,
    /// The largest error measured, levels.
    pub max: f32,
}

/// The charts whose measured error exceeds [`CLOSED_LOOP_FACTOR`] × their prediction +
/// [`CLOSED_LOOP_ROUNDING`], among those with enough points to tell (the ranking's minimum):
/// `predicted` and `measured` per chart, in chart order.
pub fn underpredicted(predicted: &[f64], measured: &[ChartError]) -> Vec<Underpredicted> {
    (predicted.iter().zip(measured).enumerate())
        .filter(|(_, (&p, m))| {
            m.points >= MIN_POINTS_PER_RANKED_CHART
                && m.mse_on_chart > CLOSED_LOOP_FACTOR * p + CLOSED_LOOP_ROUNDING
        })
        .map(|(c, (&p, m))| Underpredicted {
            chart: c as u32,
            predicted: p,
            measured: m.mse_on_chart,
            max: m.max,
        })
        .collect()
}
