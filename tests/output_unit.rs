//! The output folder is one unit: a failed or killed bake leaves it as it was, a re-bake
//! replaces an earlier bake as a whole, and a folder with other files is refused unless `--force`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

mod common;
use common::{lumatlas, repo};

/// A fresh folder per test (tests run in parallel).
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lumatlas-unit-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Bakes `input` into `out` with `options`.
fn bake(input: &Path, out: &Path, options: &[&str]) -> Output {
    let mut args = vec!["bake", input.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(options);
    lumatlas(&args)
}

fn bake_ok(input: &Path, out: &Path, options: &[&str]) {
    let run = bake(input, out, options);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

/// Every entry of a folder with its bytes (folders as empty), by name.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let bytes = if e.path().is_file() {
                std::fs::read(e.path()).unwrap()
            } else {
                Vec::new()
            };
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect()
}

fn names(dir: &Path) -> Vec<String> {
    snapshot(dir).into_keys().collect()
}

/// The report's `files`, sorted as written.
fn recorded(dir: &Path) -> Vec<String> {
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    report["files"]
        .as_array()
        .expect("report.json lists its files")
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect()
}

fn quad() -> PathBuf {
    repo("tests/data/quad.glb")
}

const SMALL: [&str; 4] = ["--atlases", "2", "--atlas-size", "64"];

fn assert_exit_3(run: &Output, says: &str) -> String {
    let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
    assert_eq!(run.status.code(), Some(3), "{stderr}");
    assert!(stderr.starts_with("lumatlas: error: "), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains(says), "{stderr}");
    stderr
}

#[test]
fn a_failed_bake_leaves_no_folder_and_an_existing_one_unchanged() {
    let dir = scratch("failed");
    let truncated = dir.join("truncated.glb");
    let bytes = std::fs::read(quad()).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let missing = dir.join("missing.glb");
    let impossible = ["--atlases", "1", "--atlas-size", "16"];
    let failures: [(&Path, &[&str]); 3] = [
        (&missing, &SMALL),
        (&truncated, &SMALL),
        (&quad(), &impossible),
    ];
    // Absent before: absent after, parents included.
    for (input, options) in failures {
        let out = dir.join("new/parent/out");
        let run = bake(input, &out, options);
        assert!(!run.status.success());
        assert!(!dir.join("new").exists(), "{input:?} {options:?}");
        assert_eq!(names(&dir), ["truncated.glb"], "{input:?} {options:?}");
    }
    // An earlier bake: unchanged after, and no staging folder left beside it.
    let out = dir.join("out");
    bake_ok(&quad(), &out, &SMALL);
    let before = snapshot(&out);
    for (input, options) in failures {
        let run = bake(input, &out, options);
        assert!(!run.status.success());
        assert!(snapshot(&out) == before, "{input:?} {options:?}");
    }
    let mut left = names(&dir);
    left.sort();
    assert_eq!(left, ["out", "truncated.glb"]);
}

#[test]
fn a_killed_bake_leaves_the_earlier_bake_unchanged() {
    let dir = scratch("killed");
    let out = dir.join("out");
    bake_ok(&quad(), &out, &SMALL);
    let before = snapshot(&out);
    // A bake long enough to be killed while it writes atlases (room: several seconds).
    let mut child = Command::new(env!("CARGO_BIN_EXE_lumatlas"))
        .args(["bake", repo("samples/room.glb").to_str().unwrap(), "-o"])
        .arg(&out)
        .args(["--atlases", "4", "--atlas-size", "1024"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill it once it has written something: into its staging folder, or (what this test
    // catches) into the output folder itself.
    let start = Instant::now();
    let wrote = || {
        let staged = names(&dir).iter().any(|n| {
            let staging = dir.join(n);
            n.starts_with(".out.lumatlas-staging-") && !names(&staging).is_empty()
        });
        staged || snapshot(&out) != before
    };
    while !wrote() {
        assert!(child.try_wait().unwrap().is_none(), "the bake ended first");
        assert!(start.elapsed() < Duration::from_secs(30), "nothing written");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(snapshot(&out) == before, "{:?}", names(&out));
    // The next run removes the killed run's staging folder.
    bake_ok(&quad(), &out, &SMALL);
    assert_eq!(names(&dir), ["out"]);
}

#[test]
fn a_re_bake_replaces_the_earlier_bake_as_a_whole() {
    let dir = scratch("rebake");
    let out = dir.join("out");
    let runs: [&[&str]; 4] = [
        &["--atlases", "8", "--atlas-size", "64", "--hdr"],
        &["--atlases", "2", "--atlas-size", "64", "--glb"],
        &[
            "--atlases",
            "8",
            "--atlas-size",
            "64",
            "--gltf-mode",
            "lightmap",
        ],
        &SMALL,
    ];
    let mut counts = Vec::new();
    for options in runs {
        bake_ok(&quad(), &out, options);
        let files = recorded(&out);
        assert_eq!(names(&out), files, "{options:?}");
        counts.push(files.len());
    }
    // The runs wrote different sets of files, so each replaced a larger or different one.
    assert!(counts[0] > counts[3], "{counts:?}");
    assert_eq!(names(&dir), ["out"]);
    // An empty folder is fine too.
    let empty = dir.join("empty");
    std::fs::create_dir(&empty).unwrap();
    bake_ok(&quad(), &empty, &SMALL);
    assert_eq!(names(&empty), recorded(&empty));
}

#[test]
fn a_folder_with_other_files_is_refused_unless_forced() {
    let dir = scratch("foreign");
    let out = dir.join("out");
    bake_ok(
        &quad(),
        &out,
        &["--atlases", "8", "--atlas-size", "64", "--hdr"],
    );
    let old = recorded(&out);
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::create_dir(out.join("crosscheck")).unwrap();
    std::fs::write(out.join("crosscheck/view.png"), "also mine").unwrap();
    let before = snapshot(&out);

    let run = bake(&quad(), &out, &SMALL);
    assert_exit_3(&run, "--force");
    assert!(snapshot(&out) == before);

    bake_ok(&quad(), &out, &[&SMALL[..], &["--force"]].concat());
    let new = recorded(&out);
    let mut expected: Vec<String> = new.clone();
    expected.extend(["crosscheck".to_string(), "notes.txt".to_string()]);
    expected.sort();
    assert_eq!(names(&out), expected, "stale outputs of {old:?}");
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    assert_eq!(
        std::fs::read(out.join("crosscheck/view.png")).unwrap(),
        b"also mine"
    );

    // A folder that was never a bake: --force replaces only lumatlas's names in it.
    let other = dir.join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("atlas_05.png"), "stale").unwrap();
    std::fs::write(other.join("keep.txt"), "kept").unwrap();
    assert_exit_3(&bake(&quad(), &other, &SMALL), "keep.txt");
    bake_ok(&quad(), &other, &[&SMALL[..], &["--force"]].concat());
    let mut expected = recorded(&other);
    expected.push("keep.txt".to_string());
    expected.sort();
    assert_eq!(names(&other), expected);
}

#[test]
fn a_read_only_folder_is_refused_before_the_bake_in_one_message() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("readonly");
    let out = dir.join("out");
    bake_ok(&quad(), &out, &SMALL);
    let before = snapshot(&out);
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o555)).unwrap();
    // The large input: refused at once, not after the bake.
    let start = Instant::now();
    let run = bake(&repo("samples/room.glb"), &out, &[]);
    let seconds = start.elapsed().as_secs_f64();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o755)).unwrap();
    let stderr = assert_exit_3(&run, "read-only");
    assert_eq!(stderr.matches(out.to_str().unwrap()).count(), 1, "{stderr}");
    assert!(seconds < 1.0, "{seconds} s");
    assert!(snapshot(&out) == before);
}
