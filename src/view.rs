//! `lumatlas view OUTDIR`: a bake's folder served over HTTP on 127.0.0.1, so that a browser
//! opens `report.html` from a server. Browsers refuse to let a page fetch scene files from
//! `file://`, so a live view of the scenes needs one. Only the folder's own files are served,
//! read-only; nothing listens beyond the local machine. Under [`X_ITE_PREFIX`] it also serves
//! X_ITE, the web VRML97/X3D and glTF browser the report's live view runs in: its built files
//! (`assets/x_ite/`, vendored by `scripts/vendor_x_ite.sh`) are embedded in the binary, so
//! `view` needs no network.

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
        let response = if let Some((name, bytes)) = shipped_file(request.url()) {
            with_type(bytes.to_vec(), Path::new(name))
        } else {
            match file_of(folder, request.url()) {
                Some(path) => match std::fs::read(&path) {
                    Ok(bytes) => with_type(bytes, &path),
                    Err(_) => not_found(),
                },
                None => not_found(),
            }
        };
        // A browser that went away mid-response is not the server's problem.
        let _ = request.respond(response);
    }
    Ok(())
}

fn with_type(bytes: Vec<u8>, path: &Path) -> tiny_http::Response<std::io::Cursor<Vec<u8>>> {
    tiny_http::Response::from_data(bytes).with_header(
        tiny_http::Header::from_bytes("Content-Type", content_type(path)).expect("a valid header"),
    )
}

fn not_found() -> tiny_http::Response<std::io::Cursor<Vec<u8>>> {
    tiny_http::Response::from_string("not found").with_status_code(404)
}

/// Where the report finds X_ITE when served: `/_x_ite/x_ite.min.js` and the files beside it.
/// No bake writes a name starting with `_`, so the prefix never hides one of the folder's files.
pub const X_ITE_PREFIX: &str = "/_x_ite/";

macro_rules! shipped {
    ($($path:literal),* $(,)?) => {
        &[$(($path, include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/x_ite/", $path))
            as &[u8])),*]
    };
}

/// X_ITE's files as vendored in `assets/x_ite/` (relative path, bytes); tests/view.rs checks
/// that this list and the folder agree.
pub const X_ITE_FILES: &[(&str, &[u8])] = shipped!(
    "LICENSE.md",
    "assets/components/ScriptingComponent.min.js",
    "assets/components/TextComponent.min.js",
    "assets/fonts/PT_Sans/OFL.txt",
    "assets/fonts/PT_Sans/PTSans-Bold.woff2",
    "assets/fonts/PT_Sans/PTSans-BoldItalic.woff2",
    "assets/fonts/PT_Sans/PTSans-Italic.woff2",
    "assets/fonts/PT_Sans/PTSans-Regular.woff2",
    "assets/images/animation.svg",
    "assets/images/block.svg",
    "assets/images/border_all.svg",
    "assets/images/check_circle.svg",
    "assets/images/directions_run.svg",
    "assets/images/done_all.svg",
    "assets/images/eye_tracking.svg",
    "assets/images/fullscreen.svg",
    "assets/images/fullscreen_exit.svg",
    "assets/images/globe.svg",
    "assets/images/hexagon.svg",
    "assets/images/info.svg",
    "assets/images/language.svg",
    "assets/images/logo.svg",
    "assets/images/no_sound.svg",
    "assets/images/play_circle.svg",
    "assets/images/point_scan.svg",
    "assets/images/radio_button_checked.svg",
    "assets/images/radio_button_unchecked.svg",
    "assets/images/schedule.svg",
    "assets/images/stadia_controller.svg",
    "assets/images/stop_circle.svg",
    "assets/images/stroke_partial.svg",
    "assets/images/texture.svg",
    "assets/images/travel.svg",
    "assets/images/visibility.svg",
    "assets/images/xr.svg",
    "assets/lib/lut_charlie.png",
    "assets/lib/lut_ggx.png",
    "assets/lib/mikktspace_bg.wasm",
    "assets/linetype/linetypes.png",
    "x_ite.css",
    "x_ite.min.js",
);

/// The shipped X_ITE file a request names, if any.
fn shipped_file(url: &str) -> Option<(&'static str, &'static [u8])> {
    let path = url.split(['?', '#']).next().unwrap_or("");
    let name = path.strip_prefix(X_ITE_PREFIX)?;
    X_ITE_FILES.iter().copied().find(|(n, _)| *n == name)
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
        "svg" => "image/svg+xml",
        "woff2" => "font/woff2",
        // Browsers compile WebAssembly as it streams only when it comes with its own type.
        "wasm" => "application/wasm",
        "md" | "txt" => "text/plain; charset=utf-8",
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
        assert!(shipped_file("/_x_ite/x_ite.min.js?v=1").is_some());
        assert!(shipped_file("/_x_ite/../report.json").is_none());
        assert!(shipped_file("/x_ite.min.js").is_none());
    }
}
