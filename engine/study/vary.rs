//! The `[vary]` distribution builder: one raw entry becomes a [`Dist`] in
//! file units, checked against the key's valid range (docs/reference.md `[vary]`).

use serde_spanned::Spanned;

use super::dist::{Dist, DistKind};
use super::error::{word_error, Ctx};
use super::keys::Key;
use super::raw::RawDist;
use super::settings::RunSettings;

/// One `[vary]` entry as written: the key's name and the entry, for errors.
struct Entry<'a> {
    name: &'a str,
    d: &'a Spanned<RawDist>,
}

impl Entry<'_> {
    /// Report `msg` at the entry.
    fn bad(&self, cx: &mut Ctx, msg: String) {
        cx.err(self.d, self.name, format!("[vary] {}: {msg}", self.name));
    }
}

pub(super) fn build_dist(
    base: &RunSettings,
    key: Key,
    k: &Spanned<String>,
    d: &Spanned<RawDist>,
    cx: &mut Ctx,
) -> Option<Dist> {
    let name = k.get_ref().as_str();
    let raw = d.get_ref();
    let nominal = base.get(key);
    let e = Entry { name, d };
    let bad = |cx: &mut Ctx, msg: String| e.bad(cx, msg);
    let Some(word) = &raw.dist else {
        let names: Vec<String> = DistKind::names().iter().map(|n| format!("\"{n}\"")).collect();
        let (last, rest) = names.split_last().expect("four kinds");
        bad(cx, format!("`dist` is required: {} or {last}", rest.join(", ")));
        return None;
    };
    let Some(kind) = DistKind::from_name(word.get_ref()) else {
        cx.err(word, name, word_error("dist", word.get_ref(), &DistKind::names()));
        return None;
    };
    let allowed = kind.params();
    let present = [
        ("mean", raw.mean.is_some()),
        ("sd", raw.sd.is_some()),
        ("rel_sd", raw.rel_sd.is_some()),
        ("clip", raw.clip.is_some()),
        ("lo", raw.lo.is_some()),
        ("hi", raw.hi.is_some()),
        ("rel", raw.rel.is_some()),
        ("median", raw.median.is_some()),
        ("sigma", raw.sigma.is_some()),
        ("values", raw.values.is_some()),
        ("weights", raw.weights.is_some()),
        ("file", raw.file.is_some()),
        ("column", raw.column.is_some()),
    ];
    for (p, is) in present {
        if is && !allowed.contains(&p) {
            bad(cx, format!("`{p}` does not apply to dist = \"{}\" (it takes {})", kind.name(), allowed.join(", ")));
            return None;
        }
    }
    // A whole-number key drawn from a continuous distribution would record
    // a value (7.98 tones) the run does not use (7).
    let whole = matches!(key, Key::Param(p) if p.def().bounds.integer);
    if whole && kind != DistKind::Choice {
        bad(
            cx,
            format!(
                "{name} takes whole numbers only: draw it with dist = \"choice\" (values = [...], optional weights), \
                 not \"{}\"",
                kind.name()
            ),
        );
        return None;
    }
    let dist = match kind {
        DistKind::Normal => normal(&e, raw, nominal, cx)?,
        DistKind::Uniform => uniform(&e, raw, nominal, cx)?,
        DistKind::LogNormal => lognormal(&e, raw, nominal, cx)?,
        DistKind::Choice => choice(&e, raw, cx)?,
        DistKind::Data => data(&e, raw, key, cx)?,
    };
    let (lo, hi) = dist.support();
    for v in [lo, hi] {
        if let Err(m) = key.check(v) {
            let hint = if matches!(dist, Dist::Normal { clip: None, .. }) {
                " (a normal without clip is checked at mean ± 6 sd; add clip)"
            } else {
                ""
            };
            bad(cx, format!("draws can leave the valid range: {m}{hint}"));
            return None;
        }
    }
    Some(dist)
}

/// `dist = "normal"`: `mean` (or the nominal) and `sd` or `rel_sd`, an optional `clip`.
fn normal(e: &Entry<'_>, raw: &RawDist, nominal: f64, cx: &mut Ctx) -> Option<Dist> {
    let f = |x: &Option<Spanned<f64>>| x.as_ref().map(|v| *v.get_ref());
    let bad = |cx: &mut Ctx, msg: String| e.bad(cx, msg);
    let mean = f(&raw.mean).unwrap_or(nominal);
    let sd = match (f(&raw.sd), f(&raw.rel_sd)) {
        (Some(sd), None) => sd,
        (None, Some(r)) => r * mean.abs(),
        _ => {
            bad(cx, "normal needs exactly one of `sd` or `rel_sd`".into());
            return None;
        }
    };
    if !(sd >= 0.0 && sd.is_finite()) {
        bad(cx, format!("sd = {} must be ≥ 0", super::error::shown(sd)));
        return None;
    }
    let clip = match &raw.clip {
        None => None,
        Some(c) if c.get_ref().len() == 2 && c.get_ref()[0] <= c.get_ref()[1] => {
            let (lo, hi) = (c.get_ref()[0], c.get_ref()[1]);
            if !(lo <= mean && mean <= hi) {
                bad(cx, format!("clip = [{lo}, {hi}] excludes the mean {mean}"));
                return None;
            }
            let mass = normal_mass(mean, sd, lo, hi);
            if sd > 0.0 && mass < 1e-6 {
                bad(cx, format!("clip = [{lo}, {hi}] holds {mass:.2e} of the normal's mass (< 1e-6): widen it"));
                return None;
            }
            Some((lo, hi))
        }
        Some(_) => {
            bad(cx, "clip must be [lo, hi] with lo ≤ hi".into());
            return None;
        }
    };
    Some(Dist::Normal { mean, sd, clip })
}

/// `dist = "uniform"`: `lo` and `hi`, or `rel` about the nominal.
fn uniform(e: &Entry<'_>, raw: &RawDist, nominal: f64, cx: &mut Ctx) -> Option<Dist> {
    let f = |x: &Option<Spanned<f64>>| x.as_ref().map(|v| *v.get_ref());
    let bad = |cx: &mut Ctx, msg: String| e.bad(cx, msg);
    let (lo, hi) = match (f(&raw.lo), f(&raw.hi), f(&raw.rel)) {
        (Some(lo), Some(hi), None) => (lo, hi),
        (None, None, Some(r)) if r >= 0.0 => (nominal - r * nominal.abs(), nominal + r * nominal.abs()),
        (None, None, Some(r)) => {
            bad(cx, format!("rel = {} must be ≥ 0", super::error::shown(r)));
            return None;
        }
        _ => {
            bad(cx, "uniform needs `lo` and `hi`, or `rel`".into());
            return None;
        }
    };
    if lo > hi {
        bad(cx, format!("lo = {lo} is above hi = {hi}"));
        return None;
    }
    Some(Dist::Uniform { lo, hi })
}

/// `dist = "lognormal"`: `median` (or the nominal) and `sigma`.
fn lognormal(e: &Entry<'_>, raw: &RawDist, nominal: f64, cx: &mut Ctx) -> Option<Dist> {
    let f = |x: &Option<Spanned<f64>>| x.as_ref().map(|v| *v.get_ref());
    let bad = |cx: &mut Ctx, msg: String| e.bad(cx, msg);
    let median = f(&raw.median).unwrap_or(nominal);
    let Some(sigma) = f(&raw.sigma) else {
        bad(cx, "lognormal needs `sigma`".into());
        return None;
    };
    if !(median > 0.0) || !(sigma >= 0.0) {
        bad(cx, format!("lognormal needs median > 0 and sigma ≥ 0 (got median {median}, sigma {sigma})"));
        return None;
    }
    Some(Dist::LogNormal { median, sigma })
}

/// `dist = "choice"`: `values` and optional `weights`.
fn choice(e: &Entry<'_>, raw: &RawDist, cx: &mut Ctx) -> Option<Dist> {
    let bad = |cx: &mut Ctx, msg: String| e.bad(cx, msg);
    let Some(values) = raw.values.as_ref().map(|v| v.get_ref().clone()).filter(|v| !v.is_empty()) else {
        bad(cx, "choice needs a non-empty `values` list".into());
        return None;
    };
    let weights = raw.weights.as_ref().map(|w| w.get_ref().clone()).unwrap_or_else(|| vec![1.0; values.len()]);
    if values.iter().any(|v| !v.is_finite()) {
        bad(cx, "values must be finite numbers".into());
        return None;
    }
    if weights.len() != values.len()
        || weights.iter().any(|w| !(w.is_finite() && *w >= 0.0))
        || !(weights.iter().sum::<f64>() > 0.0)
    {
        bad(cx, "weights must be as many as values, finite, ≥ 0, not all 0".into());
        return None;
    }
    let total: f64 = weights.iter().sum();
    let mut acc = 0.0;
    let cumulative = weights
        .iter()
        .map(|w| {
            acc += w / total;
            acc
        })
        .collect();
    Some(Dist::Choice { values, cumulative })
}

/// `dist = "data"`: a column of a CSV file, checked value by value.
fn data(e: &Entry<'_>, raw: &RawDist, key: Key, cx: &mut Ctx) -> Option<Dist> {
    let (name, bad) = (e.name, |cx: &mut Ctx, msg: String| e.bad(cx, msg));
    let (Some(file), Some(column)) = (&raw.file, &raw.column) else {
        bad(cx, "data needs `file` (a CSV file, relative to the study file) and `column`".into());
        return None;
    };
    let read = super::data::read_table(file.get_ref(), cx.base).and_then(|t| {
        let values = t.column(column.get_ref())?;
        Ok((t.file, values))
    });
    let (source, values) = match read {
        Ok(x) => x,
        Err(m) => {
            cx.err(file, name, format!("[vary] {name}: {m}"));
            return None;
        }
    };
    let shown = source.resolved.display().to_string();
    if values.len() < super::dist::MIN_DATA_ROWS {
        let msg = format!(
            "[vary] {name}: {shown} has {} values of `{}`; a measured marginal takes at least {}",
            values.len(),
            column.get_ref(),
            super::dist::MIN_DATA_ROWS
        );
        cx.err(file, name, msg);
        return None;
    }
    if let Some((line, m)) = values.iter().find_map(|&(line, v)| key.check(v).err().map(|m| (line, m))) {
        cx.err(file, name, format!("[vary] {name}: {shown}:{line}: {m}"));
        return None;
    }
    if !cx.data.iter().any(|d| d.resolved == source.resolved) {
        cx.data.push(source);
    }
    let mut sorted: Vec<f64> = values.into_iter().map(|(_, v)| v).collect();
    sorted.sort_by(f64::total_cmp);
    Some(Dist::Data { sorted: sorted.into() })
}

/// The probability mass of `N(mean, sd²)` in `[lo, hi]`, from the tails so
/// that a small mass keeps its digits.
fn normal_mass(mean: f64, sd: f64, lo: f64, hi: f64) -> f64 {
    let upper_tail = |x: f64| crate::rare::normal::tail((x - mean) / sd);
    (upper_tail(lo) - upper_tail(hi)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::normal_mass;

    #[test]
    fn normal_mass_is_exact_enough() {
        assert!((normal_mass(0.0, 1.0, -1.959963984540054, 1.959963984540054) - 0.95).abs() < 1e-6);
        assert!((normal_mass(0.0, 1.0, 5.0, f64::INFINITY) / 2.866515718791939e-7 - 1.0).abs() < 1e-5);
    }
}
