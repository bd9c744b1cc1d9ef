//! Which varied input costs yield: Spearman rank correlation of each varied
//! input with `pass` and with `fhm_rms_nm`, over the study's runs (the first
//! [`SENSITIVITY_ROWS`] of them, so memory stays bounded).

use serde::{Deserialize, Serialize};

/// Runs used for the ranking at most.
pub const SENSITIVITY_ROWS: usize = 50_000;

/// One varied input's effect.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    /// The input column.
    pub key: String,
    /// Spearman ρ with `pass` (1 = pass): negative means larger values fail more.
    #[serde(deserialize_with = "super::summary::nan_if_null")]
    pub rho_pass: f64,
    /// Spearman ρ with `fhm_rms_nm`.
    #[serde(deserialize_with = "super::summary::nan_if_null")]
    pub rho_fhm_rms: f64,
    /// Spearman ρ with `margin_per_s` (docs/model.md §12): negative means larger
    /// values are less stable.
    #[serde(default, deserialize_with = "super::summary::nan_if_null")]
    pub rho_margin: f64,
    /// Runs used.
    pub runs: usize,
}

/// Average ranks (1-based, ties averaged) of `v`.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx == 0.0 || syy == 0.0 {
        0.0
    } else {
        sxy / (sxx * syy).sqrt()
    }
}

/// Spearman rank correlation of `x` and `y`; 0 when either is constant.
/// NaN entries (e.g. a statistic of a run with no counted samples) are dropped pairwise.
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let (x, y): (Vec<f64>, Vec<f64>) = x.iter().zip(y).filter(|(a, b)| !a.is_nan() && !b.is_nan()).unzip();
    if x.len() < 3 {
        return 0.0;
    }
    pearson(&ranks(&x), &ranks(&y))
}

/// The ranking of `inputs` (column names) over the parts in `dir`.
pub fn from_parts(dir: &std::path::Path, inputs: &[String]) -> Result<Vec<Sensitivity>, crate::store::BadPart> {
    if inputs.is_empty() {
        return Ok(Vec::new());
    }
    let mut names: Vec<&str> = vec!["pass", "fhm_rms_nm", "margin_per_s"];
    names.extend(inputs.iter().map(String::as_str));
    let cols = crate::store::table::read_columns(dir, &names, SENSITIVITY_ROWS)?;
    let pairs: Vec<(String, &[f64])> = inputs.iter().map(|k| (k.clone(), cols.get(k))).collect();
    Ok(rank_inputs(&pairs, cols.get("pass"), cols.get("fhm_rms_nm"), cols.get("margin_per_s")))
}

/// A requested rank correlation against the one the drawn inputs realise.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RealisedCorrelation {
    /// The two keys.
    pub keys: [String; 2],
    /// Spearman's ρ as the study file asks it.
    pub requested: f64,
    /// Spearman's ρ of the drawn values in the rows.
    pub realised: f64,
}

/// Each of `pairs` (two input columns and the requested Spearman ρ) with
/// the ρ its rows in the parts folder `dir` realise (the first
/// [`SENSITIVITY_ROWS`] rows).
pub fn realised_correlations(
    dir: &std::path::Path,
    pairs: &[(String, String, f64)],
) -> Result<Vec<RealisedCorrelation>, crate::store::BadPart> {
    if pairs.is_empty() {
        return Ok(Vec::new());
    }
    let mut names: Vec<&str> = pairs.iter().flat_map(|(a, b, _)| [a.as_str(), b.as_str()]).collect();
    names.sort_unstable();
    names.dedup();
    let cols = crate::store::table::read_columns(dir, &names, SENSITIVITY_ROWS)?;
    Ok(pairs
        .iter()
        .map(|(a, b, rho)| RealisedCorrelation {
            keys: [a.clone(), b.clone()],
            requested: *rho,
            realised: spearman(cols.get(a), cols.get(b)),
        })
        .collect())
}

/// Rank `inputs` (name, values) by |ρ| with `pass`, largest first.
pub fn rank_inputs(inputs: &[(String, &[f64])], pass: &[f64], fhm_rms: &[f64], margin: &[f64]) -> Vec<Sensitivity> {
    let mut out: Vec<Sensitivity> = inputs
        .iter()
        .map(|(key, v)| Sensitivity {
            key: key.clone(),
            rho_pass: spearman(v, pass),
            rho_fhm_rms: spearman(v, fhm_rms),
            rho_margin: spearman(v, margin),
            runs: v.len(),
        })
        .collect();
    out.sort_by(|a, b| b.rho_pass.abs().total_cmp(&a.rho_pass.abs()).then(a.key.cmp(&b.key)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_of_monotone_and_independent_data() {
        let x: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| v * v * v).collect();
        assert!((spearman(&x, &y) - 1.0).abs() < 1e-12);
        let z: Vec<f64> = x.iter().map(|v| -v.exp()).collect();
        assert!((spearman(&x, &z) + 1.0).abs() < 1e-12);
        assert_eq!(spearman(&x, &vec![1.0; 100]), 0.0);
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
    }

    #[test]
    fn ranking_puts_the_input_that_decides_pass_first() {
        let a: Vec<f64> = (0..200).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..200).map(|i| ((i * 37) % 200) as f64).collect();
        let pass: Vec<f64> = a.iter().map(|v| if *v > 100.0 { 1.0 } else { 0.0 }).collect();
        let r = rank_inputs(&[("b".into(), &b), ("a".into(), &a)], &pass, &a, &b);
        assert_eq!(r[0].key, "a");
        assert!(r[0].rho_pass > 0.8 && r[1].rho_pass.abs() < 0.2, "{r:?}");
    }
}
