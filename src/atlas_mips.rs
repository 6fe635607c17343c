//! Chart-aware mip chains (stage 5, for texture formats that carry their levels: KTX2).
//!
//! A viewer that builds an atlas's mipmaps itself box-filters across chart borders: past the
//! mip-safe layout's levels (`--mip-levels`), a texel of a coarse level averages two charts
//! and the chart's border shows its neighbour. Here each level is computed per chart instead:
//! a texel of level k averages only the level-0 texels one chart covers (the chart with the
//! most of them under it), weighted by how many; texels no chart covers are then filled from
//! their nearest covered neighbours, ring by ring, each from one chart only, as level 0's
//! gutters are. Every level then shows each chart's own signal, until a chart is smaller than
//! one texel of the level.
//!
//! Takes the assembled atlas ([`AtlasImage`]: linear values, coverage and owning chart per
//! texel) and gives levels 1.. in the same form, so the display and the encoders treat them as
//! level 0.

use glam::Vec3;

use crate::raster::{AtlasImage, NO_CHART};

/// Levels 1..=`levels` of `image`'s chart-aware chain (each half the one before, rounded
/// down, at least 1 texel a side).
pub fn chain(image: &AtlasImage, levels: usize) -> Vec<AtlasImage> {
    let mut out: Vec<AtlasImage> = Vec::with_capacity(levels);
    // Per texel of the level before: how many level-0 covered texels of its chart it stands
    // for (0 where no chart covers it).
    let mut weight: Vec<f32> = image.covered.iter().map(|&c| c as u8 as f32).collect();
    for _ in 0..levels {
        let prev = out.last().unwrap_or(image);
        let (next, next_weight) = halve(prev, &weight);
        weight = next_weight;
        out.push(next);
    }
    out
}

/// The next level of `prev` (whose covered texels stand for `weight` level-0 texels each),
/// with the next weights.
fn halve(prev: &AtlasImage, weight: &[f32]) -> (AtlasImage, Vec<f32>) {
    let (pw, ph) = (prev.width as usize, prev.height as usize);
    let (w, h) = ((pw / 2).max(1), (ph / 2).max(1));
    let mut next = AtlasImage {
        width: w as u32,
        height: h as u32,
        linear: vec![Vec3::ZERO; w * h],
        covered: vec![false; w * h],
        chart: vec![NO_CHART; w * h],
    };
    let mut next_weight = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            // The (up to) 2 × 2 texels under it: a side of 1 stays 1.
            let children = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .map(|(dx, dy)| ((2 * x + dx).min(pw - 1), (2 * y + dy).min(ph - 1)))
                .map(|(cx, cy)| cy * pw + cx);
            let mut best: Option<(u32, f32)> = None;
            for &c in &children {
                let chart = prev.chart[c];
                if !prev.covered[c] || chart == NO_CHART {
                    continue;
                }
                // The chart's weight under this texel (a child repeated at a side of 1 counts
                // once per repeat, as for every chart alike).
                let total: f32 = children
                    .iter()
                    .filter(|&&d| prev.covered[d] && prev.chart[d] == chart)
                    .map(|&d| weight[d])
                    .sum();
                let better = match best {
                    None => true,
                    Some((b, t)) => total > t || (total == t && chart < b),
                };
                if better {
                    best = Some((chart, total));
                }
            }
            let Some((chart, total)) = best.filter(|&(_, t)| t > 0.0) else {
                continue;
            };
            let sum: Vec3 = children
                .iter()
                .filter(|&&d| prev.covered[d] && prev.chart[d] == chart)
                .map(|&d| prev.linear[d] * weight[d])
                .sum();
            let i = y * w + x;
            next.linear[i] = sum / total;
            next.covered[i] = true;
            next.chart[i] = chart;
            next_weight[i] = total;
        }
    }
    fill_from_nearest_chart(&mut next);
    (next, next_weight)
}

/// Fills the texels no chart covers, ring by ring outward from the covered ones: a texel of
/// the next ring takes the mean of its filled 8-neighbours of one chart (the chart most of
/// them belong to, the lower index on a tie), so no filled texel mixes two charts.
fn fill_from_nearest_chart(image: &mut AtlasImage) {
    let (w, h) = (image.width as i64, image.height as i64);
    let mut owner: Vec<u32> = image.chart.clone();
    let neighbours = move |i: usize| {
        let (x, y) = ((i as i64) % w, (i as i64) / w);
        (-1..=1)
            .flat_map(move |dy| (-1..=1).map(move |dx| (x + dx, y + dy)))
            .filter(move |&(nx, ny)| (nx, ny) != (x, y) && nx >= 0 && ny >= 0 && nx < w && ny < h)
            .map(move |(nx, ny)| (ny * w + nx) as usize)
    };
    let mut queued = vec![false; owner.len()];
    let mut ring: Vec<usize> = Vec::new();
    for i in 0..owner.len() {
        if owner[i] == NO_CHART && neighbours(i).any(|n| owner[n] != NO_CHART) {
            queued[i] = true;
            ring.push(i);
        }
    }
    while !ring.is_empty() {
        // Values first, from the filled texels only, then the ring is filled at once (so the
        // result does not depend on the order within a ring).
        let values: Vec<(usize, u32, Vec3)> = ring
            .iter()
            .map(|&i| {
                let mut counts: Vec<(u32, u32, Vec3)> = Vec::with_capacity(2);
                for n in neighbours(i).filter(|&n| owner[n] != NO_CHART) {
                    match counts.iter_mut().find(|c| c.0 == owner[n]) {
                        Some(c) => {
                            c.1 += 1;
                            c.2 += image.linear[n];
                        }
                        None => counts.push((owner[n], 1, image.linear[n])),
                    }
                }
                let (chart, n, sum) = counts
                    .into_iter()
                    .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
                    .expect("a ring texel has a filled neighbour");
                (i, chart, sum / n as f32)
            })
            .collect();
        let mut next = Vec::new();
        for (i, chart, value) in values {
            owner[i] = chart;
            image.linear[i] = value;
        }
        for &i in &ring {
            for n in neighbours(i) {
                if owner[n] == NO_CHART && !queued[n] {
                    queued[n] = true;
                    next.push(n);
                }
            }
        }
        ring = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two charts side by side with no gutter between them: a box filter mixes them at level
    /// 1 already; the chart-aware chain keeps each texel one chart's mean.
    #[test]
    fn no_level_mixes_two_charts() {
        let (w, h) = (8usize, 8usize);
        let mut image = AtlasImage {
            width: w as u32,
            height: h as u32,
            linear: vec![Vec3::ZERO; w * h],
            covered: vec![false; w * h],
            chart: vec![NO_CHART; w * h],
        };
        // Chart 0 on columns 0..3 (value 10), chart 1 on columns 3..6 (value 50); columns 6..8
        // uncovered.
        for y in 0..h {
            for x in 0..6 {
                let i = y * w + x;
                let c = (x >= 3) as u32;
                image.covered[i] = true;
                image.chart[i] = c;
                image.linear[i] = Vec3::splat(if c == 0 { 10.0 } else { 50.0 });
            }
        }
        let levels = chain(&image, 3);
        assert_eq!(
            levels
                .iter()
                .map(|l| (l.width, l.height))
                .collect::<Vec<_>>(),
            [(4, 4), (2, 2), (1, 1)]
        );
        for level in &levels {
            for &v in &level.linear {
                assert!(v.x == 10.0 || v.x == 50.0, "a mixed texel: {v}");
            }
        }
        // Level 1, column 1 covers columns 2 and 3: one texel of each chart, a tie that the
        // lower chart wins; column 2 (columns 4, 5) is chart 1; column 3 (6, 7: uncovered) is
        // filled from its neighbour, chart 1.
        let row: Vec<f32> = (0..4).map(|x| levels[0].linear[x].x).collect();
        assert_eq!(row, [10.0, 10.0, 50.0, 50.0]);
        assert!(!levels[0].covered[3]);
        // Level 2: column 0 stands over level-1 texels of chart 0 only (weights 4 and 2 a
        // row); column 1 over chart 1's and a filled gutter.
        assert_eq!(levels[1].linear[0].x, 10.0);
        assert_eq!(levels[1].linear[1].x, 50.0);
        // Level 3: chart 0's 24 level-0 texels against the 16 of chart 1's that level 1 kept.
        assert_eq!(levels[2].linear[0].x, 10.0);
    }

    /// Within one chart, a level is the weighted mean of the covered texels under it: an
    /// uncovered (gutter) texel under a level texel does not pull it.
    #[test]
    fn a_level_averages_covered_texels_only() {
        let image = AtlasImage {
            width: 2,
            height: 2,
            linear: vec![
                Vec3::splat(1.0),
                Vec3::splat(3.0),
                Vec3::splat(5.0),
                Vec3::splat(99.0),
            ],
            covered: vec![true, true, true, false],
            chart: vec![7, 7, 7, NO_CHART],
        };
        let levels = chain(&image, 1);
        assert_eq!(levels[0].linear[0], Vec3::splat(3.0));
        assert_eq!(levels[0].chart[0], 7);
    }
}
