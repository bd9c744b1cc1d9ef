//! The failure modes of a slider run ([`modes`]), which the rare-event
//! estimators climb each on its own scale (`super::ModeScales`), and the
//! badness, the scalar whose sign is the run's fate (the rows' `badness`
//! column).
//!
//! `b = max(-margin_per_s / M, max|FHM| / (0.1 FH0ᵈ) - 1)` with `M =`
//! [`MARGIN_SCALE_PER_S`]: the negative stability margin (docs/model.md §12) and the
//! FHM over its ±10 % limit (docs/model.md §10), whichever is worse, both
//! dimensionless. `b ≥ 0` exactly when the run does not pass: a run that
//! fails for another reason (contact within the FHM limit, a failed design,
//! a dt check) gets at least 0, and a diverged run at least 1; a run that
//! passes gets at most `-f64::MIN_POSITIVE`. A NaN (no margin) counts as 1.

use crate::stats::{Status, FHM_BUDGET};

/// The margin that counts as much as a full FHM budget: 1000 s⁻¹ (chosen:
/// the margins of 0.2 % length changes are ±1.5·10³ s⁻¹, docs/model.md §12).
pub const MARGIN_SCALE_PER_S: f64 = 1000.0;

/// The badness of a run with `status`, `fhm_max_abs_nm` and
/// `margin_per_s`, designed for the gap `fh0_design_nm`.
pub fn badness(status: Status, fhm_max_abs_nm: f64, margin_per_s: f64, fh0_design_nm: f64) -> f64 {
    let b = (-margin_per_s / MARGIN_SCALE_PER_S).max(fhm_max_abs_nm / (FHM_BUDGET * fh0_design_nm) - 1.0);
    let b = if b.is_nan() { 1.0 } else { b };
    match status {
        Status::Ok => b.min(-f64::MIN_POSITIVE),
        Status::Diverged => b.max(1.0),
        _ => b.max(0.0),
    }
}

/// The failure modes of [`modes`], in order.
pub const MODE_NAMES: [&str; 2] = ["flight", "stability"];

/// The run's two failure modes, each its own limit state (failure at `≥ 0`):
/// - **flight**, `max|FHM| / (0.1 FH0ᵈ) - 1`, and at least 0 for every
///   failing status but `unstable` (contact, FHM, a failed design or step),
///   at least 1 for `diverged`;
/// - **stability**, `-margin_per_s / 1000 s⁻¹`, at least 0 for `unstable`.
///
/// A NaN counts as 1; a passing run has both below 0. So a run fails
/// exactly when some mode is `≥ 0`, and `max` of the two is [`badness`]
/// where neither is NaN. The estimators put each on the scale it has
/// in direct draws ([`super::ModeScales`]), so the 1000 s⁻¹ here only
/// fixes the unit.
pub fn modes(status: Status, fhm_max_abs_nm: f64, margin_per_s: f64, fh0_design_nm: f64) -> [f64; 2] {
    let or_one = |x: f64| if x.is_nan() { 1.0 } else { x };
    let flight = or_one(fhm_max_abs_nm / (FHM_BUDGET * fh0_design_nm) - 1.0);
    let stability = or_one(-margin_per_s / MARGIN_SCALE_PER_S);
    match status {
        Status::Ok => [flight.min(-f64::MIN_POSITIVE), stability.min(-f64::MIN_POSITIVE)],
        Status::Unstable => [flight, stability.max(0.0)],
        Status::Diverged => [flight.max(1.0), stability],
        _ => [flight.max(0.0), stability],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn some_mode_fails_exactly_when_the_run_does() {
        for s in Status::ALL {
            for (fhm, margin) in [(0.05, 100.0), (0.5, 100.0), (0.05, -100.0), (f64::NAN, f64::NAN)] {
                let m = modes(s, fhm, margin, 2.35);
                assert_eq!(m.iter().any(|&g| g >= 0.0), s != Status::Ok, "{s:?} {fhm} {margin}");
                if !fhm.is_nan() {
                    assert_eq!(m[0].max(m[1]), badness(s, fhm, margin, 2.35), "{s:?} {fhm} {margin}");
                }
            }
        }
    }

    #[test]
    fn the_sign_is_the_status() {
        assert_eq!(badness(Status::Ok, 0.1175, 500.0, 2.35), -0.5);
        assert_eq!(badness(Status::Unstable, 0.1, -2000.0, 2.35), 2.0);
        assert!((badness(Status::FhmExceeded, 0.47, 500.0, 2.35) - 1.0).abs() < 1e-12);
        assert_eq!(badness(Status::Contact, 0.1, 500.0, 2.35), 0.0);
        assert_eq!(badness(Status::Diverged, f64::NAN, f64::NAN, 2.35), 1.0);
        assert!(badness(Status::Ok, 0.0, f64::INFINITY, 2.35) < 0.0);
        for s in Status::ALL {
            assert_eq!(badness(s, 0.05, 100.0, 2.35) >= 0.0, s != Status::Ok, "{s:?}");
        }
    }
}
