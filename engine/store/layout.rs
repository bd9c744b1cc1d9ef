//! Where a study's runs go: fixed run ranges per Parquet part, which parts a
//! shard owns, and the manifest of a (sharded) run. Parts are named by their
//! index, so shards of one study write disjoint files into one folder.

use std::path::PathBuf;

use super::folder::StudyFolder;
use super::shard::Shard;

/// One part: runs `first..end` in `part-<index>.parquet`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PartSpec {
    /// Part number (global across shards).
    pub index: u64,
    /// First run id.
    pub first: u64,
    /// One past the last run id.
    pub end: u64,
}

impl PartSpec {
    /// The part's file name.
    pub fn file_name(&self) -> String {
        super::folder::part_file_name(self.index)
    }

    /// Runs in the part.
    pub fn runs(&self) -> u64 {
        self.end - self.first
    }
}

/// The parts of a study of `total` runs in blocks of `part_runs`, and the
/// ones `shard` owns (every `N`-th part, starting at part `I-1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PartPlan {
    /// Runs in the study.
    pub total: u64,
    /// Runs per part (the last part may be shorter).
    pub part_runs: u64,
    /// The shard this process runs, if any.
    pub shard: Option<Shard>,
}

impl PartPlan {
    /// The plan for `total` runs with at most `part_runs` per part. A sharded
    /// study uses parts of at most ⌈total/N⌉ runs, so that every shard has work.
    pub fn new(total: u64, part_runs: u64, shard: Option<Shard>) -> Self {
        let mut part_runs = part_runs.max(1);
        if let Some(s) = shard {
            part_runs = part_runs.min(total.div_ceil(s.count).max(1));
        }
        PartPlan { total, part_runs, shard }
    }

    /// Every part of the study, in run order.
    pub fn all(&self) -> impl Iterator<Item = PartSpec> + '_ {
        (0..self.total.div_ceil(self.part_runs)).map(|index| PartSpec {
            index,
            first: index * self.part_runs,
            end: ((index + 1) * self.part_runs).min(self.total),
        })
    }

    /// The parts this process runs.
    pub fn owned(&self) -> Vec<PartSpec> {
        self.all().filter(|p| self.shard.is_none_or(|s| p.index % s.count == s.index - 1)).collect()
    }

    /// The manifest this process keeps: `manifest.json` for a whole study,
    /// `_shards/shard-I-of-N.json` for a shard (a folder readers skip).
    pub fn manifest_path(&self, folder: &StudyFolder) -> PathBuf {
        match self.shard {
            None => folder.manifest(),
            Some(s) => folder.shard_manifest(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_parts() {
        for total in [1u64, 5, 100, 1000, 16385] {
            for n in 1..=6u64 {
                let mut seen = vec![0u32; total as usize];
                for i in 1..=n {
                    let plan = PartPlan::new(total, 16384, Some(Shard { index: i, count: n }));
                    for p in plan.owned() {
                        for id in p.first..p.end {
                            seen[id as usize] += 1;
                        }
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "total {total}, {n} shards");
            }
        }
    }

    #[test]
    fn shard_syntax() {
        assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 2, count: 4 }));
        for bad in ["3/2", "0/2", "1/0", "x", "1/", "/2", "1-2", "-1/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
