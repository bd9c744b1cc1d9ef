//! Centre-pad (pole-tip) air bearing: stiffness and damping fits of paper Eq. 4
//! and 5, and the two force laws of docs/model.md §3.
//!
//! Gaps enter in metres and are converted to nm for the fits, as the paper's
//! coefficients are per nm. Below `h = 0` (penetration, only reached in contact)
//! the fits are evaluated at `h = 0` for the `integrated` law (the air film's
//! force is finite there) and at `h_contact` for the stiffness of the `paper` law
//! (`k → ∞` as `h → 0`); both **chosen**, SPEC is silent.
//!
//! The evaluation is branch-free (both sides of every knee are computed and one
//! is selected) and uses [`crate::math::ln`], so that the batched kernel
//! vectorises it across lanes.

use super::params::{AirBearing, AirBearingLaw};
use crate::math::{ln, max, min, LnCoefficients};

/// Conversion m → nm.
const NM: f64 = 1e9;
/// Conversion nm → m (a multiply is cheaper than dividing by [`NM`]).
const INV_NM: f64 = 1e-9;

/// Which law a caller compiles in, as a const-generic `u8`: the model's own
/// (`PER_MODEL`, both computed and one selected) or one fixed law.
pub struct LawChoice;

impl LawChoice {
    /// Select per model (`AirBearingModel::law`).
    pub const PER_MODEL: u8 = 0;
    /// Always the integrated law.
    pub const INTEGRATED: u8 = 1;
    /// Always the paper law.
    pub const PAPER: u8 = 2;

    /// The constant for runs that all use `law`.
    pub fn fixed(law: AirBearingLaw) -> u8 {
        match law {
            AirBearingLaw::Integrated => Self::INTEGRATED,
            AirBearingLaw::Paper => Self::PAPER,
        }
    }

    /// Whether choice `L` evaluates the paper law for a model whose law is `law`.
    #[inline(always)]
    fn is_paper<const L: u8>(law: AirBearingLaw) -> bool {
        match L {
            Self::INTEGRATED => false,
            Self::PAPER => true,
            _ => law == AirBearingLaw::Paper,
        }
    }
}

/// An air-bearing law prepared for one run: the fits plus the constants of the
/// closed-form integral at this run's `FH0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirBearingModel {
    /// The fits as the file gives them (law, `β_k`, `α_k`, floor, `β_c`, `α_c`, knee).
    pub fit: AirBearing,
    /// Floor knee `h* = exp((k_floor - α_k)/β_k)` (nm).
    pub h_star_nm: f64,
    /// `G(h*)` (N/m·nm).
    pub g_star: f64,
    /// The run's passive gap `FH0` (nm).
    pub fh0_nm: f64,
    /// `G(FH0)` (N/m·nm).
    pub g_fh0: f64,
    /// Lowest gap for the `paper` law's stiffness (nm): the contact threshold.
    pub h_min_paper_nm: f64,
    /// The constants of the log in [`Self::elastic_force_as`] (always
    /// [`LnCoefficients::DEFAULT`]): data, so that the lane kernel reads
    /// them per lane as vector operands.
    pub ln: LnCoefficients,
}

crate::lanes!(AirBearingModel => AirBearingLanes {
    fit: AirBearing, h_star_nm: f64, g_star: f64, fh0_nm: f64, g_fh0: f64, h_min_paper_nm: f64, ln: LnCoefficients,
});

impl AirBearingModel {
    /// Prepare the law for a run with passive gap `fh0` (m) and contact threshold `h_contact` (m).
    pub fn new(p: &AirBearing, fh0: f64, h_contact: f64) -> Self {
        let h_star_nm = ((p.k_floor - p.alpha_k) / p.beta_k).exp();
        let mut m = AirBearingModel {
            fit: *p,
            h_star_nm,
            g_star: 0.0,
            fh0_nm: fh0 * NM,
            g_fh0: 0.0,
            h_min_paper_nm: h_contact * NM,
            ln: LnCoefficients::DEFAULT,
        };
        m.g_star = m.g_below_knee(h_star_nm);
        m.g_fh0 = m.integral(m.fh0_nm);
        m
    }

    /// Stiffness `k(h) = max(β_k ln h + α_k, k_floor)` (N/m), Eq. 4, `h` in nm.
    #[inline(always)]
    pub fn stiffness(&self, h_nm: f64) -> f64 {
        max(self.fit.beta_k * ln(h_nm) + self.fit.alpha_k, self.fit.k_floor)
    }

    /// Damping `c(h) = β_c min(h, knee) + α_c` (N·s/m), Eq. 5, `h` in nm (clamped at 0).
    #[inline(always)]
    pub fn damping(&self, h_nm: f64) -> f64 {
        self.fit.beta_c.mul_add(min(max(h_nm, 0.0), self.fit.c_knee_nm), self.fit.alpha_c)
    }

    /// `β_k (h ln h - h) + α_k h = h (β_k ln h + α_k - β_k)`, the integral of
    /// the log fit from 0 (N/m·nm), given `ln_h = ln h` for `h > 0`.
    #[inline(always)]
    fn g_below_knee_ln(&self, h_nm: f64, ln_h: f64) -> f64 {
        h_nm * self.fit.beta_k.mul_add(ln_h, self.fit.alpha_k - self.fit.beta_k)
    }

    /// `β_k (h ln h - h) + α_k h` (N/m·nm), `h > 0`.
    fn g_below_knee(&self, h_nm: f64) -> f64 {
        self.g_below_knee_ln(h_nm, ln(h_nm))
    }

    /// Where the integral's log is taken: `h` clamped to `[MIN_POSITIVE, h*]`,
    /// so that the log is finite (`h ln h → 0` as `h → 0`: the integral is
    /// finite at contact, and `G(MIN_POSITIVE)` is 0 to within 1e-300).
    #[inline(always)]
    fn integral_arg(&self, h_nm: f64) -> f64 {
        min(max(h_nm, f64::MIN_POSITIVE), self.h_star_nm)
    }

    /// `G(h)` given `arg = integral_arg(h)` and `ln_arg = ln(arg)`.
    #[inline(always)]
    fn integral_ln(&self, h_nm: f64, arg: f64, ln_arg: f64) -> f64 {
        let below = self.g_below_knee_ln(arg, ln_arg);
        let above = self.fit.k_floor.mul_add(h_nm - self.h_star_nm, self.g_star);
        if h_nm <= self.h_star_nm {
            below
        } else {
            above
        }
    }

    /// `G(h) = ∫₀^h k(s) ds` (N/m·nm) with the floor knee (docs/model.md §3), `h` clamped at 0.
    #[inline(always)]
    pub fn integral(&self, h_nm: f64) -> f64 {
        let arg = self.integral_arg(h_nm);
        self.integral_ln(h_nm, arg, ln(arg))
    }

    /// Elastic part of the force on the tip (N) at gap `h` (m).
    #[inline(always)]
    pub fn elastic_force(&self, h: f64) -> f64 {
        self.elastic_force_as::<{ LawChoice::PER_MODEL }>(h)
    }

    /// [`Self::elastic_force`] with the law fixed at compile time by `L` (a
    /// [`LawChoice`] constant): a batch whose runs share one law computes only
    /// that law; [`LawChoice::PER_MODEL`] computes both and selects `self.fit.law`.
    #[inline(always)]
    pub fn elastic_force_as<const L: u8>(&self, h: f64) -> f64 {
        let h_nm = h * NM;
        // One logarithm, of the argument the law needs; both laws are then
        // evaluated from it and one is selected (branch-free).
        let paper_law = LawChoice::is_paper::<L>(self.fit.law);
        let arg_int = self.integral_arg(h_nm);
        let arg = if paper_law { max(h_nm, self.h_min_paper_nm) } else { arg_int };
        let ln_arg = self.ln.ln(arg);
        let integrated = (self.g_fh0 - self.integral_ln(h_nm, arg_int, ln_arg)) * INV_NM;
        let k_paper = max(self.fit.beta_k.mul_add(ln_arg, self.fit.alpha_k), self.fit.k_floor);
        let paper = k_paper * (self.fh0_nm - h_nm) * INV_NM;
        if paper_law {
            paper
        } else {
            integrated
        }
    }

    /// Total air-bearing force on the tip (N), `F_ab = elastic(h) - c(h) ḣ`, with `h` in m and `ḣ` in m/s.
    #[inline(always)]
    pub fn force(&self, h: f64, hdot: f64) -> f64 {
        self.force_as::<{ LawChoice::PER_MODEL }>(h, hdot)
    }

    /// [`Self::force`] with the law fixed by `L` (see [`Self::elastic_force_as`]).
    #[inline(always)]
    pub fn force_as<const L: u8>(&self, h: f64, hdot: f64) -> f64 {
        (-self.damping(h * NM)).mul_add(hdot, self.elastic_force_as::<L>(h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    fn model(law: AirBearingLaw) -> AirBearingModel {
        let mut p = Params::default();
        p.air_bearing.law = law;
        AirBearingModel::new(&p.air_bearing, p.slider.fh0, p.contact.h_contact)
    }

    #[test]
    fn table3_values_at_the_operating_point() {
        let m = model(AirBearingLaw::Integrated);
        // Eq. 4 at 2.35 nm: 0.28 MN/m in Table 3; Eq. 5: 0.01554 N·s/m.
        assert!((m.stiffness(2.35) / 0.28e6 - 1.0).abs() < 0.01);
        assert!((m.damping(2.35) - 0.01534).abs() < 1e-12);
        assert_eq!(m.stiffness(9.5), 0.04e6);
        assert_eq!(m.damping(5.0), m.damping(3.0));
    }

    #[test]
    fn integrated_law_tangent_is_k_and_continuous_at_the_knee() {
        let m = model(AirBearingLaw::Integrated);
        for h in [0.3, 1.0, 2.35, 5.0, 8.0, 12.0] {
            let d = 1e-6;
            let f1 = m.elastic_force((h + d) * 1e-9);
            let f0 = m.elastic_force((h - d) * 1e-9);
            let k = -(f1 - f0) / (2.0 * d * 1e-9);
            assert!((k / m.stiffness(h) - 1.0).abs() < 1e-5, "h={h} k={k}");
        }
        let hs = m.h_star_nm;
        let a = m.integral(hs - 1e-9);
        let b = m.integral(hs + 1e-9);
        assert!((a - b).abs() < 1e-3);
        assert_eq!(m.elastic_force(2.35e-9), 0.0);
        assert!(m.elastic_force(0.0).is_finite());
        assert_eq!(m.elastic_force(-1e-9), m.elastic_force(0.0));
    }

    #[test]
    fn laws_agree_to_first_order() {
        let a = model(AirBearingLaw::Integrated);
        let b = model(AirBearingLaw::Paper);
        let dh = 1e-12;
        let fa = a.elastic_force(2.35e-9 + dh);
        let fb = b.elastic_force(2.35e-9 + dh);
        assert!((fa / fb - 1.0).abs() < 1e-3, "{fa} {fb}");
    }
}
