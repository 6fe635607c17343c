//! Prefiltered base colour textures for stage 5: a box-filtered mip pyramid per texture, so a
//! sample standing for a cell of an atlas texel averages the texture detail inside that cell
//! instead of aliasing it (a point lookup of a texture ten times finer than the atlas texel
//! picks one stripe of a brick at random).
//!
//! # Pixel contract
//! Level 0 is the texture itself (8-bit sRGB, looked up by [`crate::shading::texture_lookup`]).
//! Level k ≥ 1 is `max(1, w >> k) × max(1, h >> k)` texels of linear RGB (f32), row 0 at the top,
//! each the mean of the 2 × 2 texels of level k − 1 under it (the last row or column repeated
//! for odd sizes); UVs follow glTF (origin top-left, texel centres at (i + 0.5) / size) and the
//! texture's wrap modes. Lookups are trilinear in the level of detail `lod` (log2 of the
//! footprint's side in level-0 texels; `lod ≤ 0` is the plain bilinear lookup).

use glam::{Vec2, Vec3, Vec3A};
use rayon::prelude::*;

use crate::scene::{Scene, Texture, TextureId};
use crate::shading::{bilinear_axis, srgb8_to_linear, texture_lookup};

struct Level {
    width: u32,
    height: u32,
    texels: Vec<Vec3>,
}

/// The pyramids of all of a scene's textures (levels 1 and coarser).
pub struct Mipmaps {
    levels: Vec<Vec<Level>>,
}

impl Mipmaps {
    /// Builds every texture's pyramid (in parallel over textures).
    pub fn new(scene: &Scene) -> Mipmaps {
        Mipmaps {
            levels: scene.textures.par_iter().map(pyramid).collect(),
        }
    }

    /// No pyramids: every lookup is a plain bilinear one (for illuminance, which reads no
    /// texture).
    pub fn none() -> Mipmaps {
        Mipmaps { levels: Vec::new() }
    }

    /// The linear base colour at `uv`, averaged over a footprint of `2^lod` level-0 texels.
    pub fn lookup(&self, scene: &Scene, id: TextureId, uv: Vec2, lod: f32) -> Vec3 {
        let texture = &scene.textures[id.0 as usize];
        let Some(levels) = self.levels.get(id.0 as usize) else {
            return texture_lookup(texture, uv);
        };
        if lod <= 0.0 || levels.is_empty() {
            return texture_lookup(texture, uv);
        }
        let lod = lod.min(levels.len() as f32);
        let k = lod.floor() as usize;
        let fine = if k == 0 {
            texture_lookup(texture, uv)
        } else {
            bilinear(&levels[k - 1], texture, uv)
        };
        let f = lod - k as f32;
        if f == 0.0 {
            return fine;
        }
        fine.lerp(bilinear(&levels[k], texture, uv), f)
    }
}

fn pyramid(texture: &Texture) -> Vec<Level> {
    let (w, h) = texture.image.dimensions();
    let base = Level {
        width: w,
        height: h,
        texels: texture
            .image
            .pixels()
            .map(|p| {
                Vec3::new(
                    srgb8_to_linear(p[0]),
                    srgb8_to_linear(p[1]),
                    srgb8_to_linear(p[2]),
                )
            })
            .collect(),
    };
    let mut levels: Vec<Level> = Vec::new();
    loop {
        let previous = levels.last().unwrap_or(&base);
        if previous.width == 1 && previous.height == 1 {
            return levels;
        }
        let next = halve(previous);
        levels.push(next);
    }
}

fn halve(level: &Level) -> Level {
    let (w, h) = ((level.width / 2).max(1), (level.height / 2).max(1));
    let at = |x: u32, y: u32| {
        level.texels[(y.min(level.height - 1) * level.width + x.min(level.width - 1)) as usize]
    };
    let texels = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            0.25 * (at(2 * x, 2 * y)
                + at(2 * x + 1, 2 * y)
                + at(2 * x, 2 * y + 1)
                + at(2 * x + 1, 2 * y + 1))
        })
        .collect();
    Level {
        width: w,
        height: h,
        texels,
    }
}

fn bilinear(level: &Level, texture: &Texture, uv: Vec2) -> Vec3 {
    let (w, h) = (level.width, level.height);
    let (columns, fx) = bilinear_axis(uv.x * w as f32 - 0.5, w, texture.wrap_s);
    let (rows, fy) = bilinear_axis(uv.y * h as f32 - 0.5, h, texture.wrap_t);
    let texel = |column: u32, row: u32| Vec3A::from(level.texels[(row * w + column) as usize]);
    let top = texel(columns[0], rows[0]).lerp(texel(columns[1], rows[0]), fx);
    let bottom = texel(columns[0], rows[1]).lerp(texel(columns[1], rows[1]), fx);
    top.lerp(bottom, fy).into()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Wrap;
    use glam::DVec3;

    /// A scene holding one 4 × 4 texture of vertical stripes, white and black.
    fn striped() -> Scene {
        let p = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let mut scene = Scene::from_triangles(&p, &[[0, 1, 2]], &[Vec3::ONE; 3]);
        scene.textures.push(Texture {
            source_index: 0,
            image: image::RgbaImage::from_fn(4, 4, |x, _| {
                let c = if x % 2 == 0 { 255 } else { 0 };
                image::Rgba([c, c, c, 255])
            }),
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
        });
        scene
    }

    #[test]
    fn coarser_levels_average_the_stripes_in_linear_units() {
        let scene = striped();
        let mips = Mipmaps::new(&scene);
        let id = TextureId(0);
        // Level 0 at a texel centre: the stripe itself.
        let uv = Vec2::new(0.125, 0.125);
        assert_eq!(mips.lookup(&scene, id, uv, 0.0), Vec3::ONE);
        // Level 1 (2 × 2) and level 2 (1 × 1): white and black averaged, 0.5 linear.
        for lod in [1.0, 1.5, 2.0, 7.0] {
            let v = mips.lookup(&scene, id, uv, lod);
            assert!((v - Vec3::splat(0.5)).length() < 1e-6, "lod {lod}: {v}");
        }
        // Halfway to level 1: the mean of 1 and 0.5.
        let v = mips.lookup(&scene, id, uv, 0.5);
        assert!((v - Vec3::splat(0.75)).length() < 1e-6, "{v}");
        assert_eq!(mips.levels[0].len(), 2);
    }
}
