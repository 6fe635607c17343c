//! Texture images: located (a buffer view or a URI), their format told by their bytes, sized
//! from their headers before any is decoded (the memory limit), then decoded.

use std::path::Path;

use super::{ktx2, uri, Texture, Wrap};
use crate::error::LoadError;

/// A texture's image, still encoded, with what its [`Texture`] needs beside the pixels.
pub(super) struct EncodedTexture<'a> {
    bytes: std::borrow::Cow<'a, [u8]>,
    format: Format,
    /// The glTF image index (for messages).
    image: usize,
    texture: usize,
    wrap_s: Wrap,
    wrap_t: Wrap,
}

/// How an image is decoded: by the `image` crate, or KHR_texture_basisu's KTX2 transcoder.
#[derive(Clone, Copy, Debug)]
enum Format {
    Image(image::ImageFormat),
    Ktx2,
}

/// A KTX2 problem as the `image` crate's decoding error, so that it reads like any other.
fn ktx2_error(message: String) -> image::ImageError {
    image::ImageError::Decoding(image::error::DecodingError::new(
        image::error::ImageFormatHint::Name("KTX2".into()),
        message,
    ))
}

impl EncodedTexture<'_> {
    fn reader(&self, format: image::ImageFormat) -> image::ImageReader<std::io::Cursor<&[u8]>> {
        image::ImageReader::with_format(std::io::Cursor::new(&self.bytes[..]), format)
    }

    fn error(&self, path: &Path, source: image::ImageError) -> LoadError {
        LoadError::ImageDecode {
            path: path.to_path_buf(),
            image: self.image,
            source,
        }
    }

    /// Its pixel count, from the header alone.
    pub(super) fn pixels(&self, path: &Path) -> Result<u64, LoadError> {
        let (w, h) = match self.format {
            Format::Image(format) => self.reader(format).into_dimensions(),
            Format::Ktx2 => ktx2::dimensions(&self.bytes).map_err(ktx2_error),
        }
        .map_err(|e| self.error(path, e))?;
        Ok(w as u64 * h as u64)
    }

    /// Decodes it. `checked`: the memory limit has already admitted its size, so the image
    /// crate's own default cap (512 MiB per image, which would call a large texture
    /// undecodable) is lifted.
    pub(super) fn decode(&self, path: &Path, checked: bool) -> Result<Texture, LoadError> {
        let image = match self.format {
            Format::Image(format) => {
                let mut reader = self.reader(format);
                if checked {
                    reader.no_limits();
                }
                reader.decode().map(|d| d.to_rgba8())
            }
            // The transcoder is young: a panic on a corrupt payload the checks did not foresee
            // becomes this image's error, not the bake's end.
            Format::Ktx2 => std::panic::catch_unwind(|| ktx2::decode(&self.bytes))
                .unwrap_or_else(|_| Err("the KTX2 transcoder failed on this payload".into()))
                .map_err(ktx2_error),
        }
        .map_err(|e| self.error(path, e))?;
        Ok(Texture {
            source_index: self.texture,
            image,
            wrap_s: self.wrap_s,
            wrap_t: self.wrap_t,
        })
    }
}

/// Texture extensions whose image replaces the core `source`, in the order the reader prefers
/// them, with whether it can decode them.
const IMAGE_EXTENSIONS: &[(&str, bool)] = &[
    ("EXT_texture_webp", true),
    ("KHR_texture_basisu", true),
    ("EXT_texture_avif", false),
];

/// The image a texture shows: EXT_texture_webp's where it has one (the reader decodes WebP),
/// else the core `source` (another extension's fallback); a texture with neither, but an image
/// in a format the reader cannot decode, is refused naming that extension.
fn image_of<'a>(
    path: &Path,
    document: &'a gltf::Document,
    texture: &gltf::Texture<'a>,
) -> Result<gltf::Image<'a>, LoadError> {
    let extensions = texture.extensions();
    let extension = |name: &str| extensions.and_then(|e| e.get(name));
    let webp = extension("EXT_texture_webp").and_then(|w| w.get("source")?.as_u64());
    if let Some(index) = webp {
        return (usize::try_from(index).ok())
            .and_then(|i| document.images().nth(i))
            .ok_or_else(|| LoadError::DanglingReference {
                path: path.to_path_buf(),
                pointer: format!(
                    "/textures/{}/extensions/EXT_texture_webp/source",
                    texture.index()
                ),
                found: index.to_string(),
                count: document.images().len(),
            });
    }
    if let Some(image) = texture.source() {
        return Ok(image);
    }
    // KTX2 only without a fallback: a PNG or JPEG beside it is the less lossy copy.
    let basisu = extension("KHR_texture_basisu").and_then(|w| w.get("source")?.as_u64());
    if let Some(image) = basisu.and_then(|i| document.images().nth(i as usize)) {
        return Ok(image);
    }
    let undecodable = IMAGE_EXTENSIONS
        .iter()
        .find(|(name, decodable)| !decodable && extension(name).is_some());
    Err(match undecodable {
        Some((name, _)) => LoadError::RequiredExtension {
            path: path.to_path_buf(),
            name: name.to_string(),
        },
        None => LoadError::TextureWithoutImage {
            path: path.to_path_buf(),
            texture: texture.index(),
        },
    })
}

pub(super) fn encoded_texture<'a>(
    path: &Path,
    document: &gltf::Document,
    buffers: &'a [Vec<u8>],
    texture: usize,
) -> Result<EncodedTexture<'a>, LoadError> {
    let texture = document
        .textures()
        .nth(texture)
        .expect("texture indices come from the validated document");
    let image = image_of(path, document, &texture)?;
    let index = image.index();
    // `Image::source` unwraps what validation does not check; check it first.
    let declared = &document.as_json().images[index];
    let reason = match (&declared.buffer_view, &declared.mime_type, &declared.uri) {
        (Some(_), None, _) => Some("it has a bufferView but no mimeType"),
        (None, _, None) => Some("it has neither a uri nor a bufferView"),
        _ => None,
    };
    if let Some(reason) = reason {
        return Err(LoadError::ImageSource {
            path: path.to_path_buf(),
            image: index,
            reason,
        });
    }
    let type_error = |found: String| LoadError::ImageType {
        path: path.to_path_buf(),
        image: index,
        found,
    };
    let (bytes, declared): (std::borrow::Cow<'a, [u8]>, Option<String>) = match image.source() {
        gltf::image::Source::View { view, mime_type } => {
            let data = &buffers[view.buffer().index()];
            let bytes = data
                .get(view.offset()..view.offset() + view.length())
                .ok_or_else(|| LoadError::BufferLength {
                    path: path.to_path_buf(),
                    buffer: view.buffer().index(),
                    expected: view.offset() + view.length(),
                    actual: data.len(),
                })?;
            (bytes.into(), Some(mime_type.to_string()))
        }
        gltf::image::Source::Uri { uri: u, mime_type } => {
            let declared = mime_type
                .map(str::to_string)
                .or(uri::data_uri_mime(u).map(str::to_string));
            (
                uri::read(path, &format!("image {index}"), u)?.into(),
                declared,
            )
        }
    };
    // The bytes decide the format; a declared type only matters when it names neither.
    let format = match image::guess_format(&bytes) {
        _ if bytes.starts_with(&ktx2::MAGIC) => Format::Ktx2,
        Ok(f @ (image::ImageFormat::Png | image::ImageFormat::Jpeg | image::ImageFormat::WebP)) => {
            Format::Image(f)
        }
        Ok(other) => return Err(type_error(format!("{other:?}"))),
        // Declared PNG, JPEG, WebP or KTX2 but not recognised as any: broken data (decoding
        // says why), not an unsupported type.
        Err(_) => match declared.as_deref() {
            Some("image/png") => Format::Image(image::ImageFormat::Png),
            Some("image/jpeg") => Format::Image(image::ImageFormat::Jpeg),
            Some("image/webp") => Format::Image(image::ImageFormat::WebP),
            Some("image/ktx2") => Format::Ktx2,
            _ => {
                return Err(type_error(
                    declared.unwrap_or_else(|| "unknown".to_string()),
                ))
            }
        },
    };
    let sampler = texture.sampler();
    Ok(EncodedTexture {
        bytes,
        format,
        image: index,
        texture: texture.index(),
        wrap_s: wrap(sampler.wrap_s()),
        wrap_t: wrap(sampler.wrap_t()),
    })
}

fn wrap(mode: gltf::texture::WrappingMode) -> Wrap {
    match mode {
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
    }
}
