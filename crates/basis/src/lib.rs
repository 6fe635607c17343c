//! KTX2 files for lumatlas's atlases: an 8-bit RGB image and the mip levels lumatlas computed
//! for it (chart-aware, so the encoder must not make its own), encoded by the reference Basis
//! Universal encoder (through the `basis-universal` crate) as ETC1S or UASTC, and wrapped in a
//! KTX 2.0 container as glTF's `KHR_texture_basisu` asks.
//!
//! The encoder's `init` and `process` are `unsafe` because the C++ library does not validate
//! its parameters; [`encode`] validates them first (level sides, byte lengths, the chain's
//! shape), so this crate, beside lumatlas-xatlas, holds lumatlas's unsafe code.
//!
//! The encoder only returns a `.basis` file; [`ktx2`] re-wraps it (the `.basis` slices become
//! the KTX2 levels; for ETC1S its codebooks and tables become the BasisLZ global data).

mod ktx2;

use basis_universal::{BasisTextureFormat, ColorSpace, Compressor, CompressorParams};

/// The Basis Universal codec.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Codec {
    /// Block-compressed with a shared codebook (BasisLZ supercompression): ~0.75 bit a texel,
    /// transcodes to ETC1, BC7, ASTC…; visibly lossy.
    Etc1s,
    /// UASTC 4×4 (a subset of ASTC and BC7), Zstandard supercompressed: ~5 bits a texel,
    /// near-lossless.
    Uastc,
}

/// How the texel values are to be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transfer {
    /// sRGB-encoded colour (BT.709 primaries): a base colour texture.
    Srgb,
    /// Linear data (primaries unspecified): a lightmap.
    Linear,
}

/// One mip level: `width × height` RGB texels, rows top to bottom, 3 bytes each.
#[derive(Clone, Copy, Debug)]
pub struct Level<'a> {
    pub width: u32,
    pub height: u32,
    pub rgb: &'a [u8],
}

/// Why a chain could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    #[error("no levels to encode")]
    Empty,
    #[error("level {level} is {got_w}x{got_h}, but a mip chain from {width}x{height} has {want_w}x{want_h} there")]
    LevelSize {
        level: usize,
        width: u32,
        height: u32,
        got_w: u32,
        got_h: u32,
        want_w: u32,
        want_h: u32,
    },
    #[error("level {level} holds {got} bytes, {width}x{height} RGB needs {want}")]
    Bytes {
        level: usize,
        width: u32,
        height: u32,
        got: usize,
        want: usize,
    },
    #[error("level 0 is {0}x{1}; KTX2 files of lumatlas have sides of 1 to 16384 texels")]
    Side(u32, u32),
    #[error("{levels} levels given, a {width}x{height} chain has at most {max}")]
    TooManyLevels {
        levels: usize,
        width: u32,
        height: u32,
        max: usize,
    },
    #[error("the Basis Universal encoder failed: {0}")]
    Encoder(String),
    #[error("the encoder's .basis output is not what this crate can re-wrap: {0}")]
    Container(String),
}

/// The UASTC pack level: 1, "faster". Measured on the room's six atlases (five of 2048²;
/// `lumatlas bake samples/room.glb -o OUT --texture-format ktx2-uastc`, PSNR as transcoded to
/// BC7 against the PNG's 57.73 dB; one atlas's encoding time alone in brackets, 2048², 2 cores):
/// level 0 53.36 dB (2.5 s), level 1 53.95 dB (7.2 s), level 2, the encoder's default,
/// 54.35 dB (27.8 s). Level 1 keeps most of level 2's quality at a quarter of its time.
pub const UASTC_LEVEL: u32 = 1;

/// The largest side [`encode`] takes (the KTX2 reader of lumatlas refuses larger ones too).
pub const MAX_SIDE: u32 = 16384;

/// The levels of a full mip chain from `width × height` to 1 × 1.
pub fn full_chain_levels(width: u32, height: u32) -> usize {
    32 - width.max(height).max(1).leading_zeros() as usize
}

/// Encodes `levels` (level 0 first, each half the one before, rounded down, at least 1) as a
/// KTX2 file of `codec`, with `threads` encoder threads (the caller's included).
pub fn encode(
    levels: &[Level],
    codec: Codec,
    transfer: Transfer,
    threads: u32,
) -> Result<Vec<u8>, EncodeError> {
    check(levels)?;
    let mut params = CompressorParams::new();
    match codec {
        Codec::Etc1s => {
            params.set_basis_format(BasisTextureFormat::ETC1S);
            params.set_etc1s_quality_level(basis_universal::ETC1S_QUALITY_DEFAULT);
        }
        Codec::Uastc => {
            params.set_basis_format(BasisTextureFormat::UASTC4x4);
            // SAFETY: `params.0` is the live parameter object `params` owns; the flags are the
            // level alone (the crate's own setter ORs it into the default level).
            unsafe {
                basis_universal_sys::compressor_params_set_pack_uastc_flags(
                    params.0,
                    UASTC_LEVEL as i32,
                );
            }
        }
    }
    params.set_color_space(match transfer {
        Transfer::Srgb => ColorSpace::Srgb,
        Transfer::Linear => ColorSpace::Linear,
    });
    // The levels are the caller's (chart-aware): the encoder must not filter its own.
    params.set_generate_mipmaps(false);
    // Level 0 is the source image; the encoder's "mipmap" list starts at level 1.
    params
        .source_image_mut(0)
        .init(levels[0].rgb, levels[0].width, levels[0].height, 3);
    for (k, level) in levels.iter().enumerate().skip(1) {
        params.source_mipmap_image_mut(0, (k - 1) as u32).init(
            level.rgb,
            level.width,
            level.height,
            3,
        );
    }
    let mut compressor = Compressor::new(threads.max(1));
    // SAFETY: `check` has validated what the C++ encoder trusts: one 2D image of sides 1 to
    // MAX_SIDE, every level's byte length equal to its width × height × 3 (the `init` calls
    // above copied exactly those bytes), and mip levels of the sizes the encoder expects
    // (each half the one before); the parameters set are the crate's own enum values.
    let processed = unsafe {
        if !compressor.init(&params) {
            return Err(EncodeError::Encoder("init refused the parameters".into()));
        }
        compressor.process()
    };
    processed.map_err(|e| EncodeError::Encoder(format!("{e:?}")))?;
    let basis = compressor.basis_file();
    ktx2::from_basis(basis, transfer, codec).map_err(EncodeError::Container)
}

/// What [`encode`] promises the C++ encoder.
fn check(levels: &[Level]) -> Result<(), EncodeError> {
    let first = levels.first().ok_or(EncodeError::Empty)?;
    let (width, height) = (first.width, first.height);
    if !(1..=MAX_SIDE).contains(&width) || !(1..=MAX_SIDE).contains(&height) {
        return Err(EncodeError::Side(width, height));
    }
    let max = full_chain_levels(width, height);
    if levels.len() > max {
        return Err(EncodeError::TooManyLevels {
            levels: levels.len(),
            width,
            height,
            max,
        });
    }
    for (k, level) in levels.iter().enumerate() {
        let (want_w, want_h) = ((width >> k).max(1), (height >> k).max(1));
        if (level.width, level.height) != (want_w, want_h) {
            return Err(EncodeError::LevelSize {
                level: k,
                width,
                height,
                got_w: level.width,
                got_h: level.height,
                want_w,
                want_h,
            });
        }
        let want = level.width as usize * level.height as usize * 3;
        if level.rgb.len() != want {
            return Err(EncodeError::Bytes {
                level: k,
                width: level.width,
                height: level.height,
                got: level.rgb.len(),
                want,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(w: u32, h: u32) -> Vec<Vec<u8>> {
        (0..full_chain_levels(w, h))
            .map(|k| {
                let (lw, lh) = ((w >> k).max(1), (h >> k).max(1));
                (0..lw * lh * 3).map(|i| (i * 7 % 251) as u8).collect()
            })
            .collect()
    }

    fn levels(w: u32, h: u32, data: &[Vec<u8>]) -> Vec<Level<'_>> {
        data.iter()
            .enumerate()
            .map(|(k, rgb)| Level {
                width: (w >> k).max(1),
                height: (h >> k).max(1),
                rgb,
            })
            .collect()
    }

    #[test]
    fn both_codecs_write_a_ktx2_file_with_every_level() {
        let data = chain(64, 32);
        for codec in [Codec::Etc1s, Codec::Uastc] {
            let file = encode(&levels(64, 32, &data), codec, Transfer::Srgb, 1).unwrap();
            assert_eq!(&file[..12], &ktx2::IDENTIFIER);
            let word = |o: usize| u32::from_le_bytes(file[o..o + 4].try_into().unwrap());
            assert_eq!((word(20), word(24)), (64, 32));
            assert_eq!(word(40), 7, "levels");
            let scheme = if codec == Codec::Etc1s { 1 } else { 2 };
            assert_eq!(word(44), scheme, "supercompression");
        }
    }

    #[test]
    fn a_wrong_chain_is_refused_before_the_encoder() {
        let data = chain(64, 32);
        let mut bad = levels(64, 32, &data);
        bad[2].width = 17;
        assert!(matches!(
            encode(&bad, Codec::Uastc, Transfer::Srgb, 1),
            Err(EncodeError::LevelSize { level: 2, .. })
        ));
        let mut short = levels(64, 32, &data);
        short[1].rgb = &data[1][..10];
        assert!(matches!(
            encode(&short, Codec::Uastc, Transfer::Srgb, 1),
            Err(EncodeError::Bytes { level: 1, .. })
        ));
        assert!(matches!(
            encode(&[], Codec::Etc1s, Transfer::Srgb, 1),
            Err(EncodeError::Empty)
        ));
    }
}
