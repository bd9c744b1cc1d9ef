//! `[correlation]`: rank (Spearman) correlations between per-run `[vary]`
//! keys, realised by a Gaussian copula (docs/model.md §15). Each correlated
//! key still draws one standard normal from its own stream; the copula's
//! Cholesky factor mixes those normals, and each key's own marginal maps its
//! mixed normal to a value (`Dist::from_normal`). The same map serves the
//! rare-event methods, which already work in standard normal space: the
//! copula is one linear map before the marginals (the Nataf transform).
//!
//! Spearman's ρ_S of a Gaussian copula is `(6/π) asin(r/2)` for its normal
//! correlation `r`, so a requested ρ_S is realised exactly, over any
//! continuous marginals, by `r = 2 sin(π ρ_S / 6)` (Kruskal 1958).

use serde_spanned::Spanned;

use super::dist::Dist;
use super::error::Ctx;
use super::raw::RawCorrelation;
use super::varied::Varied;

/// The validated copula over the per-run `[vary]` keys.
#[derive(Clone, Debug, PartialEq)]
pub struct Copula {
    /// The correlated keys' places among the per-run `[vary]` keys
    /// (registry order), ascending.
    pub members: Vec<usize>,
    /// The lower Cholesky factor of the members' normal correlation matrix,
    /// row-major, `members.len()²`.
    pub chol: Vec<f64>,
    /// The pairs as written: keys and Spearman's ρ.
    pub pairs: Vec<(String, String, f64)>,
    /// The pairs as places among the per-run `[vary]` keys.
    pub links: Vec<(usize, usize)>,
}

/// The normal correlation of a Gaussian copula whose Spearman rank
/// correlation is `rho_s`: `2 sin(π ρ_S / 6)`.
pub fn normal_correlation(rho_s: f64) -> f64 {
    2.0 * (std::f64::consts::PI * rho_s / 6.0).sin()
}

impl Copula {
    /// The groups of keys joined by correlations (connected through the
    /// pairs), each ascending, in the order of their first key.
    pub fn components(&self) -> Vec<Vec<usize>> {
        let mut out: Vec<Vec<usize>> = Vec::new();
        for &(a, b) in &self.links {
            let ia = out.iter().position(|g| g.contains(&a));
            let ib = out.iter().position(|g| g.contains(&b));
            match (ia, ib) {
                (Some(i), Some(j)) if i != j => {
                    let moved = out.remove(i.max(j));
                    out[i.min(j)].extend(moved);
                }
                (Some(_), Some(_)) => {}
                (Some(i), None) => out[i].push(b),
                (None, Some(j)) => out[j].push(a),
                (None, None) => out.push(vec![a, b]),
            }
        }
        for g in &mut out {
            g.sort_unstable();
        }
        out.sort();
        out
    }

    /// Whether the per-run `[vary]` key at `j` is correlated.
    pub fn has(&self, j: usize) -> bool {
        self.members.binary_search(&j).is_ok()
    }

    /// Mix the members' independent standard normals in `z` (one per
    /// per-run `[vary]` key) into correlated ones, in place: `z_m ← L z_m`.
    pub fn correlate(&self, z: &mut [f64]) {
        let m = self.members.len();
        let src: Vec<f64> = self.members.iter().map(|&j| z[j]).collect();
        for (r, &j) in self.members.iter().enumerate() {
            // A fixed order of summation: the same bits on every thread.
            z[j] = (0..=r).fold(0.0, |acc, c| self.chol[r * m + c].mul_add(src[c], acc));
        }
    }
}

/// The lower Cholesky factor of the symmetric `n × n` matrix `a`
/// (row-major), or `None` when it is not positive definite.
fn cholesky(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let s = (0..j).fold(a[i * n + j], |s, k| s - l[i * n + k] * l[j * n + k]);
            if i == j {
                if !(s > 1e-12) {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    Some(l)
}

/// The smallest eigenvalue of the symmetric `n × n` matrix `a`.
fn smallest_eigenvalue(a: &[f64], n: usize) -> f64 {
    let m = nalgebra::DMatrix::from_row_slice(n, n, a);
    m.symmetric_eigen().eigenvalues.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Validate `[correlation]` against the per-run `[vary]` keys (`None`
/// without correlations). Every pair names two distinct per-run keys drawn
/// from a continuous marginal, once; ρ lies in (−1, 1); the normal
/// correlation matrix is positive definite.
pub(super) fn copula(raw: Option<&Spanned<RawCorrelation>>, vary: &[Varied], cx: &mut Ctx) -> Option<Copula> {
    let r = raw?;
    let Some(list) = r.get_ref().spearman.as_ref() else {
        cx.err(r, "correlation", "[correlation] needs spearman = [[key_a, key_b, rho], …]");
        return None;
    };
    let per_run: Vec<&Varied> = vary.iter().filter(|v| !v.key.per_bump()).collect();
    let place = |name: &str| per_run.iter().position(|v| v.key.name() == name);
    let mut pairs: Vec<(usize, usize, f64)> = Vec::new();
    let mut written = Vec::new();
    let mut ok = true;
    for p in list.get_ref() {
        let (a, b, rho) = p.get_ref();
        let mut bad = |msg: String| {
            cx.err(p, "spearman", format!("[correlation] spearman [{a:?}, {b:?}, {rho}]: {msg}"));
            ok = false;
        };
        let (Some(i), Some(j)) = (place(a), place(b)) else {
            let missing: Vec<&str> = [a, b].into_iter().filter(|k| place(k).is_none()).map(String::as_str).collect();
            bad(format!(
                "{} is not drawn per run in [vary]; a correlation joins two [vary] keys",
                missing.join(" and ")
            ));
            continue;
        };
        if i == j {
            bad("a key is correlated with itself by definition; name two keys".into());
            continue;
        }
        if !(rho.is_finite() && rho.abs() < 1.0) {
            bad("rho must lie strictly between -1 and 1".into());
            continue;
        }
        if let Some(d) = [i, j].into_iter().find(|&k| matches!(per_run[k].dist, Dist::Choice { .. })) {
            bad(format!(
                "{} is drawn by `choice`, whose ties leave its rank correlation undefined; correlate continuous draws",
                per_run[d].key.name()
            ));
            continue;
        }
        let (lo, hi) = (i.min(j), i.max(j));
        if pairs.iter().any(|&(x, y, _)| (x, y) == (lo, hi)) {
            bad("this pair is given twice".into());
            continue;
        }
        pairs.push((lo, hi, *rho));
        written.push((a.clone(), b.clone(), *rho));
    }
    if !ok || pairs.is_empty() {
        if ok {
            cx.err(list, "spearman", "[correlation] spearman lists no pair");
        }
        return None;
    }
    let mut members: Vec<usize> = pairs.iter().flat_map(|&(a, b, _)| [a, b]).collect();
    members.sort_unstable();
    members.dedup();
    let m = members.len();
    let at = |k: usize| members.binary_search(&k).expect("a member");
    let mut corr = vec![0.0; m * m];
    for i in 0..m {
        corr[i * m + i] = 1.0;
    }
    for &(a, b, rho) in &pairs {
        let (i, j) = (at(a), at(b));
        corr[i * m + j] = normal_correlation(rho);
        corr[j * m + i] = corr[i * m + j];
    }
    let Some(chol) = cholesky(&corr, m) else {
        let names: Vec<String> = written.iter().map(|(a, b, r)| format!("{a}–{b} {r}")).collect();
        cx.err(
            list,
            "spearman",
            format!(
                "[correlation] the correlations of {} cannot hold together: their normal correlation matrix is \
                 not positive definite (smallest eigenvalue {:.3e}); weaken one of them",
                names.join(", "),
                smallest_eigenvalue(&corr, m)
            ),
        );
        return None;
    };
    let links = pairs.iter().map(|&(a, b, _)| (a, b)).collect();
    Some(Copula { members, chol, pairs: written, links })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_correlation_realises_spearman() {
        // ρ_S = (6/π) asin(r/2) inverts 2 sin(π ρ_S/6); the ends stay ±1.
        for rho in [-0.9, -0.3, 0.0, 0.5, 0.8] {
            let r = normal_correlation(rho);
            assert!(((6.0 / std::f64::consts::PI) * (r / 2.0).asin() - rho).abs() < 1e-15);
        }
        assert!((normal_correlation(1.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn cholesky_refuses_what_is_not_positive_definite() {
        let good = [1.0, 0.5, 0.5, 1.0];
        let l = cholesky(&good, 2).unwrap();
        assert!((l[2] - 0.5).abs() < 1e-15 && (l[3] - 0.75f64.sqrt()).abs() < 1e-15);
        // Three keys each correlated -0.9 with the others cannot be.
        let r = normal_correlation(-0.9);
        let bad = [1.0, r, r, r, 1.0, r, r, r, 1.0];
        assert!(cholesky(&bad, 3).is_none());
        assert!(smallest_eigenvalue(&bad, 3) < 0.0);
    }
}
