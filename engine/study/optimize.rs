//! `[optimize]`: what `cfp-mc optimize` searches, what it maximises or
//! minimises, what it must respect and how many runs it may spend
//! (docs/guide.md "Which design to build"). Validated with the rest of stage
//! 2; the search itself is `engine/optimize/`.

use serde_spanned::Spanned;

use super::error::Ctx;
use super::keys::{Key, WordKey};
use super::method::Method;
use super::raw::{RawOptimize, RawStudy};
use crate::stats::F64_STATS;

/// A summary quantity of a candidate's runs.
#[derive(Clone, Debug, PartialEq)]
pub enum Quantity {
    /// The fraction of runs that pass (higher is better).
    Yield,
    /// The failure probability: `1 - yield` with plain Monte Carlo, the
    /// estimator's with `method = "importance"`, `"subset"` or `"form"`.
    FailureProbability,
    /// The fraction of runs with a contact event.
    ContactRate,
    /// The `q`-quantile (0 < q < 1) of a row statistic.
    Quantile {
        /// The level, e.g. 0.99 for `p99`.
        q: f64,
        /// The row column.
        column: &'static str,
    },
    /// The mean of a row statistic over the runs where it is a number.
    Mean {
        /// The row column.
        column: &'static str,
    },
}

/// Row columns that are null unless something happens in the run (the
/// first contact's time, the time a run diverged): no candidate can be
/// ranked by them.
const NULL_WHEN_NOTHING_HAPPENS: [&str; 2] = ["first_contact_us", "diverged_at_us"];

impl Quantity {
    /// Whether `value` is a value this quantity can take: a rate in [0, 1]
    /// for the yield, the failure probability and the contact rate; any
    /// finite number for a row statistic's quantile or mean.
    pub fn admits(&self, value: f64) -> bool {
        match self {
            Quantity::Yield | Quantity::FailureProbability | Quantity::ContactRate => (0.0..=1.0).contains(&value),
            Quantity::Quantile { .. } | Quantity::Mean { .. } => value.is_finite(),
        }
    }

    /// Read `yield`, `failure_probability`, `contact_rate`, `p99:v_peak_v`,
    /// `p50.5:…`, `mean:fhm_rms_nm`.
    pub fn parse(s: &str) -> Result<Quantity, String> {
        let column = |c: &str| {
            F64_STATS.iter().map(|(n, _)| *n).find(|n| *n == c).ok_or_else(|| {
                let names: Vec<&str> = F64_STATS.iter().map(|(n, _)| *n).collect();
                let hint = super::error::suggest(c, names.iter().copied())
                    .map_or_else(|| format!("one of {}", names.join(", ")), |m| format!("did you mean `{m}`?"));
                format!("`{c}` is not a row statistic; {hint}")
            })
        };
        match s.trim() {
            "yield" => Ok(Quantity::Yield),
            "failure_probability" => Ok(Quantity::FailureProbability),
            "contact_rate" => Ok(Quantity::ContactRate),
            q => match q.split_once(':') {
                Some((_, c)) if NULL_WHEN_NOTHING_HAPPENS.contains(&c.trim()) => Err(format!(
                    "`{}` is null in every run where nothing happens (no contact, no divergence), so a \
                     candidate without such runs has no value to rank by; use contact_rate, yield or \
                     failure_probability, or a column every run has (contact_time_us, max_penetration_nm)",
                    c.trim()
                )),
                Some(("mean", c)) => Ok(Quantity::Mean { column: column(c.trim())? }),
                Some((p, c)) if p.starts_with('p') => {
                    let level: f64 =
                        p[1..].parse().map_err(|_| format!("`{p}` is not a percentile (p50, p99, p99.9)"))?;
                    if !(level > 0.0 && level < 100.0) {
                        return Err(format!("`{p}`: a percentile lies strictly between p0 and p100"));
                    }
                    Ok(Quantity::Quantile { q: level / 100.0, column: column(c.trim())? })
                }
                _ => Err(format!(
                    "`{q}` is not a quantity: use yield, failure_probability, contact_rate, pNN:<column> \
                     (p99:v_peak_v) or mean:<column>"
                )),
            },
        }
    }

    /// As written in files and column names.
    pub fn name(&self) -> String {
        match self {
            Quantity::Yield => "yield".into(),
            Quantity::FailureProbability => "failure_probability".into(),
            Quantity::ContactRate => "contact_rate".into(),
            Quantity::Quantile { q, column } => format!("p{}:{column}", super::error::summary_number(q * 100.0)),
            Quantity::Mean { column } => format!("mean:{column}"),
        }
    }

    /// Whether larger is better (only the yield); the rest are minimised.
    pub fn maximised(&self) -> bool {
        matches!(self, Quantity::Yield)
    }
}

/// Which side of its bound a constraint keeps a quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// `quantity <= bound`.
    AtMost,
    /// `quantity >= bound`.
    AtLeast,
}

/// A constraint on a summary quantity, e.g. `p99:v_peak_v <= 35`.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    /// The quantity.
    pub quantity: Quantity,
    /// Its side of the bound.
    pub side: Side,
    /// The bound (the quantity's units).
    pub bound: f64,
}

impl Constraint {
    /// Read `"quantity <= bound"` or `"quantity >= bound"`.
    pub fn parse(s: &str) -> Result<Constraint, String> {
        let (q, side, b) = if let Some((q, b)) = s.split_once("<=") {
            (q, Side::AtMost, b)
        } else if let Some((q, b)) = s.split_once(">=") {
            (q, Side::AtLeast, b)
        } else {
            return Err(format!("{s:?}: write `quantity <= bound` or `quantity >= bound`"));
        };
        let bound: f64 = b.trim().parse().map_err(|_| format!("{s:?}: the bound {:?} is not a number", b.trim()))?;
        let quantity = Quantity::parse(q)?;
        if !bound.is_finite() {
            return Err(format!("{s:?}: the bound must be a finite number"));
        }
        let rate = matches!(quantity, Quantity::Yield | Quantity::FailureProbability | Quantity::ContactRate);
        if rate && !quantity.admits(bound) {
            return Err(format!(
                "{s:?}: {} is a rate in [0, 1], so a bound of {} either no design can meet or every design \
                 meets; give a bound in [0, 1]",
                quantity.name(),
                super::error::shown(bound)
            ));
        }
        Ok(Constraint { quantity, side, bound })
    }

    /// How far `value` is on the wrong side, relative to the bound (0 when met; NaN counts as violated by 1).
    pub fn violation(&self, value: f64) -> f64 {
        let excess = match self.side {
            Side::AtMost => value - self.bound,
            Side::AtLeast => self.bound - value,
        };
        if excess.is_nan() {
            1.0
        } else {
            (excess / self.bound.abs().max(1e-12)).max(0.0)
        }
    }

    /// As written: `p99:v_peak_v <= 35`.
    pub fn text(&self) -> String {
        let op = match self.side {
            Side::AtMost => "<=",
            Side::AtLeast => ">=",
        };
        format!("{} {op} {}", self.quantity.name(), self.bound)
    }
}

/// A searched key with its bounds (file units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// The key.
    pub key: Key,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// The validated `[optimize]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct Optimize {
    /// What is maximised (the yield) or minimised (the rest).
    pub objective: Quantity,
    /// The continuous design keys and their bounds.
    pub keys: Vec<Bound>,
    /// The word keys searched as an outer choice, with the word indices to try.
    pub choices: Vec<(WordKey, Vec<f64>)>,
    /// What every chosen design must respect.
    pub constraints: Vec<Constraint>,
    /// Runs per candidate.
    pub runs_per_candidate: u64,
    /// Every run optimize may spend.
    pub budget_runs: u64,
    /// Candidates per generation.
    pub population: usize,
}

impl Optimize {
    /// Every combination of the outer choices (one empty one without choices).
    pub fn combinations(&self) -> Vec<Vec<(Key, f64)>> {
        let mut out = vec![Vec::new()];
        for (w, words) in &self.choices {
            out = out
                .into_iter()
                .flat_map(|c| {
                    words.iter().map(move |&v| {
                        let mut c = c.clone();
                        c.push((Key::Word(*w), v));
                        c
                    })
                })
                .collect();
        }
        out
    }
}

/// Why the searched key `name` would not follow the design a candidate
/// writes in: `[vary]` draws it on an absolute range (`lo`/`hi`, `mean`,
/// `median`, `choice`), or `[sweep]` sets it; with the line that does so.
fn drawn_apart_from_nominal(raw: &RawStudy, name: &str, text: &str) -> Option<String> {
    let line = |pos: usize| super::error::line_col(text, pos).0;
    if let Some((k, _)) = raw.vary.iter().flatten().find(|(k, _)| k.get_ref() == name) {
        let d = raw.vary.as_ref().and_then(|v| v.get(k)).expect("found");
        let r = d.get_ref();
        let absolute = [
            ("lo", r.lo.is_some()),
            ("hi", r.hi.is_some()),
            ("mean", r.mean.is_some()),
            ("median", r.median.is_some()),
            ("values", r.values.is_some()),
            ("file", r.file.is_some()),
        ];
        let fixed: Vec<&str> = absolute.iter().filter(|(_, on)| *on).map(|(n, _)| *n).collect();
        let choice = r.dist.as_ref().is_some_and(|d| d.get_ref() == "choice");
        if choice || !fixed.is_empty() {
            return Some(format!(
                "[vary] draws it with {} at line {}",
                if choice { "`choice`".to_string() } else { format!("an absolute {}", fixed.join("/")) },
                line(k.span().start)
            ));
        }
    }
    if let Some((k, _)) = raw.sweep.iter().flatten().find(|(k, _)| k.get_ref() == name) {
        return Some(format!("[sweep] sets it at line {}", line(k.span().start)));
    }
    None
}

/// `[optimize] keys`: each searched key and its bounds, checked.
fn searched_keys(raw: &RawStudy, r: &RawOptimize, harmonics: usize, cx: &mut Ctx) -> Vec<Bound> {
    let mut keys = Vec::new();
    for (k, b) in r.keys.iter().flatten() {
        let key = match Key::parse(k.get_ref(), harmonics) {
            Ok(key @ Key::Param(p)) if !p.def().bounds.integer && !p.per_bump() => key,
            Ok(Key::Word(_)) => {
                cx.err(
                    k,
                    k.get_ref(),
                    format!("[optimize] keys: {} is a word; list its words under [optimize] choices", k.get_ref()),
                );
                continue;
            }
            Ok(_) => {
                cx.err(
                    k,
                    k.get_ref(),
                    format!("[optimize] keys: {} cannot be searched continuously (a whole number, a per-bump draw or a harmonic)", k.get_ref()),
                );
                continue;
            }
            Err(m) => {
                cx.err(k, k.get_ref(), format!("[optimize] keys: {m}"));
                continue;
            }
        };
        if let Some(why) = drawn_apart_from_nominal(raw, k.get_ref(), cx.text) {
            cx.err(
                k,
                k.get_ref(),
                format!(
                    "[optimize] keys: {} is searched, but {why}, so every candidate would draw the same values \
                     and the search could not move it; draw it about its nominal (`rel`, `rel_sd`, or `sd` \
                     without `mean`) or search another key",
                    k.get_ref()
                ),
            );
            continue;
        }
        match b.get_ref().as_slice() {
            &[lo, hi] if lo < hi => {
                let bad: Vec<String> = [lo, hi].iter().filter_map(|&v| key.check(v).err()).collect();
                if bad.is_empty() {
                    keys.push(Bound { key, lo, hi });
                } else {
                    cx.err(b, k.get_ref(), format!("[optimize] keys: {}", bad.join("; ")));
                }
            }
            v => cx.err(
                b,
                k.get_ref(),
                format!("[optimize] keys: {} = {v:?}: give its bounds as [lo, hi] with lo < hi", k.get_ref()),
            ),
        }
    }
    keys
}

/// `[optimize] choices`: each word key and the words searched, as indices.
fn word_choices(r: &RawOptimize, harmonics: usize, cx: &mut Ctx) -> Vec<(WordKey, Vec<f64>)> {
    let mut choices = Vec::new();
    for (k, words) in r.choices.iter().flatten() {
        let Ok(Key::Word(w)) = Key::parse(k.get_ref(), harmonics) else {
            cx.err(k, k.get_ref(), format!("[optimize] choices: {} is not a word key (law, design)", k.get_ref()));
            continue;
        };
        let valid = w.words();
        let mut idx = Vec::new();
        for word in words.get_ref() {
            match valid.iter().position(|x| x == word) {
                Some(i) if !idx.contains(&(i as f64)) => idx.push(i as f64),
                Some(_) => cx.err(words, k.get_ref(), format!("[optimize] choices: {word:?} is listed twice")),
                None => cx.err(
                    words,
                    k.get_ref(),
                    format!("[optimize] choices: {} = {word:?} is not one of {valid:?}", w.name()),
                ),
            }
        }
        if words.get_ref().is_empty() {
            cx.err(words, k.get_ref(), "[optimize] choices: list at least one word");
        }
        choices.push((w, idx));
    }
    choices
}

/// Validate `[optimize]` (`None` when the file has none).
pub(super) fn optimize(raw: &RawStudy, harmonics: usize, method: Method, runs: u64, cx: &mut Ctx) -> Option<Optimize> {
    let o = raw.optimize.as_ref()?;
    let r = o.get_ref();
    if method == Method::Sobol {
        cx.err(o, "optimize", "[optimize] searches designs on plain draws: remove method = \"sobol\" (or [optimize])");
    }
    if let Some(s) = raw.sweep.as_ref().and_then(|s| s.keys().next()) {
        cx.err(
            s,
            s.get_ref(),
            "a study with [optimize] takes no [sweep]: optimize searches the design itself (search a word key \
             with [optimize] choices)",
        );
    }
    let objective = match &r.objective {
        None => Quantity::Yield,
        Some(s) => match Quantity::parse(s.get_ref()) {
            Ok(q) => q,
            Err(m) => {
                cx.err(s, "objective", format!("[optimize] objective: {m}"));
                Quantity::Yield
            }
        },
    };
    if method != Method::Mc && objective != Quantity::FailureProbability {
        if let Some(s) = &r.objective {
            cx.err(
                s,
                "objective",
                format!(
                    "[optimize] objective = {:?} with method = \"{}\": a rare-event method's runs are not draws of \
                     the slider population; optimize failure_probability, or use method = \"mc\"",
                    objective.name(),
                    method.name()
                ),
            );
        }
    }
    let keys = searched_keys(raw, r, harmonics, cx);
    let choices = word_choices(r, harmonics, cx);
    if keys.is_empty() && r.keys.as_ref().is_none_or(|k| k.is_empty()) {
        cx.err(o, "keys", "[optimize] needs keys = { name = [lo, hi], … }: the design keys to search");
    }
    let mut constraints = Vec::new();
    if let Some(c) = &r.constraints {
        for s in c.get_ref() {
            match Constraint::parse(s) {
                Ok(k) if method != Method::Mc && k.quantity != Quantity::FailureProbability => cx.err(
                    c,
                    "constraints",
                    format!("[optimize] constraints: {s:?} needs plain Monte Carlo rows (method = \"mc\")"),
                ),
                Ok(k) => constraints.push(k),
                Err(m) => cx.err(c, "constraints", format!("[optimize] constraints: {m}")),
            }
        }
    }
    let whole = |v: &Option<Spanned<i64>>, name: &str, default: u64, cx: &mut Ctx| match v {
        None => default,
        Some(s) if *s.get_ref() >= 1 => *s.get_ref() as u64,
        Some(s) => {
            cx.err(s, name, format!("[optimize] {name} = {}: give at least 1", s.get_ref()));
            default
        }
    };
    let runs_per_candidate = whole(&r.runs_per_candidate, "runs_per_candidate", runs, cx);
    let default_budget = runs_per_candidate * 100;
    let budget_runs = whole(&r.budget_runs, "budget_runs", default_budget, cx);
    let outer: u64 = choices.iter().map(|(_, w): &(WordKey, Vec<f64>)| w.len().max(1) as u64).product();
    let least = (2 * outer + 2) * runs_per_candidate;
    if budget_runs < least {
        let at = r.budget_runs.as_ref();
        let msg = format!(
            "[optimize] budget_runs = {budget_runs} is less than {least}: {} runs_per_candidate for the start and \
             one more candidate of each of the {outer} outer choice(s), and a fresh replicate of the start and the best",
            2 * outer + 2
        );
        match at {
            Some(s) => cx.err(s, "budget_runs", msg),
            None => cx.err_nospan("budget_runs", msg),
        }
    }
    let dims = keys.len().max(1) as f64;
    let population = match &r.population {
        None => 4 + (3.0 * dims.ln()).floor() as usize,
        Some(s) if (2..=1000).contains(s.get_ref()) => *s.get_ref() as usize,
        Some(s) => {
            cx.err(s, "population", format!("[optimize] population = {}: give 2 to 1000", s.get_ref()));
            4
        }
    };
    Some(Optimize { objective, keys, choices, constraints, runs_per_candidate, budget_runs, population })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_read_and_write_back() {
        for s in ["yield", "failure_probability", "contact_rate", "p99:v_peak_v", "mean:fhm_rms_nm", "p99.9:v_peak_v"] {
            assert_eq!(Quantity::parse(s).unwrap().name(), s);
        }
        assert_eq!(Quantity::parse("p99:v_peak_v").unwrap(), Quantity::Quantile { q: 0.99, column: "v_peak_v" });
        assert!(Quantity::parse("p99:v_peek_v").unwrap_err().contains("did you mean `v_peak_v`"));
        assert!(Quantity::parse("p100:v_peak_v").is_err());
        assert!(Quantity::parse("median").is_err());
    }

    #[test]
    fn constraints_measure_their_violation() {
        let c = Constraint::parse("p99:v_peak_v <= 35").unwrap();
        assert_eq!(c.text(), "p99:v_peak_v <= 35");
        assert_eq!(c.violation(30.0), 0.0);
        assert!((c.violation(42.0) - 0.2).abs() < 1e-12);
        assert_eq!(c.violation(f64::NAN), 1.0);
        let c = Constraint::parse("yield >= 0.9").unwrap();
        assert!(c.violation(0.45) > 0.0 && c.violation(0.95) == 0.0);
        assert!(Constraint::parse("yield > 0.9").is_err());
    }
}
