//! The KTX2 container around the encoder's `.basis` file (Basis Universal 1.x `.basis`
//! layout): the `basis-universal` crate hands back nothing else.
//!
//! What goes where (KTX 2.0.4 spec, and KHR_texture_basisu):
//! - ETC1S: supercompressionScheme = BasisLZ (1). The `.basis` file's endpoint codebook,
//!   selector codebook and Huffman tables go, as they are, into the supercompression global
//!   data (sgd) after a 20-byte header and one 20-byte image descriptor per level; each level's
//!   slice bytes become that level's data (uncompressedByteLength 0).
//! - UASTC: no supercompression (0) or Zstandard (2), one level = that slice's 16-byte blocks.
//! - DFD: one basic block, colour model ETC1S (163) or UASTC (166), BT.709 + sRGB or
//!   unspecified primaries + linear transfer (the two pairs KHR_texture_basisu allows), 4x4
//!   texel blocks, bytesPlane0 sized (8 / 16) as spec 2.0.4 asks (0 gives a validator warning).
//! - Levels are written smallest first; for no supercompression each level starts on a
//!   16-byte boundary (lcm(16, 4)).
//!
//! Only what lumatlas writes: one 2D image (RGB, no alpha slices), any number of levels.
//! Checked with the Khronos validator (`ktx validate --gltf-basisu`, KTX-Software 5.0.0-rc2,
//! built from source: no registry packages it): 0 errors, 0 warnings for ETC1S and UASTC.

use crate::{Codec, Transfer};

fn rd(b: &[u8], o: usize, n: usize) -> u32 {
    let mut v = 0u32;
    for i in 0..n {
        v |= (b[o + i] as u32) << (8 * i);
    }
    v
}

#[derive(Debug, Clone)]
struct Slice {
    image_index: u32,
    level: u32,
    flags: u32,
    width: u32,
    height: u32,
    ofs: usize,
    size: usize,
}

#[derive(Debug)]
struct BasisFile {
    etc1s: bool,
    flags: u32,
    total_endpoints: u32,
    endpoints: (usize, usize),
    total_selectors: u32,
    selectors: (usize, usize),
    tables: (usize, usize),
    slices: Vec<Slice>,
}

fn parse_basis(b: &[u8]) -> Result<BasisFile, String> {
    if b.len() < 77 || rd(b, 0, 2) != (('B' as u32) << 8 | 's' as u32) {
        return Err("not a .basis file".into());
    }
    let header_size = rd(b, 4, 2) as usize;
    if header_size != 77 {
        return Err(format!("unexpected .basis header size {header_size}"));
    }
    let total_slices = rd(b, 14, 3) as usize;
    let tex_format = rd(b, 20, 1);
    let flags = rd(b, 21, 2);
    let tex_type = rd(b, 23, 1);
    if tex_type != 0 {
        return Err(format!(".basis texture type {tex_type} (only 2D)"));
    }
    let slice_ofs = rd(b, 65, 4) as usize;
    let mut slices = Vec::with_capacity(total_slices);
    for i in 0..total_slices {
        let o = slice_ofs + 23 * i;
        if o + 23 > b.len() {
            return Err("truncated slice descriptors".into());
        }
        let s = Slice {
            image_index: rd(b, o, 3),
            level: rd(b, o + 3, 1),
            flags: rd(b, o + 4, 1),
            width: rd(b, o + 5, 2),
            height: rd(b, o + 7, 2),
            ofs: rd(b, o + 13, 4) as usize,
            size: rd(b, o + 17, 4) as usize,
        };
        if s.ofs + s.size > b.len() {
            return Err("slice data out of range".into());
        }
        slices.push(s);
    }
    let range = |o: usize, n: usize| (o + n <= b.len()).then_some((o, n));
    let (endpoints, selectors, tables) = (
        range(rd(b, 41, 4) as usize, rd(b, 45, 3) as usize),
        range(rd(b, 50, 4) as usize, rd(b, 54, 3) as usize),
        range(rd(b, 57, 4) as usize, rd(b, 61, 4) as usize),
    );
    let (Some(endpoints), Some(selectors), Some(tables)) = (endpoints, selectors, tables) else {
        return Err("codebooks or tables out of range".into());
    };
    Ok(BasisFile {
        etc1s: tex_format == 0,
        flags,
        total_endpoints: rd(b, 39, 2),
        endpoints,
        total_selectors: rd(b, 48, 2),
        selectors,
        tables,
        slices,
    })
}

pub(crate) const IDENTIFIER: [u8; 12] = [
    0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
];

fn push32(v: &mut Vec<u8>, x: u32) {
    v.extend_from_slice(&x.to_le_bytes());
}
fn put32(v: &mut [u8], o: usize, x: u32) {
    v[o..o + 4].copy_from_slice(&x.to_le_bytes());
}
fn put64(v: &mut [u8], o: usize, x: u64) {
    v[o..o + 8].copy_from_slice(&x.to_le_bytes());
}
fn pad_to(v: &mut Vec<u8>, a: usize) {
    while !v.len().is_multiple_of(a) {
        v.push(0);
    }
}

/// The basic data format descriptor (one block, one sample), with its dfdTotalSize.
fn dfd(etc1s: bool, transfer: Transfer) -> Vec<u8> {
    let mut d = Vec::with_capacity(44);
    push32(&mut d, 44); // dfdTotalSize
    push32(&mut d, 0); // vendorId 0 (Khronos) | descriptorType 0 (basic)
    push32(&mut d, 2 | (40 << 16)); // versionNumber 2 | descriptorBlockSize 24 + 16
    let model: u32 = if etc1s { 163 } else { 166 };
    // KHR_texture_basisu allows BT.709 primaries with the sRGB transfer, or unspecified
    // primaries with the linear one, nothing else (ktx validate --gltf-basisu checks it).
    let (primaries, transfer): (u32, u32) = match transfer {
        Transfer::Srgb => (1, 2),
        Transfer::Linear => (0, 1),
    };
    push32(&mut d, model | (primaries << 8) | (transfer << 16)); // flags 0 (straight alpha)
    push32(&mut d, 3 | (3 << 8)); // texelBlockDimension 4x4x1x1 (stored minus one)
    push32(&mut d, if etc1s { 8 } else { 16 }); // bytesPlane0 (sized), planes 1..3
    push32(&mut d, 0); // bytesPlane4..7
                       // sample 0: bitOffset 0, bitLength (minus one) 63 / 127, channelType ETC1S_RGB / UASTC_RGB (0)
    push32(&mut d, if etc1s { 63 << 16 } else { 127 << 16 });
    push32(&mut d, 0); // samplePosition0..3
    push32(&mut d, 0); // sampleLower
    push32(&mut d, u32::MAX); // sampleUpper
    d
}

fn kvd(pairs: &[(&str, &str)]) -> Vec<u8> {
    let mut sorted: Vec<_> = pairs.to_vec();
    sorted.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut v = Vec::new();
    for (k, val) in sorted {
        let len = k.len() + 1 + val.len() + 1;
        push32(&mut v, len as u32);
        v.extend_from_slice(k.as_bytes());
        v.push(0);
        v.extend_from_slice(val.as_bytes());
        v.push(0);
        pad_to(&mut v, 4);
    }
    v
}

/// What lumatlas writes in the KTX2 key/value data.
const WRITER: &str = concat!(
    "lumatlas-basis ",
    env!("CARGO_PKG_VERSION"),
    " / basis-universal-rs 0.3.1 (Basis Universal 1.16)"
);

/// Wraps a one-image `.basis` file of `codec` as a KTX2 file: ETC1S with BasisLZ, UASTC with
/// Zstandard.
pub(crate) fn from_basis(
    basis: &[u8],
    transfer: Transfer,
    codec: Codec,
) -> Result<Vec<u8>, String> {
    let bf = parse_basis(basis)?;
    if bf.flags & 4 != 0 || bf.slices.iter().any(|s| s.flags & 1 != 0) {
        return Err("alpha slices (lumatlas writes RGB only)".into());
    }
    if bf.slices.iter().any(|s| s.image_index != 0) {
        return Err("more than one image".into());
    }
    let mut slices = bf.slices.clone();
    slices.sort_by_key(|s| s.level);
    for (i, s) in slices.iter().enumerate() {
        if s.level as usize != i {
            return Err("levels missing or repeated".into());
        }
    }
    let n = slices.len();
    let (w, h) = (slices[0].width, slices[0].height);
    if bf.etc1s != (codec == Codec::Etc1s) {
        return Err(format!(
            "asked for {codec:?}, the encoder wrote the other codec"
        ));
    }
    // BasisLZ (1) for ETC1S; Zstandard (2) for UASTC.
    let scheme: u32 = if bf.etc1s { 1 } else { 2 };

    // Level payloads (raw and as stored).
    let raw: Vec<&[u8]> = slices
        .iter()
        .map(|s| &basis[s.ofs..s.ofs + s.size])
        .collect();
    let stored: Vec<Vec<u8>> = raw
        .iter()
        .map(|r| {
            if scheme == 2 {
                ruzstd::encoding::compress_to_vec(*r, ruzstd::encoding::CompressionLevel::Fastest)
            } else {
                r.to_vec()
            }
        })
        .collect();

    let mut f = vec![0u8; 80 + 24 * n];
    f[..12].copy_from_slice(&IDENTIFIER);
    put32(&mut f, 12, 0); // vkFormat UNDEFINED
    put32(&mut f, 16, 1); // typeSize
    put32(&mut f, 20, w);
    put32(&mut f, 24, h);
    put32(&mut f, 28, 0); // depth
    put32(&mut f, 32, 0); // layers
    put32(&mut f, 36, 1); // faces
    put32(&mut f, 40, n as u32);
    put32(&mut f, 44, scheme);

    let d = dfd(bf.etc1s, transfer);
    let at = f.len() as u32;
    put32(&mut f, 48, at);
    put32(&mut f, 52, d.len() as u32);
    f.extend_from_slice(&d);

    let k = kvd(&[("KTXwriter", WRITER)]);
    let at = f.len() as u32;
    put32(&mut f, 56, at);
    put32(&mut f, 60, k.len() as u32);
    f.extend_from_slice(&k);

    if bf.etc1s {
        pad_to(&mut f, 8);
        let mut sgd = Vec::new();
        let (eo, es) = bf.endpoints;
        let (so, ss) = bf.selectors;
        let (to, ts) = bf.tables;
        sgd.extend_from_slice(&(bf.total_endpoints as u16).to_le_bytes());
        sgd.extend_from_slice(&(bf.total_selectors as u16).to_le_bytes());
        push32(&mut sgd, es as u32);
        push32(&mut sgd, ss as u32);
        push32(&mut sgd, ts as u32);
        push32(&mut sgd, 0); // extendedByteLength
        for s in &slices {
            push32(&mut sgd, 0); // imageFlags (not a P-frame)
            push32(&mut sgd, 0); // rgbSliceByteOffset within the level
            push32(&mut sgd, s.size as u32);
            push32(&mut sgd, 0); // alphaSliceByteOffset
            push32(&mut sgd, 0); // alphaSliceByteLength
        }
        sgd.extend_from_slice(&basis[eo..eo + es]);
        sgd.extend_from_slice(&basis[so..so + ss]);
        sgd.extend_from_slice(&basis[to..to + ts]);
        let at = f.len() as u64;
        put64(&mut f, 64, at);
        put64(&mut f, 72, sgd.len() as u64);
        f.extend_from_slice(&sgd);
    }

    // Level data, smallest level first.
    let align = if scheme == 0 { 16 } else { 1 };
    for l in (0..n).rev() {
        pad_to(&mut f, align);
        let o = 80 + 24 * l;
        let at = f.len() as u64;
        put64(&mut f, o, at);
        put64(&mut f, o + 8, stored[l].len() as u64);
        put64(
            &mut f,
            o + 16,
            if bf.etc1s { 0 } else { raw[l].len() as u64 },
        );
        f.extend_from_slice(&stored[l]);
    }
    Ok(f)
}
