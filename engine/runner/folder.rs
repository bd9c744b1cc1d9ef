//! The study folder is the user's data. Before a run writes anything:
//! - the folder must be safe to write: not empty, `/`, or a system folder;
//! - a folder that holds files must be a cfp-mc study folder (a manifest);
//! - one writer at a time: `run`, `--resume` and `summarize` lock the
//!   folder itself exclusively (a folder that holds files cannot be unlinked
//!   away from its holder, as a lock file could); the shards of one study
//!   lock it shared, each with an exclusive lock of its own
//!   (`shards/shard-I-of-N.lock`), so shards run side by side while a whole
//!   run, a `summarize` or the same shard twice are refused with the holder's
//!   pid (from `.lock`, which only names it);
//! - cfp-mc follows no symbolic link at its own names: its files are opened
//!   with `O_NOFOLLOW` or replaced by rename, and a subfolder it writes
//!   (`parts/`, `shards/`, `traces/`, `report/`) must be a real folder;
//! - `--force` removes only what cfp-mc wrote there: the parts the manifests
//!   list (or that carry cfp-mc's metadata), the manifests, `summary.json` and
//!   `traces/traces.parquet`; anything else stays, and a foreign file in
//!   `parts/` makes the run refuse.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use super::RunError;
use crate::store::folder::{is_part_file_name, TEMP_PREFIX};
use crate::store::Manifest;
use crate::store::Shard;
use crate::store::StudyFolder;

/// Folders never written into, whatever `--out` or `[output] dir` says.
const SYSTEM_DIRS: &[&str] = &[
    "/", "/bin", "/boot", "/dev", "/etc", "/home", "/lib", "/lib32", "/lib64", "/opt", "/proc", "/root", "/run",
    "/sbin", "/srv", "/sys", "/tmp", "/usr", "/var",
];

/// Refuse an output folder that is empty, `/`, a system folder or the home
/// folder itself.
pub fn check_out_dir(dir: &Path) -> Result<(), RunError> {
    let unsafe_dir = |why: &str| RunError::UnsafeDir { path: dir.display().to_string(), why: why.to_string() };
    if dir.as_os_str().is_empty() {
        return Err(unsafe_dir("the output folder is empty: name one"));
    }
    let absolute = if dir.is_absolute() {
        dir.to_path_buf()
    } else {
        std::env::current_dir().map(|c| c.join(dir)).unwrap_or_else(|_| dir.to_path_buf())
    };
    // Resolve what exists (symlinks, `..`), keep the rest as written.
    let resolved = std::fs::canonicalize(&absolute).unwrap_or_else(|_| normalise(&absolute));
    let shown = resolved.display().to_string();
    if SYSTEM_DIRS.contains(&shown.as_str()) {
        return Err(unsafe_dir("a system folder"));
    }
    if std::env::var_os("HOME").is_some_and(|h| Path::new(&h) == resolved) {
        return Err(unsafe_dir("the home folder itself"));
    }
    // The folder itself is one of cfp-mc's names: never followed when it is
    // a link (a link to an empty folder would be written, and its target
    // later removed from, through it).
    if std::fs::symlink_metadata(dir).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(unsafe_dir(&format!(
            "it is a symbolic link (to {}); cfp-mc writes into no folder through one: pass the target itself",
            std::fs::read_link(dir).map(|t| t.display().to_string()).unwrap_or_else(|_| "?".into())
        )));
    }
    Ok(())
}

/// `p` with `.` and `..` components resolved textually.
fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            std::path::Component::ParentDir => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

/// The manifests in `folder`: `manifest.json` and every `shards/*.json`.
pub fn manifests(folder: &StudyFolder) -> Result<Vec<(PathBuf, Manifest)>, RunError> {
    let mut paths = Vec::new();
    let top = folder.manifest();
    if top.exists() {
        paths.push(top);
    }
    if let Ok(entries) = std::fs::read_dir(folder.shards_dir()) {
        let mut shard: Vec<PathBuf> =
            entries.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "json")).collect();
        shard.sort();
        paths.extend(shard);
    }
    paths.into_iter().map(|p| Manifest::read(&p).map(|m| (p, m)).map_err(RunError::from)).collect()
}

/// The folder's lock, held while this process writes it; released on drop
/// (and by the system if the process dies).
#[derive(Debug)]
pub struct FolderLock {
    _files: Vec<File>,
}

/// Open (creating) the lock file at `path`, never through a symbolic link.
fn lock_file(path: &Path) -> Result<File, RunError> {
    use std::os::unix::fs::OpenOptionsExt;
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
        .map_err(|source| match source.raw_os_error() {
            Some(libc::ELOOP) => RunError::UnsafeDir {
                path: path.display().to_string(),
                why: "it is a symbolic link; cfp-mc writes none of its files through one".into(),
            },
            Some(libc::EISDIR) => RunError::UnsafeDir {
                path: path.display().to_string(),
                why: "it is a folder where cfp-mc keeps its lock file; remove that folder (cfp-mc did not make it)"
                    .into(),
            },
            _ => RunError::Options(format!("cannot open the lock file {}: {source}", path.display())),
        })
}

/// The folder itself, opened to be locked.
fn folder_handle(folder: &StudyFolder) -> Result<File, RunError> {
    File::open(folder.root()).map_err(|source| RunError::OutDir { path: folder.root().display().to_string(), source })
}

/// The pid a lock file names, if any.
fn holder(f: &mut File) -> String {
    let mut s = String::new();
    let _ = f.rewind();
    let _ = f.read_to_string(&mut s);
    match s.trim() {
        "" => "another cfp-mc".to_string(),
        pid => format!("cfp-mc pid {pid}"),
    }
}

/// Write this process's pid into a lock file it holds exclusively.
fn claim(f: &mut File) {
    let _ = f.set_len(0);
    let _ = f.rewind();
    let _ = write!(f, "{}", std::process::id());
    let _ = f.flush();
}

/// Take `folder`'s lock: exclusive for a whole study or `summarize`
/// (`shard = None`), shared plus the shard's own exclusive lock for a shard.
pub fn lock(folder: &StudyFolder, shard: Option<Shard>) -> Result<FolderLock, RunError> {
    let busy = |who: String| RunError::Busy { path: folder.root().display().to_string(), holder: who };
    let dir = folder_handle(folder)?;
    let mut pid = lock_file(&folder.lock())?;
    match shard {
        None => {
            if dir.try_lock().is_err() {
                let mut who = holder(&mut pid);
                if who == "another cfp-mc" {
                    who = shard_holders(folder).unwrap_or(who);
                }
                return Err(busy(who));
            }
            claim(&mut pid);
            Ok(FolderLock { _files: vec![dir, pid] })
        }
        Some(s) => {
            if dir.try_lock_shared().is_err() {
                return Err(busy(holder(&mut pid)));
            }
            let path = folder.shards_dir().join(format!("shard-{}-of-{}.lock", s.index, s.count));
            let mut own = lock_file(&path)?;
            if own.try_lock().is_err() {
                return Err(busy(format!("{} (shard {s})", holder(&mut own))));
            }
            claim(&mut own);
            Ok(FolderLock { _files: vec![dir, own] })
        }
    }
}

/// Create `dir` (a subfolder cfp-mc writes) if it is missing; refuse it when
/// it is a symbolic link, whose target cfp-mc would write or delete in.
pub fn own_subdir(dir: &Path) -> Result<(), RunError> {
    crate::store::folder::own_subdir(dir).map_err(|e| match e {
        crate::store::OutputError::Link { path } => {
            RunError::UnsafeDir { path, why: "it is a symbolic link; cfp-mc writes into no folder through one".into() }
        }
        other => RunError::Output(other),
    })
}

/// The pids of the shards holding `folder`, for a refused whole run.
fn shard_holders(folder: &StudyFolder) -> Option<String> {
    let mut pids = Vec::new();
    for e in std::fs::read_dir(folder.shards_dir()).ok()?.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "lock") {
            if let Ok(mut f) = File::open(&p) {
                if f.try_lock_shared().is_err() {
                    pids.push(holder(&mut f));
                }
            }
        }
    }
    (!pids.is_empty()).then(|| format!("its shards ({})", pids.join(", ")))
}

/// Refuse a folder that holds files but no cfp-mc manifest. What a cfp-mc
/// writer creates before its first manifest (the lock, `parts/`, `shards/`,
/// its temporaries) does not count: shards starting together see each
/// other's.
pub fn check_ours(folder: &StudyFolder, found: &[(PathBuf, Manifest)]) -> Result<(), RunError> {
    for sub in [folder.parts_dir(), folder.shards_dir(), folder.traces_dir(), folder.report_dir()] {
        if std::fs::symlink_metadata(&sub).is_ok_and(|m| m.file_type().is_symlink()) {
            return own_subdir(&sub);
        }
    }
    if !found.is_empty() {
        return Ok(());
    }
    use crate::store::folder::{LOCK, PARTS_DIR, SHARDS_DIR, TRACES_DIR};
    // `cfp-mc trace` before `run` leaves its traces in `traces/`: ours.
    let traces_ours = std::fs::read_dir(folder.traces_dir()).is_ok_and(|it| {
        it.flatten().all(|e| e.path().extension().is_some_and(|x| x == "parquet") && written_by_us(&e.path()))
    });
    let foreign = std::fs::read_dir(folder.root()).is_ok_and(|it| {
        it.flatten().any(|e| {
            let n = e.file_name().to_string_lossy().to_string();
            let ours = n == LOCK || n == PARTS_DIR || n == SHARDS_DIR || n.starts_with(TEMP_PREFIX);
            !(ours || (n == TRACES_DIR && traces_ours))
        })
    });
    if foreign {
        return Err(RunError::NotOurs { path: folder.root().display().to_string() });
    }
    // Without a manifest, a file in `parts/` is ours only if its metadata
    // says so (another writer's part); the user's own is not replaced.
    for e in std::fs::read_dir(folder.parts_dir()).into_iter().flatten().flatten() {
        let path = e.path();
        if !written_by_us(&path) {
            return Err(RunError::Foreign { path: path.display().to_string() });
        }
    }
    Ok(())
}

/// Whether the Parquet file at `path` was written by cfp-mc (its metadata
/// names the spec hash).
fn written_by_us(path: &Path) -> bool {
    crate::store::readback::open_projected(path, &[])
        .is_ok_and(|(meta, _)| meta.iter().any(|(k, _)| k == "cfp_mc.spec_hash"))
}

/// Under `--force`, remove what cfp-mc wrote in `folder`: the parts the
/// manifests list or that carry cfp-mc metadata (all of them for a whole
/// study; a shard only its `own` parts), the manifests and `summary.json` (a
/// whole study), `traces/traces.parquet`, and leftover temporary files.
/// A foreign file in `parts/` is refused, not removed.
pub fn force_clear(
    folder: &StudyFolder,
    found: &[(PathBuf, Manifest)],
    own: Option<&[String]>,
) -> Result<(), RunError> {
    let io = |p: &Path| {
        let shown = p.display().to_string();
        move |source| RunError::Output(crate::store::OutputError::Io { path: shown, source })
    };
    let listed: Vec<&str> = found.iter().flat_map(|(_, m)| m.parts.iter().map(|p| p.file.as_str())).collect();
    let parts = folder.parts_dir();
    if let Ok(entries) = std::fs::read_dir(&parts) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let path = e.path();
            let ours = is_part_file_name(&name) && (listed.contains(&name.as_str()) || written_by_us(&path));
            if !ours {
                return Err(RunError::Foreign { path: path.display().to_string() });
            }
            if own.is_none_or(|o| o.contains(&name)) {
                std::fs::remove_file(&path).map_err(io(&path))?;
            }
        }
    }
    if own.is_none() {
        for (p, _) in found {
            std::fs::remove_file(p).map_err(io(p))?;
        }
        for p in [folder.summary(), folder.traces()] {
            if p.exists() {
                std::fs::remove_file(&p).map_err(io(&p))?;
            }
        }
        // The report of the study replaced would sit beside the new data.
        crate::store::folder::OwnedFiles::clear(&folder.report_dir());
    }
    // A shard's temporaries beside it may be another shard's, being written.
    if own.is_none() {
        remove_temporaries(folder);
    }
    Ok(())
}

/// Remove the temporary files a killed writer left in the folder (only by a
/// run that has the folder to itself: a shard's neighbours write theirs
/// there too).
pub fn remove_temporaries(folder: &StudyFolder) {
    if let Ok(entries) = std::fs::read_dir(folder.root()) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with(TEMP_PREFIX) && name.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Part files in `parts/` that `plan_names` does not hold: stale rows that a
/// reader would count twice.
pub fn stray_parts(folder: &StudyFolder, plan_names: &[String]) -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_dir(folder.parts_dir())
        .map(|it| {
            it.flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|n| !plan_names.contains(n))
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}
