//! Resolving glTF URIs safely: `data:` URIs, and relative paths that stay inside the input's
//! folder. Absolute paths, `..` escapes (including through symbolic links) and every other URI
//! scheme are refused, because a scene file must not make lumatlas read (or fetch) anything its
//! user did not hand it.

use std::path::{Component, Path, PathBuf};

use base64::Engine;

use crate::error::LoadError;

/// Reads the bytes a URI names. `input` is the glTF file (for messages and the base folder);
/// `what` names the referring object ("buffer 0", "image 3").
pub fn read(input: &Path, what: &str, uri: &str) -> Result<Vec<u8>, LoadError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        return decode_data_uri(rest).map_err(|reason| LoadError::DataUri {
            path: input.to_path_buf(),
            what: what.to_string(),
            reason,
        });
    }
    let refused = |reason| LoadError::UriRefused {
        path: input.to_path_buf(),
        what: what.to_string(),
        uri: uri.to_string(),
        reason,
    };
    let relative = relative_path(uri).map_err(refused)?;
    let base = input.parent().unwrap_or(Path::new("."));
    let resolved = base.join(&relative);
    let read_error = |source| LoadError::UriRead {
        path: input.to_path_buf(),
        what: what.to_string(),
        uri: uri.to_string(),
        resolved: resolved.clone(),
        source,
    };
    // Step 2 - symbolic links may still lead out of the folder: compare canonical paths.
    let canonical = resolved.canonicalize().map_err(read_error)?;
    let base_canonical = base.canonicalize().map_err(read_error)?;
    if !canonical.starts_with(&base_canonical) {
        return Err(refused(
            "it leads outside the input's folder (through a link)",
        ));
    }
    // Step 3 - only a regular file: reading a FIFO or a device would block or never end.
    if !std::fs::metadata(&canonical).map_err(read_error)?.is_file() {
        return Err(refused("it is not a regular file"));
    }
    std::fs::read(&canonical).map_err(read_error)
}

/// Step 1 - turns a URI reference into a relative path that cannot leave its base folder.
fn relative_path(uri: &str) -> Result<PathBuf, &'static str> {
    if uri.is_empty() {
        return Err("it is empty");
    }
    // RFC 3986: a scheme is letters, digits, '+', '-', '.' before the first ':'. A one-letter
    // scheme is a Windows drive ("C:"), which is an absolute path.
    if let Some(colon) = uri.find(':') {
        let scheme = &uri[..colon];
        if !scheme.is_empty()
            && scheme
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
            && !scheme.contains('/')
        {
            return Err(if scheme.len() == 1 {
                "absolute paths are not allowed"
            } else {
                "only relative paths and data: URIs are allowed (no network or other schemes)"
            });
        }
    }
    let decoded = percent_decode(uri).ok_or("it has a malformed percent-escape")?;
    if decoded.starts_with('/') || decoded.starts_with('\\') {
        return Err("absolute paths are not allowed");
    }
    let mut out = PathBuf::new();
    let mut depth = 0usize;
    for component in Path::new(&decoded.replace('\\', "/")).components() {
        match component {
            Component::Normal(part) => {
                out.push(part);
                depth += 1;
            }
            Component::CurDir => {}
            Component::ParentDir => {
                if depth == 0 {
                    return Err("it leads outside the input's folder (\"..\")");
                }
                out.pop();
                depth -= 1;
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err("absolute paths are not allowed")
            }
        }
    }
    if depth == 0 {
        return Err("it names no file");
    }
    Ok(out)
}

fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Decodes the part of a `data:` URI after the scheme: `[<mime>][;base64],<payload>`.
fn decode_data_uri(rest: &str) -> Result<Vec<u8>, String> {
    let (header, payload) = rest.split_once(',').ok_or("no ',' after the media type")?;
    if header.ends_with(";base64") {
        base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .map_err(|e| format!("bad base64: {e}"))
    } else {
        percent_decode(payload)
            .map(String::into_bytes)
            .ok_or_else(|| "bad percent-encoding".to_string())
    }
}

/// The media type a `data:` URI declares, if any.
pub fn data_uri_mime(uri: &str) -> Option<&str> {
    let header = uri.strip_prefix("data:")?.split(',').next()?;
    let mime = header.split(';').next()?;
    (!mime.is_empty()).then_some(mime)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_not_read() {
        // Reading a FIFO blocks until a writer comes; the read runs on a thread so that a
        // regression fails here instead of hanging the suite.
        let dir = std::env::temp_dir().join(format!("lumatlas-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("x.png");
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo {}", fifo.display());
        let input = dir.join("scene.gltf");
        let (send, receive) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = send.send(
                read(&input, "image 0", "x.png")
                    .map(|_| ())
                    .map_err(|e| e.to_string()),
            );
        });
        let result = receive.recv_timeout(std::time::Duration::from_secs(10));
        let _ = std::fs::remove_dir_all(&dir);
        let message = result.expect("the read returns").unwrap_err();
        assert!(message.contains("not a regular file"), "{message}");
    }

    #[test]
    fn relative_paths_stay_inside() {
        assert_eq!(relative_path("a/b.bin").unwrap(), PathBuf::from("a/b.bin"));
        assert_eq!(relative_path("a/../b.bin").unwrap(), PathBuf::from("b.bin"));
        assert_eq!(
            relative_path("my%20file.bin").unwrap(),
            PathBuf::from("my file.bin")
        );
        assert!(relative_path("../b.bin").unwrap_err().contains(".."));
        assert!(relative_path("a/../../b.bin").unwrap_err().contains(".."));
        assert!(relative_path("/etc/passwd")
            .unwrap_err()
            .contains("absolute"));
        assert!(relative_path("C:/x.bin").unwrap_err().contains("absolute"));
        assert!(relative_path("http://example.com/a.bin")
            .unwrap_err()
            .contains("network"));
        assert!(relative_path("file:///etc/passwd")
            .unwrap_err()
            .contains("network"));
        assert!(relative_path("%2e%2e/x").unwrap_err().contains(".."));
    }

    #[test]
    fn data_uris_decode() {
        assert_eq!(
            decode_data_uri("application/octet-stream;base64,AAEC").unwrap(),
            [0, 1, 2]
        );
        assert_eq!(decode_data_uri(",a%20b").unwrap(), b"a b");
        assert!(decode_data_uri("application/octet-stream;base64,@@").is_err());
        assert_eq!(data_uri_mime("data:image/png;base64,AA"), Some("image/png"));
    }
}
