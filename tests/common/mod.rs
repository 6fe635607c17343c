//! Helpers the binary's integration tests share.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the built `lumatlas` with `args` and waits for it.
pub fn lumatlas(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lumatlas"))
        .args(args)
        .output()
        .expect("runs")
}

/// A path inside the repository.
pub fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}
