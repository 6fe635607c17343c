//! The atlases as GPUs hold them (stage 5's output for `--texture-format ktx2-*`): the KTX2
//! file of an atlas (its chart-aware mip chain to 1 × 1, Basis Universal encoded), the texels
//! a viewer transcodes it to (BC7, decoded back, for the error meter), and the GPU memory of
//! atlases as RGBA8 and as shipped.

use lumatlas_basis::{Codec, Level, Transfer};

use crate::raster::AtlasImage;
use crate::tonemap::ToneMap;

/// One atlas as a KTX2 file.
pub struct Ktx2Atlas {
    /// The file.
    pub file: Vec<u8>,
    /// Its levels 0..=`measured` transcoded to BC7 and decoded to 8-bit texels, as a viewer
    /// on a desktop GPU shows them.
    pub transcoded: Vec<image::RgbImage>,
}

/// What the KTX2 atlases are transcoded to, for the meter and the GPU memory as shipped: BC7,
/// which three.js's KTX2Loader picks for both codecs on desktop GPUs (measured in Chromium).
pub const TRANSCODE_TARGET: &str = "bc7";

/// The levels of the meter's transcoded images: level 0 and the mip levels it measures.
pub const TRANSCODED_LEVELS: usize = 1 + crate::metrics::MIP_LEVELS_MEASURED;

/// Encodes an atlas, whose level 0 `display` shows (the PNG's texels), with its chart-aware
/// chain to 1 × 1 (tone-mapped alike) as KTX2 of `codec`, and transcodes it back.
pub fn encode(
    image: &AtlasImage,
    display: &image::RgbImage,
    tonemap: &ToneMap,
    codec: Codec,
) -> Result<Ktx2Atlas, String> {
    let (w, h) = (image.width, image.height);
    // KHR_texture_basisu: level 0's sides are multiples of 4 (the atlases are powers of two).
    if w % 4 != 0 || h % 4 != 0 {
        return Err(format!(
            "{w}x{h} texels: KHR_texture_basisu needs sides that are multiples of 4"
        ));
    }
    let count = lumatlas_basis::full_chain_levels(w, h);
    let shown = crate::tonemap::Tabulated::new(tonemap);
    let levels: Vec<image::RgbImage> =
        crate::atlas_mips::chain(image, |v| shown.display(v), count - 1)
            .iter()
            .map(|level| level.rgb8())
            .collect();
    let chain: Vec<Level> = std::iter::once(display)
        .chain(&levels)
        .map(|l| Level {
            width: l.width(),
            height: l.height(),
            rgb: l.as_raw(),
        })
        .collect();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get() as u32);
    let file = lumatlas_basis::encode(&chain, codec, Transfer::Srgb, threads)
        .map_err(|e| e.to_string())?;
    let transcoded = transcode_bc7(&file, TRANSCODED_LEVELS)?;
    Ok(Ktx2Atlas { file, transcoded })
}

/// Levels 0..`levels` (those the file has) of a KTX2 file, transcoded to BC7 as three.js's
/// KTX2Loader does where the GPU has BPTC, and decoded to RGB.
pub fn transcode_bc7(file: &[u8], levels: usize) -> Result<Vec<image::RgbImage>, String> {
    let tex = basisu::Transcoder::new(file).map_err(|e| format!("transcoder: {e:?}"))?;
    (0..tex.level_count().min(levels as u32))
        .map(|level| {
            let info = tex
                .image_level_info(level)
                .map_err(|e| format!("level {level}: {e:?}"))?;
            let blocks = tex
                .transcode(
                    level,
                    basisu::TargetFormat::Bc7Rgba,
                    basisu::DecodeFlags::NONE,
                )
                .map_err(|e| format!("level {level}: {e:?}"))?;
            let (w, h) = (info.width as usize, info.height as usize);
            let mut texels = vec![0u32; w.div_ceil(4) * 4 * h.div_ceil(4) * 4];
            texture2ddecoder::decode_bc7(&blocks, w, h, &mut texels)
                .map_err(|e| format!("BC7 of level {level}: {e}"))?;
            // texture2ddecoder packs a texel as little-endian B, G, R, A.
            let rgb = texels[..w * h]
                .iter()
                .flat_map(|t| {
                    let [b, g, r, _] = t.to_le_bytes();
                    [r, g, b]
                })
                .collect();
            Ok(image::RgbImage::from_raw(w as u32, h as u32, rgb).expect("3 bytes a texel"))
        })
        .collect()
}

/// The GPU memory of the atlases (report.json `gpu_memory`), bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct GpuMemory {
    /// The texture format written (`png`, `ktx2-uastc`, `ktx2-etc1s`).
    pub format: crate::settings::TextureFormat,
    /// Every atlas with its full mip chain as RGBA8 (4 bytes a texel): what a viewer holds of
    /// a PNG atlas once it has built its mipmaps.
    pub rgba8_bytes: u64,
    /// As shipped: RGBA8 for PNG; for KTX2, BC7 blocks (16 bytes per 4 × 4 texels, a level
    /// under 4 texels a side still takes one block), what three.js transcodes both codecs to
    /// on desktop GPUs.
    pub shipped_bytes: u64,
    /// The GPU format of `shipped_bytes`: `rgba8` or `bc7`.
    pub shipped_as: &'static str,
    /// The atlas files of that format on disk (the PNGs, or the KTX2 files).
    pub file_bytes: u64,
}

impl GpuMemory {
    /// No atlases yet, of `format`.
    pub fn new(format: crate::settings::TextureFormat) -> GpuMemory {
        GpuMemory {
            format,
            rgba8_bytes: 0,
            shipped_bytes: 0,
            shipped_as: match format.codec() {
                Some(_) => TRANSCODE_TARGET,
                None => "rgba8",
            },
            file_bytes: 0,
        }
    }

    /// Adds an atlas of `width × height` whose file takes `file_bytes`.
    pub fn add(&mut self, (width, height): (u32, u32), file_bytes: u64) {
        let ktx2 = self.format.codec().is_some();
        for k in 0..lumatlas_basis::full_chain_levels(width, height) {
            let (w, h) = ((width >> k).max(1) as u64, (height >> k).max(1) as u64);
            self.rgba8_bytes += 4 * w * h;
            self.shipped_bytes += match ktx2 {
                true => 16 * w.div_ceil(4) * h.div_ceil(4),
                false => 4 * w * h,
            };
        }
        self.file_bytes += file_bytes;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::NO_CHART;
    use glam::Vec3;

    /// A 64² atlas of two charts, encoded in both codecs and transcoded back: every level is
    /// there, and level 0 comes back near the PNG's texels (UASTC within a few levels).
    #[test]
    fn a_ktx2_atlas_transcodes_back_near_its_png() {
        let n = 64usize;
        let mut image = AtlasImage {
            width: n as u32,
            height: n as u32,
            linear: vec![Vec3::ZERO; n * n],
            covered: vec![false; n * n],
            chart: vec![NO_CHART; n * n],
        };
        for y in 4..60 {
            for x in 4..60 {
                let i = y * n + x;
                image.covered[i] = true;
                image.chart[i] = (x >= 32) as u32;
                image.linear[i] = Vec3::new(x as f32, y as f32, 30.0) * 2.0;
            }
        }
        let tonemap = ToneMap {
            operator: crate::tonemap::Operator::Linear,
            quantity: crate::shading::Quantity::Luminance,
            white: 255.0,
            log_average: None,
        };
        let display = crate::raster::display_rgb8(&image, &tonemap);
        for (codec, bound) in [(Codec::Uastc, 3.0), (Codec::Etc1s, 12.0)] {
            let atlas = encode(&image, &display, &tonemap, codec).unwrap();
            assert_eq!(atlas.transcoded.len(), TRANSCODED_LEVELS);
            assert_eq!(atlas.transcoded[2].dimensions(), (16, 16));
            let rmse = (display.as_raw().iter())
                .zip(atlas.transcoded[0].as_raw())
                .map(|(&a, &b)| (a as f64 - b as f64).powi(2))
                .sum::<f64>()
                / display.as_raw().len() as f64;
            assert!(rmse.sqrt() < bound, "{codec:?}: rmse {}", rmse.sqrt());
        }
    }

    #[test]
    fn bc7_is_a_quarter_of_rgba8_but_for_the_smallest_levels() {
        let mut memory = GpuMemory::new(crate::settings::TextureFormat::Ktx2Uastc);
        memory.add((2048, 2048), 1000);
        // 2048² to 1²: 12 levels; RGBA8 4/3 of 16 MiB, BC7 one byte a texel but for levels
        // 2², 1² (a block each).
        assert_eq!(memory.rgba8_bytes, 22_369_620);
        assert_eq!(memory.shipped_bytes, 5_592_432);
        assert_eq!(memory.shipped_as, "bc7");
    }
}
