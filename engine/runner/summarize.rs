//! `cfp-mc summarize DIR`: rebuild `summary.json` and a complete
//! `manifest.json` from the parts in a study folder — after the shards of a
//! sharded study have all finished, or for any study folder. Every run of the
//! study must be in exactly one part, written for the same spec.

use std::path::Path;

use super::folder::{lock, manifests};
use super::record::{manifest_of, summary_of, write_json};
use super::{RunError, ENGINE_VERSION};
use crate::analysis::settling::Settling;
use crate::analysis::summary::PointAccumulator;
use crate::analysis::Summary;
use crate::store::readback::{read_digests, PartIdentity};
use crate::store::table::part_files;
use crate::store::PartPlan;
use crate::store::StudyFolder;
use crate::store::{Manifest, PartEntry};
use crate::study::{parse_study, Overrides, Study};

/// What `summarize` found and wrote.
#[derive(Debug, Clone)]
pub struct SummarizeReport {
    /// The study, as its manifests describe it.
    pub study: Study,
    /// The rebuilt summary (also in `summary.json`).
    pub summary: Summary,
    /// Part files read.
    pub parts: u64,
}

/// Rebuild `dir`'s `summary.json` and `manifest.json` from its parts.
/// With `rebuild`, a folder that lost its manifests is recovered from the
/// parts themselves, from the spec, seed and runs per point each carries.
pub fn summarize(dir: &Path, rebuild: bool) -> Result<SummarizeReport, RunError> {
    let shown = dir.display().to_string();
    let folder = StudyFolder::new(dir);
    if manifests(&folder)?.is_empty() {
        if !rebuild || part_files(&folder.parts_dir()).is_empty() {
            return Err(RunError::NoStudy(format!(
                "{shown} holds no cfp-mc study (no manifest.json, no shards/*.json){}",
                if part_files(&folder.parts_dir()).is_empty() {
                    ""
                } else {
                    "; its parts carry their spec: `cfp-mc summarize --rebuild` recovers the folder from them"
                }
            )));
        }
        let _lock = lock(&folder, None)?;
        recover_manifest(&folder)?;
    }
    let _lock = lock(&folder, None)?;
    let found = manifests(&folder)?;
    let Some((first_path, first)) = found.first().cloned() else {
        return Err(RunError::NoStudy(format!("{shown} holds no cfp-mc study (no manifest.json, no shards/*.json)")));
    };
    consistent(&found)?;
    let study = first
        .study(&format!("{} (spec)", first_path.display()))
        .and_then(|s| s.with_overrides(Overrides { runs: Some(first.runs_per_point), seed: Some(first.seed) }))
        .map_err(|e| RunError::Folder(format!("the spec in {} does not parse: {e}", first_path.display())))?;
    if study.is_rare() || study.estimation().target_rel_ci.is_some() {
        return Err(RunError::Folder(format!(
            "{shown} holds a study that decides what to run as it goes (method = \"{}\"{}); its summary comes \
             from the run itself: `cfp-mc run <spec> --out {shown} --resume` rebuilds it from the parts",
            study.estimation().method.name(),
            if study.estimation().target_rel_ci.is_some() { ", target_rel_ci" } else { "" }
        )));
    }
    let total = study.total_runs();
    let names: Vec<String> = part_files(&folder.parts_dir())
        .iter()
        .map(|p| p.file_name().unwrap_or_default().to_string_lossy().into_owned())
        .collect();
    let mut seen = vec![false; total as usize];
    let mut duplicates = 0u64;
    let mut points: Vec<PointAccumulator> = vec![PointAccumulator::new(Settling::of(&study)); study.points() as usize];
    let mut parts = Vec::new();
    for name in &names {
        // Every part must be vouched for by a manifest, bit for bit.
        let Some(listed) = found.iter().flat_map(|(_, m)| m.parts.iter()).find(|p| p.file == *name) else {
            return Err(RunError::Folder(format!(
                "{}: no manifest lists it (a stale part of another layout?); remove it or run the study again with --force",
                folder.parts_dir().join(name).display()
            )));
        };
        if listed.digest.is_empty() {
            return Err(RunError::Folder(format!(
                "{}: its manifest records no digest, so cfp-mc cannot vouch for its rows; run the study (or its \
                 shard) again with --resume",
                folder.parts_dir().join(name).display()
            )));
        }
        let identity = PartIdentity {
            spec_hash: first.spec_hash.clone(),
            seed: first.seed,
            runs_per_point: first.runs_per_point,
            engine_version: ENGINE_VERSION.to_string(),
            digest: Some(listed.digest.clone()),
        };
        let rows = read_digests(&folder.parts_dir().join(name), Some(&identity))
            .map_err(|e| RunError::Folder(e.to_string()))?;
        for r in &rows {
            match seen.get_mut(r.run_id as usize) {
                Some(s) if !*s => *s = true,
                Some(_) => duplicates += 1,
                None => {
                    return Err(RunError::Folder(format!("{name}: run {} is beyond the study's {total}", r.run_id)))
                }
            }
            points[r.point as usize].add(r);
        }
        parts.push(PartEntry {
            file: name.clone(),
            first_run: rows.first().map_or(0, |r| r.run_id),
            runs: rows.len() as u64,
            digest: listed.digest.clone(),
        });
    }
    if duplicates > 0 {
        return Err(RunError::Folder(format!("{shown}: {duplicates} runs appear in more than one part")));
    }
    let missing = missing_ranges(&seen);
    if !missing.is_empty() {
        let count: u64 = missing.iter().map(|(a, b)| b - a).sum();
        let shown_ranges: Vec<String> = missing.iter().take(5).map(|(a, b)| format!("{a}..{b}")).collect();
        return Err(RunError::Folder(format!(
            "{shown}: {count} of {total} runs are missing (runs {}{}); finish the shards (or run with --resume) first",
            shown_ranges.join(", "),
            if missing.len() > 5 { ", …" } else { "" }
        )));
    }
    let mut summary = summary_of(&study, points);
    super::record::explain(&mut summary, &study, &folder)?;
    write_json(&folder.summary(), &serde_json::to_value(&summary).expect("serialisable"))?;
    let plan = PartPlan::new(total, first.part_runs, None);
    manifest_of(&study, &plan, first.lanes, &parts, true).write(&folder.manifest())?;
    Ok(SummarizeReport { study, summary, parts: names.len() as u64 })
}

/// Every manifest's spec matches its hash, and all describe one study.
fn consistent(found: &[(std::path::PathBuf, Manifest)]) -> Result<(), RunError> {
    let (first_path, first) = &found[0];
    for (path, m) in found {
        if m.expected_hash() != m.spec_hash {
            return Err(RunError::Folder(format!(
                "{}: its spec text does not match its spec hash {} (edited by hand?)",
                path.display(),
                m.spec_hash
            )));
        }
    }
    for (path, m) in &found[1..] {
        if let Some(what) = first.identity_mismatch(m) {
            return Err(RunError::Folder(format!(
                "{} and {} describe different studies ({what})",
                first_path.display(),
                path.display()
            )));
        }
    }
    Ok(())
}

/// Ranges `a..b` of run ids not seen.
fn missing_ranges(seen: &[bool]) -> Vec<(u64, u64)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &s) in seen.iter().enumerate() {
        match (s, start) {
            (false, None) => start = Some(i as u64),
            (true, Some(a)) => {
                out.push((a, i as u64));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        out.push((a, seen.len() as u64));
    }
    out
}

/// Write `folder`'s `manifest.json` from its parts alone: every part
/// carries the spec text, its hash, the seed, the runs per point and the
/// engine version in its metadata. The parts must agree on all of them and
/// the spec must give its hash; their digests are taken as they are now.
/// `summarize` then reads every part against that manifest as usual.
fn recover_manifest(folder: &StudyFolder) -> Result<(), RunError> {
    let bad = |path: &Path, why: String| RunError::Folder(format!("{}: {why}", path.display()));
    let mut identity: Option<Vec<(String, String)>> = None;
    let mut entries = Vec::new();
    for path in part_files(&folder.parts_dir()) {
        let (meta, reader) =
            crate::store::readback::open_projected(&path, &["run_id"]).map_err(|e| bad(&path, e.reason))?;
        let keys = ["cfp_mc.spec", "cfp_mc.spec_hash", "cfp_mc.seed", "cfp_mc.runs_per_point", "cfp_mc.engine_version"];
        let mine: Vec<(String, String)> = keys
            .iter()
            .map(|k| (k.to_string(), meta.iter().find(|(m, _)| m == k).map_or(String::new(), |(_, v)| v.clone())))
            .collect();
        if mine.iter().any(|(_, v)| v.is_empty()) {
            return Err(bad(&path, "carries no cfp-mc metadata: not a part cfp-mc wrote".into()));
        }
        match &identity {
            None => identity = Some(mine),
            Some(first) if *first != mine => {
                return Err(bad(&path, "was written for another study than the other parts".into()))
            }
            Some(_) => {}
        }
        let mut ids = Vec::new();
        for batch in reader {
            let batch = batch.map_err(|e| bad(&path, e.to_string()))?;
            let col = batch
                .column(0)
                .as_any()
                .downcast_ref::<arrow_array::Int64Array>()
                .ok_or_else(|| bad(&path, "no run_id".into()))?;
            ids.extend(col.values().iter().map(|&v| v as u64));
        }
        let name = path.file_name().unwrap_or_default().to_string_lossy().to_string();
        let digest = crate::store::file_digest(&path).map_err(|e| bad(&path, e.to_string()))?;
        entries.push(PartEntry {
            file: name,
            first_run: ids.first().copied().unwrap_or(0),
            runs: ids.len() as u64,
            digest,
        });
    }
    let id = identity.expect("at least one part");
    let get = |k: &str| id.iter().find(|(m, _)| m == k).map(|(_, v)| v.clone()).unwrap_or_default();
    let (spec, hash) = (get("cfp_mc.spec"), get("cfp_mc.spec_hash"));
    if crate::study::spec_hash(&spec) != hash {
        return Err(RunError::Folder(format!("the parts' spec does not give their spec hash {hash}")));
    }
    if get("cfp_mc.engine_version") != ENGINE_VERSION {
        return Err(RunError::Folder(format!(
            "the parts were written by cfp-mc {}, not {ENGINE_VERSION}: rebuild with that engine",
            get("cfp_mc.engine_version")
        )));
    }
    let parse =
        |k: &str| get(k).parse::<u64>().map_err(|_| RunError::Folder(format!("the parts' {k} is not a number")));
    let (runs, seed) = (parse("cfp_mc.runs_per_point")?, parse("cfp_mc.seed")?);
    let study = parse_study(&spec, "the parts' spec")
        .and_then(|s| s.with_overrides(Overrides { runs: Some(runs), seed: Some(seed) }))
        .map_err(|e| RunError::Folder(format!("the parts' spec does not parse: {e}")))?;
    entries.sort_by_key(|e| e.first_run);
    let part_runs = entries.iter().map(|e| e.runs).max().unwrap_or(1);
    let plan = PartPlan::new(study.total_runs(), part_runs, None);
    manifest_of(&study, &plan, 0, &entries, false).write(&folder.manifest())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::missing_ranges;

    #[test]
    fn missing_ranges_are_half_open() {
        assert_eq!(missing_ranges(&[true, false, false, true, false]), vec![(1, 3), (4, 5)]);
        assert!(missing_ranges(&[true, true]).is_empty());
    }
}
