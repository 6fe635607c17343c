//! `lumatlas view`: a bake's folder served on 127.0.0.1, as a browser fetches it.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};

mod common;
use common::{lumatlas, repo};

/// GET `path` from `address` ("127.0.0.1:PORT"): the status line, the headers and the body.
fn get(address: &str, path: &str) -> (String, String, Vec<u8>) {
    // HTTP/1.0: the body comes whole, not in chunks.
    let mut stream = TcpStream::connect(address).unwrap();
    write!(stream, "GET {path} HTTP/1.0\r\nHost: {address}\r\n\r\n").unwrap();
    let mut bytes = Vec::new();
    stream.read_to_end(&mut bytes).unwrap();
    let split = bytes.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8(bytes[..split].to_vec()).unwrap();
    let (status, headers) = head.split_once("\r\n").unwrap_or((&head, ""));
    (
        status.to_string(),
        headers.to_lowercase(),
        bytes[split + 4..].to_vec(),
    )
}

#[test]
fn view_serves_the_bake_and_nothing_else() {
    let dir = std::env::temp_dir().join(format!("lumatlas-view-{}", std::process::id()));
    let out = lumatlas(&[
        "bake",
        repo("samples/cornell.glb").to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--force",
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Killed however the test ends (a server left running would hold the harness's stderr).
    struct Server(std::process::Child);
    impl Drop for Server {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut server = Server(
        Command::new(env!("CARGO_BIN_EXE_lumatlas"))
            .args(["view", dir.to_str().unwrap()])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let child = &mut server.0;
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    // "FOLDER: http://127.0.0.1:PORT/report.html (Ctrl-C to stop)"
    let url = line.split_whitespace().nth(1).unwrap().to_string();
    let address = url
        .strip_prefix("http://")
        .and_then(|rest| rest.strip_suffix("/report.html"))
        .unwrap_or_else(|| panic!("{line}"))
        .to_string();
    assert!(address.starts_with("127.0.0.1:"), "{line}");
    let (status, headers, body) = get(&address, "/report.html");
    assert!(status.contains("200"), "{status}");
    assert!(headers.contains("content-type: text/html"), "{headers}");
    assert_eq!(body, std::fs::read(dir.join("report.html")).unwrap());
    let (_, headers, body) = get(&address, "/");
    assert!(headers.contains("text/html") && !body.is_empty());
    for (file, kind) in [("atlas_00.png", "image/png"), ("scene.wrl", "model/vrml")] {
        let (status, headers, body) = get(&address, &format!("/{file}"));
        assert!(
            status.contains("200") && headers.contains(kind),
            "{file}: {headers}"
        );
        assert_eq!(body, std::fs::read(dir.join(file)).unwrap());
    }
    // X_ITE comes from the binary, beside the folder's files.
    for (file, kind) in [
        ("x_ite.min.js", "text/javascript"),
        ("assets/lib/mikktspace_bg.wasm", "application/wasm"),
    ] {
        let (status, headers, body) = get(&address, &format!("/_x_ite/{file}"));
        assert!(
            status.contains("200") && headers.contains(kind),
            "{file}: {status} {headers}"
        );
        assert_eq!(
            body,
            std::fs::read(repo("assets/x_ite").join(file)).unwrap()
        );
    }
    for outside in [
        "/../Cargo.toml",
        "/nothing.png",
        "/.hidden",
        "/_x_ite/assets/lib/libktx.wasm",
    ] {
        let (status, _, _) = get(&address, outside);
        assert!(status.contains("404"), "{outside}: {status}");
    }
    drop(server);
    // A folder that is not a bake's is refused at once.
    let out = lumatlas(&["view", repo("samples").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8(out.stderr)
        .unwrap()
        .contains("holds no report.json"));
}

/// Every vendored X_ITE file is served, and every served one is vendored.
#[test]
fn the_shipped_x_ite_files_are_the_vendored_folder() {
    fn walk(dir: &std::path::Path, base: &std::path::Path, out: &mut Vec<String>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, base, out);
            } else if path.file_name().unwrap() != "VERSION" {
                let relative = path.strip_prefix(base).unwrap();
                out.push(relative.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    let base = repo("assets/x_ite");
    let mut vendored = Vec::new();
    walk(&base, &base, &mut vendored);
    vendored.sort();
    let mut shipped: Vec<String> = lumatlas::view::X_ITE_FILES
        .iter()
        .map(|(name, _)| name.to_string())
        .collect();
    shipped.sort();
    assert_eq!(shipped, vendored);
}
