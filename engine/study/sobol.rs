//! `[study] method = "sobol"` and `[sobol]`: Saltelli's design for
//! variance-based sensitivity (docs/guide.md "Which tolerance to tighten").
//!
//! The input groups are the per-run `[vary]` keys, in registry order, and
//! `disk`: everything else drawn at random (the disk's waviness and bumps,
//! per-bump draws, sensor noise, calibration errors), so that what the
//! tolerances do not explain is measured too, not mistaken for noise. With
//! `D` groups and `runs = N` base samples the study has `N (D + 2)` runs;
//! run `j (D + 2) + b` is block `b` of base sample `j` (A, then A_B⁽ⁱ⁾ for
//! each group, then B: SALib's layout). Base sample `j` has the points
//! `a_j` and `b_j` in the unit cube of the keys, from an Owen-scrambled
//! Sobol sequence (`sobol_burley`: dimensions 0..k for A, k..2k for B) or
//! pseudo-random streams, and two disks (stream indices `2j` and `2j + 1`).

use super::error::Ctx;
use super::raw::RawStudy;
use super::stream::stream;
use super::varied::Varied;
use crate::stats::F64_STATS;

/// Where the base points come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sequence {
    /// An Owen-scrambled Sobol sequence, seeded by the study's seed (at most [`MAX_SOBOL_POINTS`]).
    Sobol,
    /// Pseudo-random streams keyed by (seed, base sample).
    Random,
}

/// The most base samples the Sobol sequence has (`sobol_burley`: 2^16).
pub const MAX_SOBOL_POINTS: u64 = 1 << 16;

/// The fewest base samples a Sobol study takes (**chosen**): 20, below
/// which one slider more or less moves an index by more than its size.
pub const MIN_BASE_SAMPLES: u64 = 20;

/// The name of the group of everything else drawn at random.
pub const DISK_GROUP: &str = "disk";

/// The default outputs.
pub const DEFAULT_OUTPUTS: [&str; 4] = ["pass", "fhm_rms_nm", "v_peak_v", "margin_per_s"];

/// The validated design.
#[derive(Clone, Debug, PartialEq)]
pub struct SobolDesign {
    /// The input groups: the per-run `[vary]` keys (the keys of one
    /// `[correlation]` joined as one group, `a+b`), then [`DISK_GROUP`].
    pub groups: Vec<String>,
    /// Each group's dimensions of the unit point (one per per-run key), but
    /// the disk's.
    pub dims: Vec<Vec<usize>>,
    /// The per-run keys: the unit point's dimensions.
    pub keys: usize,
    /// The row columns whose variance is decomposed.
    pub outputs: Vec<String>,
    /// Where the base points come from.
    pub sequence: Sequence,
    /// Bootstrap resamples.
    pub resamples: usize,
}

/// Where one run of the design comes from.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignRun {
    /// Block: 0 = A, 1..=D = A_B⁽ⁱ⁾, D + 1 = B.
    pub block: usize,
    /// Base sample.
    pub index: u64,
    /// The unit-cube point of the per-run keys.
    pub unit: Vec<f64>,
    /// The stream index of the disk and everything else random.
    pub disk: u64,
}

impl SobolDesign {
    /// Runs per base sample: `D + 2`.
    pub fn blocks(&self) -> u64 {
        self.groups.len() as u64 + 2
    }

    /// Block `b`'s name in the rows' `sobol_block` column: `A`, `B`, `AB_<group>`.
    pub fn block_name(&self, b: usize) -> String {
        match b {
            0 => "A".into(),
            b if b == self.groups.len() + 1 => "B".into(),
            b => format!("AB_{}", self.groups[b - 1]),
        }
    }

    /// The design point of run `run_id` of a study with master `seed`.
    pub fn run(&self, run_id: u64, seed: u64) -> DesignRun {
        let (j, block) = (run_id / self.blocks(), (run_id % self.blocks()) as usize);
        let (k, g) = (self.keys, self.groups.len() - 1);
        let point = |matrix: u32| -> Vec<f64> {
            match self.sequence {
                Sequence::Sobol => (0..k as u32)
                    .map(|d| {
                        let u = sobol_burley::sample(j as u32, matrix * k as u32 + d, seed as u32) as f64;
                        // An f32 grid point k/2²⁴, moved to its cell's middle: never 0 or 1.
                        ((u * 16_777_216.0).floor() + 0.5) / 16_777_216.0
                    })
                    .collect(),
                Sequence::Random => {
                    use rand::RngExt;
                    let mut r = stream(seed, if matrix == 0 { "sobol:A" } else { "sobol:B" }, j);
                    // A multiple of 2⁻⁵³ moved by 2⁻⁵⁴: never 0 or 1.
                    (0..k).map(|_| r.random::<f64>() + f64::EPSILON / 4.0).collect()
                }
            }
        };
        let (a, b) = (point(0), point(1));
        let (unit, disk) = match block {
            0 => (a, 2 * j),
            x if x == g + 2 => (b, 2 * j + 1),
            x if x == g + 1 => (a, 2 * j + 1),
            x => {
                let mut m = a;
                for &d in &self.dims[x - 1] {
                    m[d] = b[d];
                }
                (m, 2 * j)
            }
        };
        DesignRun { block, index: j, unit, disk }
    }
}

/// Validate `[sobol]` for a study with `method = "sobol"` (`None` otherwise;
/// a `[sobol]` section without the method is an error).
pub(super) fn sobol(
    raw: &RawStudy,
    sobol_method: bool,
    vary: &[Varied],
    copula: Option<&super::correlation::Copula>,
    runs: u64,
    cx: &mut Ctx,
) -> Option<SobolDesign> {
    let r = raw.sobol.as_ref();
    if !sobol_method {
        if let Some(s) = r {
            cx.err(s, "sobol", "[sobol] sets up method = \"sobol\": add it to [study], or remove [sobol]");
        }
        return None;
    }
    let r = r.map(|s| s.get_ref());
    let names: Vec<String> = vary.iter().filter(|v| !v.key.per_bump()).map(|v| v.key.name()).collect();
    // Correlated keys cannot be moved one without the other: one group.
    let joined = copula.map(|c| c.components()).unwrap_or_default();
    let mut dims: Vec<Vec<usize>> = Vec::new();
    for j in 0..names.len() {
        match joined.iter().find(|g| g.contains(&j)) {
            Some(g) if g[0] != j => {}
            Some(g) => dims.push(g.clone()),
            None => dims.push(vec![j]),
        }
    }
    let mut groups: Vec<String> =
        dims.iter().map(|d| d.iter().map(|&j| names[j].as_str()).collect::<Vec<_>>().join("+")).collect();
    groups.push(DISK_GROUP.to_string());
    let columns: Vec<&str> = std::iter::once("pass").chain(F64_STATS.iter().map(|(n, _)| *n)).collect();
    let outputs = match r.and_then(|r| r.outputs.as_ref()) {
        None => DEFAULT_OUTPUTS.iter().map(|s| s.to_string()).collect(),
        Some(o) => {
            for name in o.get_ref() {
                if !columns.contains(&name.as_str()) {
                    let hint = super::error::suggest(name, columns.iter().copied())
                        .map_or_else(|| format!("one of {}", columns.join(", ")), |m| format!("did you mean `{m}`?"));
                    cx.err(o, "outputs", format!("[sobol] outputs: `{name}` is not a row statistic; {hint}"));
                }
            }
            if o.get_ref().is_empty() {
                cx.err(o, "outputs", "[sobol] outputs: name at least one row statistic");
            }
            o.get_ref().clone()
        }
    };
    let sequence = match r.and_then(|r| r.sequence.as_ref()) {
        None => Sequence::Sobol,
        Some(s) => match s.get_ref().as_str() {
            "sobol" => Sequence::Sobol,
            "random" => Sequence::Random,
            other => {
                cx.err(s, "sequence", format!("[sobol] sequence = {other:?} is not one of \"sobol\", \"random\""));
                Sequence::Sobol
            }
        },
    };
    if runs < MIN_BASE_SAMPLES {
        let msg = format!(
            "method = \"sobol\" with runs = {runs}: give at least {MIN_BASE_SAMPLES} base samples; with fewer the \
             variance the indices divide and their bootstrap intervals are not estimated, only guessed (the runs \
             are N (D + 2) for N base samples and D input groups)"
        );
        match raw.study.as_ref().and_then(|s| s.get_ref().runs.as_ref()) {
            Some(at) => cx.err(at, "runs", msg),
            None => cx.err_nospan("runs", msg),
        }
    }
    if sequence == Sequence::Sobol && runs > MAX_SOBOL_POINTS {
        let msg = format!(
            "method = \"sobol\" with runs = {runs}: the Sobol sequence has {MAX_SOBOL_POINTS} points; give fewer \
             runs (base samples), or [sobol] sequence = \"random\""
        );
        match raw.study.as_ref().and_then(|s| s.get_ref().runs.as_ref()) {
            Some(at) => cx.err(at, "runs", msg),
            None => cx.err_nospan("runs", msg),
        }
    }
    if groups.len() > 120 {
        cx.err_nospan("vary", "method = \"sobol\" takes at most 119 varied keys (the sequence's 256 dimensions)");
    }
    let resamples = match r.and_then(|r| r.resamples.as_ref()) {
        None => 1000,
        Some(s) if (10..=100_000).contains(s.get_ref()) => *s.get_ref() as usize,
        Some(s) => {
            cx.err(s, "resamples", format!("[sobol] resamples = {}: give 10 to 100000", s.get_ref()));
            1000
        }
    };
    let keys = names.len();
    Some(SobolDesign { groups, dims, keys, outputs, sequence, resamples })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(sequence: Sequence) -> SobolDesign {
        SobolDesign {
            groups: vec!["length_mm".into(), "t_pzt_um".into(), DISK_GROUP.into()],
            dims: vec![vec![0], vec![1]],
            keys: 2,
            outputs: vec!["pass".into()],
            sequence,
            resamples: 10,
        }
    }

    #[test]
    fn each_block_mixes_a_and_b_as_saltelli_lays_them_out() {
        for seq in [Sequence::Sobol, Sequence::Random] {
            let d = design(seq);
            assert_eq!(d.blocks(), 5);
            let runs: Vec<DesignRun> = (10..15).map(|id| d.run(id, 3)).collect();
            let (a, ab1, ab2, ab_disk, b) = (&runs[0], &runs[1], &runs[2], &runs[3], &runs[4]);
            assert!(runs.iter().all(|r| r.index == 2));
            assert_eq!([a.block, b.block], [0, 4]);
            assert_eq!((ab1.unit[0], ab1.unit[1]), (b.unit[0], a.unit[1]));
            assert_eq!((ab2.unit[0], ab2.unit[1]), (a.unit[0], b.unit[1]));
            assert_eq!(ab_disk.unit, a.unit);
            assert_eq!([a.disk, ab1.disk, ab2.disk, ab_disk.disk, b.disk], [4, 4, 4, 5, 5]);
            assert!(a.unit.iter().chain(&b.unit).all(|&u| u > 0.0 && u < 1.0));
            assert_ne!(a.unit, b.unit);
            assert_eq!(d.block_name(3), "AB_disk");
        }
    }

    #[test]
    fn the_sobol_points_fill_the_cube_evenly() {
        // 256 points of dimension 0: one in each of 256 equal cells.
        let d = design(Sequence::Sobol);
        let mut cells: Vec<usize> = (0..256).map(|j| (d.run(j * 5, 1).unit[0] * 256.0) as usize).collect();
        cells.sort();
        cells.dedup();
        assert_eq!(cells.len(), 256);
    }
}
