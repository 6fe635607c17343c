//! Stage 4 and packing together: from compressed chart sizes to charts placed in atlases.
//!
//! Step 1 groups the padded compressed textures by the paper's bisection ([`crate::group`]),
//! starting from one atlas's texels times [`PACKING_DENSITY`]. Step 2 fits the budget: when the
//! groups need more than that, every texture side is scaled by one common factor (quality stays
//! uniform across the scene, as the paper wants): the paper's budget gives it, and since padding
//! does not scale, a bisection on the factor refines it to the largest whose scaled sizes still
//! form at most N groups under the limit. Step 3 packs each
//! group ([`crate::pack`]); a group whose texels fit but whose shapes do not pack shrinks its own
//! factor in steps of [`SHRINK_STEP`] until it packs. No side goes below `min_size` (or its
//! compressed size, if smaller); if N atlases cannot hold the charts even then, [`LayoutError`]
//! gives the numbers.

use glam::DVec2;

use rayon::prelude::*;

use crate::frame::TexelFrame;
use crate::group;
use crate::mask::Mask;
use crate::pack::{self, Placement};
use crate::search;
use crate::settings::AtlasSettings;

/// A group that does not pack shrinks its factor by this much per try.
pub const SHRINK_STEP: f64 = 0.99;
/// The share of an atlas's texels a group may fill: MaxRects packs mixed chart sizes to about
/// this density, so groups sized for it pack without shrinking (and meet the 85 % bar).
pub const PACKING_DENSITY: f64 = 0.9;

/// The share of an atlas's texels a group of dilated coverage masks may fill: what the shape
/// packer reaches on mixed charts, so groups sized for it pack without shrinking.
pub const SHAPE_PACKING_DENSITY: f64 = 0.85;

/// A chart's coverage mask (undilated) in a frame, for the shape packer: `shapes(chart, frame)`.
pub type Shapes<'a> = &'a (dyn Fn(usize, &TexelFrame) -> Mask + Sync);

/// A chart's triangles in a frame, texel units, cut to it, for xatlas's packer:
/// `triangles(chart, frame)`.
pub type Triangles<'a> = &'a (dyn Fn(usize, &TexelFrame) -> Vec<[DVec2; 3]> + Sync);

/// What stage 4 needs of a chart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChartSize {
    /// Compressed texture size, texels.
    pub width: u32,
    pub height: u32,
    /// Metres per texel at that size, per plane axis.
    pub texel: DVec2,
    /// Surface area, m² (weights the reported texel size).
    pub area: f64,
}

/// One chart in an atlas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed {
    /// Index into the chart list.
    pub chart: usize,
    /// Final texture size, texels (padding excluded).
    pub width: u32,
    pub height: u32,
    /// Metres per texel at the final size, per plane axis.
    pub texel: DVec2,
    /// Corner of the padded rectangle; the texture starts `padding` texels further in.
    pub placement: Placement,
}

impl Placed {
    /// The chart's texel frame at its final size.
    pub fn frame(&self) -> TexelFrame {
        TexelFrame {
            texel: self.texel,
            width: self.width,
            height: self.height,
        }
    }
}

/// One atlas's layout.
#[derive(Clone, Debug, PartialEq)]
pub struct AtlasLayout {
    pub width: u32,
    pub height: u32,
    pub charts: Vec<Placed>,
    /// The factor this atlas's textures were scaled by (the common one, or less).
    pub scale: f64,
}

impl AtlasLayout {
    /// Texels of the padded rectangles over the atlas's texels.
    pub fn efficiency(&self, padding: u32) -> f64 {
        let used: u64 = self
            .charts
            .iter()
            .map(|c| (c.width + 2 * padding) as u64 * (c.height + 2 * padding) as u64)
            .sum();
        used as f64 / (self.width as u64 * self.height as u64) as f64
    }
}

/// All atlases.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub atlases: Vec<AtlasLayout>,
    /// The common scale factor (1 when everything fits at compressed resolution).
    pub scale_factor: f64,
    /// The group budget the bisection settled on, texels.
    pub group_budget: u64,
}

impl Layout {
    /// Per chart (of `charts`), its placement and the size of the atlas it is in; `None` for a
    /// chart no atlas holds.
    pub fn placements(&self, charts: usize) -> Vec<Option<(&Placed, (u32, u32))>> {
        let mut placed = vec![None; charts];
        for atlas in &self.atlases {
            for c in &atlas.charts {
                placed[c.chart] = Some((c, (atlas.width, atlas.height)));
            }
        }
        placed
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayoutError {
    #[error(
        "{} of {size}×{size} cannot hold the {} even at the minimum size: they need {needed} \
         texels with padding, the budget is {budget}",
        crate::count(*.atlases, "atlas", "atlases"),
        crate::count(*.charts as u64, "chart", "charts")
    )]
    OverBudget {
        charts: usize,
        atlases: u32,
        size: u32,
        needed: u64,
        budget: u64,
    },
    /// The padded rectangles fit the texels, but the packer finds no placement (shapes and
    /// rectangles leave gaps; xatlas's packer needs one texel more padding than ours).
    #[error(
        "the {packer} packer cannot place the {} in {} of {size}×{size} even at the minimum \
         size, though their padded rectangles ({needed} texels) are within the budget \
         ({budget}): use more atlases, a larger --atlas-size or another --packer",
        crate::count(*.charts as u64, "chart", "charts"),
        crate::count(*.atlases, "atlas", "atlases")
    )]
    Unpackable {
        packer: String,
        charts: usize,
        atlases: u32,
        size: u32,
        needed: u64,
        budget: u64,
    },
}

/// The frame of chart size `c` shrunk to `w × h`: each axis stretches its texels so the texture
/// still covers the chart.
fn frame(c: &ChartSize, w: u32, h: u32) -> TexelFrame {
    TexelFrame {
        texel: c.texel * DVec2::new(c.width as f64 / w as f64, c.height as f64 / h as f64),
        width: w,
        height: h,
    }
}

fn side(compressed: u32, factor: f64, min_size: u32) -> u32 {
    let floor = compressed.min(min_size).max(1);
    ((compressed as f64 * factor).round() as u32).clamp(floor, compressed.max(floor))
}

fn padded(c: &ChartSize, factor: f64, min_size: u32, padding: u32) -> (u32, u32) {
    (
        side(c.width, factor, min_size) + 2 * padding,
        side(c.height, factor, min_size) + 2 * padding,
    )
}

fn texels(size: (u32, u32)) -> u64 {
    size.0 as u64 * size.1 as u64
}

/// What charts of these sides need at the minimum size (no side below `min_size`, or its own
/// side if smaller), padding included.
fn minimum_texels(sides: impl Iterator<Item = (u32, u32)>, min_size: u32, padding: u32) -> u64 {
    let side = |s: u32| side(s, 0.0, min_size) + 2 * padding;
    sides.map(|(w, h)| texels((side(w), side(h)))).sum()
}

/// Before stage 2: [`LayoutError::OverBudget`] when no layout can exist whatever stages 2 and 3
/// find. No stage takes a side below its stage-2 side or `min_size`, whichever is smaller (tiles
/// only add charts), so the charts need at least that, padded, each; a scene of a million tiny
/// charts is refused here rather than after rendering them all.
pub fn check_minimum(
    frames: &[TexelFrame],
    settings: &AtlasSettings,
    min_size: u32,
) -> Result<(), LayoutError> {
    let needed = minimum_texels(
        frames.iter().map(|f| (f.width, f.height)),
        min_size,
        settings.padding,
    );
    let budget = texels((settings.atlas_size, settings.atlas_size)) * settings.atlases as u64;
    if needed > budget {
        return Err(LayoutError::OverBudget {
            charts: frames.len(),
            atlases: settings.atlases,
            size: settings.atlas_size,
            needed,
            budget,
        });
    }
    Ok(())
}

/// [`layout`] where the charts pack at their sizes, with no common scale; `None` where they
/// do not (found by one packing attempt of the shapes, where [`layout`] would go on to search
/// for the scale).
pub fn layout_at_full_size(
    sizes: &[ChartSize],
    settings: &AtlasSettings,
    min_size: u32,
    shapes: Option<Shapes>,
    triangles: Option<Triangles>,
) -> Option<Layout> {
    match shapes {
        Some(shapes) => pack_across(sizes, settings, min_size, shapes, triangles, false),
        None => layout(sizes, settings, min_size, None, None).ok(),
    }
    .filter(|l| l.scale_factor >= 1.0)
}

/// Stage 4 and packing for all charts: padded rectangles by MaxRects, or, given `shapes`,
/// coverage masks dilated by the padding by the shape packer, or, given `triangles` too, by
/// xatlas's packer.
pub fn layout(
    sizes: &[ChartSize],
    settings: &AtlasSettings,
    min_size: u32,
    shapes: Option<Shapes>,
    triangles: Option<Triangles>,
) -> Result<Layout, LayoutError> {
    let (n, s, p) = (
        settings.atlases as usize,
        settings.atlas_size,
        settings.padding,
    );
    let atlas_texels = texels((s, s));
    let group_limit = (atlas_texels as f64 * PACKING_DENSITY) as u64;
    // What the charts need at the minimum size, padding included: over the budget, no layout
    // can exist; within it, a failure is the packer's.
    let minimum = minimum_texels(sizes.iter().map(|c| (c.width, c.height)), min_size, p);
    let budget = atlas_texels * n as u64;
    let over_budget = || {
        let (charts, atlases, needed) = (sizes.len(), settings.atlases, minimum);
        if needed > budget {
            return LayoutError::OverBudget {
                charts,
                atlases,
                size: s,
                needed,
                budget,
            };
        }
        LayoutError::Unpackable {
            // The name the command line gives it.
            packer: clap::ValueEnum::to_possible_value(&settings.packer)
                .map_or_else(String::new, |v| v.get_name().to_string()),
            charts,
            atlases,
            size: s,
            needed,
            budget,
        }
    };
    if minimum > budget {
        return Err(over_budget());
    }

    if let Some(shapes) = shapes {
        return pack_across(sizes, settings, min_size, shapes, triangles, true)
            .ok_or_else(over_budget);
    }

    // Step 1 - group by the paper's bisection on A, on padded compressed sizes, largest first.
    let grouped = |f: f64| {
        let scaled: Vec<u64> = sizes
            .iter()
            .map(|c| texels(padded(c, f, min_size, p)))
            .collect();
        let mut order: Vec<usize> = (0..sizes.len()).collect();
        order.sort_by(|&a, &b| scaled[b].cmp(&scaled[a]).then(a.cmp(&b)));
        let sorted: Vec<u64> = order.iter().map(|&i| scaled[i]).collect();
        (order, sorted)
    };
    let (order, sorted) = grouped(1.0);
    let solution = group::solve(&sorted, n, group_limit);
    let mut groups: Vec<Vec<usize>> = solution
        .groups
        .iter()
        .map(|g| g.iter().map(|&k| order[k]).collect())
        .collect();

    // Step 2 - one common factor. The paper's budget A gives sqrt(limit / A); padding does not
    // scale, so the factor is then refined by a bisection on the factor itself: the largest one
    // whose scaled sizes still form at most N groups under the limit.
    let mut factor = 1.0;
    if solution.budget > group_limit {
        let feasible = |f: f64| {
            let (order, sorted) = grouped(f);
            let g = group::groups(&sorted, group_limit);
            let fits = g.len() <= n
                && g.iter()
                    .all(|g| g.iter().map(|&k| sorted[k]).sum::<u64>() <= group_limit);
            fits.then(|| {
                g.iter()
                    .map(|g| g.iter().map(|&k| order[k]).collect())
                    .collect::<Vec<Vec<usize>>>()
            })
        };
        let mut lo = (group_limit as f64 / solution.budget as f64).sqrt();
        // Shrink until feasible (the minimum is feasible: checked above against the budget).
        let best = loop {
            if let Some(g) = feasible(lo) {
                break g;
            }
            if lo < 1e-6 {
                return Err(over_budget());
            }
            lo *= 0.9;
        };
        // Factor 1 needs a larger budget than the limit, so it is taken to fail.
        let found = search::bisect(
            1.0,
            (lo, best),
            search::Split::Linear,
            40,
            search::relative(1e-4),
            feasible,
        );
        factor = found.at;
        groups = found.value;
    }
    let group_texels = |g: &[usize], f: f64| -> u64 {
        g.iter()
            .map(|&i| texels(padded(&sizes[i], f, min_size, p)))
            .sum()
    };

    // Step 3 - pack each group, shrinking its own factor while its shapes do not fit.
    let mut atlases = Vec::with_capacity(groups.len());
    for g in &groups {
        let mut f = factor;
        loop {
            let rects: Vec<(u32, u32)> = g
                .iter()
                .map(|&i| padded(&sizes[i], f, min_size, p))
                .collect();
            if group_texels(g, f) <= atlas_texels {
                let frames: Vec<TexelFrame> = g
                    .iter()
                    .zip(&rects)
                    .map(|(&i, &(w, h))| frame(&sizes[i], w - 2 * p, h - 2 * p))
                    .collect();
                if let Some(packing) = pack::pack_on_grid(&rects, s, settings.block()) {
                    let charts = g
                        .iter()
                        .zip(&packing.placements)
                        .zip(&frames)
                        .map(|((&i, &placement), frame)| Placed {
                            chart: i,
                            width: frame.width,
                            height: frame.height,
                            texel: frame.texel,
                            placement,
                        })
                        .collect();
                    atlases.push(AtlasLayout {
                        width: packing.width,
                        height: packing.height,
                        charts,
                        scale: f,
                    });
                    break;
                }
            }
            let at_minimum = g
                .iter()
                .all(|&i| padded(&sizes[i], f, min_size, p) == padded(&sizes[i], 0.0, min_size, p));
            if at_minimum {
                return Err(over_budget());
            }
            f *= SHRINK_STEP;
        }
    }
    Ok(Layout {
        atlases,
        scale_factor: factor,
        group_budget: solution.budget,
    })
}

/// Coarse steps of the common factor while the shapes do not pack across the atlases.
const ACROSS_STEP: f64 = 0.95;

/// The shape packer's layout: rather than grouping by texel counts (a group of a few large
/// charts may not pack however few texels it has), every chart's dilated mask goes, largest
/// first, into the first of the N atlases where it fits ([`pack::pack_masks_across`]), so small
/// charts fill what large ones leave anywhere. If some chart fits nowhere, all sides shrink by
/// one common factor, found by coarse steps and then a bisection ([`crate::search`]). Each
/// atlas is then re-packed alone into the smallest power-of-two size that holds it, and unused
/// atlases are dropped. Given `triangles`, xatlas's packer places the charts instead
/// ([`pack::pack_xatlas`]), under the same factor search, and each atlas is cut to the
/// power-of-two size its placements reach. `None`: nothing packs even at the minimum sizes.
fn pack_across(
    sizes: &[ChartSize],
    settings: &AtlasSettings,
    min_size: u32,
    shapes: Shapes,
    triangles: Option<Triangles>,
    shrink: bool,
) -> Option<Layout> {
    let (n, s, p) = (
        settings.atlases as usize,
        settings.atlas_size,
        settings.padding,
    );
    let frames = |f: f64| -> Vec<TexelFrame> {
        sizes
            .iter()
            .map(|c| frame(c, side(c.width, f, min_size), side(c.height, f, min_size)))
            .collect()
    };
    let attempt = |f: f64| {
        let frames = frames(f);
        let masks: Vec<Mask> = frames
            .par_iter()
            .enumerate()
            .map(|(i, frame)| shapes(i, frame).dilate(p))
            .collect();
        let placed = match triangles {
            Some(triangles) => {
                let uv: Vec<Vec<[DVec2; 3]>> = frames
                    .par_iter()
                    .enumerate()
                    .map(|(i, frame)| triangles(i, frame))
                    .collect();
                pack::pack_xatlas(&uv, &masks, p, n, s)
            }
            None => pack::pack_masks_across_on_grid(&masks, n, s, settings.block()),
        };
        placed.map(|placed| (frames, masks, placed))
    };
    let at_minimum = |f: f64| frames(f) == frames(0.0);
    let mut fail = None;
    let mut factor = 1.0;
    let mut packed = loop {
        if let Some(done) = attempt(factor) {
            break done;
        }
        if !shrink || at_minimum(factor) {
            return None;
        }
        fail = Some(factor);
        factor *= ACROSS_STEP;
    };
    if let Some(fail) = fail {
        let found = search::bisect(
            fail,
            (factor, packed),
            search::Split::Linear,
            6,
            search::relative(0.005),
            attempt,
        );
        factor = found.at;
        packed = found.value;
    }
    let (frames, masks, placed) = packed;
    let mut atlases = Vec::new();
    for b in 0..n {
        let members: Vec<usize> = (0..sizes.len()).filter(|&i| placed[i].0 == b).collect();
        if members.is_empty() {
            continue;
        }
        // Alone, the atlas's charts take the same first fits at full size, so this finds a
        // size whenever the shared packing did; a smaller one when they leave room.
        let kept = || members.iter().map(|&i| placed[i].1).collect();
        let (width, height, placements) = if triangles.is_some() {
            let reach = |i: usize, along: bool| {
                let (m, pl) = (&masks[i], placed[i].1);
                let (w, h) = if pl.rotated {
                    (m.height, m.width)
                } else {
                    (m.width, m.height)
                };
                if along {
                    pl.x + w
                } else {
                    pl.y + h
                }
            };
            let side = |along: bool| {
                let r = members.iter().map(|&i| reach(i, along)).max().unwrap_or(1);
                r.next_power_of_two().min(s)
            };
            (side(true), side(false), kept())
        } else {
            let bin_masks: Vec<Mask> = members.iter().map(|&i| masks[i].clone()).collect();
            match pack::pack_masks_on_grid(&bin_masks, s, settings.block()) {
                Some(packing) => (packing.width, packing.height, packing.placements),
                None => (s, s, kept()),
            }
        };
        atlases.push(AtlasLayout {
            width,
            height,
            charts: members
                .iter()
                .zip(placements)
                .map(|(&i, placement)| Placed {
                    chart: i,
                    width: frames[i].width,
                    height: frames[i].height,
                    texel: frames[i].texel,
                    placement,
                })
                .collect(),
            scale: factor,
        });
    }
    Some(Layout {
        atlases,
        scale_factor: factor,
        group_budget: (s as f64 * s as f64 * SHAPE_PACKING_DENSITY) as u64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart(w: u32, h: u32) -> ChartSize {
        ChartSize {
            width: w,
            height: h,
            texel: DVec2::splat(0.01),
            area: 1.0,
        }
    }

    const SMALL: AtlasSettings = AtlasSettings {
        atlases: 2,
        atlas_size: 256,
        padding: 2,
        mip_levels: 0,
        packer: crate::settings::Packer::Rect,
    };

    #[test]
    fn what_fits_is_not_scaled_and_uses_few_atlases() {
        let sizes = vec![chart(60, 60); 4];
        let l = layout(&sizes, &SMALL, 16, None, None).unwrap();
        assert_eq!(l.scale_factor, 1.0);
        assert_eq!(l.atlases.len(), 1);
        assert_eq!((l.atlases[0].width, l.atlases[0].height), (128, 128));
        assert!(l.atlases[0]
            .charts
            .iter()
            .all(|c| c.width == 60 && c.texel == DVec2::splat(0.01)));
    }

    #[test]
    fn too_much_is_scaled_uniformly_into_n_atlases() {
        // 40 charts of 100² texels (plus padding) into 2 atlases of 256²: about a quarter each.
        let sizes = vec![chart(100, 100); 40];
        let l = layout(&sizes, &SMALL, 16, None, None).unwrap();
        assert_eq!(l.atlases.len(), 2);
        assert!(
            l.scale_factor < 0.6 && l.scale_factor > 0.3,
            "{}",
            l.scale_factor
        );
        for a in &l.atlases {
            assert!(a.width <= 256 && a.height <= 256);
            let sides: Vec<u32> = a.charts.iter().map(|c| c.width).collect();
            assert!(sides.iter().all(|&w| w == sides[0]), "uniform: {sides:?}");
            assert!(a.charts[0].texel.x > 0.01);
        }
        let total: usize = l.atlases.iter().map(|a| a.charts.len()).sum();
        assert_eq!(total, 40);
    }

    #[test]
    fn over_budget_even_at_the_minimum_is_an_error_with_numbers() {
        let sizes = vec![chart(100, 100); 600];
        let e = layout(&sizes, &SMALL, 16, None, None).unwrap_err();
        assert_eq!(
            e,
            LayoutError::OverBudget {
                charts: 600,
                atlases: 2,
                size: 256,
                needed: 600 * 20 * 20,
                budget: 2 * 256 * 256
            }
        );
        assert!(e.to_string().contains("600 charts"));
        // Before stage 2 the same charts (their stage-2 frames) are refused with the same
        // numbers; small frames count at their own size, and 327 padded 20² squares fit.
        let frames = |n: usize, side: u32| {
            vec![TexelFrame::covering(DVec2::splat(side as f64), DVec2::ONE); n]
        };
        assert_eq!(check_minimum(&frames(600, 100), &SMALL, 16), Err(e));
        assert!(check_minimum(&frames(327, 100), &SMALL, 16).is_ok());
        let tiny = check_minimum(&frames(2100, 4), &SMALL, 16).unwrap_err();
        assert!(matches!(tiny, LayoutError::OverBudget { needed, .. } if needed == 2100 * 8 * 8));
    }

    #[test]
    fn charts_whose_rectangles_fit_the_texels_but_not_the_atlases_are_unpackable() {
        // 300 padded 20 × 20 squares are 120,000 texels of 131,072, but a 256² atlas holds
        // 12 × 12 of them: 288 in two.
        let sizes = vec![chart(100, 100); 300];
        let e = layout(&sizes, &SMALL, 16, None, None).unwrap_err();
        assert_eq!(
            e,
            LayoutError::Unpackable {
                packer: "rect".to_string(),
                charts: 300,
                atlases: 2,
                size: 256,
                needed: 300 * 20 * 20,
                budget: 2 * 256 * 256
            }
        );
        assert!(e.to_string().contains("--packer"), "{e}");
    }
}
