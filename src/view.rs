//! `lumatlas view OUTDIR`: a bake's folder served over HTTP on 127.0.0.1, so that a browser
//! opens `report.html` from a server. Browsers refuse to let a page fetch scene files from
//! `file://`, so a live view of the scenes needs one. Only the folder's own files are served,
//! read-only; nothing listens beyond the local machine.

use std::path::{Component, Path, PathBuf};

use crate::error::ViewError;

/// Serves `folder` (a bake's: it holds `report.json`) on 127.0.0.1:`port` (0: any free port)
/// until the process ends; `ready` gets the report's URL once the server listens.
pub fn serve(folder: &Path, port: u16, ready: impl FnOnce(&str)) -> Result<(), ViewError> {
    if !folder.join(crate::outdir::REPORT).is_file() {
        return Err(ViewError::NotABake(folder.to_path_buf()));
    }
    let server = tiny_http::Server::http(("127.0.0.1", port)).map_err(|e| ViewError::Listen {
        port,
        message: e.to_string(),
    })?;
    let address = server
        .server_addr()
        .to_ip()
        .map(|a| a.to_string())
        .unwrap_or_else(|| format!("127.0.0.1:{port}"));
    ready(&format!(
        "http://{address}/{}",
        crate::write::html::REPORT_HTML
    ));
    for request in server.incoming_requests() {
        let response = match file_of(folder, request.url()) {
            Some(path) => match std::fs::read(&path) {
                Ok(bytes) => tiny_http::Response::from_data(bytes).with_header(
                    tiny_http::Header::from_bytes("Content-Type", content_type(&path))
                        .expect("a valid header"),
                ),
                Err(_) => not_found(),
            },
            None => not_found(),
        };
        // A browser that went away mid-response is not the server's problem.
        let _ = request.respond(response);
    }
    Ok(())
}

fn not_found() -> tiny_http::Response<std::io::Cursor<Vec<u8>>> {
    tiny_http::Response::from_string("not found").with_status_code(404)
}

/// The file a request names inside `folder`: `/` is the report; anything that would leave the
/// folder (`..`, an absolute path, a hidden name such as the staging folder) is none.
fn file_of(folder: &Path, url: &str) -> Option<PathBuf> {
    let path = url.split(['?', '#']).next().unwrap_or("");
    let path = path.trim_start_matches('/');
    let path = if path.is_empty() {
        crate::write::html::REPORT_HTML
    } else {
        path
    };
    let relative = Path::new(path);
    let plain = relative.components().all(|c| match c {
        Component::Normal(name) => !name.to_string_lossy().starts_with('.'),
        _ => false,
    });
    let file = folder.join(relative);
    (plain && !path.contains('\\') && file.is_file()).then_some(file)
}

/// The media type browsers (and X_ITE) expect of each kind of file a bake writes.
fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "json" => "application/json",
        "png" => "image/png",
        "exr" => "image/x-exr",
        "wrl" => "model/vrml",
        "gltf" => "model/gltf+json",
        "glb" => "model/gltf-binary",
        "js" => "text/javascript",
        "css" => "text/css",
        _ => "application/octet-stream",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_folders_own_files_are_served() {
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples");
        assert!(file_of(&folder, "/room.glb").is_some());
        assert!(file_of(&folder, "/room.glb?x=1").is_some());
        for outside in [
            "/../Cargo.toml",
            "/%2e%2e/Cargo.toml",
            "//etc/passwd",
            "/.git/HEAD",
        ] {
            assert!(file_of(&folder, outside).is_none(), "{outside}");
        }
        assert_eq!(content_type(Path::new("scene.wrl")), "model/vrml");
    }
}
