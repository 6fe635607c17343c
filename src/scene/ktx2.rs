//! KHR_texture_basisu: decodes a KTX2 image (Basis Universal ETC1S/BasisLZ or UASTC, with or
//! without Zstandard supercompression) to RGBA8, mip level 0 only.
//!
//! Through the `basisu` crate (a pure-Rust port of Basis Universal 2.1's transcoder,
//! Apache-2.0; Zstandard through the pure-Rust `ruzstd`). A helper found it byte-identical to
//! the C++ 1.16 transcoder on 14 ETC1S / UASTC files, and that it aborts or panics on some
//! corrupt headers, which the checks below refuse first (≈ 25,000 corrupted copies then gave
//! errors only).
//!
//! Colour: the bytes come back as they were encoded. A base colour texture (KTX2 transfer
//! function sRGB) therefore holds sRGB-encoded values, just as a PNG does, and the caller
//! linearises them the way it does for PNG/JPEG. Nothing here converts.

use image::RgbaImage;

/// The largest width or height accepted, checked before anything is allocated: the
/// transcoder sizes its output from the header (`width * height * 4`), so a corrupt or hostile
/// header could otherwise ask for gigabytes. It matches lumatlas's largest atlas. Even so a
/// 16384² texture is 1 GiB of RGBA: a caller with a memory budget reads width and height
/// (little-endian u32s at bytes 20 and 24) and admits `w * h * 4` before calling this.
const MAX_SIDE: u32 = 16384;

/// KTX2 file identifier: `«KTX 20»\r\n\x1A\n`.
pub(super) const MAGIC: [u8; 12] = [
    0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
];

/// Width and height from the header, for the memory limit before anything is decoded.
pub(super) fn dimensions(bytes: &[u8]) -> Result<(u32, u32), String> {
    if bytes.len() < 80 || bytes[..12] != MAGIC {
        return Err("not a KTX2 file (no KTX2 identifier)".into());
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
    Ok((u32_at(20), u32_at(24)))
}

/// Decodes mip level 0 of a Basis Universal KTX2 image to RGBA8 (alpha 255 where the image
/// has no alpha). A 2D texture only: KHR_texture_basisu forbids arrays, cubemaps and 3D.
pub(super) fn decode(bytes: &[u8]) -> Result<RgbaImage, String> {
    if bytes.len() < 80 || bytes[..12] != MAGIC {
        return Err("not a KTX2 file (no KTX2 identifier)".into());
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
    let (width, height) = (u32_at(20), u32_at(24));
    let (depth, layers, faces) = (u32_at(28), u32_at(32), u32_at(36));
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(format!(
            "KTX2 size {width}x{height} is outside 1..={MAX_SIDE}"
        ));
    }
    if depth != 0 || layers > 1 || faces != 1 {
        return Err(format!(
            "KTX2 is not a 2D texture (depth {depth}, layers {layers}, faces {faces}); \
             KHR_texture_basisu allows only 2D"
        ));
    }

    // The transcoder finds a cut file only when it runs out of bytes mid-level, and then says
    // "target not yet implemented"; the level index (24 bytes a level from byte 80; level 0,
    // the largest, is stored last) tells it plainly first.
    let levels = u32_at(40).max(1) as usize;
    if levels > 16 || bytes.len() < 80 + 24 * levels {
        return Err("KTX2 is truncated (in its level index) or corrupt".into());
    }
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
    let zstd = u32_at(44) == 2;
    for l in 0..levels {
        let (offset, length) = (u64_at(80 + 24 * l), u64_at(88 + 24 * l));
        // basisu 0.1.0 allocates a Zstandard level's recorded uncompressed length up front
        // (`vec![0; n]`): a corrupt length is an allocation abort, not an Err. Cap it at
        // the largest a level of this size can be (16-byte blocks of 4x4 texels).
        let (lw, lh) = ((width >> l).max(1) as u64, (height >> l).max(1) as u64);
        if zstd && u64_at(96 + 24 * l) > lw.div_ceil(4) * lh.div_ceil(4) * 16 {
            return Err(format!("KTX2 mip level {l}: corrupt uncompressed length"));
        }
        if offset
            .checked_add(length)
            .is_none_or(|end| end > bytes.len() as u64)
        {
            return Err(format!(
                "KTX2 is truncated: mip level {l} needs bytes up to {}, the file has {}",
                offset.saturating_add(length),
                bytes.len()
            ));
        }
    }

    let tex = basisu::Transcoder::new(bytes)
        .map_err(|e| format!("not a Basis Universal KTX2 (ETC1S or UASTC), or corrupt: {e:?}"))?;
    if tex.is_video() {
        return Err("KTX2 is an ETC1S video; only still images are textures".into());
    }
    let info = tex
        .image_level_info(0)
        .map_err(|e| format!("KTX2 level 0: {e:?}"))?;
    let pixels = tex
        .transcode(0, basisu::TargetFormat::Rgba32, basisu::DecodeFlags::NONE)
        .map_err(|e| match e {
            basisu::Error::Truncated => "KTX2 is truncated".to_string(),
            basisu::Error::Unsupported { source, .. } => {
                format!("KTX2 payload {source:?} does not transcode to RGBA8 (HDR?)")
            }
            // A payload that fails mid-decode (corrupt) comes back as UnsupportedFeature.
            other => format!("KTX2 level 0 does not transcode (corrupt?): {other:?}"),
        })?;
    RgbaImage::from_raw(info.width, info.height, pixels)
        .ok_or_else(|| "KTX2 transcoder returned a buffer of the wrong size".to_string())
}
