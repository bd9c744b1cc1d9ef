//! Opening the study folder for a run: what an existing study in it means
//! for this one (refuse, resume or replace: [`Existing`]), whether a shard
//! fits the shards already there, and which parts the run may keep.

use std::path::PathBuf;

use super::record::manifest_of;
use super::{folder, Existing, RunError, RunOptions};
use crate::integrate::lanes::LaneWidth;
use crate::store::Manifest;
use crate::store::PartEntry;
use crate::store::PartPlan;
use crate::store::Shard;
use crate::store::StudyFolder;
use crate::study::Study;

/// Check the folder against `opts` and take its lock ([`folder`]): a
/// folder that is unsafe, holds files cfp-mc did not write, or holds another
/// study is refused; an existing study is refused unless `--resume` matches
/// it or `--force` replaces it; parts that do not belong to the plan are
/// refused. Returns the part plan in force (a resumed study keeps the layout
/// its parts were written with), the lock, and the parts the study's own
/// manifest lists (with their digests, for `--resume`).
pub(super) fn open_folder(
    study: &Study,
    opts: &RunOptions,
    folder: &StudyFolder,
    lanes: LaneWidth,
) -> Result<(PartPlan, folder::FolderLock, Vec<PartEntry>), RunError> {
    let before = Debris::before(folder, opts);
    let opened = open_checked(study, opts, folder, lanes);
    if opened.is_err() {
        before.sweep(folder, opts);
    }
    opened
}

/// What existed of the folder before a run opened it, so that a refused run
/// leaves nothing behind: the folder, its lock, `parts/`, `shards/` and the
/// shard's lock file that the refused run created.
struct Debris {
    root: bool,
    lock: bool,
    parts: bool,
    shards: bool,
    shard_lock: bool,
}

impl Debris {
    fn shard_lock(folder: &StudyFolder, opts: &RunOptions) -> Option<PathBuf> {
        opts.shard.map(|s| folder.shards_dir().join(format!("shard-{}-of-{}.lock", s.index, s.count)))
    }

    fn before(folder: &StudyFolder, opts: &RunOptions) -> Debris {
        let here = |p: &std::path::Path| std::fs::symlink_metadata(p).is_ok();
        Debris {
            root: here(folder.root()),
            lock: here(&folder.lock()),
            parts: here(&folder.parts_dir()),
            shards: here(&folder.shards_dir()),
            shard_lock: Self::shard_lock(folder, opts).is_none_or(|p| here(&p)),
        }
    }

    /// Remove what the refused run created (folders only while empty; a
    /// lock file only while no other process holds it); a refused shard
    /// removes only its own lock file.
    fn sweep(&self, folder: &StudyFolder, opts: &RunOptions) {
        let remove_unheld = |p: &std::path::Path| {
            if std::fs::File::open(p).is_ok_and(|f| f.try_lock().is_ok()) {
                let _ = std::fs::remove_file(p);
            }
        };
        if !self.shard_lock {
            if let Some(p) = Self::shard_lock(folder, opts) {
                remove_unheld(&p);
            }
        }
        if opts.shard.is_some() {
            // The folder, its lock, `parts/` and `shards/` are the shards'
            // together: a shard beside this one may be about to write into
            // them (a refused shard took `parts/` from under one that was
            // about to write its first part).
            return;
        }
        if !self.shards {
            let _ = std::fs::remove_dir(folder.shards_dir());
        }
        if !self.parts {
            let _ = std::fs::remove_dir(folder.parts_dir());
        }
        if !self.lock {
            remove_unheld(&folder.lock());
        }
        if !self.root {
            let _ = std::fs::remove_dir(folder.root());
        }
    }
}

/// [`open_folder`]'s checks, which may leave what they created on refusal.
fn open_checked(
    study: &Study,
    opts: &RunOptions,
    folder: &StudyFolder,
    lanes: LaneWidth,
) -> Result<(PartPlan, folder::FolderLock, Vec<PartEntry>), RunError> {
    let dir = folder.root();
    folder::check_out_dir(dir)?;
    // A rare-event study writes one part per batch its estimator asks for,
    // with consecutive run ids: any part index below the budget may occur.
    let part_runs = if study.is_rare() { 1 } else { opts.part_runs };
    let mut plan = PartPlan::new(study.total_runs(), part_runs, opts.shard);
    folder::check_ours(folder, &folder::manifests(folder)?)?;
    std::fs::create_dir_all(dir).map_err(|source| RunError::OutDir { path: dir.display().to_string(), source })?;
    folder::own_subdir(&folder.parts_dir())?;
    if plan.shard.is_some() {
        folder::own_subdir(&folder.shards_dir())?;
    }
    let lock = folder::lock(folder, plan.shard)?;
    // Read again under the lock: what another writer left is now settled.
    let found = folder::manifests(folder)?;
    let manifest_path = plan.manifest_path(folder);
    let asked = manifest_of(study, &plan, 0, &[], false);
    if let Some(s) = plan.shard {
        shard_fits(folder, &found, s, opts.existing == Existing::Replace)?;
    }
    let found = if plan.shard.is_some()
        && opts.existing == Existing::Replace
        && found.iter().any(|(p, _)| *p == folder.manifest())
    {
        // A shard forced into a whole study: the whole study goes (its
        // manifest and summary would count rows the shards replace).
        folder::force_clear(folder, &found, None)?;
        Vec::new()
    } else {
        found
    };
    if opts.existing != Existing::Replace {
        for (path, m) in &found {
            if let Some(what) = asked.identity_mismatch(m) {
                return Err(RunError::Mismatch { path: path.display().to_string(), what });
            }
        }
        match found.iter().find(|(p, _)| *p == manifest_path) {
            Some((_, m)) if opts.existing == Existing::Resume => plan.part_runs = m.part_runs.max(1),
            Some(_) => {
                return Err(RunError::Exists {
                    path: dir.display().to_string(),
                    manifest: manifest_path.display().to_string(),
                })
            }
            None if plan.shard.is_none() && !found.is_empty() => {
                return Err(RunError::Options(format!(
                    "{} holds shards of this study ({}): run the remaining shards with --shard I/N and merge \
                     them with `cfp-mc summarize {}`, or pass --force to replace them with a whole run",
                    dir.display(),
                    found[0].0.display(),
                    dir.display()
                )))
            }
            None => {}
        }
    } else {
        let own: Option<Vec<String>> = plan.shard.map(|_| plan.owned().iter().map(|p| p.file_name()).collect());
        folder::force_clear(folder, &found, own.as_deref())?;
    }
    // A shard shares the folder with shards that may be writing: their
    // temporaries are not debris (removing one failed that shard's part).
    if plan.shard.is_none() {
        folder::remove_temporaries(folder);
    }
    let names: Vec<String> = plan.all().map(|p| p.file_name()).collect();
    let stray = folder::stray_parts(folder, &names);
    if !stray.is_empty() {
        return Err(RunError::Stray {
            path: folder.parts_dir().display().to_string(),
            parts: stray,
            part_runs: plan.part_runs,
        });
    }
    // The parts the study's manifest vouches for (by digest), for `--resume`.
    let vouched = match found.into_iter().find(|(p, _)| *p == manifest_path) {
        Some((_, m)) if opts.existing == Existing::Resume => m.parts,
        _ => Vec::new(),
    };
    manifest_of(study, &plan, lanes.lanes(), &[], false).write(&manifest_path)?;
    Ok((plan, lock, vouched))
}

/// Whether shard `s` may run in `folder`, which holds the manifests `found`:
/// not into a whole study (its manifest counts every part; `--force`
/// replaces it), and never beside shards of another count (their parts are
/// of another size and would overwrite each other's).
fn shard_fits(folder: &StudyFolder, found: &[(PathBuf, Manifest)], s: Shard, force: bool) -> Result<(), RunError> {
    let dir = folder.root().display();
    if !force && found.iter().any(|(p, _)| *p == folder.manifest()) {
        return Err(RunError::Options(format!(
            "{dir} holds the whole study (manifest.json): a shard runs into an empty folder or beside the other \
             shards of its study; choose another --out, or pass --force to replace the whole study with shards"
        )));
    }
    let other = found.iter().find_map(|(p, _)| {
        let name = p.file_stem()?.to_string_lossy().to_string();
        let count: u64 = name.strip_prefix("shard-")?.split("-of-").nth(1)?.parse().ok()?;
        (count != s.count).then_some(count)
    });
    if let Some(n) = other {
        return Err(RunError::Options(format!(
            "{dir} holds shards of {n} (shards/shard-*-of-{n}.json), not of {}: run --shard I/{n}, or start \
             again in an empty folder",
            s.count
        )));
    }
    Ok(())
}
