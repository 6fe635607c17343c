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

#[cfg(test)]
mod tests {
    use super::*;

    fn texture(w: u32, h: u32, f: impl Fn(u32, u32) -> Option<f32>) -> ChartTexture {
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
