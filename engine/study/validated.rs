//! The validated study: what to simulate, what varies and where results go,
//! in SI units (built from a study file by [`super::build`]).

use super::error::StudyError;
use super::keys::{Key, ParamKey};
use super::method::{Estimation, Method};
use super::settings::RunSettings;
use super::stream::spec_hash;
use super::varied::{Swept, Varied};

/// `[output]` settings.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct OutputSettings {
    /// Output folder; `results/<name>` when absent.
    pub dir: Option<String>,
    /// Runs whose time series go to `traces.parquet`.
    pub trace_runs: Vec<u64>,
    /// Keep every n-th step in traces.
    pub trace_decimate: u64,
    /// Pairs of varied inputs whose failure map the report draws (besides the top two).
    pub maps: Vec<(String, String)>,
}

/// Most runs a study may have in all (points × runs per point), checked for
/// the file's `runs` and for `--runs` alike.
pub const MAX_RUNS: u64 = 1 << 40;

/// A validated study: what to simulate, what varies, where results go. SI units.
///
/// Its fields are private: a `Study` exists only as [`super::build`] (or
/// [`Study::with_overrides`]) made it, so its invariants (at most 2^40 runs,
/// trace runs inside the study, `fade_in ≤ settle`, …) hold wherever one is
/// read.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// `study.name`.
    pub(super) name: String,
    /// The study file's text, as read (kept in outputs for provenance).
    pub(super) text: String,
    /// Runs per sweep point.
    pub(super) runs: u64,
    /// Master seed.
    pub(super) seed: u64,
    /// Simulated time per run (s).
    pub(super) duration: f64,
    /// Start of statistics (s).
    pub(super) settle: f64,
    /// RK4 step (s).
    pub(super) dt: f64,
    /// Also run each run with the controller off (`open_*` columns).
    pub(super) open_loop_baseline: bool,
    /// Where each run's state starts (docs/model.md §14).
    pub(super) start: crate::integrate::Start,
    /// How the steps are taken (docs/model.md §9).
    pub(super) integrator: crate::integrate::Integrator,
    /// The disk's fade-in time (s), at most `settle`.
    pub(super) fade_in: f64,
    /// Replicate r of every sweep point draws the same tolerances and disk.
    pub(super) common_random_numbers: bool,
    /// The nominal point (before sweeps and draws).
    pub(super) base: RunSettings,
    /// Per-run random inputs, in registry order.
    pub(super) vary: Vec<Varied>,
    /// Sweep axes; the first varies slowest.
    pub(super) sweep: Vec<Swept>,
    /// Output settings.
    pub(super) output: OutputSettings,
    /// The estimation method and its stopping rule.
    pub(super) estimation: Estimation,
    /// `[optimize]`, the design search of `cfp-mc optimize`.
    pub(super) optimize: Option<super::optimize::Optimize>,
    /// Saltelli's design, with `method = "sobol"`.
    pub(super) sobol: Option<super::sobol::SobolDesign>,
    /// `[correlation]`: the Gaussian copula over correlated `[vary]` keys.
    pub(super) copula: Option<super::correlation::Copula>,
    /// `[measured]`: the measured sliders each run takes one of.
    pub(super) measured: Option<super::measured::Measured>,
    /// `[disk.profile]` and `[disk.psd]`: the measured disk.
    pub(super) measured_disk: super::surface::MeasuredDisk,
    /// The data files the study read, in the order it read them.
    pub(super) data_files: Vec<super::data::DataFile>,
    /// The study file's folder (data paths are relative to it), if read from a file.
    pub(super) base_dir: Option<std::path::PathBuf>,
}

/// Read access to the validated values.
impl Study {
    /// `study.name`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The study file's text, as read (kept in outputs for provenance).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// Runs per sweep point.
    pub fn runs(&self) -> u64 {
        self.runs
    }

    /// Master seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Simulated time per run (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Start of statistics (s).
    pub fn settle(&self) -> f64 {
        self.settle
    }

    /// RK4 step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// What the study's settings make of its answer that a reader of its
    /// summary must know: a `[loop]` without `sample_rate_mhz` holds the
    /// measurement and the voltage over each RK4 step, a sample-and-hold
    /// at `1/dt`, so pass and fail depend on `dt_ns` even for an ideal
    /// sensor (docs/model.md §9). `check`, `run` and `summary.json` say so.
    pub fn result_warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let lp = &self.base().digital_loop;
        if self.base().controller.enabled && lp.active() && lp.sample_rate == 0.0 {
            w.push(format!(
                "[loop] without sample_rate_mhz: the measurement and the voltage are held over each RK4 step, a \
                 sample-and-hold at 1/dt = {} MHz, so pass and fail depend on dt_ns (even for an ideal sensor); \
                 set sample_rate_mhz to the drive's controller rate, a whole number of steps",
                super::error::shown(1e-6 / self.dt)
            ));
        }
        w
    }

    /// The per-key standard normals of the independent standard normals `z`
    /// (one per per-run `[vary]` key): the copula's linear map `L z` where
    /// the study has one (docs/model.md §15), else `z`. Runs are drawn
    /// through it, and the rare-event answers are mapped back through it.
    pub fn key_normals(&self, mut z: Vec<f64>) -> Vec<f64> {
        if let Some(c) = &self.copula {
            c.correlate(&mut z);
        }
        z
    }

    /// The Gaussian copula of `[correlation]`, if any (docs/model.md §15).
    pub fn copula(&self) -> Option<&super::correlation::Copula> {
        self.copula.as_ref()
    }

    /// The adaptive integrator's tolerances, `None` for RK4 (docs/model.md §9).
    pub fn tolerances(&self) -> Option<crate::integrate::Tolerances> {
        match self.integrator {
            crate::integrate::Integrator::Adaptive(t) => Some(t),
            crate::integrate::Integrator::Rk4 => None,
        }
    }

    /// Also run each run with the controller off (`open_*` columns).
    pub fn open_loop_baseline(&self) -> bool {
        self.open_loop_baseline
    }

    /// Where each run's state starts (docs/model.md §14).
    pub fn start(&self) -> crate::integrate::Start {
        self.start
    }

    /// The disk's fade-in time (s), at most `settle`.
    pub fn fade_in(&self) -> f64 {
        self.fade_in
    }

    /// Replicate r of every sweep point draws the same tolerances and disk.
    pub fn common_random_numbers(&self) -> bool {
        self.common_random_numbers
    }

    /// The nominal point (before sweeps and draws).
    pub fn base(&self) -> &RunSettings {
        &self.base
    }

    /// Per-run random inputs, in registry order.
    pub fn vary(&self) -> &[Varied] {
        &self.vary
    }

    /// Sweep axes; the first varies slowest.
    pub fn sweep(&self) -> &[Swept] {
        &self.sweep
    }

    /// Output settings.
    pub fn output(&self) -> &OutputSettings {
        &self.output
    }

    /// The estimation method and its stopping rule.
    pub fn estimation(&self) -> Estimation {
        self.estimation
    }

    /// Saltelli's design, with `method = "sobol"`.
    pub fn sobol(&self) -> Option<&super::sobol::SobolDesign> {
        self.sobol.as_ref()
    }

    /// `[optimize]`, when the file has it.
    pub fn optimize(&self) -> Option<&super::optimize::Optimize> {
        self.optimize.as_ref()
    }
}

impl Study {
    /// This study writing to `dir` instead of its `[output] dir` (a trace
    /// of a study folder goes into that folder).
    pub fn with_out_dir(mut self, dir: String) -> Study {
        self.output.dir = Some(dir);
        self
    }
}

impl Study {
    /// Number of sweep points (1 without a sweep).
    pub fn points(&self) -> u64 {
        self.sweep.iter().map(|s| s.values.len() as u64).product()
    }

    /// Total runs: points × runs per point; with `method = "sobol"`, the
    /// base samples × their `D + 2` blocks.
    pub fn total_runs(&self) -> u64 {
        match &self.sobol {
            Some(d) => self.runs * d.blocks(),
            None => self.points() * self.runs,
        }
    }

    /// The swept values `(key, value)` of point `p`.
    pub fn point_values(&self, p: u64) -> Vec<(Key, f64)> {
        let mut rem = p;
        let mut out = vec![(Key::Param(ParamKey::ALL[0]), 0.0); self.sweep.len()];
        for (i, s) in self.sweep.iter().enumerate().rev() {
            let n = s.values.len() as u64;
            out[i] = (s.key, s.values[(rem % n) as usize]);
            rem /= n;
        }
        out
    }

    /// The nominal settings of point `p` (swept keys applied): the design point
    /// of that sweep point.
    pub fn point_settings(&self, p: u64) -> RunSettings {
        let mut s = self.base.clone();
        for (k, v) in self.point_values(p) {
            s.set(k, v);
        }
        s
    }

    /// Steps per run.
    pub fn steps(&self) -> u64 {
        (self.duration / self.dt).round() as u64
    }

    /// Columns for the sampled inputs: swept keys then varied per-run keys.
    pub fn input_columns(&self) -> Vec<Key> {
        let mut v: Vec<Key> = self.sweep.iter().map(|s| s.key).collect();
        let measured = self.measured.iter().flat_map(|m| m.keys.iter().copied());
        for k in self.vary.iter().filter(|x| !x.key.per_bump()).map(|x| x.key).chain(measured) {
            if !v.contains(&k) {
                v.push(k);
            }
        }
        v
    }

    /// The columns of the varied inputs (`[vary]` keys drawn per run; swept
    /// keys are fixed per point).
    pub fn varied_columns(&self) -> Vec<String> {
        let swept: Vec<String> = self.sweep.iter().map(|s| s.key.name()).collect();
        self.input_columns().iter().map(|k| k.name()).filter(|k| !swept.contains(k)).collect()
    }

    /// The output folder: `[output] dir`, else `results/<name>`.
    pub fn out_dir(&self) -> std::path::PathBuf {
        std::path::PathBuf::from(self.output.dir.clone().unwrap_or_else(|| format!("results/{}", self.name)))
    }

    /// FNV-1a 64-bit hash of the study text, as 16 hex digits; with data
    /// files, of the text and each file's digest (a study whose data
    /// changed is another study).
    pub fn hash(&self) -> String {
        study_hash(&self.text, self.data_files.iter().map(|d| (d.written.as_str(), d.digest.as_str())))
    }

    /// `[disk.profile]` and `[disk.psd]`, the measured disk (docs/model.md §7).
    pub fn measured_disk(&self) -> &super::surface::MeasuredDisk {
        &self.measured_disk
    }

    /// `[measured]`: the measured sliders, if any (docs/model.md §15).
    pub fn measured(&self) -> Option<&super::measured::Measured> {
        self.measured.as_ref()
    }

    /// The data files the study read (docs/model.md §15).
    pub fn data_files(&self) -> &[super::data::DataFile] {
        &self.data_files
    }

    /// The study file's folder, if it was read from a file.
    pub fn base_dir(&self) -> Option<&std::path::Path> {
        self.base_dir.as_deref()
    }
}

/// The hash of a study: its text's [`spec_hash`], or with data files, that
/// of the text followed by each file's path as written and digest.
pub fn study_hash<'a>(text: &str, data: impl Iterator<Item = (&'a str, &'a str)>) -> String {
    let digests: Vec<String> = data.map(|(path, digest)| format!("{path} {digest}")).collect();
    if digests.is_empty() {
        spec_hash(text)
    } else {
        spec_hash(&format!("{text}\n{}", digests.join("\n")))
    }
}

/// Values given on the command line that replace the study file's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Overrides {
    /// Runs per sweep point (`--runs`).
    pub runs: Option<u64>,
    /// Master seed (`--seed`).
    pub seed: Option<u64>,
}

impl Study {
    /// This study with `o` applied, checked as the file's own values are: at
    /// least one run, and every `[output] trace_runs` id still a run.
    pub fn with_overrides(mut self, o: Overrides) -> Result<Study, StudyError> {
        if let Some(r) = o.runs {
            if r == 0 {
                return Err(StudyError::Override {
                    flag: "--runs".into(),
                    message: "--runs must be at least 1".into(),
                });
            }
            // The same limit as `study.runs`.
            if self.points().checked_mul(r).is_none_or(|t| t > MAX_RUNS) {
                return Err(StudyError::Override {
                    flag: "--runs".into(),
                    message: format!(
                        "--runs {r}: {} sweep points × {r} runs is too many (at most 2^40)",
                        self.points()
                    ),
                });
            }
            if self.sobol.is_some() && r < super::sobol::MIN_BASE_SAMPLES {
                return Err(StudyError::Override {
                    flag: "--runs".into(),
                    message: format!(
                        "--runs {r}: method = \"sobol\" needs at least {} base samples",
                        super::sobol::MIN_BASE_SAMPLES
                    ),
                });
            }
            if self.is_rare() && r < self.estimation.level_runs {
                return Err(StudyError::Override {
                    flag: "--runs".into(),
                    message: format!(
                        "--runs {r}: method = \"{}\" spends its runs {} at a time (level_runs): give at least that",
                        self.estimation.method.name(),
                        self.estimation.level_runs
                    ),
                });
            }
            self.runs = r;
        }
        if let Some(s) = o.seed {
            self.seed = s;
        }
        if let Some(message) = self.missing_trace_run() {
            return Err(StudyError::Override { flag: "--runs".into(), message });
        }
        Ok(self)
    }

    /// Whether the study estimates by a rare-event method (its rows are not
    /// draws of the slider population).
    pub fn is_rare(&self) -> bool {
        matches!(self.estimation.method, Method::Importance | Method::Subset | Method::Form)
    }

    /// What is wrong when an `[output] trace_runs` id is not a run of the study.
    pub fn missing_trace_run(&self) -> Option<String> {
        let id = self.output.trace_runs.iter().find(|&&id| id >= self.total_runs())?;
        Some(format!(
            "[output] trace_runs names run {id}, but the study has runs 0..{} (was --runs lowered?)",
            self.total_runs()
        ))
    }

    /// The time program of every run: the fixed step and how a run starts.
    pub fn numerics(&self) -> crate::integrate::Numerics {
        crate::integrate::Numerics::new(self.dt, self.duration, self.settle)
            .starting(self.start, self.fade_in)
            .integrated_by(self.integrator)
    }
}
