//! The quantity at a surface point, computed exactly from the source data: the barycentric
//! illuminance of the triangle, times ρ/π for luminance, where ρ is the base colour factor times a
//! bilinear lookup of the base colour texture (sRGB-decoded, with the sampler's wrap modes).
//! Stage 2 (chart textures), stage 5 (baking) and the error measurement all use it.

use glam::{DVec3, Vec2, Vec3, Vec3A};

use crate::scene::{Scene, Texture, TextureId, Wrap};

/// What the textures hold.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// Luminance L = ρE/π, cd/m².
    #[default]
    Luminance,
    /// Illuminance E, lux.
    Illuminance,
}

/// sRGB-encoded [0, 1] to linear [0, 1].
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB-encoded 8-bit value to linear, by table.
pub fn srgb8_to_linear(c: u8) -> f32 {
    srgb8_table()[c as usize]
}

fn srgb8_table() -> &'static [f32; 256] {
    static TABLE: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| srgb_to_linear(i as f32 / 255.0)))
}

/// Relative luminance of linear RGB (Rec. 709 weights).
pub fn luma(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Linear [0, 1] to sRGB-encoded [0, 1].
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// `c.floor()` without the library call x86-64's baseline makes of it (no rounding
/// instruction before SSE4.1): the same value for every `c` (−0 may come out as +0), and 0 for
/// NaN, which `as i64` makes of NaN anyway. Texture lookups spent a third of their time there.
#[inline(always)]
fn floor(c: f32) -> f32 {
    if c.abs() >= 8_388_608.0 {
        return c; // 2²³ and beyond: already an integer (or infinite)
    }
    let t = c as i32 as f32;
    if t > c {
        t - 1.0
    } else {
        t
    }
}

/// The texel index a coordinate (in texels) falls in, under a wrap mode.
#[inline(always)]
pub fn wrap(coordinate: f32, size: u32, mode: Wrap) -> u32 {
    wrap_index(floor(coordinate) as i64, size, mode)
}

/// Texel index `i` under a wrap mode.
#[inline(always)]
fn wrap_index(i: i64, size: u32, mode: Wrap) -> u32 {
    let n = size as i64;
    // rem_euclid without the division where it is not needed (a power-of-two period is a mask).
    // The mask first: most textures have power-of-two sides, and a repeated texture's lookups
    // mostly fall outside the first period, so a range test first would often be mispredicted.
    let modulo = |i: i64, m: i64| {
        if m & (m - 1) == 0 {
            i & (m - 1)
        } else if (0..m).contains(&i) {
            i
        } else {
            i.rem_euclid(m)
        }
    };
    let wrapped = match mode {
        Wrap::ClampToEdge => i.clamp(0, n - 1),
        Wrap::Repeat => modulo(i, n),
        Wrap::MirroredRepeat => {
            let period = modulo(i, 2 * n);
            if period < n {
                period
            } else {
                2 * n - 1 - period
            }
        }
    };
    wrapped as u32
}

/// One axis of a bilinear lookup at texel coordinate `c` (texel centres at whole numbers, i.e.
/// `uv · size − 0.5`): the two texels it reads and the weight of the second. Inlined: it is
/// the inner loop of every texture lookup (a tenth of a bake's time as a call).
#[inline(always)]
pub fn bilinear_axis(c: f32, size: u32, mode: Wrap) -> ([u32; 2], f32) {
    // The floor as an integer straight away (what `floor` then `as i64` gives, without the
    // float round trip); from 2²³ on, c is an integer already, or not finite.
    let (i, f) = if c.abs() < 8_388_608.0 {
        let t = c as i32;
        let i = t - ((t as f32) > c) as i32;
        (i as i64, c - i as f32)
    } else {
        // c − floor(c): 0, or NaN for ±∞ and NaN.
        (c as i64, if c.is_finite() { 0.0 } else { f32::NAN })
    };
    // The second texel is the first's neighbour (not floor(c + 1), which f32 rounding may put
    // two texels on for c just below an integer).
    (
        [
            wrap_index(i, size, mode),
            wrap_index(i.saturating_add(1), size, mode),
        ],
        f,
    )
}

/// Bilinear lookup, linear RGB. `uv` in glTF convention (origin top-left, texel centres at
/// (i + 0.5) / size). Each tap is one bounds check on its four bytes, and the blends run on
/// SIMD lanes (`Vec3A`, the same arithmetic per channel as `Vec3`): together a quarter of
/// the lookup's time.
pub fn texture_lookup(texture: &Texture, uv: Vec2) -> Vec3 {
    let (w, h) = texture.image.dimensions();
    let (columns, fx) = bilinear_axis(uv.x * w as f32 - 0.5, w, texture.wrap_s);
    let (rows, fy) = bilinear_axis(uv.y * h as f32 - 0.5, h, texture.wrap_t);
    let (decode, rgba) = (srgb8_table(), texture.image.as_raw());
    let texel = |column: u32, row: u32| {
        let i = 4 * (row as usize * w as usize + column as usize);
        let [r, g, b, _]: [u8; 4] = rgba[i..i + 4].try_into().expect("four bytes");
        Vec3A::new(decode[r as usize], decode[g as usize], decode[b as usize])
    };
    let top = texel(columns[0], rows[0]).lerp(texel(columns[1], rows[0]), fx);
    let bottom = texel(columns[0], rows[1]).lerp(texel(columns[1], rows[1]), fx);
    top.lerp(bottom, fy).into()
}

/// The quantity on triangle `t` at barycentric coordinates `b` (weights of its three vertices).
pub fn quantity(scene: &Scene, t: u32, b: Vec3, what: Quantity) -> Vec3 {
    quantity_with(scene, t, b, what, |texture, uv| {
        texture_lookup(&scene.textures[texture.0 as usize], uv)
    })
}

/// [`quantity`] with another base colour lookup (`lookup(texture, uv)`, linear RGB), such as a
/// prefiltered one.
pub fn quantity_with(
    scene: &Scene,
    t: u32,
    b: Vec3,
    quantity: Quantity,
    lookup: impl Fn(TextureId, Vec2) -> Vec3,
) -> Vec3 {
    Surface::of(scene, t).quantity_with(b, quantity, lookup)
}

/// What the quantity needs of one triangle, gathered once for the many points a raster asks
/// about.
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    illuminance: [Vec3; 3],
    uv: [Vec2; 3],
    base_color_factor: Vec3,
    texture: Option<TextureId>,
}

impl Surface {
    pub fn of(scene: &Scene, t: u32) -> Surface {
        let triangle = &scene.triangles[t as usize];
        let vertices = triangle.vertices.map(|v| v as usize);
        let material = &scene.materials[triangle.material.0 as usize];
        Surface {
            illuminance: vertices.map(|v| scene.vertices.illuminance[v]),
            uv: vertices.map(|v| scene.vertices.uv[v]),
            base_color_factor: material.base_color_factor.truncate(),
            texture: material.base_color_texture.map(|t| t.texture),
        }
    }

    /// [`quantity_with`] on this triangle.
    #[inline]
    pub fn quantity_with(
        &self,
        b: Vec3,
        quantity: Quantity,
        lookup: impl Fn(TextureId, Vec2) -> Vec3,
    ) -> Vec3 {
        let [e0, e1, e2] = self.illuminance;
        let illuminance = e0 * b.x + e1 * b.y + e2 * b.z;
        match quantity {
            Quantity::Illuminance => illuminance,
            Quantity::Luminance => {
                let mut rho = self.base_color_factor;
                if let Some(texture) = self.texture {
                    let [uv0, uv1, uv2] = self.uv;
                    rho *= lookup(texture, uv0 * b.x + uv1 * b.y + uv2 * b.z);
                }
                illuminance * rho / std::f32::consts::PI
            }
        }
    }
}

/// `count` area-uniform points of the surface as (triangle, barycentric weights), from a
/// SplitMix64 generator seeded with `seed`: per point one draw picks the triangle by cumulative
/// area, two more the barycentrics (reflected into the triangle). Deterministic.
pub fn area_uniform_points(scene: &Scene, count: usize, seed: u64) -> Vec<(u32, Vec3)> {
    let mut cumulative = Vec::with_capacity(scene.triangles.len());
    let mut total = 0.0f64;
    for t in &scene.triangles {
        total += scene.triangle_area(t);
        cumulative.push(total);
    }
    let mut rng = SplitMix(seed);
    (0..count)
        .map(|_| {
            let target = rng.unit() * total;
            let t = cumulative
                .partition_point(|&c| c < target)
                .min(scene.triangles.len() - 1);
            let (mut r1, mut r2) = (rng.unit(), rng.unit());
            if r1 + r2 > 1.0 {
                (r1, r2) = (1.0 - r1, 1.0 - r2);
            }
            (
                t as u32,
                Vec3::new((1.0 - r1 - r2) as f32, r1 as f32, r2 as f32),
            )
        })
        .collect()
}

/// `count` stratified area-uniform points of triangles, deterministic for a seed. Point i takes
/// the jittered stratum [i, i + 1) / count of the cumulative area, which picks its triangle and
/// a fraction f along it, and the base-2 radical inverse of i (shifted by one random offset) as
/// a second coordinate g; consecutive points in a triangle then form a jittered Hammersley set of
/// the unit square, mapped area-uniformly and continuously onto the triangle (weights 1 − √f,
/// √f (1 − g), √f g). Every triangle gets its share of points to within one, spread evenly over
/// it, and the points of consecutive triangles are consecutive, so each point can be made on its
/// own ([`StratifiedPoints::point`]) and a run of triangles knows its points
/// ([`StratifiedPoints::of_triangles`]).
pub struct StratifiedPoints {
    /// Running sums of the triangles' areas.
    cumulative: Vec<f64>,
    count: usize,
    seed: u64,
    shift: f64,
}

impl StratifiedPoints {
    pub fn new(areas: impl IntoIterator<Item = f64>, count: usize, seed: u64) -> Self {
        let mut total = 0.0f64;
        let cumulative = areas
            .into_iter()
            .map(|a| {
                total += a;
                total
            })
            .collect();
        StratifiedPoints {
            cumulative,
            count,
            seed,
            shift: SplitMix(seed).unit(),
        }
    }

    /// Where point i falls on the cumulative area.
    fn target(&self, i: usize) -> f64 {
        let jitter = SplitMix(self.seed.wrapping_add((i as u64 + 1).wrapping_mul(GAMMA))).unit();
        let total = self.cumulative.last().copied().unwrap_or(0.0);
        (i as f64 + jitter) / self.count as f64 * total
    }

    /// Point i (below `count`): its triangle and barycentric weights.
    pub fn point(&self, i: usize) -> (u32, DVec3) {
        let target = self.target(i);
        let n = self.cumulative.len();
        let t = self.cumulative.partition_point(|&c| c <= target).min(n - 1);
        let below = if t == 0 { 0.0 } else { self.cumulative[t - 1] };
        let area = self.cumulative[t] - below;
        let f = if area > 0.0 {
            ((target - below) / area).clamp(0.0, 1.0)
        } else {
            0.5 // only when rounding put the target at the very end
        };
        let g = (radical_inverse_2(i as u64) + self.shift).fract();
        let r = f.sqrt();
        (t as u32, DVec3::new(1.0 - r, r * (1.0 - g), r * g))
    }

    /// The points whose triangles are `triangles` (consecutive indices).
    pub fn of_triangles(&self, triangles: std::ops::Range<usize>) -> std::ops::Range<usize> {
        // Point i lies in triangle t or later exactly when cumulative[t - 1] <= target(i), the
        // test `point` makes; targets grow with i, and target(i) is within [i, i + 1) strata.
        let first_at = |t: usize| -> usize {
            if t == 0 {
                return 0;
            }
            if t >= self.cumulative.len() {
                return self.count;
            }
            let bound = self.cumulative[t - 1];
            let total = self.cumulative[self.cumulative.len() - 1];
            let mut i = ((bound / total * self.count as f64).floor() as usize)
                .saturating_sub(1)
                .min(self.count);
            while i < self.count && self.target(i) < bound {
                i += 1;
            }
            i
        };
        first_at(triangles.start)..first_at(triangles.end)
    }
}

/// The base-2 radical inverse (van der Corput): the bits of `i` mirrored behind the point.
fn radical_inverse_2(i: u64) -> f64 {
    (i.reverse_bits() >> 11) as f64 / (1u64 << 53) as f64
}

const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// SplitMix64, for deterministic sampling.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GAMMA);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker(wrap_s: Wrap, wrap_t: Wrap) -> Texture {
        let image = image::RgbaImage::from_fn(2, 2, |x, y| {
            if (x + y) % 2 == 0 {
                image::Rgba([255, 255, 255, 255])
            } else {
                image::Rgba([0, 0, 0, 255])
            }
        });
        Texture {
            source_index: 0,
            image,
            wrap_s,
            wrap_t,
        }
    }

    #[test]
    fn bilinear_lookup_hits_texel_centres_and_wraps() {
        let t = checker(Wrap::Repeat, Wrap::ClampToEdge);
        assert_eq!(texture_lookup(&t, Vec2::new(0.25, 0.25)), Vec3::ONE);
        assert_eq!(texture_lookup(&t, Vec2::new(0.75, 0.25)), Vec3::ZERO);
        // Halfway between centres: the mean, in linear units.
        assert!((texture_lookup(&t, Vec2::new(0.5, 0.25)) - Vec3::splat(0.5)).length() < 1e-6);
        // Repeat in s: one period on is the same texel.
        assert_eq!(texture_lookup(&t, Vec2::new(1.25, 0.25)), Vec3::ONE);
        // Clamp in t: far below the image is the last row (y = 1: black at x = 0).
        assert_eq!(texture_lookup(&t, Vec2::new(0.25, 7.0)), Vec3::ZERO);
        let m = checker(Wrap::MirroredRepeat, Wrap::MirroredRepeat);
        assert_eq!(texture_lookup(&m, Vec2::new(1.25, 0.25)), Vec3::ZERO);
    }

    #[test]
    fn stratified_points_give_each_triangle_its_share_and_cover_it() {
        let areas = [1.0, 3.0, 0.5, 0.0, 2.5];
        let n = 70_000;
        let strata = StratifiedPoints::new(areas, n, 7);
        let points: Vec<(u32, DVec3)> = (0..n).map(|i| strata.point(i)).collect();
        let mut count = [0usize; 5];
        for &(t, b) in &points {
            count[t as usize] += 1;
            assert!(b.min_element() >= 0.0 && (b.element_sum() - 1.0).abs() < 1e-12);
        }
        for (c, a) in count.iter().zip(areas) {
            let share = a / 7.0 * n as f64;
            assert!((*c as f64 - share).abs() <= 1.0, "{c} points for {share}");
        }
        // Runs of triangles know their points.
        for (a, b) in [(0, 1), (1, 3), (3, 4), (2, 5), (0, 5), (4, 5)] {
            let inside: Vec<usize> = (0..n)
                .filter(|&i| (a..b).contains(&(points[i].0 as usize)))
                .collect();
            let range = strata.of_triangles(a..b);
            assert_eq!(range.clone().collect::<Vec<_>>(), inside, "{a}..{b}");
        }
        // Within a triangle: area-uniform, and evenly spread — each of the four sub-triangles
        // cut at the edge midpoints (a quarter of the area each) gets a quarter of the points.
        let mut quarters = [0usize; 4];
        for &(_, b) in points.iter().filter(|(t, _)| *t == 1) {
            let q = if b.x > 0.5 {
                0
            } else if b.y > 0.5 {
                1
            } else if b.z > 0.5 {
                2
            } else {
                3
            };
            quarters[q] += 1;
        }
        for q in quarters {
            assert!((q as f64 - 7_500.0).abs() < 75.0, "{quarters:?}");
        }
    }

    #[test]
    fn floor_is_the_standard_librarys() {
        for c in [
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999_8,
            -2.999_999_8,
            -1e-30,
            1e-30,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            1e20,
            -1e20,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ] {
            assert_eq!(floor(c), c.floor(), "{c}");
        }
        assert_eq!(floor(f32::NAN) as i64, f32::NAN.floor() as i64);
    }

    #[test]
    fn wrap_is_rem_euclid() {
        for size in [1u32, 3, 4, 256] {
            for c in [
                -1000.5f32, -257.0, -4.5, -1.0, -0.25, 0.0, 0.5, 3.0, 255.9, 256.0, 1e4,
            ] {
                let n = size as i64;
                let i = c.floor() as i64;
                assert_eq!(wrap(c, size, Wrap::Repeat) as i64, i.rem_euclid(n));
                let m = i.rem_euclid(2 * n);
                let mirrored = if m < n { m } else { 2 * n - 1 - m };
                assert_eq!(wrap(c, size, Wrap::MirroredRepeat) as i64, mirrored);
            }
        }
    }

    #[test]
    fn srgb_round_trip() {
        for i in [0u8, 1, 50, 128, 200, 255] {
            assert!((linear_to_srgb(srgb8_to_linear(i)) * 255.0 - i as f32).abs() < 1e-3);
        }
    }
}
