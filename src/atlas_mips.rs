//! Chart-aware mip chains (stage 5, for texture formats that carry their levels: KTX2).
//!
//! A viewer that builds an atlas's mipmaps itself box-filters across chart borders: past the
//! mip-safe layout's levels (`--mip-levels`), a texel of a coarse level averages two charts
//! and the chart's border shows its neighbour. Here each level is computed per chart instead:
//! a texel of level k averages the level-0 texels of one chart under it — the chart that
//! covers most of them — those the chart covers and those holding its own continuation past
//! its border (its fit's ring, its grid blocks' fill), never another chart's or the dilation
//! between charts. Texels no chart holds are then filled from their nearest such texels, ring
//! by ring, each from one chart only, as level 0's gutters are. Every level then shows each
//! chart's own signal, until a chart is smaller than one texel of the level; up to the
//! mip-safe layout's levels, where every block is one chart's, the chain is the box filter.
//!
//! Why the continuation counts, not only the covered texels: measured on KTX2 (UASTC) bakes,
//! PSNR inside / at chart borders at levels 1-4 (`lumatlas bake IN -o OUT --texture-format
//! ktx2-uastc`, report.json `error.transcoded.mip_levels`), covered texels only: room 51.9 /
//! 51.6, 47.9 / 46.7, 44.5 / 44.0, 43.8 / 40.2; gallery 47.7 / 54.1, 44.2 / 48.3, 41.6 / 42.4,
//! 37.6 / 26.6; with the continuation: room 51.9 / 50.7, 47.9 / 49.6, 44.5 / 44.3, 43.7 / 36.7;
//! gallery 47.7 / 52.8, 44.2 / 47.6, 41.6 / 45.0, 37.7 / 29.7. Neither is better everywhere (a
//! partly covered block's covered mean is the signal at the covered part's centroid, not at
//! the texel's centre; the continuation is the fit's, made for level 0's bilinear lookup), and
//! the continuation makes the chain the box filter wherever that averages one chart, so a
//! viewer of the PNG and one of the KTX2 file see the same levels up to `--mip-levels`.
//!
//! The averages are of display values (tone-mapped, sRGB-encoded, unrounded), as a viewer's
//! box filter of the 8-bit atlas averages and as the error meter's references are.

use glam::Vec3;

use crate::raster::{AtlasImage, NO_CHART};

/// One level of a chain: display values (0–255, unrounded) and the chart each texel shows.
pub struct Level {
    pub width: u32,
    pub height: u32,
    pub display: Vec<Vec3>,
    pub chart: Vec<u32>,
}

impl Level {
    /// The level as an 8-bit RGB image (rounded, as the PNG's texels are).
    pub fn rgb8(&self) -> image::RgbImage {
        let bytes = (self.display.iter())
            .flat_map(|v| v.to_array().map(|c| c.round().clamp(0.0, 255.0) as u8))
            .collect();
        image::RgbImage::from_raw(self.width, self.height, bytes).expect("3 bytes a texel")
    }
}

/// Levels 1..=`levels` of `image`'s chart-aware chain (each half the one before, rounded
/// down, at least 1 texel a side), its texels shown through `display` (linear quantity to
/// display values).
pub fn chain(image: &AtlasImage, display: impl Fn(Vec3) -> Vec3, levels: usize) -> Vec<Level> {
    let level0 = Level {
        width: image.width,
        height: image.height,
        display: image.linear.iter().map(|&v| display(v)).collect(),
        chart: image.chart.clone(),
    };
    // Per texel of the level before: how many level-0 texels of its chart it stands for, and
    // how many of those the chart covers.
    let mut weights: Vec<(f32, f32)> = (image.chart.iter().zip(&image.covered))
        .map(|(&chart, &covered)| match chart {
            NO_CHART => (0.0, 0.0),
            _ => (1.0, covered as u8 as f32),
        })
        .collect();
    let mut out: Vec<Level> = Vec::with_capacity(levels);
    for _ in 0..levels {
        let prev = out.last().unwrap_or(&level0);
        let (next, next_weights) = halve(prev, &weights);
        weights = next_weights;
        out.push(next);
    }
    out
}

/// The next level of `prev`, whose texels stand for `weights` (held, covered) level-0 texels
/// of their chart each, with the next weights.
fn halve(prev: &Level, weights: &[(f32, f32)]) -> (Level, Vec<(f32, f32)>) {
    let (pw, ph) = (prev.width as usize, prev.height as usize);
    let (w, h) = ((pw / 2).max(1), (ph / 2).max(1));
    let mut next = Level {
        width: w as u32,
        height: h as u32,
        display: vec![Vec3::ZERO; w * h],
        chart: vec![NO_CHART; w * h],
    };
    let mut next_weights = vec![(0.0f32, 0.0f32); w * h];
    for y in 0..h {
        for x in 0..w {
            // The (up to) 2 × 2 texels under it: a side of 1 stays 1 (its texels counted once
            // per repeat, for every chart alike).
            let children = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .map(|(dx, dy)| ((2 * x + dx).min(pw - 1), (2 * y + dy).min(ph - 1)))
                .map(|(cx, cy)| cy * pw + cx);
            // The chart covering most level-0 texels here (then the one holding most; then the
            // lower index), with its summed weights.
            let mut best: Option<(u32, (f32, f32))> = None;
            for &c in &children {
                let chart = prev.chart[c];
                if chart == NO_CHART || best.is_some_and(|(b, _)| b == chart) {
                    continue;
                }
                let total = (children.iter())
                    .filter(|&&d| prev.chart[d] == chart)
                    .fold((0.0, 0.0), |(h, c), &d| {
                        (h + weights[d].0, c + weights[d].1)
                    });
                let better = match best {
                    None => true,
                    Some((b, t)) => {
                        (total.1, total.0) > (t.1, t.0)
                            || ((total.1, total.0) == (t.1, t.0) && chart < b)
                    }
                };
                if better {
                    best = Some((chart, total));
                }
            }
            let Some((chart, total)) = best.filter(|&(_, t)| t.0 > 0.0) else {
                continue;
            };
            let sum: Vec3 = (children.iter())
                .filter(|&&d| prev.chart[d] == chart)
                .map(|&d| prev.display[d] * weights[d].0)
                .sum();
            let i = y * w + x;
            next.display[i] = sum / total.0;
            next.chart[i] = chart;
            next_weights[i] = total;
        }
    }
    fill_from_nearest_chart(&mut next);
    (next, next_weights)
}

/// Fills the texels no chart holds, ring by ring outward from those it does: a texel of the
/// next ring takes the mean of its filled 8-neighbours of one chart (the chart most of them
/// belong to, the lower index on a tie), so no filled texel mixes two charts. The texels it
/// fills keep [`NO_CHART`] (the next level does not average them).
fn fill_from_nearest_chart(level: &mut Level) {
    let (w, h) = (level.width as i64, level.height as i64);
    let mut owner: Vec<u32> = level.chart.clone();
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
                            c.2 += level.display[n];
                        }
                        None => counts.push((owner[n], 1, level.display[n])),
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
            level.display[i] = value;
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
        let levels = chain(&image, |v| v, 3);
        assert_eq!(
            levels
                .iter()
                .map(|l| (l.width, l.height))
                .collect::<Vec<_>>(),
            [(4, 4), (2, 2), (1, 1)]
        );
        for level in &levels {
            for &v in &level.display {
                assert!(v.x == 10.0 || v.x == 50.0, "a mixed texel: {v}");
            }
        }
        // Level 1, column 1 covers columns 2 and 3: one texel of each chart, a tie that the
        // lower chart wins; column 2 (columns 4, 5) is chart 1; column 3 (6, 7: uncovered) is
        // filled from its neighbour, chart 1.
        let row: Vec<f32> = (0..4).map(|x| levels[0].display[x].x).collect();
        assert_eq!(row, [10.0, 10.0, 50.0, 50.0]);
        assert_eq!(
            levels[0].chart[3], NO_CHART,
            "a filled gutter is no chart's"
        );
        // Level 2: column 0 stands over level-1 texels of chart 0 only (weights 4 and 2 a
        // row); column 1 over chart 1's and a filled gutter.
        assert_eq!(levels[1].display[0].x, 10.0);
        assert_eq!(levels[1].display[1].x, 50.0);
        // Level 3: chart 0's 24 level-0 texels against the 16 of chart 1's that level 1 kept.
        assert_eq!(levels[2].display[0].x, 10.0);
    }

    /// Within one chart, a level is the mean of the texels the chart holds under it: a texel
    /// only the dilation between charts reached does not pull it; the chart's own
    /// continuation past its border does, as in a box filter of a mip-safe layout.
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
        let levels = chain(&image, |v| v, 1);
        assert_eq!(levels[0].display[0], Vec3::splat(3.0));
        assert_eq!(levels[0].chart[0], 7);
        let continued = AtlasImage {
            chart: vec![7; 4],
            ..image
        };
        let levels = chain(&continued, |v| v, 1);
        assert_eq!(levels[0].display[0], Vec3::splat(27.0));
    }
}
