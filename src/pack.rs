//! Stage 5a — packing: a group's padded chart rectangles into the smallest power-of-two atlas.
//!
//! MaxRects with the best-short-side-fit rule and 90° rotation (Jylänki 2010, "A Thousand Ways to
//! Pack the Bin"), rectangles inserted longest side first; when that fails, other insertion
//! orders and rules are tried before a bin is given up. The atlas is the first power-of-two
//! size, at most the maximum side, in order of area (squarer first on ties) that holds them all.
//!
//! [`pack_masks`] packs chart shapes instead: coverage masks ([`crate::mask`]) interlock where
//! their rectangles could not, into the same kind of atlas and the same [`Packing`].

use std::cmp::Reverse;
use std::collections::HashMap;

use crate::mask::Mask;

/// A placed rectangle: its corner in the atlas (texels, row 0 at the top) and whether it is
/// rotated by 90° (its width then runs along the atlas's rows' height).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placement {
    pub x: u32,
    pub y: u32,
    pub rotated: bool,
}

/// A packed atlas.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Packing {
    pub width: u32,
    pub height: u32,
    /// Per input rectangle, in input order.
    pub placements: Vec<Placement>,
}

impl Placement {
    /// The placement on a grid of `block` texels as texels.
    fn scaled(self, block: u32) -> Placement {
        Placement {
            x: self.x * block,
            y: self.y * block,
            ..self
        }
    }
}

impl Packing {
    /// A packing of grid blocks of `block` texels as texels.
    fn scaled(self, block: u32) -> Packing {
        Packing {
            width: self.width * block,
            height: self.height * block,
            placements: self
                .placements
                .into_iter()
                .map(|p| p.scaled(block))
                .collect(),
        }
    }
}

/// [`pack`] on a grid of `block` texels (the mip-safe layout, [`crate::settings::AtlasSettings::block`]):
/// every rectangle rounded up to whole blocks and placed on block corners.
pub fn pack_on_grid(sizes: &[(u32, u32)], max_side: u32, block: u32) -> Option<Packing> {
    if block <= 1 {
        return pack(sizes, max_side);
    }
    let blocks: Vec<(u32, u32)> = (sizes.iter())
        .map(|&(w, h)| (w.div_ceil(block), h.div_ceil(block)))
        .collect();
    pack(&blocks, max_side / block).map(|p| p.scaled(block))
}

/// [`pack_masks`] on a grid of `block` texels: every mask coarsened to the blocks it touches
/// ([`Mask::coarsen`]), so no block holds two charts.
pub fn pack_masks_on_grid(masks: &[Mask], max_side: u32, block: u32) -> Option<Packing> {
    if block <= 1 {
        return pack_masks(masks, max_side);
    }
    let blocks: Vec<Mask> = masks.iter().map(|m| m.coarsen(block)).collect();
    pack_masks(&blocks, max_side / block).map(|p| p.scaled(block))
}

/// [`pack_masks_across`] on a grid of `block` texels.
pub fn pack_masks_across_on_grid(
    masks: &[Mask],
    bins: usize,
    side: u32,
    block: u32,
) -> Option<Vec<(usize, Placement)>> {
    if block <= 1 {
        return pack_masks_across(masks, bins, side);
    }
    let blocks: Vec<Mask> = masks.iter().map(|m| m.coarsen(block)).collect();
    let placed = pack_masks_across(&blocks, bins, side / block)?;
    Some(
        placed
            .into_iter()
            .map(|(b, p)| (b, p.scaled(block)))
            .collect(),
    )
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Free {
    x: u32,
    y: u32,
    w: u32,
    h: u32,
}

impl Free {
    fn contains(&self, o: &Free) -> bool {
        o.x >= self.x
            && o.y >= self.y
            && o.x + o.w <= self.x + self.w
            && o.y + o.h <= self.y + self.h
    }
}

/// Packs `(width, height)` rectangles (padding included) into one atlas of sides at most
/// `max_side`, or `None` if they do not fit.
pub fn pack(sizes: &[(u32, u32)], max_side: u32) -> Option<Packing> {
    let area: u64 = sizes.iter().map(|&(w, h)| w as u64 * h as u64).sum();
    atlas_sizes(sizes, area, max_side)
        .into_iter()
        .find_map(|(w, h)| {
            pack_into(sizes, w, h).map(|placements| Packing {
                width: w,
                height: h,
                placements,
            })
        })
}

/// The power-of-two atlas sizes, sides at most `max_side`, that could hold boxes of these sizes
/// (rotation allowed) covering `area` texels: smallest area first, squarer first on ties.
fn atlas_sizes(boxes: &[(u32, u32)], area: u64, max_side: u32) -> Vec<(u32, u32)> {
    let longest = boxes.iter().map(|&(w, h)| w.max(h)).max().unwrap_or(1);
    let shortest_needed = boxes.iter().map(|&(w, h)| w.min(h)).max().unwrap_or(1);
    let mut candidates: Vec<(u32, u32)> = Vec::new();
    let mut w = 1;
    while w <= max_side {
        let mut h = 1;
        while h <= max_side {
            if w as u64 * h as u64 >= area && w.max(h) >= longest && w.min(h) >= shortest_needed {
                candidates.push((w, h));
            }
            h *= 2;
        }
        w *= 2;
    }
    candidates.sort_by_key(|&(w, h)| (w as u64 * h as u64, w.abs_diff(h), std::cmp::Reverse(w)));
    candidates
}

/// Orders in which rectangles are inserted, tried in turn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Order {
    LongestSide,
    Area,
    Perimeter,
}

/// Placement rules, tried in turn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Rule {
    /// Best short side fit, then best long side fit.
    ShortSide,
    /// Best area fit, then best short side fit.
    Area,
    /// Lowest top edge, then leftmost (bottom-left, in image rows).
    BottomLeft,
}

/// Packs into a `width × height` bin: MaxRects best-short-side-fit, longest side first; when that
/// fails, the other insertion orders and rules (Jylänki's variants) before giving up.
pub fn pack_into(sizes: &[(u32, u32)], width: u32, height: u32) -> Option<Vec<Placement>> {
    for rule in [Rule::ShortSide, Rule::Area, Rule::BottomLeft] {
        for order in [Order::LongestSide, Order::Area, Order::Perimeter] {
            if let Some(p) = pack_with(sizes, width, height, order, rule) {
                return Some(p);
            }
        }
    }
    None
}

fn pack_with(
    sizes: &[(u32, u32)],
    width: u32,
    height: u32,
    order: Order,
    rule: Rule,
) -> Option<Vec<Placement>> {
    let mut sequence: Vec<usize> = (0..sizes.len()).collect();
    sequence.sort_by_key(|&i| {
        let (w, h) = sizes[i];
        let key = match order {
            Order::LongestSide => w.max(h) as u64,
            Order::Area => w as u64 * h as u64,
            Order::Perimeter => w as u64 + h as u64,
        };
        (std::cmp::Reverse(key), std::cmp::Reverse(w.min(h)), i)
    });
    let mut free = vec![Free {
        x: 0,
        y: 0,
        w: width,
        h: height,
    }];
    let mut placements = vec![
        Placement {
            x: 0,
            y: 0,
            rotated: false
        };
        sizes.len()
    ];
    for i in sequence {
        let (w, h) = sizes[i];
        let mut best: Option<((u64, u64), Free, bool)> = None;
        for f in &free {
            for (rw, rh, rotated) in [(w, h, false), (h, w, true)] {
                if rotated && w == h {
                    continue;
                }
                if rw <= f.w && rh <= f.h {
                    let (dw, dh) = ((f.w - rw) as u64, (f.h - rh) as u64);
                    let score = match rule {
                        Rule::ShortSide => (dw.min(dh), dw.max(dh)),
                        Rule::Area => (f.w as u64 * f.h as u64 - rw as u64 * rh as u64, dw.min(dh)),
                        Rule::BottomLeft => ((f.y + rh) as u64, f.x as u64),
                    };
                    if best.is_none_or(|(s, _, _)| score < s) {
                        best = Some((
                            score,
                            Free {
                                x: f.x,
                                y: f.y,
                                w: rw,
                                h: rh,
                            },
                            rotated,
                        ));
                    }
                }
            }
        }
        let (_, used, rotated) = best?;
        placements[i] = Placement {
            x: used.x,
            y: used.y,
            rotated,
        };
        split(&mut free, &used);
    }
    Some(placements)
}

/// Replaces every free rectangle that `used` overlaps by its up to four maximal remainders, then
/// drops free rectangles contained in others. Rectangles that `used` did not touch were maximal
/// before and stay so among themselves, so only pairs with a new remainder need checking.
fn split(free: &mut Vec<Free>, used: &Free) {
    let mut old = Vec::with_capacity(free.len());
    let mut new = Vec::new();
    for f in free.iter() {
        let overlaps = used.x < f.x + f.w
            && used.x + used.w > f.x
            && used.y < f.y + f.h
            && used.y + used.h > f.y;
        if !overlaps {
            old.push(*f);
            continue;
        }
        if used.x > f.x {
            new.push(Free {
                x: f.x,
                y: f.y,
                w: used.x - f.x,
                h: f.h,
            });
        }
        if used.x + used.w < f.x + f.w {
            new.push(Free {
                x: used.x + used.w,
                y: f.y,
                w: f.x + f.w - (used.x + used.w),
                h: f.h,
            });
        }
        if used.y > f.y {
            new.push(Free {
                x: f.x,
                y: f.y,
                w: f.w,
                h: used.y - f.y,
            });
        }
        if used.y + used.h < f.y + f.h {
            new.push(Free {
                x: f.x,
                y: used.y + used.h,
                w: f.w,
                h: f.y + f.h - (used.y + used.h),
            });
        }
    }
    // A new remainder inside an old rectangle or inside another new one (the first of equals
    // stays) is dropped; an old rectangle inside a new one is dropped.
    let mut keep_new = vec![true; new.len()];
    for i in 0..new.len() {
        let inside_old = old.iter().any(|o| o.contains(&new[i]));
        let inside_new = (0..new.len()).any(|j| {
            j != i && keep_new[j] && new[j].contains(&new[i]) && (new[j] != new[i] || j < i)
        });
        if inside_old || inside_new {
            keep_new[i] = false;
        }
    }
    let new: Vec<Free> = new
        .into_iter()
        .zip(keep_new)
        .filter(|(_, k)| *k)
        .map(|(f, _)| f)
        .collect();
    old.retain(|o| !new.iter().any(|n| n.contains(o)));
    old.extend(new);
    *free = old;
}

/// Packs coverage masks (padding included, see [`crate::mask`]) into one atlas of sides at
/// most `max_side`, or `None` if they do not fit: a shape packer after xatlas's bit-image
/// packer (`findChartLocation_bruteForce`), so charts interlock where their rectangles cannot.
///
/// A placement is the corner of its mask's box in the atlas; `rotated` means the mask lands
/// transposed (its texel (x, y) at column `px + y`, row `py + x`, the raster's convention).
///
/// Guarantees: no two masks share a set texel and every box lies inside the atlas. Atlas sizes
/// are tried as [`pack`] tries them (smallest area first, squarer first on ties), from those with
/// room for the masks' set texels; the first one the shape heuristic fills is taken, and where it
/// does not, the rectangle packer on the masks' boxes is tried at the same size, so `pack_masks`
/// never needs a larger atlas than [`pack`] needs for the boxes.
///
/// The heuristic: masks go in larger boxes first; each takes the topmost, then leftmost,
/// position where it fits in each orientation, and of the two the one whose bottom edge is
/// nearer the top (then the left one), so the used rows stay few. The search is exact (it finds that
/// first fit) and prunes by what cannot fit (see `Bin`).
pub fn pack_masks(masks: &[Mask], max_side: u32) -> Option<Packing> {
    let boxes: Vec<(u32, u32)> = masks.iter().map(|m| (m.width, m.height)).collect();
    let box_texels: u64 = boxes.iter().map(|&(w, h)| w as u64 * h as u64).sum();
    let bits: u64 = masks.iter().map(Mask::count).sum();
    let sizes = atlas_sizes(&boxes, bits, max_side);
    if sizes.is_empty() {
        return None;
    }
    let shapes: Vec<Orientations> = masks.iter().map(Orientations::of).collect();
    let mut order: Vec<usize> = (0..masks.len()).collect();
    order.sort_by_key(|&i| {
        let (w, h) = boxes[i];
        (Reverse(w as u64 * h as u64), i)
    });
    sizes.into_iter().find_map(|(w, h)| {
        let placements = pack_masks_into(&shapes, &order, w, h).or_else(|| {
            // Boxes apart keep masks apart: rectangles are a fallback, where they have room.
            (w as u64 * h as u64 >= box_texels)
                .then(|| pack_into(&boxes, w, h))
                .flatten()
        })?;
        Some(Packing {
            width: w,
            height: h,
            placements,
        })
    })
}

/// A mask in both orientations; `transposed` is `None` when it equals its transpose.
struct Orientations {
    upright: Shape,
    transposed: Option<Shape>,
}

impl Orientations {
    fn of(mask: &Mask) -> Orientations {
        let t = mask.transpose();
        Orientations {
            upright: Shape::of(mask),
            transposed: (t != *mask).then(|| Shape::of(&t)),
        }
    }
}

/// A run of set texels in one row of a mask.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Run {
    row: u32,
    start: u32,
    len: u32,
}

/// An axis-aligned rectangle, texels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Rectangle {
    x: u32,
    y: u32,
    width: u32,
    height: u32,
}

/// A mask as the packer tests it: its set texels exactly, as runs.
struct Shape {
    width: u32,
    height: u32,
    /// All runs, rows spread out (middle row, then the quarter rows, …): runs of distant rows
    /// collide independently, so a misfit shows after few tests.
    runs: Vec<Run>,
    /// Per row, its longest run (0 when empty).
    longest: Vec<u32>,
    /// A solid rectangle inside the mask (empty for an empty mask).
    core: Rectangle,
}

impl Shape {
    fn of(mask: &Mask) -> Shape {
        let rows: Vec<Vec<(u32, u32)>> = (0..mask.height)
            .map(|y| {
                let row = mask.row(y);
                let mut r: Vec<(u32, u32)> = runs(|k| row[k], mask.width).collect();
                r.sort_by_key(|&(start, len)| (Reverse(len), start));
                r
            })
            .collect();
        let longest: Vec<u32> = rows
            .iter()
            .map(|row| row.first().map_or(0, |r| r.1))
            .collect();
        // Rows in bit-reversed order of their index: the middle, then the quarters, ….
        let bits = (u32::BITS - mask.height.leading_zeros()).max(1);
        let runs = (0..1u64 << bits)
            .map(|k| (k as u32).reverse_bits() >> (u32::BITS - bits))
            .filter(|&row| row < mask.height)
            .flat_map(|row| {
                rows[row as usize]
                    .iter()
                    .map(move |&(start, len)| Run { row, start, len })
            })
            .collect();
        Shape {
            width: mask.width,
            height: mask.height,
            runs,
            core: core(&rows, &longest),
            longest,
        }
    }

    fn rectangle(width: u32, height: u32) -> Shape {
        Shape::of(&Mask::full(width, height))
    }
}

/// A large solid rectangle in a mask given as runs per row: grown from the widest run one row
/// at a time, up or down to whichever keeps more width, and the largest area seen kept.
fn core(rows: &[Vec<(u32, u32)>], longest: &[u32]) -> Rectangle {
    let empty = Rectangle {
        x: 0,
        y: 0,
        width: 0,
        height: 0,
    };
    let Some((row, &len)) = longest
        .iter()
        .enumerate()
        .max_by_key(|&(y, &len)| (len, Reverse(y)))
    else {
        return empty;
    };
    if len == 0 {
        return empty;
    }
    // Each row's runs are longest first.
    let (row, start) = (row as u32, rows[row][0].0);
    let (mut top, mut bottom, mut lo, mut hi) = (row, row, start, start + len);
    let mut best = Rectangle {
        x: lo,
        y: top,
        width: hi - lo,
        height: 1,
    };
    // The widest part of [lo, hi) that one run of row y covers.
    let overlap = |y: u32, lo: u32, hi: u32| {
        rows[y as usize]
            .iter()
            .map(|&(s, l)| (s.max(lo), (s + l).min(hi)))
            .filter(|(a, b)| a < b)
            .max_by_key(|(a, b)| b - a)
    };
    loop {
        let up = top.checked_sub(1).and_then(|y| overlap(y, lo, hi));
        let down = (bottom + 1 < rows.len() as u32)
            .then(|| overlap(bottom + 1, lo, hi))
            .flatten();
        let take_up = up.is_some_and(|u| down.is_none_or(|d| u.1 - u.0 >= d.1 - d.0));
        let Some(kept) = (if take_up { up } else { down }) else {
            return best;
        };
        if take_up {
            top -= 1;
        } else {
            bottom += 1;
        }
        (lo, hi) = kept;
        let height = bottom - top + 1;
        if (hi - lo) as u64 * height as u64 > best.width as u64 * best.height as u64 {
            best = Rectangle {
                x: lo,
                y: top,
                width: hi - lo,
                height,
            };
        }
    }
}

/// The runs of set bits among the first `width` bits of a bit row given word by word, as
/// `(start, len)`, left to right.
fn runs(word: impl Fn(usize) -> u64, width: u32) -> impl Iterator<Item = (u32, u32)> {
    let mut x = 0;
    std::iter::from_fn(move || {
        // Skip clear bits a word at a time, then count set ones.
        loop {
            if x >= width {
                return None;
            }
            let rest = word(x as usize / 64) >> (x % 64);
            if rest != 0 {
                x += rest.trailing_zeros();
                break;
            }
            x = (x / 64 + 1) * 64;
        }
        if x >= width {
            return None;
        }
        let start = x;
        loop {
            let shift = x % 64;
            let ones = (!(word(x as usize / 64) >> shift)).trailing_zeros();
            x += ones;
            // A run reaching the word's end may go on in the next one.
            if ones < 64 - shift || x >= width {
                break;
            }
        }
        x = x.min(width);
        Some((start, x - start))
    })
}

/// Sizes of the solid rectangles whose first free row [`Bin`] tracks: every size rounded down
/// to its three highest bits (1–8, 10, 12, 14, 16, 20, 24, 28, 32, 40, …), four per octave.
fn probe_side(side: u32) -> u32 {
    let keep = (u32::BITS - side.leading_zeros()).saturating_sub(3);
    side >> keep << keep
}

/// An atlas being filled: occupied texels as bit rows.
///
/// How the search prunes, none of it changing what it finds:
/// 1. occupancy only grows, so where a free `w × h` rectangle was found nowhere above some row,
///    none will be; the bin keeps that row per rectangle size ([`probe_side`] classes). A mask
///    starts its search where the class of its core rectangle first fits (less the core's
///    offset in the mask), and does not search at all when the core fits nowhere;
/// 2. every atlas row keeps its longest free run: a row too short for the core's width rules
///    out every position whose core band holds it, so the search skips past it; a row shorter
///    than the mask row that would land on it rules out that position;
/// 3. along a row, each collision moves x past the occupied stretch it found, since no position
///    in between can hold the run that collided.
struct Bin {
    width: u32,
    height: u32,
    stride: usize,
    words: Vec<u64>,
    /// Per row, its longest run of free texels.
    free_run: Vec<u32>,
    /// Per probe rectangle size: the rectangle, and the first row where it may still fit.
    probes: HashMap<(u32, u32), (Shape, u32)>,
}

impl Bin {
    fn new(width: u32, height: u32) -> Bin {
        let stride = (width as usize).div_ceil(64);
        Bin {
            width,
            height,
            stride,
            words: vec![0; stride * height as usize],
            free_run: vec![width; height as usize],
            probes: HashMap::new(),
        }
    }

    fn row(&self, y: u32) -> &[u64] {
        let start = y as usize * self.stride;
        &self.words[start..start + self.stride]
    }

    /// The last occupied column of `c..c + len` in row y, read 64 columns at a time from the
    /// end.
    fn last_occupied(&self, y: u32, c: u32, len: u32) -> Option<u32> {
        let row = self.row(y);
        let mut end = c + len;
        while end > c {
            let n = (end - c).min(64);
            let start = end - n;
            let (k, shift) = (start as usize / 64, start % 64);
            let mut window = row[k] >> shift;
            if shift > 0 {
                window |= row.get(k + 1).map_or(0, |w| w << (64 - shift));
            }
            window &= u64::MAX >> (64 - n);
            if window != 0 {
                return Some(start + 63 - window.leading_zeros());
            }
            end = start;
        }
        None
    }

    /// The first free column at or after c in row y.
    fn next_free(&self, y: u32, c: u32) -> Option<u32> {
        let row = self.row(y);
        let mut k = c as usize / 64;
        let mut free = !*row.get(k)? & u64::MAX << (c % 64);
        while free == 0 {
            k += 1;
            free = !*row.get(k)?;
        }
        let x = 64 * k as u32 + free.trailing_zeros();
        (x < self.width).then_some(x)
    }

    /// The first column `x ≤ x_max` where `shape` fits at row y: a position holds once every
    /// run has passed in a row. `next` carries the run that failed last from row to row, since
    /// neighbouring rows mostly fail on the same one.
    fn first_fit_in_row(&self, shape: &Shape, y: u32, x_max: u32, next: &mut usize) -> Option<u32> {
        let n = shape.runs.len();
        let mut x = 0;
        let mut passed = 0;
        while passed < n {
            let run = shape.runs[*next];
            match self.last_occupied(y + run.row, x + run.start, run.len) {
                Some(b) => {
                    x = self.next_free(y + run.row, b + 1)? - run.start;
                    if x > x_max {
                        return None;
                    }
                    passed = 0;
                }
                None => {
                    passed += 1;
                    *next = if *next + 1 == n { 0 } else { *next + 1 };
                }
            }
        }
        Some(x)
    }

    /// The topmost, then leftmost, position at row `from` or below where `shape` fits with its
    /// bottom edge at most `bottom`.
    fn first_fit(&self, shape: &Shape, from: u32, bottom: u32) -> Option<Spot> {
        let bottom = bottom.min(self.height);
        if shape.width > self.width || shape.height > bottom {
            return None;
        }
        let x_max = self.width - shape.width;
        let core = shape.core;
        let mut next = 0;
        let mut y = from;
        // Rows of the core band above this one are known to have room (free runs do not
        // change during a search), so each row is checked once.
        let mut roomy_to = 0;
        while y + shape.height <= bottom {
            // Step 1 - a row too short for the core rules out every position whose core band
            // holds it.
            let (band, band_end) = (y + core.y, y + core.y + core.height);
            let unknown = roomy_to.max(band)..band_end;
            if let Some(short) = unknown
                .into_iter()
                .find(|&r| self.free_run[r as usize] < core.width)
            {
                y = short + 1 - core.y;
                roomy_to = short + 1;
                continue;
            }
            roomy_to = band_end;
            // Step 2 - every row needs a free run as long as the mask row landing on it. Checked
            // bottom up; a row short for mask row r is short for the rows above r that are no
            // shorter, so those alignments are skipped (Boyer–Moore's bad-character rule).
            let short = (0..shape.height).rev().find_map(|r| {
                let room = self.free_run[(y + r) as usize];
                (room < shape.longest[r as usize]).then_some((r, room))
            });
            if let Some((r, room)) = short {
                let skip = (1..=r)
                    .find(|&d| shape.longest[(r - d) as usize] <= room)
                    .unwrap_or(r + 1);
                y += skip;
                continue;
            }
            // Step 3 - along the row.
            if let Some(x) = self.first_fit_in_row(shape, y, x_max, &mut next) {
                return Some(Spot {
                    bottom: y + shape.height,
                    x,
                    y,
                });
            }
            y += 1;
        }
        None
    }

    /// The first row from which `shape` may fit: its core's probe class fits first there (plus
    /// the core's offset); `None` if the probe fits nowhere, so neither does the shape.
    fn start_row(&mut self, shape: &Shape) -> Option<u32> {
        let core = shape.core;
        if core.width == 0 {
            return Some(0);
        }
        let size = (probe_side(core.width), probe_side(core.height));
        let (probe, from) = self
            .probes
            .remove(&size)
            .unwrap_or_else(|| (Shape::rectangle(size.0, size.1), 0));
        let found = self.first_fit(&probe, from, self.height).map(|s| s.y);
        self.probes
            .insert(size, (probe, found.unwrap_or(self.height)));
        found.map(|y| y.saturating_sub(core.y))
    }

    /// The topmost, then leftmost, fit of `shape` with its bottom edge at most `bottom`.
    fn find(&mut self, shape: &Shape, bottom: u32) -> Option<Spot> {
        let from = self.start_row(shape)?;
        self.first_fit(shape, from, bottom)
    }

    fn place(&mut self, shape: &Shape, x: u32, y: u32) {
        for run in &shape.runs {
            let row = (y + run.row) as usize * self.stride;
            let (mut c, end) = (x + run.start, x + run.start + run.len);
            while c < end {
                let (k, bit) = (c as usize / 64, c % 64);
                let n = (64 - bit).min(end - c);
                self.words[row + k] |= if n == 64 {
                    u64::MAX
                } else {
                    ((1 << n) - 1) << bit
                };
                c += n;
            }
        }
        for r in (0..shape.height).filter(|&r| shape.longest[r as usize] > 0) {
            let row = self.row(y + r);
            let longest = runs(|k| !row[k], self.width).map(|r| r.1).max();
            self.free_run[(y + r) as usize] = longest.unwrap_or(0);
        }
    }
}

/// A position for a shape, and its bottom edge (`y + height`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Spot {
    bottom: u32,
    x: u32,
    y: u32,
}

/// Packs coverage masks into at most `bins` atlases of `side × side`, first fit across the
/// atlases: masks go in larger boxes first, each into the first atlas where it fits (the same
/// search as [`pack_masks`]), so small charts fill the gaps large ones leave in any atlas.
/// Returns per mask its atlas and placement, or `None` if some mask fits in none.
pub fn pack_masks_across(
    masks: &[Mask],
    bins: usize,
    side: u32,
) -> Option<Vec<(usize, Placement)>> {
    let shapes: Vec<Orientations> = masks.iter().map(Orientations::of).collect();
    let mut order: Vec<usize> = (0..masks.len()).collect();
    order.sort_by_key(|&i| (Reverse(masks[i].width as u64 * masks[i].height as u64), i));
    let mut open: Vec<Bin> = Vec::new();
    let mut out = vec![
        (
            0,
            Placement {
                x: 0,
                y: 0,
                rotated: false
            }
        );
        masks.len()
    ];
    for &i in &order {
        let mut placed = false;
        for b in 0..bins {
            if b == open.len() {
                open.push(Bin::new(side, side));
            }
            let bin = &mut open[b];
            let Some((spot, shape, rotated)) = first_fit(bin, &shapes[i], side) else {
                continue;
            };
            bin.place(shape, spot.x, spot.y);
            out[i] = (
                b,
                Placement {
                    x: spot.x,
                    y: spot.y,
                    rotated,
                },
            );
            placed = true;
            break;
        }
        if !placed {
            return None;
        }
    }
    Some(out)
}

/// A mask's spot in a bin of `height` rows: each orientation's first fit, and of the two the
/// one whose bottom edge is nearer the top (then the left one), which keeps the used rows
/// fewest. The transposed search stops at the upright one's bottom. `true`: transposed.
fn first_fit<'a>(
    bin: &mut Bin,
    shape: &'a Orientations,
    height: u32,
) -> Option<(Spot, &'a Shape, bool)> {
    let upright = bin.find(&shape.upright, height);
    let transposed = shape.transposed.as_ref().and_then(|t| {
        let bottom = upright.map_or(height, |s| s.bottom);
        bin.find(t, bottom).map(|s| (s, t))
    });
    match (upright, transposed) {
        (Some(u), Some((t, shape))) if t < u => Some((t, shape, true)),
        (Some(u), _) => Some((u, &shape.upright, false)),
        (None, Some((t, shape))) => Some((t, shape, true)),
        (None, None) => None,
    }
}

fn pack_masks_into(
    shapes: &[Orientations],
    order: &[usize],
    width: u32,
    height: u32,
) -> Option<Vec<Placement>> {
    let mut bin = Bin::new(width, height);
    let mut placements = vec![
        Placement {
            x: 0,
            y: 0,
            rotated: false
        };
        shapes.len()
    ];
    for &i in order {
        let (spot, shape, rotated) = first_fit(&mut bin, &shapes[i], height)?;
        bin.place(shape, spot.x, spot.y);
        placements[i] = Placement {
            x: spot.x,
            y: spot.y,
            rotated,
        };
    }
    Some(placements)
}

/// How many texels more than the padding xatlas is first given around each chart: its
/// rasteriser places a chart's texels half a texel off ours and stretches the chart to whole
/// texels, so its footprint may sit up to a texel off our mask.
const XATLAS_EXTRA_PADDING: u32 = 1;
/// Twice the smallest triangle area (texels²) handed to xatlas: well above the FLT_EPSILON
/// below which it ignores a face.
const XATLAS_MIN_DOUBLE_AREA: f64 = 1e-5;
/// Further tries, one more texel of padding each, when our masks overlap at xatlas's spots.
const XATLAS_RETRIES: u32 = 2;

/// Packs charts with xatlas's packer (`PackCharts` on a UV mesh, see [`lumatlas_xatlas`]) into
/// at most `bins` atlases of `side × side`. `triangles[i]` is chart i's triangles in its texel
/// frame (cut to it), `masks[i]` its coverage mask dilated by `padding` (what the raster
/// writes). xatlas places each chart whole, translated or transposed; the placement kept is
/// xatlas's rounded to our texel grid, and it is checked: every dilated mask inside its atlas and
/// no two overlapping (else xatlas gets one more texel of padding and packs again). Returns per
/// chart its atlas and placement, or `None` if xatlas needs more than `bins` atlases or the
/// check fails every time.
pub fn pack_xatlas(
    triangles: &[Vec<[glam::DVec2; 3]>],
    masks: &[Mask],
    padding: u32,
    bins: usize,
    side: u32,
) -> Option<Vec<(usize, Placement)>> {
    let mesh = XatlasMesh::new(triangles, masks, padding);
    for extra in XATLAS_EXTRA_PADDING..=XATLAS_EXTRA_PADDING + XATLAS_RETRIES {
        let pad = padding + extra;
        let resolution = side.checked_sub(2 * pad).filter(|&r| r > 0)?;
        let packing =
            lumatlas_xatlas::pack(&mesh.uvs, &mesh.faces, &mesh.charts, pad, resolution, true)?;
        if packing.atlases as usize > bins {
            return None;
        }
        let placed = mesh.placements(&packing, padding, pad)?;
        if fits_without_overlap(masks, &placed, bins, side) {
            return Some(placed);
        }
    }
    None
}

/// The UV mesh handed to xatlas: each chart's triangles, corners shared where they coincide (to
/// 1/1024 texel), triangles too thin for xatlas thickened a little, pieces of one chart joined by
/// thin slivers so xatlas keeps it whole.
struct XatlasMesh {
    uvs: Vec<[f32; 2]>,
    faces: Vec<[u32; 3]>,
    charts: Vec<u32>,
    /// Per chart, its vertices' range in `uvs`.
    ranges: Vec<std::ops::Range<usize>>,
}

impl XatlasMesh {
    fn new(triangles: &[Vec<[glam::DVec2; 3]>], masks: &[Mask], padding: u32) -> XatlasMesh {
        let mut mesh = XatlasMesh {
            uvs: Vec::new(),
            faces: Vec::new(),
            charts: Vec::new(),
            ranges: Vec::new(),
        };
        for (c, chart) in triangles.iter().enumerate() {
            let start = mesh.uvs.len();
            let area = |t: &[glam::DVec2; 3]| (t[1] - t[0]).perp_dot(t[2] - t[0]).abs();
            // A chart that is degenerate to xatlas (no triangle of any area) stands as its box.
            let boxed;
            let chart = if chart.iter().any(|t| area(t) > 1e-3) {
                chart
            } else {
                let (w, h) = (
                    (masks[c].width - 2 * padding) as f64,
                    (masks[c].height - 2 * padding) as f64,
                );
                let q =
                    [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)].map(|(x, y)| glam::DVec2::new(x, y));
                boxed = vec![[q[0], q[1], q[2]], [q[0], q[2], q[3]]];
                &boxed
            };
            let mut index: HashMap<(i64, i64), u32> = HashMap::new();
            let mut parent: Vec<u32> = Vec::new();
            // xatlas drops faces of area ≤ FLT_EPSILON texels², and a vertex of dropped faces
            // only would come back unplaced: a thinner triangle (or one whose corners merged)
            // is handed over as its longest edge and a fresh point just off it.
            for t in chart {
                let longest = (0..3)
                    .map(|k| (t[(k + 1) % 3] - t[k]).length())
                    .fold(0.0, f64::max);
                if longest < 1e-4 {
                    continue; // a point: nothing to place
                }
                let mut ids = t.map(|p| {
                    let key = ((p.x * 1024.0).round() as i64, (p.y * 1024.0).round() as i64);
                    *index.entry(key).or_insert_with(|| {
                        mesh.uvs.push([p.x as f32, p.y as f32]);
                        parent.push(parent.len() as u32);
                        (mesh.uvs.len() - 1) as u32
                    })
                });
                let q = ids.map(|i| {
                    let [x, y] = mesh.uvs[i as usize];
                    glam::DVec2::new(x as f64, y as f64)
                });
                if area(&q) <= XATLAS_MIN_DOUBLE_AREA {
                    let (i, j) = [(0, 1), (1, 2), (2, 0)]
                        .into_iter()
                        .max_by(|&(a, b), &(c, d)| {
                            (q[b] - q[a]).length().total_cmp(&(q[d] - q[c]).length())
                        })
                        .expect("three edges");
                    let d = q[j] - q[i];
                    let len = d.length();
                    if len < 1e-4 {
                        continue;
                    }
                    let normal = glam::DVec2::new(-d.y, d.x) / len;
                    let off = (q[i] + q[j]) * 0.5
                        + normal * (2.0 * XATLAS_MIN_DOUBLE_AREA / len).max(0.01);
                    mesh.uvs.push([off.x as f32, off.y as f32]);
                    parent.push(parent.len() as u32);
                    ids = [ids[i], ids[j], (mesh.uvs.len() - 1) as u32];
                }
                mesh.faces.push(ids);
                mesh.charts.push(c as u32);
                let local = ids.map(|i| i - start as u32);
                union(&mut parent, local[0], local[1]);
                union(&mut parent, local[0], local[2]);
            }
            // A tile's content may not reach its frame's corners, but the frame must fit the
            // atlas where xatlas puts the content: slivers to the corners it misses.
            let (w, h) = (
                (masks[c].width - 2 * padding) as f32,
                (masks[c].height - 2 * padding) as f32,
            );
            for corner in [[0.0, 0.0], [w, h]] {
                let near = (start..mesh.uvs.len()).min_by(|&a, &b| {
                    let d = |v: usize| {
                        (mesh.uvs[v][0] - corner[0]).abs() + (mesh.uvs[v][1] - corner[1]).abs()
                    };
                    d(a).total_cmp(&d(b))
                });
                let Some(near) = near else { continue };
                let [x, y] = mesh.uvs[near];
                let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
                for v in &mesh.uvs[start..] {
                    for k in 0..2 {
                        lo[k] = lo[k].min(v[k]);
                        hi[k] = hi[k].max(v[k]);
                    }
                }
                let misses = if corner[0] == 0.0 {
                    lo[0].max(lo[1]) > 0.5
                } else {
                    hi[0] < w - 0.5 || hi[1] < h - 0.5
                };
                if misses {
                    let (dx, dy) = (corner[0] - x, corner[1] - y);
                    let len = (dx * dx + dy * dy).sqrt().max(1e-6);
                    mesh.uvs.push(corner);
                    mesh.uvs
                        .push([corner[0] - dy / len * 0.05, corner[1] + dx / len * 0.05]);
                    let n = mesh.uvs.len() as u32;
                    mesh.faces.push([near as u32, n - 2, n - 1]);
                    mesh.charts.push(c as u32);
                    parent.push(parent.len() as u32);
                    parent.push(parent.len() as u32);
                    let local = near as u32 - start as u32;
                    let len = parent.len() as u32;
                    union(&mut parent, local, len - 2);
                    union(&mut parent, local, len - 1);
                }
            }
            // Join the pieces: a sliver from each piece's first vertex to the first piece's.
            let mut roots: Vec<u32> = Vec::new();
            for v in 0..parent.len() as u32 {
                let r = find(&mut parent, v);
                if r == v {
                    roots.push(v);
                }
            }
            for &r in roots.iter().skip(1) {
                let (a, b) = (start as u32 + roots[0], start as u32 + r);
                let (pa, pb) = (mesh.uvs[a as usize], mesh.uvs[b as usize]);
                let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
                let len = (dx * dx + dy * dy).sqrt().max(1e-6);
                let off = [pb[0] - dy / len * 0.05, pb[1] + dx / len * 0.05];
                mesh.uvs.push(off);
                mesh.faces.push([a, b, (mesh.uvs.len() - 1) as u32]);
                mesh.charts.push(c as u32);
            }
            mesh.ranges.push(start..mesh.uvs.len());
        }
        mesh
    }

    /// Our placements from xatlas's: a chart's smallest packed UV is its smallest input UV
    /// plus xatlas's offset plus half a texel (xatlas aligns to texel centres), and xatlas's
    /// atlas coordinates start `pad` texels in. `None` when a chart was not placed whole.
    fn placements(
        &self,
        packing: &lumatlas_xatlas::Packing,
        padding: u32,
        pad: u32,
    ) -> Option<Vec<(usize, Placement)>> {
        self.ranges
            .iter()
            .map(|range| {
                let atlas = packing.vertex_atlas[range.start]?;
                let (mut lo_in, mut lo_out) = ([f32::MAX; 2], [f32::MAX; 2]);
                for v in range.clone() {
                    if packing.vertex_atlas[v] != Some(atlas) {
                        return None;
                    }
                    for k in 0..2 {
                        lo_in[k] = lo_in[k].min(self.uvs[v][k]);
                        lo_out[k] = lo_out[k].min(packing.vertex_uv[v][k]);
                    }
                }
                // Transposed when the packed extents follow the input's swapped.
                let misfit = |swap: bool| -> f32 {
                    range
                        .clone()
                        .map(|v| {
                            let (i, o) = (self.uvs[v], packing.vertex_uv[v]);
                            let (ix, iy) = if swap { (1, 0) } else { (0, 1) };
                            ((o[0] - lo_out[0]) - (i[ix] - lo_in[ix])).abs()
                                + ((o[1] - lo_out[1]) - (i[iy] - lo_in[iy])).abs()
                        })
                        .fold(0.0, f32::max)
                };
                let rotated = misfit(true) < misfit(false);
                let (ix, iy) = if rotated { (1, 0) } else { (0, 1) };
                // xatlas stretches a chart by less than a texel per axis; more is a split chart.
                if misfit(rotated) > 2.0 {
                    return None;
                }
                let origin =
                    |k: usize, i: usize| (lo_out[k] - lo_in[i]).floor() as i64 + pad as i64;
                let (x, y) = (
                    origin(0, ix) - padding as i64,
                    origin(1, iy) - padding as i64,
                );
                Some((
                    atlas as usize,
                    Placement {
                        x: u32::try_from(x).ok()?,
                        y: u32::try_from(y).ok()?,
                        rotated,
                    },
                ))
            })
            .collect()
    }
}

fn find(parent: &mut [u32], mut v: u32) -> u32 {
    while parent[v as usize] != v {
        parent[v as usize] = parent[parent[v as usize] as usize];
        v = parent[v as usize];
    }
    v
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (a, b) = (find(parent, a), find(parent, b));
    parent[a.max(b) as usize] = a.min(b);
}

/// Whether the masks, placed (transposed when rotated), lie inside their `side × side` atlases
/// without two sharing a texel.
pub fn fits_without_overlap(
    masks: &[Mask],
    placed: &[(usize, Placement)],
    bins: usize,
    side: u32,
) -> bool {
    let mut atlases: Vec<Mask> = (0..bins).map(|_| Mask::new(side, side)).collect();
    for (mask, &(b, p)) in masks.iter().zip(placed) {
        let (w, h) = if p.rotated {
            (mask.height, mask.width)
        } else {
            (mask.width, mask.height)
        };
        if b >= bins || p.x + w > side || p.y + h > side {
            return false;
        }
        for y in 0..mask.height {
            for x in 0..mask.width {
                if mask.get(x, y) {
                    let (ax, ay) = if p.rotated {
                        (p.x + y, p.y + x)
                    } else {
                        (p.x + x, p.y + y)
                    };
                    if atlases[b].get(ax, ay) {
                        return false;
                    }
                    atlases[b].set(ax, ay);
                }
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {

    #[test]
    fn on_a_grid_every_placement_is_on_a_block_corner_and_no_block_holds_two() {
        let sizes = [(37, 20), (13, 13), (8, 8), (9, 30), (100, 4)];
        let p = pack_on_grid(&sizes, 256, 8).unwrap();
        let mut owner = vec![usize::MAX; (p.width / 8 * p.height / 8) as usize];
        for (i, (pl, &(w, h))) in p.placements.iter().zip(&sizes).enumerate() {
            assert!(pl.x % 8 == 0 && pl.y % 8 == 0, "{pl:?}");
            let (w, h) = if pl.rotated { (h, w) } else { (w, h) };
            for by in pl.y / 8..(pl.y + h).div_ceil(8) {
                for bx in pl.x / 8..(pl.x + w).div_ceil(8) {
                    let k = (by * p.width / 8 + bx) as usize;
                    assert_eq!(owner[k], usize::MAX, "block ({bx}, {by})");
                    owner[k] = i;
                }
            }
        }
        let masks: Vec<Mask> = sizes.iter().map(|&(w, h)| Mask::full(w, h)).collect();
        let q = pack_masks_on_grid(&masks, 256, 8).unwrap();
        assert!(q.placements.iter().all(|pl| pl.x % 8 == 0 && pl.y % 8 == 0));
    }

    use super::*;

    #[test]
    fn xatlas_interlocks_triangles_whose_rectangles_cannot_fit() {
        // 16 right triangles of 62 × 62 texels, padding 2: a 256² atlas holds only 3 × 3 of
        // their padded boxes (66²), so only interlocking (a triangle and its transpose along
        // the hypotenuse) packs them into one.
        let (w, p) = (62u32, 2u32);
        let t = [(0.0, 0.0), (w as f64, 0.0), (w as f64, w as f64)]
            .map(|(x, y)| glam::DVec2::new(x, y));
        let mut mask = Mask::new(w, w);
        mask.cover_triangle(&t);
        let masks = vec![mask.dilate(p); 16];
        let triangles = vec![vec![t]; 16];
        let placed = pack_xatlas(&triangles, &masks, p, 1, 256).expect("packs into one atlas");
        assert!(placed.iter().all(|&(b, _)| b == 0));
        assert!(fits_without_overlap(&masks, &placed, 1, 256));
        // Two atlases' worth is refused when one is allowed.
        let more = vec![vec![t]; 40];
        assert!(pack_xatlas(&more, &vec![mask.dilate(p); 40], p, 1, 256).is_none());
    }

    fn assert_valid(sizes: &[(u32, u32)], p: &Packing) {
        assert!(p.width.is_power_of_two() && p.height.is_power_of_two());
        let rects: Vec<(u32, u32, u32, u32)> = sizes
            .iter()
            .zip(&p.placements)
            .map(|(&(w, h), pl)| {
                let (w, h) = if pl.rotated { (h, w) } else { (w, h) };
                assert!(
                    pl.x + w <= p.width && pl.y + h <= p.height,
                    "outside the atlas"
                );
                (pl.x, pl.y, w, h)
            })
            .collect();
        for i in 0..rects.len() {
            for j in i + 1..rects.len() {
                let (a, b) = (rects[i], rects[j]);
                let apart =
                    a.0 + a.2 <= b.0 || b.0 + b.2 <= a.0 || a.1 + a.3 <= b.1 || b.1 + b.3 <= a.1;
                assert!(apart, "{a:?} overlaps {b:?}");
            }
        }
    }

    #[test]
    fn equal_squares_fill_a_square_atlas() {
        let sizes = vec![(64, 64); 16];
        let p = pack(&sizes, 2048).unwrap();
        assert_eq!((p.width, p.height), (256, 256));
        assert_valid(&sizes, &p);
    }

    #[test]
    fn rotation_is_used_when_it_helps() {
        // A 16 × 4 bin holds a 4 × 16 rectangle only rotated.
        let p = pack_into(&[(4, 16)], 16, 4).unwrap();
        assert!(p[0].rotated);
    }

    #[test]
    fn too_much_does_not_fit() {
        assert!(pack(&[(300, 300), (300, 300)], 256).is_none());
        assert!(pack(&[(2049, 10)], 2048).is_none());
    }

    /// Property: over random lists, placements never overlap and stay inside a power-of-two atlas.
    #[test]
    fn random_lists_pack_without_overlap() {
        let mut state = 5u64;
        let mut next = |m: u64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) % m
        };
        for _ in 0..200 {
            let n = 1 + next(80) as usize;
            let sizes: Vec<(u32, u32)> = (0..n)
                .map(|_| (4 + next(120) as u32, 4 + next(120) as u32))
                .collect();
            if let Some(p) = pack(&sizes, 2048) {
                assert_valid(&sizes, &p);
            } else {
                panic!("{n} rectangles up to 124² must fit 2048²");
            }
        }
    }

    /// Paints every mask into the atlas the way the raster lands a chart (a rotated texel
    /// (x, y) at column px + y, row py + x) and fails on a shared texel or one outside.
    fn assert_masks_valid(masks: &[Mask], p: &Packing) {
        assert!(p.width.is_power_of_two() && p.height.is_power_of_two());
        let mut atlas = Mask::new(p.width, p.height);
        for (i, (m, pl)) in masks.iter().zip(&p.placements).enumerate() {
            let (w, h) = if pl.rotated {
                (m.height, m.width)
            } else {
                (m.width, m.height)
            };
            assert!(pl.x + w <= p.width && pl.y + h <= p.height, "{i} outside");
            for y in 0..m.height {
                for x in 0..m.width {
                    if m.get(x, y) {
                        let (c, r) = if pl.rotated {
                            (pl.x + y, pl.y + x)
                        } else {
                            (pl.x + x, pl.y + y)
                        };
                        assert!(!atlas.get(c, r), "mask {i} overlaps at ({c}, {r})");
                        atlas.set(c, r);
                    }
                }
            }
        }
    }

    fn mask_where(w: u32, h: u32, set: impl Fn(u32, u32) -> bool) -> Mask {
        let mut m = Mask::new(w, h);
        for y in 0..h {
            for x in 0..w {
                if set(x, y) {
                    m.set(x, y);
                }
            }
        }
        m
    }

    #[test]
    fn runs_span_words_and_stop_at_the_width() {
        let mut m = Mask::new(256, 1);
        for x in (3..5).chain(60..130).chain(200..256) {
            m.set(x, 0);
        }
        let row = m.row(0);
        let set: Vec<(u32, u32)> = runs(|k| row[k], 256).collect();
        assert_eq!(set, vec![(3, 2), (60, 70), (200, 56)]);
        let free: Vec<(u32, u32)> = runs(|k| !row[k], 250).collect();
        assert_eq!(free, vec![(0, 3), (5, 55), (130, 70)]);
    }

    #[test]
    fn two_right_triangles_interlock_where_their_rectangles_cannot() {
        // Legs of 100 texels, dilated by 2 into 104² boxes: the upper-left one holds
        // X + Y ≤ 107, the lower-right one X + Y ≥ 99 of its own box, so the second fits at any
        // offset (dx, dy) with dx + dy ≥ 9, inside 128². Two 104² rectangles need 256 × 128.
        let upper = mask_where(100, 100, |x, y| x + y <= 99).dilate(2);
        let lower = mask_where(100, 100, |x, y| x + y >= 99).dilate(2);
        let masks = [upper, lower];
        let p = pack_masks(&masks, 2048).unwrap();
        assert_eq!((p.width, p.height), (128, 128));
        assert_masks_valid(&masks, &p);
        let rects = pack(&[(104, 104), (104, 104)], 2048).unwrap();
        assert_eq!(rects.width * rects.height, 256 * 128);
    }

    #[test]
    fn a_block_fills_the_notch_of_an_l() {
        // A 64² L with 32-wide arms (its top-right quarter empty) and a 32² block: the block goes
        // into the notch, one 64² atlas; their rectangles need 128 × 64.
        let l = mask_where(64, 64, |x, y| x < 32 || y >= 32);
        let block = mask_where(32, 32, |_, _| true);
        let masks = [l, block];
        let p = pack_masks(&masks, 2048).unwrap();
        assert_eq!((p.width, p.height), (64, 64));
        assert_eq!((p.placements[1].x, p.placements[1].y), (32, 0));
        assert_masks_valid(&masks, &p);
        let rects = pack(&[(64, 64), (32, 32)], 2048).unwrap();
        assert_eq!(rects.width * rects.height, 128 * 64);
    }

    #[test]
    fn rotated_placements_land_as_the_raster_transposes() {
        // A 16 × 15 block (rows 0..12 full, plus texel (0, 14)) leaves a 16 × 4 strip with one
        // occupied texel; a 3 × 16 bar missing texel (2, 0) fits only transposed at (0, 12),
        // where its missing texel lands on (0, 14): column 0 + 0, row 12 + 2.
        let block = mask_where(16, 15, |x, y| y < 12 || (x, y) == (0, 14));
        let bar = mask_where(3, 16, |x, y| (x, y) != (2, 0));
        let masks = [block, bar];
        let p = pack_masks(&masks, 16).unwrap();
        assert_eq!((p.width, p.height), (16, 16));
        assert_eq!(
            p.placements,
            vec![
                Placement {
                    x: 0,
                    y: 0,
                    rotated: false
                },
                Placement {
                    x: 0,
                    y: 12,
                    rotated: true
                }
            ]
        );
        assert_masks_valid(&masks, &p);
    }

    #[test]
    fn where_the_shape_heuristic_fails_rectangles_still_pack() {
        // Seven 283 × 449 blocks (85 % of 1024²): the greedy first fit leaves no room for the
        // last one, MaxRects's rules and orders find an arrangement.
        let masks = vec![Mask::full(283, 449); 7];
        let shapes: Vec<Orientations> = masks.iter().map(Orientations::of).collect();
        let order: Vec<usize> = (0..7).collect();
        assert!(pack_masks_into(&shapes, &order, 1024, 1024).is_none());
        let p = pack_masks(&masks, 1024).unwrap();
        assert_eq!((p.width, p.height), (1024, 1024));
        assert_masks_valid(&masks, &p);
    }

    #[test]
    fn masks_that_cannot_fit_do_not_pack() {
        let full = mask_where(200, 200, |_, _| true);
        assert!(pack_masks(&[full.clone(), full], 256).is_none());
        assert!(pack_masks(&[mask_where(300, 1, |_, _| true)], 256).is_none());
        assert_eq!(
            pack_masks(&[], 256).map(|p| (p.width, p.height)),
            Some((1, 1))
        );
    }

    /// Property: random blobs (dilated random triangles) never overlap and stay inside a
    /// power-of-two atlas no larger than their rectangles need.
    #[test]
    fn random_masks_pack_without_overlap() {
        let mut state = 11u64;
        let mut next = |m: u64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) % m
        };
        for _ in 0..40 {
            let n = 1 + next(60) as usize;
            let masks: Vec<Mask> = (0..n)
                .map(|_| {
                    let (w, h) = (1 + next(90) as u32, 1 + next(90) as u32);
                    let corners: Vec<(i64, i64)> = (0..3)
                        .map(|_| (next(w as u64) as i64, next(h as u64) as i64))
                        .collect();
                    let side = |a: (i64, i64), b: (i64, i64), x: i64, y: i64| {
                        (b.0 - a.0) * (y - a.1) - (b.1 - a.1) * (x - a.0)
                    };
                    mask_where(w, h, |x, y| {
                        let (x, y) = (x as i64, y as i64);
                        let s = [
                            side(corners[0], corners[1], x, y),
                            side(corners[1], corners[2], x, y),
                            side(corners[2], corners[0], x, y),
                        ];
                        s.iter().all(|&v| v >= 0) || s.iter().all(|&v| v <= 0)
                    })
                    .dilate(next(3) as u32)
                })
                .collect();
            let p = pack_masks(&masks, 2048).expect("small blobs fit 2048²");
            assert_masks_valid(&masks, &p);
            let boxes: Vec<(u32, u32)> = masks.iter().map(|m| (m.width, m.height)).collect();
            let rects = pack(&boxes, 2048).unwrap();
            assert!(p.width * p.height <= rects.width * rects.height);
        }
    }

    #[test]
    fn masks_across_atlases_fill_gaps_in_any_atlas_and_never_overlap() {
        // Two 48×48 squares take most of two 64² atlases (the second square does not fit beside
        // the first); sixteen 8×8 squares go into the L-shaped gap the first leaves.
        let mut masks = vec![Mask::full(48, 48), Mask::full(48, 48)];
        masks.extend((0..16).map(|_| Mask::full(8, 8)));
        let placed = pack_masks_across(&masks, 2, 64).unwrap();
        assert_eq!((placed[0].0, placed[1].0), (0, 1));
        assert!(placed[2..].iter().all(|&(bin, _)| bin == 0));
        for b in 0..2 {
            let mut used = vec![false; 64 * 64];
            for (m, &(bin, p)) in masks.iter().zip(&placed) {
                if bin != b {
                    continue;
                }
                for y in 0..m.height {
                    for x in 0..m.width {
                        let (cx, cy) = if p.rotated {
                            (p.x + y, p.y + x)
                        } else {
                            (p.x + x, p.y + y)
                        };
                        assert!(cx < 64 && cy < 64);
                        let k = (cy * 64 + cx) as usize;
                        assert!(!used[k], "overlap at ({cx}, {cy})");
                        used[k] = true;
                    }
                }
            }
        }
        // A third large square fits nowhere.
        masks.push(Mask::full(48, 48));
        assert_eq!(pack_masks_across(&masks, 2, 64), None);
    }
}
