//! Procedural diffuse textures for the samples: sRGB 8-bit images, deterministic.

use image::{Rgb, RgbImage};

/// The textures the samples use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pattern {
    /// Floor tiles with grout, 2×2 per image.
    Tiles,
    /// Wooden floor planks, four per image, staggered.
    Planks,
    /// Brick bond with mortar.
    Bricks,
    /// Wood grain for a door or table top.
    Wood,
    /// A fine woven seat fabric.
    Fabric,
    /// Speckled carpet.
    Carpet,
}

impl Pattern {
    pub fn size(self) -> u32 {
        match self {
            Pattern::Planks => 512,
            Pattern::Fabric => 64,
            _ => 256,
        }
    }

    pub fn image(self) -> RgbImage {
        let n = self.size();
        RgbImage::from_fn(n, n, |x, y| {
            let (u, v) = (x as f32 / n as f32, y as f32 / n as f32);
            let c = match self {
                Pattern::Tiles => tiles(u, v),
                Pattern::Planks => planks(u, v),
                Pattern::Bricks => bricks(u, v),
                Pattern::Wood => wood(u, v),
                Pattern::Fabric => fabric(x, y),
                Pattern::Carpet => carpet(u, v),
            };
            Rgb(c.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8))
        })
    }
}

/// A hash of lattice coordinates to [0, 1).
fn hash(x: i32, y: i32, seed: u32) -> f32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h & 0x00ff_ffff) as f32 / 16_777_216.0
}

/// Smooth value noise with period `period` lattice cells (so that images tile seamlessly).
fn noise(u: f32, v: f32, period: i32, seed: u32) -> f32 {
    let (x, y) = (u * period as f32, v * period as f32);
    let (x0, y0) = (x.floor() as i32, y.floor() as i32);
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let at = |i: i32, j: i32| hash(i.rem_euclid(period), j.rem_euclid(period), seed);
    let a = at(x0, y0) + (at(x0 + 1, y0) - at(x0, y0)) * s(fx);
    let b = at(x0, y0 + 1) + (at(x0 + 1, y0 + 1) - at(x0, y0 + 1)) * s(fx);
    a + (b - a) * s(fy)
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

fn tiles(u: f32, v: f32) -> [f32; 3] {
    let (fu, fv) = ((u * 2.0).fract(), (v * 2.0).fract());
    let grout = fu < 0.03 || fv < 0.03;
    let tile = ((u * 2.0) as i32 + (v * 2.0) as i32) % 2;
    let n = noise(u, v, 16, 1) * 0.08;
    if grout {
        [0.35, 0.33, 0.30]
    } else if tile == 0 {
        [0.86 - n, 0.84 - n, 0.80 - n]
    } else {
        [0.55 - n, 0.27 - n, 0.20 - n]
    }
}

fn planks(u: f32, v: f32) -> [f32; 3] {
    let row = (v * 4.0) as i32;
    let fv = (v * 4.0).fract();
    let shift = hash(row, 0, 7) * 0.5;
    let fu = (u + shift).fract();
    let plank = (fu * 2.0) as i32;
    let seam = fv < 0.02 || (fu * 2.0).fract() < 0.006;
    let tone = hash(row, plank, 3) * 0.15;
    let grain = noise(u * 0.5 + shift, v * 8.0, 64, 5) * 0.12
        + (noise(u, v * 4.0, 32, 9) * 40.0).sin() * 0.03;
    let base = [0.62 - tone, 0.42 - tone * 0.8, 0.24 - tone * 0.5];
    if seam {
        [0.20, 0.13, 0.08]
    } else {
        mix(base, [0.35, 0.22, 0.12], grain)
    }
}

fn bricks(u: f32, v: f32) -> [f32; 3] {
    let rows = 8.0;
    let row = (v * rows) as i32;
    let fv = (v * rows).fract();
    let offset = if row % 2 == 0 { 0.0 } else { 0.5 };
    let x = u * 4.0 + offset;
    let fu = x.fract();
    let mortar = fv < 0.1 || fu < 0.04;
    let n = noise(u, v, 32, 11) * 0.15 + hash(x as i32, row, 13) * 0.12;
    if mortar {
        [0.72, 0.70, 0.66]
    } else {
        [0.58 - n, 0.24 - n * 0.5, 0.16 - n * 0.3]
    }
}

fn wood(u: f32, v: f32) -> [f32; 3] {
    let ring = ((v * 3.0 + noise(u, v, 8, 17) * 1.5) * 24.0).sin() * 0.5 + 0.5;
    mix(
        [0.66, 0.46, 0.28],
        [0.44, 0.28, 0.15],
        ring * 0.6 + noise(u, v, 64, 19) * 0.2,
    )
}

fn fabric(x: u32, y: u32) -> [f32; 3] {
    let weave = ((x / 2 + y / 2) % 2) as f32;
    let n = hash(x as i32, y as i32, 23) * 0.06;
    [
        0.16 + 0.05 * weave - n,
        0.22 + 0.06 * weave - n,
        0.42 + 0.08 * weave - n,
    ]
}

fn carpet(u: f32, v: f32) -> [f32; 3] {
    let fleck = hash((u * 256.0) as i32, (v * 256.0) as i32, 29);
    let n = noise(u, v, 16, 31) * 0.1;
    let base = [0.30 - n, 0.28 - n, 0.34 - n];
    if fleck > 0.92 {
        [0.55, 0.50, 0.40]
    } else {
        base
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_are_deterministic_and_not_flat() {
        for p in [
            Pattern::Tiles,
            Pattern::Planks,
            Pattern::Bricks,
            Pattern::Wood,
            Pattern::Fabric,
            Pattern::Carpet,
        ] {
            let a = p.image();
            assert_eq!(a, p.image());
            let first = a.get_pixel(0, 0);
            assert!(a.pixels().any(|q| q != first), "{p:?} is flat");
        }
    }
}
