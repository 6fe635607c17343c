//! The scene writers: VRML97 ([`vrml`]) and baked-texture glTF ([`gltf`]). Both write what a
//! viewer needs and nothing else, into a temporary name renamed when complete.

pub mod gltf;
pub mod html;
pub mod vrml;

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::settings::PngCompression;

/// Errors while writing an output scene.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("internal error while encoding the output: {0}")]
    Encode(String),
}

/// The GLB container (glTF 2.0, §4.4) of a JSON document and its binary buffer: the JSON chunk
/// padded with spaces, the BIN chunk with zeros (`gltf`'s writer).
pub fn glb_bytes(json: &[u8], bin: Vec<u8>) -> Vec<u8> {
    let glb = ::gltf::binary::Glb {
        header: ::gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            // The writer computes the length itself.
            length: 0,
        },
        json: json.into(),
        bin: Some(bin.into()),
    };
    glb.to_vec().expect("writing to memory cannot fail")
}

/// Writes an image as PNG at `compression`, atomically.
pub fn write_png<P>(
    path: &Path,
    image: &image::ImageBuffer<P, Vec<P::Subpixel>>,
    compression: PngCompression,
) -> Result<(), WriteError>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    atomic_write(path, |w| {
        encode_png(w, image, compression).map_err(std::io::Error::other)
    })
}

/// Encodes an image as PNG at `compression` into `w` (the encoder of [`write_png`], on its own so
/// it can be measured apart from the file system).
pub fn encode_png<P, W>(
    w: W,
    image: &image::ImageBuffer<P, Vec<P::Subpixel>>,
    compression: PngCompression,
) -> image::ImageResult<()>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    W: Write,
{
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let level = match compression {
        PngCompression::Fast => CompressionType::Fast,
        PngCompression::Default => CompressionType::Default,
        PngCompression::Best => CompressionType::Best,
    };
    // Adaptive filtering (the best of the five filters per row) made the smallest files, or
    // within 0.05 % of them, at every level on the 300k cabin's 12 atlases and 7 lightmap
    // atlases, for 25 % more time than one fixed filter at fast (atlases: 40.7 MB in 0.30 s;
    // Up 45.6 MB in 0.24 s, Paeth 43.1 MB, Sub 46.7 MB, none 133 MB).
    image.write_with_encoder(PngEncoder::new_with_quality(w, level, FilterType::Adaptive))
}

/// Writes `path` through a buffered writer into `path.partial`, renamed to `path` once complete:
/// a failure never leaves a partial file under the real name.
pub fn atomic_write(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let error = |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut temporary = path.as_os_str().to_owned();
    temporary.push(".partial");
    let temporary = PathBuf::from(temporary);
    let file = std::fs::File::create(&temporary).map_err(error)?;
    let mut writer = BufWriter::new(file);
    let result = body(&mut writer).and_then(|_| writer.flush());
    if let Err(e) = result {
        let _ = std::fs::remove_file(&temporary);
        return Err(error(e));
    }
    drop(writer);
    std::fs::rename(&temporary, path).map_err(error)
}
