//! The global tone-mapping operator, computed once per scene before stage 2.
//!
//! Statistics are taken "over surface area": at [`STATISTIC_SAMPLES`] area-uniform points of the
//! surface (fixed seed), where the quantity is computed exactly (see [`crate::shading`]).

use std::sync::OnceLock;

use glam::Vec3;

use crate::scene::Scene;
use crate::shading::{linear_to_srgb, luma, quantity, srgb_to_linear, Quantity};

/// Area-uniform points for the statistics.
pub const STATISTIC_SAMPLES: usize = 100_000;
/// `--white auto`: this fraction of the surface is at or below white.
pub const AUTO_WHITE_PERCENTILE: f64 = 0.99;
/// Reinhard's key value a.
pub const REINHARD_KEY: f32 = 0.18;
/// Keeps the logarithm finite in the log-average (in the quantity's units).
const LOG_DELTA: f32 = 1e-4;

/// `--tonemap`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Operator {
    /// display = clamp(Q / white, 0, 1), then sRGB-encoded.
    #[default]
    Linear,
    /// Reinhard et al. 2002, global: log-average key, a = 0.18, white point.
    Reinhard,
}

/// `--white`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum White {
    /// A high percentile of the quantity over surface area ([`AUTO_WHITE_PERCENTILE`]).
    #[default]
    Auto,
    /// In the quantity's units (cd/m² or lux).
    Value(f32),
}

/// Options of the tone-mapping step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TonemapSettings {
    /// Default: linear.
    pub operator: Operator,
    /// Default: auto.
    pub white: White,
}

/// The scene's tone map.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ToneMap {
    pub operator: Operator,
    pub quantity: Quantity,
    /// The quantity that maps to display white, in its units (luminance of the white point for
    /// Reinhard).
    pub white: f32,
    /// Reinhard: the log-average luminance of the scene; linear: absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_average: Option<f32>,
}

impl ToneMap {
    /// Linear quantity to display values: sRGB-encoded, 0–255 per channel (not rounded).
    pub fn display(&self, q: Vec3) -> Vec3 {
        self.tone(q).map(linear_to_srgb) * 255.0
    }

    /// The operator alone: linear quantity to linear display values in [0, 1] (before the sRGB
    /// curve of [`ToneMap::display`]).
    #[inline]
    pub fn tone(&self, q: Vec3) -> Vec3 {
        let linear = match self.operator {
            Operator::Linear => q / self.white,
            Operator::Reinhard => {
                let lw = luma(q);
                if lw <= 0.0 {
                    Vec3::ZERO
                } else {
                    // In f64: l · (1 + l / w²) overflows f32 for luminances near its largest
                    // values (3.4·10³⁸ lux gave inf / inf, so black texels). In f64 it is finite
                    // for every finite f32 input, and so is the factor.
                    let scale = REINHARD_KEY as f64 / self.log_average.unwrap_or(1.0) as f64;
                    let l = lw as f64 * scale;
                    let white = self.white as f64 * scale;
                    let ld = l * (1.0 + l / (white * white)) / (1.0 + l);
                    q * (ld / lw as f64) as f32
                }
            }
        };
        linear.clamp(Vec3::ZERO, Vec3::ONE)
    }
}

impl ToneMap {
    /// The quantity a display value stands for: the inverse of [`ToneMap::display`] where it
    /// does not clip.
    pub fn linear_of(&self, display: Vec3) -> Vec3 {
        self.untone(
            (display / 255.0)
                .clamp(Vec3::ZERO, Vec3::ONE)
                .map(srgb_to_linear),
        )
    }

    /// The inverse of [`ToneMap::tone`] where it does not clip: linear display values in
    /// [0, 1] to the quantity.
    pub fn untone(&self, c: Vec3) -> Vec3 {
        match self.operator {
            Operator::Linear => c * self.white,
            Operator::Reinhard => {
                let ld = luma(c);
                if ld <= 0.0 {
                    return Vec3::ZERO;
                }
                // Solve ld = l (1 + l / w²) / (1 + l) for l: l²/w² + l (1 − ld) − ld = 0.
                let scale = REINHARD_KEY / self.log_average.unwrap_or(1.0);
                let w2 = (self.white * scale).powi(2);
                let (a, b) = (1.0 / w2, 1.0 - ld);
                let l = (-b + (b * b + 4.0 * a * ld).sqrt()) / (2.0 * a);
                c * (l / scale / ld)
            }
        }
    }
}

/// Computes the tone map of a scene.
pub fn compute(scene: &Scene, what: Quantity, settings: &TonemapSettings) -> ToneMap {
    // Area-uniform points: plain statistics over them are statistics over the surface area.
    let lumas: Vec<f32> =
        crate::shading::area_uniform_points(scene, STATISTIC_SAMPLES, 0x1ab5_ca1e)
            .into_iter()
            .map(|(t, b)| luma(quantity(scene, t, b, what)))
            .collect();
    let white = match settings.white {
        White::Value(v) => v,
        White::Auto => percentile(&lumas, AUTO_WHITE_PERCENTILE),
    }
    .max(f32::MIN_POSITIVE);
    let log_average = (settings.operator == Operator::Reinhard).then(|| {
        let sum: f64 = lumas.iter().map(|&l| ((LOG_DELTA + l) as f64).ln()).sum();
        (sum / lumas.len() as f64).exp() as f32
    });
    ToneMap {
        operator: settings.operator,
        quantity: what,
        white,
        log_average,
    }
}

/// The smallest value with at least `fraction` of the values at or below it.
fn percentile(values: &[f32], fraction: f64) -> f32 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f32::total_cmp);
    let target = fraction * sorted.len() as f64;
    let k = (0..sorted.len()).find(|&k| (k + 1) as f64 >= target);
    k.map_or(1.0, |k| sorted[k])
}

/// The tone map's display values through tables (stages 2 and 5 evaluate hundreds of millions): sRGB encoding and
/// decoding by linear interpolation in 4096 steps, within 0.005 display levels of the exact
/// curve.
pub struct Tabulated<'a> {
    tonemap: &'a ToneMap,
    encode: &'static Table,
    decode: &'static Table,
    /// Table steps per unit of the quantity, for the linear operator.
    linear_scale: Option<f32>,
}

const TABLE_STEPS: usize = 4096;

type Table = [f32; TABLE_STEPS + 1];

fn table(f: fn(f32) -> f32) -> Box<Table> {
    Box::new(std::array::from_fn(|i| f(i as f32 / TABLE_STEPS as f32)))
}

/// The table at `t` steps, clamped to the table.
#[inline]
fn interpolate(table: &Table, t: f32) -> f32 {
    let t = t.clamp(0.0, TABLE_STEPS as f32);
    let i = (t as i32).min(TABLE_STEPS as i32 - 1) as usize;
    table[i] + (table[i + 1] - table[i]) * (t - i as f32)
}

impl Tabulated<'_> {
    pub fn new(tonemap: &ToneMap) -> Tabulated<'_> {
        static ENCODE: OnceLock<Box<Table>> = OnceLock::new();
        static DECODE: OnceLock<Box<Table>> = OnceLock::new();
        Tabulated {
            tonemap,
            encode: ENCODE.get_or_init(|| table(linear_to_srgb)),
            decode: DECODE.get_or_init(|| table(srgb_to_linear)),
            linear_scale: (tonemap.operator == Operator::Linear)
                .then(|| TABLE_STEPS as f32 / tonemap.white),
        }
    }

    /// [`ToneMap::display`], tabulated.
    #[inline]
    pub fn display(&self, q: Vec3) -> Vec3 {
        let steps = match self.linear_scale {
            Some(scale) => q * scale,
            None => self.tonemap.tone(q) * TABLE_STEPS as f32,
        };
        steps.map(|t| interpolate(self.encode, t)) * 255.0
    }

    /// The display value of a grey quantity `q` (every channel `q`): one table lookup under the
    /// linear operator, where [`Tabulated::display`] makes three.
    #[inline]
    pub fn display_grey(&self, q: f32) -> f32 {
        match self.linear_scale {
            Some(scale) => interpolate(self.encode, q * scale) * 255.0,
            None => self.display(Vec3::splat(q)).x,
        }
    }

    /// [`ToneMap::linear_of`], tabulated.
    pub fn linear_of(&self, display: Vec3) -> Vec3 {
        let steps = display * (TABLE_STEPS as f32 / 255.0);
        self.tonemap
            .untone(steps.map(|t| interpolate(self.decode, t)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linear(white: f32) -> ToneMap {
        ToneMap {
            operator: Operator::Linear,
            quantity: Quantity::Luminance,
            white,
            log_average: None,
        }
    }

    #[test]
    fn linear_maps_white_to_255_and_clamps() {
        let t = linear(100.0);
        assert!(
            (t.display(Vec3::splat(100.0)) - Vec3::splat(255.0))
                .abs()
                .max_element()
                < 1e-3
        );
        assert!(
            (t.display(Vec3::splat(1000.0)) - Vec3::splat(255.0))
                .abs()
                .max_element()
                < 1e-3
        );
        assert_eq!(t.display(Vec3::ZERO), Vec3::ZERO);
        // 18 % grey is sRGB 118.
        assert!((t.display(Vec3::splat(18.0)).x - 117.9).abs() < 0.5);
    }

    #[test]
    fn reinhard_maps_its_white_point_to_white_and_the_key_to_a_third() {
        let t = ToneMap {
            operator: Operator::Reinhard,
            quantity: Quantity::Luminance,
            white: 1000.0,
            log_average: Some(10.0),
        };
        assert!((t.display(Vec3::splat(1000.0)).x - 255.0).abs() < 1e-3);
        // At the log-average, L = a = 0.18 and (with a far white) Ld ≈ 0.18 / 1.18.
        let far = ToneMap { white: 1e9, ..t };
        let expected = linear_to_srgb(0.18 / 1.18) * 255.0;
        assert!((far.display(Vec3::splat(10.0)).x - expected).abs() < 0.05);
    }

    #[test]
    fn linear_of_inverts_display() {
        let linear = linear(100.0);
        let reinhard = ToneMap {
            operator: Operator::Reinhard,
            quantity: Quantity::Luminance,
            white: 1000.0,
            log_average: Some(10.0),
        };
        for t in [linear, reinhard] {
            for q in [1.0f32, 10.0, 50.0, 99.0] {
                let back = t.linear_of(t.display(Vec3::splat(q)));
                assert!(
                    (back.x - q).abs() < 1e-3 * q,
                    "{:?}: {q} -> {}",
                    t.operator,
                    back.x
                );
            }
        }
    }

    #[test]
    fn percentile_counts_values() {
        let v = [1.0, 2.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0];
        assert_eq!(percentile(&v, 0.1), 1.0);
        assert_eq!(percentile(&v, 0.2), 2.0);
        assert_eq!(percentile(&v, 0.99), 3.0);
    }

    #[test]
    fn reinhard_is_finite_and_white_for_the_largest_finite_inputs() {
        // Luminance and log-average near f32's largest value: the display is finite, and white
        // at and above the white point, not the NaN (black once clamped and written) that
        // l · (1 + l / w²) in f32 gave.
        for (log_average, white) in [(1.0, 1000.0), (3.0e38, 3.3e38), (1e-30, 1.0)] {
            let tonemap = ToneMap {
                operator: Operator::Reinhard,
                quantity: crate::shading::Quantity::Illuminance,
                white,
                log_average: Some(log_average),
            };
            for q in [3.4e38, 1e38, 1e30] {
                let d = tonemap.display(Vec3::splat(q));
                assert!(d.is_finite(), "{q} ({log_average}, {white}): {d}");
                if q >= white {
                    assert!(d.min_element() > 254.9, "{q} ({log_average}, {white}): {d}");
                }
            }
        }
    }

    #[test]
    fn tabulated_display_is_within_a_hundredth_of_a_level() {
        let tonemap = ToneMap {
            operator: Operator::Linear,
            quantity: crate::shading::Quantity::Illuminance,
            white: 1000.0,
            log_average: None,
        };
        let display = Tabulated::new(&tonemap);
        for q in [0.0, 0.5, 3.0, 3.2, 10.0, 99.0, 500.0, 999.0, 1000.0, 1500.0] {
            let q = Vec3::splat(q);
            let d = (display.display(q) - tonemap.display(q))
                .abs()
                .max_element();
            assert!(d < 0.01, "{q}: {d}");
            let back = display.linear_of(tonemap.display(q));
            let exact = tonemap.linear_of(tonemap.display(q));
            assert!((back - exact).abs().max_element() <= 1e-4 * exact.x.max(1.0));
        }
    }
}
