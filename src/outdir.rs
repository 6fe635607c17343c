//! The output folder as one unit: a bake writes into a staging folder beside `OUTDIR` and moves
//! it into place only once every file is written, so a failed or killed bake leaves `OUTDIR` as
//! it was (absent if it was absent), and a re-bake replaces an earlier bake as a whole.
//!
//! An earlier bake is recognised by what it recorded: the `files` list of its `report.json`.
//! A folder holding anything else is refused unless `--force`, which replaces only lumatlas's
//! own outputs and keeps every other file where it is.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::error::ErrorKind;

/// Errors while preparing, filling or committing the output folder.
#[derive(Debug, thiserror::Error)]
pub enum OutdirError {
    #[error("the output folder {0} is the input's folder; choose another so the input is never overwritten")]
    InputFolder(PathBuf),
    #[error("the output {0} exists and is not a folder")]
    NotAFolder(PathBuf),
    #[error("the output folder {path} holds files no earlier bake recorded ({names}); choose an empty folder or pass --force to replace only lumatlas's outputs")]
    Foreign { path: PathBuf, names: String },
    #[error("cannot write the output folder {target} into {parent}: {source}")]
    Create {
        target: PathBuf,
        parent: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot use the output folder {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl OutdirError {
    /// Whose fault this is: the output location is the caller's choice.
    pub fn kind(&self) -> ErrorKind {
        ErrorKind::Caller
    }
}

/// The name of the report, which every bake writes last and which lists the bake's files.
pub const REPORT: &str = "report.json";

/// How the finished staging folder becomes `OUTDIR`.
#[derive(Debug)]
enum Plan {
    /// `OUTDIR` is absent or an empty folder: one rename.
    Fresh,
    /// `OUTDIR` holds only an earlier bake's files: moved aside, the staging folder renamed in.
    Replace,
    /// `--force` on a folder with foreign files: these earlier outputs are removed, then the new
    /// files moved in one by one; every other file stays.
    Force { old_outputs: Vec<String> },
}

/// A bake's output in the making: `staging` receives the files, [`Staging::commit`] moves them
/// to `target`. Dropped without a commit, it removes the staging folder and any parents it
/// created.
#[derive(Debug)]
pub struct Staging {
    target: PathBuf,
    staging: PathBuf,
    plan: Plan,
    /// Parents of `target` this run created, deepest first (removed again on failure).
    created: Vec<PathBuf>,
    committed: bool,
}

/// The prefix of staging folders for `target`: hidden, in the same parent, so the final move is
/// a rename within one file system.
fn staging_prefix(target: &Path) -> String {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_string());
    format!(".{name}.lumatlas-staging-")
}

/// Checks `target` against the input and what it holds, removes stale staging folders of
/// killed runs, and creates the staging folder (the check that the parent is writable).
pub fn prepare(target: &Path, input: &Path, force: bool) -> Result<Staging, OutdirError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| OutdirError::Io { path, source }
    };
    // `OUTDIR` given as "x/.." or "/" has no name to stage beside, and a symbolic link to a
    // folder is kept (the bake goes where it points): resolve both.
    let linked = std::fs::symlink_metadata(target).is_ok_and(|m| m.is_symlink()) && target.is_dir();
    let target = if target.file_name().is_none() || linked {
        target.canonicalize().map_err(io(target))?
    } else {
        target.to_path_buf()
    };
    // The input is never overwritten: its folder may hold the names lumatlas writes.
    let folder = input
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if let (Ok(a), Ok(b)) = (folder.canonicalize(), target.canonicalize()) {
        if a == b {
            return Err(OutdirError::InputFolder(target));
        }
    }
    let parent = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    restore_killed(&target, &parent);
    let plan = match std::fs::symlink_metadata(&target) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Plan::Fresh,
        Err(e) => return Err(io(&target)(e)),
        Ok(m) if !m.is_dir() => return Err(OutdirError::NotAFolder(target)),
        Ok(_) => plan_existing(&target, force)?,
    };
    let mut created = Vec::new();
    let mut missing = parent.as_path();
    while !missing.as_os_str().is_empty() && !missing.exists() {
        created.push(missing.to_path_buf());
        missing = missing.parent().unwrap_or(Path::new(""));
    }
    std::fs::create_dir_all(&parent).map_err(io(&parent))?;
    remove_stale(&parent, &staging_prefix(&target));
    let staging = parent.join(format!("{}{}", staging_prefix(&target), std::process::id()));
    // A leftover of an earlier process with this id is stale too.
    let _ = std::fs::remove_dir_all(&staging);
    let mut unit = Staging {
        target,
        staging: staging.clone(),
        plan,
        created,
        committed: false,
    };
    if let Err(source) = std::fs::create_dir(&staging) {
        // Nothing to remove but the parents. The message names what the user named, not the
        // hidden staging folder.
        unit.staging = PathBuf::new();
        return Err(OutdirError::Create {
            target: unit.target.clone(),
            parent,
            source,
        });
    }
    Ok(unit)
}

/// What to do with an existing folder: empty or an earlier bake's alone is replaced; anything
/// else needs `force`.
fn plan_existing(target: &Path, force: bool) -> Result<Plan, OutdirError> {
    let names = entries(target).map_err(|source| OutdirError::Io {
        path: target.to_path_buf(),
        source,
    })?;
    check_writable(target)?;
    if names.is_empty() {
        return Ok(Plan::Fresh);
    }
    let recorded = recorded_files(target);
    let foreign: Vec<&String> = names
        .iter()
        .filter(|n| match &recorded {
            Some(files) => !files.contains(*n),
            None => true,
        })
        .collect();
    if foreign.is_empty() {
        return Ok(Plan::Replace);
    }
    if !force {
        let mut shown: Vec<String> = foreign.iter().take(3).map(|s| s.to_string()).collect();
        if foreign.len() > 3 {
            shown.push(format!("and {} more", foreign.len() - 3));
        }
        return Err(OutdirError::Foreign {
            path: target.to_path_buf(),
            names: shown.join(", "),
        });
    }
    let old_outputs = match recorded {
        Some(files) => names.into_iter().filter(|n| files.contains(n)).collect(),
        None => names.into_iter().filter(|n| is_output_name(n)).collect(),
    };
    Ok(Plan::Force { old_outputs })
}

/// Refuses a folder without write permission bits before any work is done (the write or the
/// final move would fail only after the whole bake).
fn check_writable(target: &Path) -> Result<(), OutdirError> {
    let io = |source| OutdirError::Io {
        path: target.to_path_buf(),
        source,
    };
    if std::fs::metadata(target)
        .map_err(io)?
        .permissions()
        .readonly()
    {
        let read_only = std::io::Error::new(std::io::ErrorKind::PermissionDenied, "read-only");
        return Err(io(read_only));
    }
    Ok(())
}

/// The names in a folder, sorted.
fn entries(dir: &Path) -> std::io::Result<Vec<String>> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        names.push(entry?.file_name().to_string_lossy().into_owned());
    }
    names.sort();
    Ok(names)
}

/// The files an earlier bake recorded in its `report.json` (`files`, which includes the report
/// itself), or `None` when there is no such report.
fn recorded_files(dir: &Path) -> Option<BTreeSet<String>> {
    let text = std::fs::read(dir.join(REPORT)).ok()?;
    let report: serde_json::Value = serde_json::from_slice(&text).ok()?;
    let files = report.get("files")?.as_array()?;
    let names: Option<BTreeSet<String>> = files
        .iter()
        .map(|f| f.as_str().map(str::to_string))
        .collect();
    // Only plain names: a report naming "../x" must not make lumatlas remove "../x".
    names.filter(|n| {
        n.iter()
            .all(|f| !f.is_empty() && !f.contains('/') && f != "." && f != "..")
    })
}

/// Whether `name` is one lumatlas writes (for `--force` on a folder without a recorded list).
fn is_output_name(name: &str) -> bool {
    const FIXED: [&str; 6] = [
        REPORT,
        crate::write::html::REPORT_HTML,
        "scene.wrl",
        "scene.gltf",
        "scene.bin",
        "scene.glb",
    ];
    if FIXED.contains(&name)
        || (name.ends_with(".partial") && is_output_name(&name[..name.len() - 8]))
    {
        return true;
    }
    let numbered = |prefix: &str, extension: &str| {
        name.strip_prefix(prefix)
            .and_then(|rest| rest.strip_suffix(extension))
            .is_some_and(|n| n.len() >= 2 && n.bytes().all(|b| b.is_ascii_digit()))
    };
    numbered("atlas_", ".png")
        || numbered("atlas_", ".exr")
        || numbered("atlas_", ".ktx2")
        || numbered("lightmap_", ".png")
        || numbered("lightmap_", ".exr")
        || numbered("lightmap_", "_rgbe.png")
        || numbered("texture_", ".png")
        || numbered("report_atlas_", ".png")
        || numbered("report_error_", ".png")
        || name
            .strip_prefix("report_worst_")
            .and_then(|rest| rest.strip_suffix(".png"))
            .is_some_and(|n| n.len() == 1 && n.bytes().all(|b| b.is_ascii_digit()))
}

/// Removes staging folders of runs that no longer exist (a SIGKILL leaves one behind).
fn remove_stale(parent: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(prefix) else {
            continue;
        };
        let Ok(pid) = rest.strip_prefix("old-").unwrap_or(rest).parse::<u32>() else {
            continue;
        };
        if !process_exists(pid) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// Where an earlier bake waits while the new one is moved into place: a killed run's is put
/// back by the next run, so a SIGKILL between the two renames never loses `OUTDIR`.
fn old_name(target: &Path, pid: u32) -> PathBuf {
    target.with_file_name(format!("{}old-{pid}", staging_prefix(target)))
}

/// Puts back an earlier bake a killed run had moved aside but not yet replaced (`target` is
/// absent and the run's process is gone).
fn restore_killed(target: &Path, parent: &Path) {
    if target.exists() {
        return;
    }
    let prefix = format!("{}old-", staging_prefix(target));
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let dead = name
            .strip_prefix(&prefix)
            .and_then(|p| p.parse::<u32>().ok())
            .is_some_and(|pid| !process_exists(pid));
        if dead && std::fs::rename(entry.path(), target).is_ok() {
            return;
        }
    }
}

fn process_exists(pid: u32) -> bool {
    pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists()
}

impl Staging {
    /// The folder the bake writes into.
    pub fn dir(&self) -> &Path {
        &self.staging
    }

    /// The folder the files end up in.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The files written so far, sorted (the report's `files`, with [`REPORT`] added).
    pub fn written(&self) -> Result<Vec<String>, OutdirError> {
        entries(&self.staging).map_err(|source| OutdirError::Io {
            path: self.staging.clone(),
            source,
        })
    }

    /// Moves the finished bake into place.
    pub fn commit(mut self) -> Result<(), OutdirError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutdirError::Io { path, source }
        };
        match &self.plan {
            // rename(2) replaces an empty folder in one step.
            Plan::Fresh => {
                std::fs::rename(&self.staging, &self.target).map_err(io(&self.target))?
            }
            Plan::Replace => {
                // Checked again: a file put there during the bake must not be removed with the
                // earlier bake.
                plan_existing(&self.target, false)?;
                // Two renames (std has no atomic exchange, and lumatlas has no unsafe code):
                // between them OUTDIR is absent for an instant and the earlier bake waits under
                // a hidden name, which the next run puts back if this one is killed there.
                let old = old_name(&self.target, std::process::id());
                std::fs::rename(&self.target, &old).map_err(io(&self.target))?;
                if let Err(e) = std::fs::rename(&self.staging, &self.target) {
                    let _ = std::fs::rename(&old, &self.target);
                    return Err(io(&self.target)(e));
                }
                let _ = std::fs::remove_dir_all(&old);
            }
            Plan::Force { old_outputs } => {
                for name in old_outputs {
                    let path = self.target.join(name);
                    let removed = if path.is_dir() {
                        std::fs::remove_dir_all(&path)
                    } else {
                        std::fs::remove_file(&path)
                    };
                    match removed {
                        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                            return Err(io(&path)(e))
                        }
                        _ => {}
                    }
                }
                // A foreign file under a name this bake writes is replaced by the new one; the
                // report last, so a folder with a report holds the bake it describes.
                let mut names = self.written()?;
                names.retain(|n| n != REPORT);
                names.push(REPORT.to_string());
                for name in names {
                    let to = self.target.join(&name);
                    std::fs::rename(self.staging.join(&name), &to).map_err(io(&to))?;
                }
            }
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.staging.as_os_str().is_empty() {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
        if !self.committed {
            for dir in &self.created {
                // Only empty ones: remove_dir refuses anything else.
                let _ = std::fs::remove_dir(dir);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_names_are_lumatlas_patterns_only() {
        for name in [
            "atlas_00.png",
            "atlas_12.exr",
            "atlas_12.ktx2",
            "lightmap_03.png",
            "lightmap_03.exr",
            "lightmap_03_rgbe.png",
            "texture_00.png",
            "report.html",
            "report_atlas_01.png",
            "report_error_12.png",
            "report_worst_0.png",
        ] {
            assert!(is_output_name(name), "{name}");
        }
        for name in [
            "atlas_0.png",
            "notes.txt",
            "atlas_ab.png",
            "lightmap_03_hdr.png",
            "crosscheck",
            "scene.obj",
        ] {
            assert!(!is_output_name(name), "{name}");
        }
        assert!(is_output_name("scene.gltf.partial"));
    }

    /// A pid no process has: above Linux's largest `pid_max` (2^22).
    const DEAD: u32 = 99_999_999;

    #[test]
    fn a_file_added_during_the_bake_stops_the_replacement() {
        let parent = std::env::temp_dir().join(format!("lumatlas-added-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&parent);
        let target = parent.join("out");
        std::fs::create_dir_all(&target).unwrap();
        std::fs::write(target.join(REPORT), r#"{"files": ["report.json"]}"#).unwrap();
        let unit = prepare(&target, Path::new("elsewhere/in.glb"), false).unwrap();
        std::fs::write(unit.dir().join(REPORT), "{}").unwrap();
        std::fs::write(target.join("notes.txt"), "mine").unwrap();
        let error = unit.commit().unwrap_err();
        assert!(matches!(error, OutdirError::Foreign { .. }), "{error}");
        assert_eq!(entries(&target).unwrap(), ["notes.txt", REPORT]);
        assert_eq!(entries(&parent).unwrap(), ["out"]);
        std::fs::remove_dir_all(&parent).unwrap();
    }

    #[test]
    fn a_run_killed_between_the_renames_is_undone_by_the_next() {
        let parent = std::env::temp_dir().join(format!("lumatlas-outdir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&parent);
        let target = parent.join("out");
        // Killed after moving the earlier bake aside, before renaming its staging folder in.
        let old = old_name(&target, DEAD);
        std::fs::create_dir_all(&old).unwrap();
        std::fs::write(old.join(REPORT), r#"{"files": ["report.json"]}"#).unwrap();
        let staged = parent.join(format!("{}{DEAD}", staging_prefix(&target)));
        std::fs::create_dir_all(&staged).unwrap();
        std::fs::write(staged.join("atlas_00.png"), "half").unwrap();

        let unit = prepare(&target, Path::new("elsewhere/in.glb"), false).unwrap();
        assert!(matches!(unit.plan, Plan::Replace), "{:?}", unit.plan);
        assert!(target.join(REPORT).is_file());
        assert!(!old.exists() && !staged.exists());
        drop(unit);
        let left: Vec<String> = entries(&parent).unwrap();
        assert_eq!(left, ["out"]);
        std::fs::remove_dir_all(&parent).unwrap();
    }
}
