//! Stage 1 of reading a study file: the raw serde layer. Every section is a
//! struct with `deny_unknown_fields` whose fields keep their source spans; the
//! sections of numeric keys are generated from the key table
//! ([`super::keys`]). All
//! syntax, unknown-key and type errors are collected in one pass by removing the
//! offending key and deserializing again.

use std::collections::BTreeMap;
use std::ops::Range;

use serde::Deserialize;
use serde_spanned::Spanned;
use toml::de::{DeTable, DeValue};

use super::entries::NumOrWord;
use super::error::{suggest, SpecError};

pub use super::keys::{
    RawAirBearing, RawBumps, RawCalibration, RawCantilever, RawContact, RawController, RawDisk, RawForces, RawLoop,
    RawRandom, RawSensor, RawSlider,
};

/// One pair as written: `[key_a, key_b, rho]`.
pub type RawPair = Spanned<(String, String, f64)>;

/// `[correlation]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCorrelation {
    /// `[[key_a, key_b, rho], …]`: Spearman's rank correlation of two `[vary]` keys.
    pub spearman: Option<Spanned<Vec<RawPair>>>,
}

/// `[measured]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMeasured {
    /// The CSV table, relative to the study file.
    pub file: Option<Spanned<String>>,
    /// Columns that are not study keys (a serial number, a date), left out.
    pub ignore: Option<Spanned<Vec<String>>>,
}

/// `[optimize]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOptimize {
    /// `"yield"`, `"failure_probability"`, `"contact_rate"`, `"pNN:column"` or `"mean:column"`.
    pub objective: Option<Spanned<String>>,
    /// Design key → `[lo, hi]` (file units).
    pub keys: Option<BTreeMap<Spanned<String>, Spanned<Vec<f64>>>>,
    /// Word key (`law`, `design`) → the words to try, each searched on its own.
    pub choices: Option<BTreeMap<Spanned<String>, Spanned<Vec<String>>>>,
    /// `"quantity <= bound"` or `"quantity >= bound"`.
    pub constraints: Option<Spanned<Vec<String>>>,
    /// Runs per candidate design, the same sliders for every candidate.
    pub runs_per_candidate: Option<Spanned<i64>>,
    /// Every run optimize may spend, the start's and the fresh replicate's included.
    pub budget_runs: Option<Spanned<i64>>,
    /// Candidates per CMA-ES generation (default 4 + ⌊3 ln k⌋).
    pub population: Option<Spanned<i64>>,
}

/// `[sobol]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSobol {
    /// The row columns to decompose (default `pass`, `fhm_rms_nm`, `v_peak_v`, `margin_per_s`).
    pub outputs: Option<Spanned<Vec<String>>>,
    /// `"sobol"` (default) or `"random"`: where the base points come from.
    pub sequence: Option<Spanned<String>>,
    /// Bootstrap resamples of the intervals (default 1000).
    pub resamples: Option<Spanned<i64>>,
}

/// `[study]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStudyHeader {
    /// Study name (required).
    pub name: Option<Spanned<String>>,
    /// Runs per sweep point.
    pub runs: Option<Spanned<i64>>,
    /// Master seed.
    pub seed: Option<Spanned<i64>>,
    /// Simulated time per run (ms).
    pub duration_ms: Option<Spanned<f64>>,
    /// Start of the statistics (ms).
    pub settle_ms: Option<Spanned<f64>>,
    /// RK4 step (ns).
    pub dt_ns: Option<Spanned<f64>>,
    /// Also run each run open loop.
    pub open_loop_baseline: Option<Spanned<bool>>,
    /// Replicate r of every sweep point draws the same tolerances and disk.
    pub common_random_numbers: Option<Spanned<bool>>,
    /// `"equilibrium"` (default) or `"rest"`: where each run starts (docs/model.md §14).
    pub start: Option<Spanned<String>>,
    /// The disk's fade-in time (ms); default `settle_ms / 2`.
    pub fade_in_ms: Option<Spanned<f64>>,
    /// `"adaptive"` (default, unless `dt_ns` is set or the loop needs a
    /// fixed step) or `"rk4"`: how the steps are taken (docs/model.md §9).
    pub integrator: Option<Spanned<String>>,
    /// The adaptive integrator's relative tolerance.
    pub rtol: Option<Spanned<f64>>,
    /// The adaptive integrator's absolute tolerance of the gap states (nm).
    pub atol_nm: Option<Spanned<f64>>,
    /// `"paper"` (default) or `"corrected"`: every docs/model.md §13 correction at once.
    pub physics: Option<Spanned<String>>,
    /// `"mc"` (default), `"importance"`, `"subset"` or `"form"` (`engine/rare/README.md`).
    pub method: Option<Spanned<String>>,
    /// Stop once the 95 % interval's half-width is at most this fraction of
    /// the failure-probability estimate.
    pub target_rel_ci: Option<Spanned<f64>>,
    /// Runs per subset level, per importance-sampling batch.
    pub level_runs: Option<Spanned<i64>>,
}

/// One `[vary]` distribution.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDist {
    /// `normal`, `uniform`, `lognormal` or `choice`.
    pub dist: Option<Spanned<String>>,
    /// Normal mean (default: nominal).
    pub mean: Option<Spanned<f64>>,
    /// Normal standard deviation.
    pub sd: Option<Spanned<f64>>,
    /// Normal standard deviation relative to the mean.
    pub rel_sd: Option<Spanned<f64>>,
    /// Redraw outside `[lo, hi]`.
    pub clip: Option<Spanned<Vec<f64>>>,
    /// Uniform lower bound.
    pub lo: Option<Spanned<f64>>,
    /// Uniform upper bound.
    pub hi: Option<Spanned<f64>>,
    /// Uniform nominal ± rel·nominal.
    pub rel: Option<Spanned<f64>>,
    /// Lognormal median (default: nominal).
    pub median: Option<Spanned<f64>>,
    /// Lognormal sigma (of the log).
    pub sigma: Option<Spanned<f64>>,
    /// Choice values.
    pub values: Option<Spanned<Vec<f64>>>,
    /// Choice weights (default: equal).
    pub weights: Option<Spanned<Vec<f64>>>,
    /// Data: the CSV file of measured values, relative to the study file.
    pub file: Option<Spanned<String>>,
    /// Data: the file's column.
    pub column: Option<Spanned<String>>,
}

/// `[output]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    /// Output folder.
    pub dir: Option<Spanned<String>>,
    /// Runs whose full time series go to traces.parquet.
    pub trace_runs: Option<Spanned<Vec<i64>>>,
    /// Keep every n-th step in traces.
    pub trace_decimate: Option<Spanned<i64>>,
    /// Pairs of varied inputs whose failure map the report draws.
    pub maps: Option<Spanned<Vec<Vec<String>>>>,
}

/// A whole study file as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStudy {
    /// `[study]`.
    pub study: Option<Spanned<RawStudyHeader>>,
    /// `[slider]`.
    pub slider: Option<Spanned<RawSlider>>,
    /// `[air_bearing]`.
    pub air_bearing: Option<Spanned<RawAirBearing>>,
    /// `[forces]`.
    pub forces: Option<Spanned<RawForces>>,
    /// `[contact]`.
    pub contact: Option<Spanned<RawContact>>,
    /// `[cantilever]`.
    pub cantilever: Option<Spanned<RawCantilever>>,
    /// `[controller]`.
    pub controller: Option<Spanned<RawController>>,
    /// `[calibration]`.
    pub calibration: Option<Spanned<RawCalibration>>,
    /// `[loop]`.
    #[serde(rename = "loop")]
    pub digital_loop: Option<Spanned<RawLoop>>,
    /// `[sensor]`.
    pub sensor: Option<Spanned<RawSensor>>,
    /// `[disk]` and its sub-tables.
    pub disk: Option<Spanned<RawDisk>>,
    /// `[vary]`: key → distribution.
    pub vary: Option<BTreeMap<Spanned<String>, Spanned<RawDist>>>,
    /// `[measured]`: measured sliders, one table row per run.
    pub measured: Option<Spanned<RawMeasured>>,
    /// `[correlation]`: rank correlations of `[vary]` keys (a Gaussian copula).
    pub correlation: Option<Spanned<RawCorrelation>>,
    /// `[sweep]`: key → values (words for `law` and `design`).
    pub sweep: Option<BTreeMap<Spanned<String>, Spanned<Vec<NumOrWord>>>>,
    /// `[output]`.
    pub output: Option<Spanned<RawOutput>>,
    /// `[sobol]`: the outputs and sequence of `method = "sobol"`.
    pub sobol: Option<Spanned<RawSobol>>,
    /// `[optimize]`: the design search of `cfp-mc optimize`.
    pub optimize: Option<Spanned<RawOptimize>>,
}

impl RawStudy {
    /// Every numeric key the file sets, in file order, with its span.
    pub fn numbers(&self) -> Vec<(super::keys::ParamKey, &Spanned<f64>)> {
        let disk = self.disk.as_ref().map(|d| d.get_ref());
        let mut v: Vec<(super::keys::ParamKey, &Spanned<f64>)> = [
            self.slider.as_ref().map(|s| s.get_ref().numbers()),
            self.air_bearing.as_ref().map(|s| s.get_ref().numbers()),
            self.forces.as_ref().map(|s| s.get_ref().numbers()),
            self.contact.as_ref().map(|s| s.get_ref().numbers()),
            self.cantilever.as_ref().map(|s| s.get_ref().numbers()),
            self.controller.as_ref().map(|s| s.get_ref().numbers()),
            self.calibration.as_ref().map(|s| s.get_ref().numbers()),
            self.digital_loop.as_ref().map(|s| s.get_ref().numbers()),
            self.sensor.as_ref().map(|s| s.get_ref().numbers()),
            disk.map(|d| d.numbers()),
            disk.and_then(|d| d.random.as_ref()).map(|s| s.get_ref().numbers()),
            disk.and_then(|d| d.bumps.as_ref()).map(|s| s.get_ref().numbers()),
        ]
        .into_iter()
        .flatten()
        .flatten()
        .collect();
        v.sort_by_key(|(_, s)| s.span().start);
        v
    }
}

/// What stage 1 found.
pub struct Parsed {
    /// The raw study (sections with errors left out).
    pub raw: RawStudy,
    /// Every error found.
    pub errors: Vec<SpecError>,
    /// Whether the file is not TOML at all (no validation is worth doing).
    pub syntax: bool,
}

/// Parse `text`, returning the raw study and every error found.
pub fn parse(text: &str) -> Parsed {
    let mut errors = Vec::new();
    let (mut doc, syntax) = DeTable::parse_recoverable(text);
    if !syntax.is_empty() {
        let errors = syntax.iter().map(|e| SpecError::at(text, e.span(), None, clean_message(e.message()))).collect();
        return Parsed { raw: RawStudy::default(), errors, syntax: true };
    }
    // Each pass either succeeds or removes the offending key, so this ends.
    loop {
        let span = doc.span();
        let value = Spanned::new(span, DeValue::Table(doc.get_ref().clone()));
        match RawStudy::deserialize(toml::de::ValueDeserializer::from(value)) {
            Ok(raw) => return Parsed { raw, errors, syntax: false },
            Err(e) => {
                let span = e.span();
                errors.push(SpecError::at(text, span.clone(), None, hint(text, &span, clean_message(e.message()))));
                let removed = span.is_some_and(|s| remove_at(doc.get_mut(), &s));
                if !removed {
                    return Parsed { raw: RawStudy::default(), errors, syntax: true };
                }
            }
        }
    }
}

/// A hint for the common slips: a float where a whole number goes, and a
/// single `[disk.harmonic]` table where an array of tables goes.
fn hint(text: &str, span: &Option<Range<usize>>, msg: String) -> String {
    let at = span.as_ref().map_or("", |s| text.get(s.start..).unwrap_or(""));
    if msg.contains("invalid type: floating point") && msg.contains("expected i64") {
        format!("{msg}; write a whole number (5000, not 5e3 or 5000.0)")
    } else if msg.contains("expected a sequence") && at.trim_start().starts_with("[disk.harmonic]") {
        format!("{msg}; write [[disk.harmonic]] (double brackets: one table per harmonic)")
    } else {
        msg
    }
}

/// Shorten serde's "unknown field" message and add a near-miss suggestion.
fn clean_message(msg: &str) -> String {
    let msg = msg.trim();
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        if let Some((name, tail)) = rest.split_once('`') {
            let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
            let mut out = format!("unknown key `{name}`");
            if let Some(s) = suggest(name, expected.iter().copied()) {
                out.push_str(&format!("; did you mean `{s}`?"));
            } else if !expected.is_empty() {
                out.push_str(&format!("; valid keys here: {}", expected.join(", ")));
            }
            return out;
        }
    }
    msg.to_string()
}

fn overlaps(a: &Range<usize>, b: &Range<usize>) -> bool {
    a.start < b.end.max(b.start + 1) && b.start < a.end
}

/// Remove the innermost entry of `t` that the error span points at: a key
/// whose span overlaps it, or a value whose span holds it (tables first, as a
/// table's own span may cover only its header).
fn remove_at(t: &mut DeTable<'_>, span: &Range<usize>) -> bool {
    for (_, v) in t.iter_mut() {
        let deeper = match v.get_mut() {
            DeValue::Table(inner) => remove_at(inner, span),
            DeValue::Array(items) => items.iter_mut().any(|it| match it.get_mut() {
                DeValue::Table(inner) => remove_at(inner, span),
                _ => false,
            }),
            _ => false,
        };
        if deeper {
            return true;
        }
    }
    let hit = t.iter().find_map(|(k, v)| {
        let vs = v.span();
        let holds = vs.start <= span.start && span.end <= vs.end.max(span.start);
        (overlaps(&k.span(), span) || (holds && !matches!(v.get_ref(), DeValue::Table(_)))).then(|| k.clone())
    });
    match hit {
        Some(key) => t.remove(&key).is_some(),
        None => false,
    }
}
