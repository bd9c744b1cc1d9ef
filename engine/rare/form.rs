//! FORM and SORM, then importance sampling about the design point
//! (`method = "form"`): the answer OpenTURNS, UQLab and Dakota users
//! look for first, the most likely failing slider and each input's
//! importance factor, with an estimate that does not rest on FORM's
//! linearisation.
//!
//! 1. **The design point of each failure mode** `g_k` ([`LimitState::modes`],
//!    failure at `g_k ≥ 0`): the point of `{g_k ≥ 0}` nearest the origin of
//!    standard normal space, by the improved Hasofer–Lind–Rackwitz–Fiessler
//!    iteration (Y. Zhang & A. Der Kiureghian, "Two improved algorithms for
//!    reliability analysis", *Reliability and Optimization of Structural
//!    Systems*, 1995): the HL-RF step `u' = ((∇g·u - g)/|∇g|²) ∇g`, at most
//!    [`MAX_STEP`] long, halved until the merit `½|u|² + c|g|` falls. The
//!    gradients are central differences; every point of a search batch
//!    takes the same other randomness ([`SEARCH_LEVEL`]), so they are the
//!    inputs' alone. All modes step together, one batch per iteration. A
//!    mode whose search passes [`FormSettings::beta_max`] has no design
//!    point that matters (P below `Φ(-beta_max)`).
//! 2. **FORM and SORM** at the governing mode (the smallest β):
//!    `P₁ = Φ(-β)`, and Breitung's `P₂ = Φ(-β) Π (1 + β κ_i)^(-1/2)` with
//!    the principal curvatures `κ_i` of the limit-state surface there, from
//!    a central-difference Hessian in the tangent plane.
//! 3. **Importance sampling about the design points** ([`super::importance::sample`]):
//!    a mixture of N(u*_k, I) over the modes within 3 of the smallest β,
//!    shares by their FORM probability, and a defensive N(0, I) share
//!    ([`DEFENSIVE_SHARE`], Hesterberg 1995), which bounds every weight by
//!    `1/DEFENSIVE_SHARE`. This is the estimate and its interval: unbiased
//!    whatever FORM's linearisation misses.

use super::importance::{self, Component, ImportanceSettings, Proposal};
use super::{normal_tail, Estimate, LimitState, ModeScales, Stage};

/// The `level` of the design-point searches' rows (importance sampling's
/// draws are level 1). The engine runs every point of them on run 0's
/// other randomness (its disk), so that the finite differences are the
/// inputs' alone (`runner::draw_index`, which `trace` uses too).
pub const SEARCH_LEVEL: u32 = 2;

/// The longest HL-RF step in standard normal space (chosen: a step past
/// the design point of a curved surface stays within a few σ of it).
pub const MAX_STEP: f64 = 2.0;

/// The share of N(0, I) in the sampling mixture (chosen; weights ≤ 20).
pub const DEFENSIVE_SHARE: f64 = 0.05;

/// Settings of a FORM estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FormSettings {
    /// Evaluations at most; the searches and the Hessian take at most half.
    pub budget: u64,
    /// Draws per importance-sampling batch.
    pub block: usize,
    /// Stop the draws once the 95 % half-width is this fraction of the estimate.
    pub target_rel_ci: Option<f64>,
    /// Seed of the draws' streams.
    pub seed: u64,
    /// HL-RF iterations at most per mode.
    pub max_iterations: usize,
    /// The finite-difference step of the gradients, in σ.
    pub h: f64,
    /// The finite-difference step of SORM's Hessian, in σ.
    pub h_hessian: f64,
    /// Converged when a step moves `u` less than this (in σ) and `|g|/|∇g|`
    /// is below it.
    pub tolerance: f64,
    /// A mode whose search passes this β has no design point that matters.
    pub beta_max: f64,
}

impl Default for FormSettings {
    fn default() -> Self {
        FormSettings {
            budget: 50_000,
            block: 500,
            target_rel_ci: None,
            seed: 1,
            max_iterations: 40,
            h: 0.02,
            h_hessian: 0.1,
            tolerance: 1e-3,
            beta_max: 10.0,
        }
    }
}

/// One failure mode's design-point search.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeDesign {
    /// The design point `u*` (or where the search stopped).
    pub point: Vec<f64>,
    /// `|u*|`, negative when the nominal point itself fails.
    pub beta: f64,
    /// `∇g/|∇g|` at `u*`: the importance factors are its squares.
    pub alpha: Vec<f64>,
    /// Iterations taken.
    pub iterations: usize,
    /// Whether it converged (else it passed `beta_max`, met a NaN or ran
    /// out of iterations).
    pub converged: bool,
}

/// What FORM and SORM found.
#[derive(Clone, Debug, PartialEq)]
pub struct FormResult {
    /// Each mode's search, in the order of [`LimitState::modes`].
    pub modes: Vec<ModeDesign>,
    /// The governing mode (the smallest β), if any converged.
    pub governing: Option<usize>,
    /// `Φ(-β)` of the governing mode (0 without one).
    pub p_form: f64,
    /// Breitung's SORM (NaN where some `1 + β κ_i ≤ 0`, or where the budget
    /// left no room for the Hessian).
    pub p_sorm: f64,
    /// The principal curvatures at the governing design point.
    pub curvatures: Vec<f64>,
    /// Evaluations the searches and the Hessian used.
    pub evaluations: u64,
}

/// The state of one mode's search.
struct Search {
    u: Vec<f64>,
    /// Whether the nominal point itself fails (then β < 0).
    origin_fails: bool,
    g: f64,
    grad: Vec<f64>,
    /// The step being tried from `u` and its length factor.
    trial: Option<(Vec<f64>, f64)>,
    iterations: usize,
    done: Option<bool>,
}

/// `2d + 1` points: `u` and `u ± h e_i`.
fn stencil(u: &[f64], h: f64) -> Vec<Vec<f64>> {
    let mut pts = vec![u.to_vec()];
    for i in 0..u.len() {
        for s in [h, -h] {
            let mut p = u.to_vec();
            p[i] += s;
            pts.push(p);
        }
    }
    pts
}

/// `g` and its central-difference gradient from the values at [`stencil`].
fn value_and_gradient(v: &[f64], h: f64) -> (f64, Vec<f64>) {
    let d = (v.len() - 1) / 2;
    (v[0], (0..d).map(|i| (v[1 + 2 * i] - v[2 + 2 * i]) / (2.0 * h)).collect())
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|a| a * a).sum::<f64>().sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Evaluate `points` as one search batch ([`SEARCH_LEVEL`]): every mode of each.
fn evaluate<L: LimitState>(ls: &mut L, points: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, L::Error> {
    ls.modes(points, Stage::at(SEARCH_LEVEL))
}

/// The HL-RF step from `u` with value `g` and gradient `grad`, at most
/// [`MAX_STEP`] long.
fn hlrf_step(u: &[f64], g: f64, grad: &[f64]) -> Vec<f64> {
    let n2 = dot(grad, grad);
    let target: Vec<f64> = grad.iter().map(|x| (dot(grad, u) - g) / n2 * x).collect();
    let d: Vec<f64> = target.iter().zip(u).map(|(t, x)| t - x).collect();
    let len = norm(&d);
    let f = if len > MAX_STEP { MAX_STEP / len } else { 1.0 };
    d.iter().map(|x| x * f).collect()
}

/// The merit `½|u|² + c|g|` the step must lower (Zhang & Der Kiureghian's
/// `c > |u|/|∇g|`).
fn merit(u: &[f64], g: f64, c: f64) -> f64 {
    0.5 * dot(u, u) + c * g.abs()
}

/// The design point of every mode, then FORM and SORM at the governing one.
pub fn design_points<L: LimitState>(ls: &mut L, s: &FormSettings) -> Result<FormResult, L::Error> {
    let d = ls.dim();
    let origin = vec![0.0; d];
    let first = evaluate(ls, &stencil(&origin, s.h))?;
    let mut evaluations = first.len() as u64;
    let n_modes = first[0].len();
    let mut searches: Vec<Search> = (0..n_modes)
        .map(|k| {
            let v: Vec<f64> = first.iter().map(|m| m[k]).collect();
            let (g, grad) = value_and_gradient(&v, s.h);
            Search { u: origin.clone(), origin_fails: g >= 0.0, g, grad, trial: None, iterations: 0, done: None }
        })
        .collect();
    loop {
        // Each active mode proposes a point; the batch is their stencils.
        let mut batch = Vec::new();
        let mut owners = Vec::new();
        for (k, m) in searches.iter_mut().enumerate() {
            if m.done.is_some() {
                continue;
            }
            let gn = norm(&m.grad);
            if !(gn > 0.0) || !m.g.is_finite() || m.grad.iter().any(|x| !x.is_finite()) {
                m.done = Some(false);
                continue;
            }
            if m.iterations >= s.max_iterations || norm(&m.u) > s.beta_max {
                m.done = Some(false);
                continue;
            }
            let (step, f) = match m.trial.take() {
                Some((step, f)) => (step.iter().map(|x| x * 0.5).collect::<Vec<f64>>(), f * 0.5),
                None => (hlrf_step(&m.u, m.g, &m.grad), 1.0),
            };
            if norm(&step) < s.tolerance && m.g.abs() / gn < s.tolerance {
                m.done = Some(true);
                continue;
            }
            if f < 1e-3 {
                // The merit will not fall along the step: as close as it gets.
                m.done = Some(m.g.abs() / gn < 10.0 * s.tolerance);
                continue;
            }
            let next: Vec<f64> = m.u.iter().zip(&step).map(|(a, b)| a + b).collect();
            m.trial = Some((step, f));
            owners.push((k, batch.len(), next.clone()));
            batch.extend(stencil(&next, s.h));
        }
        if owners.is_empty() {
            break;
        }
        if evaluations + batch.len() as u64 > s.budget / 2 {
            // The searches may spend at most half the budget: what has not
            // converged by then has no design point.
            for (k, _, _) in owners {
                searches[k].done = Some(false);
            }
            break;
        }
        let values = evaluate(ls, &batch)?;
        evaluations += batch.len() as u64;
        for (k, at, next) in owners {
            let m = &mut searches[k];
            let v: Vec<f64> = values[at..at + 2 * d + 1].iter().map(|x| x[k]).collect();
            let (g, grad) = value_and_gradient(&v, s.h);
            let c = 2.0 * norm(&m.u) / norm(&m.grad).max(f64::MIN_POSITIVE) + 10.0;
            if g.is_finite() && merit(&next, g, c) < merit(&m.u, m.g, c) {
                let moved = norm(&m.trial.take().expect("tried").0);
                m.u = next;
                m.g = g;
                m.grad = grad;
                m.iterations += 1;
                let gn = norm(&m.grad);
                if moved < s.tolerance && gn > 0.0 && m.g.abs() / gn < s.tolerance {
                    m.done = Some(true);
                }
            }
        }
    }
    let modes: Vec<ModeDesign> = searches
        .into_iter()
        .map(|m| {
            let gn = norm(&m.grad);
            let beta = if m.origin_fails { -norm(&m.u) } else { norm(&m.u) };
            ModeDesign {
                alpha: m.grad.iter().map(|x| x / gn).collect(),
                point: m.u,
                beta,
                iterations: m.iterations,
                converged: m.done == Some(true),
            }
        })
        .collect();
    let governing =
        (0..modes.len()).filter(|&k| modes[k].converged).min_by(|&a, &b| modes[a].beta.total_cmp(&modes[b].beta));
    let Some(k) = governing else {
        return Ok(FormResult { modes, governing, p_form: 0.0, p_sorm: 0.0, curvatures: Vec::new(), evaluations });
    };
    let d2 = d as u64;
    let hessian_runs = 1 + 2 * d2 + 2 * d2 * d2.saturating_sub(1);
    let (curvatures, used) = if evaluations + hessian_runs <= s.budget / 2 {
        curvatures(ls, &modes[k], k, s.h_hessian)?
    } else {
        (Vec::new(), 0)
    };
    evaluations += used;
    let beta = modes[k].beta;
    let p_form = normal_tail(beta);
    let p_sorm = if (curvatures.len() + 1 == d || d < 2) && curvatures.iter().all(|c| 1.0 + beta * c > 0.0) {
        curvatures.iter().fold(p_form, |p, c| p / (1.0 + beta * c).sqrt())
    } else {
        f64::NAN
    };
    Ok(FormResult { modes, governing, p_form, p_sorm, curvatures, evaluations })
}

/// The principal curvatures of mode `k`'s surface at its design point: the
/// eigenvalues of `-Qᵀ ∇²g Q / |∇g|`, `Q` an orthonormal basis of the
/// tangent plane, `∇²g` by central differences of step `h` (positive:
/// the failure region curves away from the origin). With the evaluations.
fn curvatures<L: LimitState>(ls: &mut L, m: &ModeDesign, k: usize, h: f64) -> Result<(Vec<f64>, u64), L::Error> {
    let d = m.point.len();
    if d < 2 {
        return Ok((Vec::new(), 0));
    }
    let at = |moves: &[(usize, f64)]| {
        let mut p = m.point.clone();
        for &(i, s) in moves {
            p[i] += s;
        }
        p
    };
    let mut pts = vec![m.point.clone()];
    for i in 0..d {
        pts.push(at(&[(i, h)]));
        pts.push(at(&[(i, -h)]));
    }
    let mut pairs = Vec::new();
    for i in 0..d {
        for j in i + 1..d {
            pairs.push((i, j));
            for (a, b) in [(h, h), (h, -h), (-h, h), (-h, -h)] {
                pts.push(at(&[(i, a), (j, b)]));
            }
        }
    }
    let v: Vec<f64> = evaluate(ls, &pts)?.iter().map(|x| x[k]).collect();
    let mut hess = nalgebra::DMatrix::<f64>::zeros(d, d);
    for i in 0..d {
        hess[(i, i)] = (v[1 + 2 * i] - 2.0 * v[0] + v[2 + 2 * i]) / (h * h);
    }
    let grad: Vec<f64> = (0..d).map(|i| (v[1 + 2 * i] - v[2 + 2 * i]) / (2.0 * h)).collect();
    for (n, &(i, j)) in pairs.iter().enumerate() {
        let b = 1 + 2 * d + 4 * n;
        let hij = (v[b] - v[b + 1] - v[b + 2] + v[b + 3]) / (4.0 * h * h);
        hess[(i, j)] = hij;
        hess[(j, i)] = hij;
    }
    // Q: the tangent plane's basis, from the QR of [α, e_1, ..., e_d].
    let mut a = nalgebra::DMatrix::<f64>::identity(d, d);
    let imax = (0..d).max_by(|&x, &y| m.alpha[x].abs().total_cmp(&m.alpha[y].abs())).unwrap_or(0);
    let mut col = 1;
    for i in 0..d {
        if i != imax {
            a.set_column(col, &nalgebra::DVector::from_fn(d, |r, _| (r == i) as u8 as f64));
            col += 1;
        }
    }
    a.set_column(0, &nalgebra::DVector::from_column_slice(&m.alpha));
    let q = a.qr().q();
    let tangent = q.columns(1, d - 1);
    let gn = norm(&grad).max(f64::MIN_POSITIVE);
    let reduced = -(tangent.transpose() * &hess * tangent) / gn;
    let sym = (&reduced + reduced.transpose()) * 0.5;
    let mut kappa: Vec<f64> = sym.symmetric_eigen().eigenvalues.iter().copied().collect();
    kappa.sort_by(f64::total_cmp);
    Ok((kappa, pts.len() as u64))
}

/// FORM, SORM and importance sampling about the design points
/// (module docs); the estimate is the sampling's.
pub fn estimate<L: LimitState>(ls: &mut L, s: &FormSettings) -> Result<Estimate, L::Error> {
    let form = design_points(ls, s)?;
    let d = ls.dim();
    let found: Vec<&ModeDesign> = form.modes.iter().filter(|m| m.converged).collect();
    let best = found.iter().map(|m| m.beta).fold(f64::INFINITY, f64::min);
    let near: Vec<&&ModeDesign> = found.iter().filter(|m| m.beta <= best + 3.0).collect();
    let total: f64 = near.iter().map(|m| normal_tail(m.beta)).sum();
    let mut components: Vec<Component> = near
        .iter()
        .map(|m| Component {
            share: (1.0 - DEFENSIVE_SHARE) * normal_tail(m.beta) / total,
            centre: m.point.clone(),
            spread: vec![1.0; d],
        })
        .collect();
    let defensive = if components.is_empty() { 1.0 } else { DEFENSIVE_SHARE };
    components.push(Component { share: defensive, centre: vec![0.0; d], spread: vec![1.0; d] });
    let q = Proposal { components };
    let is = ImportanceSettings {
        budget: s.budget,
        block: s.block,
        target_rel_ci: s.target_rel_ci,
        seed: s.seed,
        ..Default::default()
    };
    let mut e = importance::sample(ls, &is, &q, &ModeScales(Vec::new()), form.evaluations)?;
    e.form = Some(form);
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::super::analytic::{assert_covers_50_seeds, linear, Parabolic, TwoScales};
    use super::*;

    #[test]
    fn the_design_point_of_a_linear_limit_state() {
        let mut ls = linear(6, 4.0);
        let r = design_points(&mut ls, &FormSettings::default()).unwrap();
        let m = &r.modes[0];
        assert!(m.converged && (m.beta - 4.0).abs() < 1e-6, "{m:?}");
        for (x, a) in m.point.iter().zip(&m.alpha) {
            assert!((x - 4.0 / 6f64.sqrt()).abs() < 1e-6 && (a - 1.0 / 6f64.sqrt()).abs() < 1e-6, "{m:?}");
        }
        assert!((r.p_form / normal_tail(4.0) - 1.0).abs() < 1e-6);
        assert!(r.curvatures.iter().all(|k| k.abs() < 1e-6), "{:?}", r.curvatures);
        assert!(r.evaluations < 200, "{}", r.evaluations);
    }

    /// On `u₁ = β + κ u₂²` the curvature is 2κ, and Breitung's formula is
    /// within a few % of the exact probability where FORM is not.
    #[test]
    fn sorm_corrects_a_curved_surface() {
        let mut ls = Parabolic { beta: 4.0, kappa: 0.1 };
        let want = ls.exact();
        let r = design_points(&mut ls, &FormSettings::default()).unwrap();
        assert!((r.modes[0].beta - 4.0).abs() < 1e-4, "{r:?}");
        assert!((r.curvatures[0] - 0.2).abs() < 1e-3, "{:?}", r.curvatures);
        assert!((r.p_sorm / want - 1.0).abs() < 0.05 && (r.p_form / want - 1.0).abs() > 0.2, "{r:?} {want:e}");
    }

    /// Two modes on scales ten times apart: the governing mode is the one
    /// that fails (β 4, not 8), and the estimate covers the truth.
    #[test]
    fn the_governing_mode_of_two_scales_and_coverage() {
        let r = design_points(&mut TwoScales, &FormSettings::default()).unwrap();
        assert_eq!(r.governing, Some(1));
        assert!((r.modes[0].beta - 8.0).abs() < 1e-4 && (r.modes[1].beta - 4.0).abs() < 1e-4, "{r:?}");
        let s = |seed| FormSettings { budget: 2000, block: 200, seed, ..Default::default() };
        assert_covers_50_seeds("form, two scales", TwoScales::exact(), |seed| {
            estimate(&mut TwoScales, &s(seed)).unwrap()
        });
        assert_covers_50_seeds("form, linear 10-d", normal_tail(4.75), |seed| {
            estimate(&mut linear(10, 4.75), &s(seed)).unwrap()
        });
    }
}
