//! Piezoelectric composite cantilever: stiffness, voltage gain and equivalent
//! mass (paper Eq. 1 and 2; docs/model.md §6), with the corrections of docs/model.md §13.
//!
//! **Compliance.** A two-layer Euler–Bernoulli cantilever (PZT of thickness
//! `t_p` and modulus `E_p` on a substrate `t_s`, `E_s`; `α = E_s/E_p`,
//! `β = t_s/t_p`) loaded by a tip force `F` has the tip compliance
//! `a = L³/(3 EI_eff)`, with the bending stiffness of the composite section
//! about its neutral axis
//! `EI_eff = E_p w t_p³ (α²β⁴ + 2α(2β + 3β² + 2β³) + 1) / (12 (1 + αβ))`,
//! so `a = 4L³/(E_p w t_p³) · (1+αβ)/(α²β⁴ + 2α(2β+3β²+2β³) + 1)`
//! (`"bilayer"`). Its limits: `t_s → 0` gives the bare PZT beam
//! `4L³/(E_p w t_p³)`; `E_s = E_p` gives the homogeneous beam of thickness
//! `t_s + t_p`, `4L³/(E w (t_s+t_p)³)`, since the denominator is then
//! `(1+β)⁴`. The paper's Eq. 1 prints the numerator `αβ(1+β)` of its `b`
//! expression instead (`"paper"`, the default), which makes `k_c` 4.56× too
//! soft: softer than the 300 µm substrate alone (6.45e6 N/m). `b`, the free
//! deflection per volt, has the right form and is the same under both.
//!
//! **Tip mass.** `"paper"` is Eq. 2, `m = k_c⁰/ω_n²` with the FEA frequency
//! `f_n` of the paper's own beam, scaled by volume for a run's geometry (docs/model.md
//! §6). `"beam"` is Rayleigh's lumped tip mass of a uniform cantilever in its
//! first mode, `m = (33/140) L w (ρ_s t_s + ρ_p t_p)`: the kinetic energy of
//! the static deflection shape `y(x) = y_L (3x²L - x³)/(2L³)` is
//! `½ (33/140) μ L ẏ_L²` for a beam of mass `μ` per length.

use super::params::{Cantilever, Compliance, TipMass};

/// Derived lumped quantities of the cantilever actuator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CantileverLumped {
    /// Bending stiffness `k_c = 1/a` (N/m), Eq. 1.
    pub k_c: f64,
    /// Free tip deflection per volt `b` (m/V), Eq. 1 (negative: toward the disk for V > 0).
    pub b: f64,
    /// Equivalent tip mass `m` (kg), Eq. 2 with the volume rule of docs/model.md §6.
    pub m: f64,
    /// Actuator force gain `g = k_c |b|` (N/V), docs/model.md §6.
    pub g: f64,
}

crate::lanes!(CantileverLumped => CantileverLanes { k_c: f64, b: f64, m: f64, g: f64 });

/// The common factor `αβ(1+β) / (α²β⁴ + 2α(2β + 3β² + 2β³) + 1)` of Eq. 1.
fn shape_factor(c: &Cantilever) -> f64 {
    let alpha = c.e_slider / c.e_pzt;
    let beta = c.t_slider / c.t_pzt;
    let den = alpha * alpha * beta.powi(4) + 2.0 * alpha * (2.0 * beta + 3.0 * beta * beta + 2.0 * beta.powi(3)) + 1.0;
    alpha * beta * (1.0 + beta) / den
}

/// `(1+αβ) / (α²β⁴ + 2α(2β + 3β² + 2β³) + 1)`: the two-layer beam's factor (docs/model.md §13).
fn bilayer_factor(c: &Cantilever) -> f64 {
    let alpha = c.e_slider / c.e_pzt;
    let beta = c.t_slider / c.t_pzt;
    let den = alpha * alpha * beta.powi(4) + 2.0 * alpha * (2.0 * beta + 3.0 * beta * beta + 2.0 * beta.powi(3)) + 1.0;
    (1.0 + alpha * beta) / den
}

/// Bending stiffness `k_c = 1/a` (N/m): Eq. 1 as printed, or the two-layer
/// beam (docs/model.md §13 `cantilever.compliance`).
pub fn stiffness(c: &Cantilever) -> f64 {
    let factor = match c.compliance {
        Compliance::Paper => shape_factor(c),
        Compliance::Bilayer => bilayer_factor(c),
    };
    let a = 4.0 * c.length.powi(3) / (c.e_pzt * c.width * c.t_pzt.powi(3)) * factor;
    1.0 / a
}

/// Tip deflection per volt `b` (m/V) of Eq. 1.
pub fn deflection_per_volt(c: &Cantilever) -> f64 {
    3.0 * c.length * c.length / (c.t_pzt * c.t_pzt) * shape_factor(c) * c.d31
}

/// Beam volume `L w (t_s + t_p)` (m³), the basis of the mass rule.
fn volume(c: &Cantilever) -> f64 {
    c.length * c.width * (c.t_slider + c.t_pzt)
}

/// Rayleigh's first-mode tip mass of the uniform beam `c`,
/// `(33/140) L w (ρ_s t_s + ρ_p t_p)` (kg), docs/model.md §13 `tip_mass = "beam"`.
pub fn rayleigh_tip_mass(c: &Cantilever) -> f64 {
    33.0 / 140.0 * c.length * c.width * (c.rho_slider * c.t_slider + c.rho_pzt * c.t_pzt)
}

impl CantileverLumped {
    /// Lumped quantities of the beam `c`. With `tip_mass = "paper"` the
    /// equivalent mass follows from the `nominal` beam by Eq. 2 and the volume
    /// rule (docs/model.md §6, **chosen**): `m = (k_c⁰ / ω_n²) · V / V⁰`, with
    /// `ω_n = 2π f_n` of `c` and `k_c⁰` under `c`'s compliance; with `"beam"`
    /// it is [`rayleigh_tip_mass`] of `c` itself.
    pub fn new(c: &Cantilever, nominal: &Cantilever) -> Self {
        let k_c = stiffness(c);
        let b = deflection_per_volt(c);
        let m = match c.tip_mass {
            TipMass::Paper => {
                let omega_n = 2.0 * std::f64::consts::PI * c.f_n;
                let nominal = Cantilever { compliance: c.compliance, ..nominal.clone() };
                let m0 = stiffness(&nominal) / (omega_n * omega_n);
                m0 * volume(c) / volume(&nominal)
            }
            TipMass::Beam => rayleigh_tip_mass(c),
        };
        CantileverLumped { k_c, b, m, g: k_c * b.abs() }
    }

    /// The cantilever's own frequency `sqrt(k_c/m)/2π` (Hz).
    pub fn frequency_hz(&self) -> f64 {
        (self.k_c / self.m).sqrt() / (2.0 * std::f64::consts::PI)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    #[test]
    fn nominal_values_match_spec_section_6() {
        let c = Params::default().cantilever;
        let lumped = CantileverLumped::new(&c, &c);
        assert!((lumped.k_c / 1.689e6 - 1.0).abs() < 1e-3, "{}", lumped.k_c);
        assert!((lumped.b / -0.4756e-9 - 1.0).abs() < 1e-3, "{}", lumped.b);
        assert!((lumped.m / 1.478e-7 - 1.0).abs() < 1e-3, "{}", lumped.m);
        assert!((lumped.g / 8.035e-4 - 1.0).abs() < 1e-3, "{}", lumped.g);
    }

    #[test]
    fn corrected_values_match_spec_section_13() {
        let mut c = Params::default().cantilever;
        c.compliance = Compliance::Bilayer;
        let paper_mass = CantileverLumped::new(&c, &c);
        assert!((paper_mass.k_c / 7.704e6 - 1.0).abs() < 1e-3, "{}", paper_mass.k_c);
        assert!((paper_mass.g / 3.664e-3 - 1.0).abs() < 1e-3, "{}", paper_mass.g);
        assert!((paper_mass.b / -0.4756e-9 - 1.0).abs() < 1e-3, "b is unchanged: {}", paper_mass.b);
        assert!((paper_mass.m / 6.742e-7 - 1.0).abs() < 1e-3, "{}", paper_mass.m);
        c.tip_mass = TipMass::Beam;
        let beam = CantileverLumped::new(&c, &c);
        assert!((beam.m / 6.658e-8 - 1.0).abs() < 1e-3, "{}", beam.m);
        assert!((beam.frequency_hz() / 1712e3 - 1.0).abs() < 1e-3, "{}", beam.frequency_hz());
    }

    #[test]
    fn bilayer_limits_are_the_bare_and_the_homogeneous_beam() {
        let mut c = Params::default().cantilever;
        c.compliance = Compliance::Bilayer;
        let bare = 4.0 * c.length.powi(3) / (c.e_pzt * c.width * c.t_pzt.powi(3));
        let mut thin = c.clone();
        thin.t_slider = 1e-12;
        assert!((1.0 / stiffness(&thin) / bare - 1.0).abs() < 1e-6);
        let mut same = c.clone();
        same.e_slider = same.e_pzt;
        let t = same.t_slider + same.t_pzt;
        let homogeneous = 4.0 * c.length.powi(3) / (c.e_pzt * c.width * t.powi(3));
        assert!((1.0 / stiffness(&same) / homogeneous - 1.0).abs() < 1e-12);
        // The paper's formula fails the homogeneous limit, and is softer than the substrate alone.
        same.compliance = Compliance::Paper;
        assert!((1.0 / stiffness(&same) / homogeneous - 1.0).abs() > 0.5);
        let substrate = c.e_slider * c.width * c.t_slider.powi(3) / (4.0 * c.length.powi(3));
        assert!((substrate / 6.45e6 - 1.0).abs() < 2e-3, "{substrate}");
        let paper = Params::default().cantilever;
        assert!(stiffness(&paper) < substrate && stiffness(&c) > substrate);
    }

    #[test]
    fn rayleigh_mass_of_a_uniform_beam() {
        // A homogeneous beam: 33/140 of its whole mass.
        let mut c = Params::default().cantilever;
        c.rho_pzt = c.rho_slider;
        let whole = c.length * c.width * (c.t_slider + c.t_pzt) * c.rho_slider;
        assert!((rayleigh_tip_mass(&c) / whole - 33.0 / 140.0).abs() < 1e-12);
    }

    #[test]
    fn shorter_beam_is_stiffer_and_lighter() {
        let nominal = Params::default().cantilever;
        let mut short = nominal.clone();
        short.length *= 0.9;
        let a = CantileverLumped::new(&nominal, &nominal);
        let b = CantileverLumped::new(&short, &nominal);
        assert!(b.k_c > a.k_c);
        assert!(b.m < a.m);
        assert!((b.m / a.m - 0.9).abs() < 1e-12);
    }
}
