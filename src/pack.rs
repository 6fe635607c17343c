//! Stage 5a — packing: a group's padded chart rectangles into the smallest power-of-two atlas.
//!
//! MaxRects with the best-short-side-fit rule and 90° rotation (Jylänki 2010, "A Thousand Ways to
//! Pack the Bin"), rectangles inserted longest side first; when that fails, other insertion
//! orders and rules are tried before a bin is given up. The atlas is the first power-of-two
//! size, at most the maximum side, in order of area (squarer first on ties) that holds them all.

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
    let longest = sizes.iter().map(|&(w, h)| w.max(h)).max().unwrap_or(1);
    let shortest_needed = sizes.iter().map(|&(w, h)| w.min(h)).max().unwrap_or(1);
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
    candidates.into_iter().find_map(|(w, h)| {
        pack_into(sizes, w, h).map(|placements| Packing {
            width: w,
            height: h,
            placements,
        })
    })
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
