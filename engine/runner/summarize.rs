//! `cfp-mc summarize DIR`: rebuild `summary.json` and a complete
//! `manifest.json` from the parts in a study folder — after the shards of a
//! sharded study have all finished, or for any study folder. Every run of the
//! study must be in exactly one part, written for the same spec.

use std::path::Path;

use super::folder::{lock, manifests};
use super::record::{manifest_of, summary_of, write_json};
use super::{RunError, ENGINE_VERSION};
use crate::output::readback::{read_digests, PartIdentity};
use crate::output::summary::PointAccumulator;
use crate::output::table::part_files;
use crate::output::{PartEntry, PartPlan, StudyFolder, Summary};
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
pub fn summarize(dir: &Path) -> Result<SummarizeReport, RunError> {
    let shown = dir.display().to_string();
    let folder = StudyFolder::new(dir);
    if manifests(&folder)?.is_empty() {
        return Err(RunError::NoStudy(format!("{shown} holds no cfp-mc study (no manifest.json, no shards/*.json)")));
    }
    let _lock = lock(&folder, None)?;
    let found = manifests(&folder)?;
    let Some((first_path, first)) = found.first().cloned() else {
        return Err(RunError::NoStudy(format!("{shown} holds no cfp-mc study (no manifest.json, no shards/*.json)")));
    };
    for (path, m) in &found {
        if crate::study::spec_hash(&m.spec) != m.spec_hash {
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
    let study = parse_study(&first.spec, &format!("{} (spec)", first_path.display()))
        .and_then(|s| s.with_overrides(Overrides { runs: Some(first.runs_per_point), seed: Some(first.seed) }))
        .map_err(|e| RunError::Folder(format!("the spec in {} does not parse: {e}", first_path.display())))?;
    if study.is_rare() || study.estimation.target_rel_ci.is_some() {
        return Err(RunError::Folder(format!(
            "{shown} holds a study that decides what to run as it goes (method = \"{}\"{}); its summary comes \
             from the run itself: `cfp-mc run <spec> --out {shown} --resume` rebuilds it from the parts",
            study.estimation.method.name(),
            if study.estimation.target_rel_ci.is_some() { ", target_rel_ci" } else { "" }
        )));
    }
    let total = study.total_runs();
    let names: Vec<String> = part_files(&folder.parts_dir())
        .iter()
        .map(|p| p.file_name().unwrap_or_default().to_string_lossy().into_owned())
        .collect();
    let mut seen = vec![false; total as usize];
    let mut duplicates = 0u64;
    let mut points: Vec<PointAccumulator> = vec![PointAccumulator::new(study.settle); study.points() as usize];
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

#[cfg(test)]
mod tests {
    use super::missing_ranges;

    #[test]
    fn missing_ranges_are_half_open() {
        assert_eq!(missing_ranges(&[true, false, false, true, false]), vec![(1, 3), (4, 5)]);
        assert!(missing_ranges(&[true, true]).is_empty());
    }
}
