//! Piezoelectric composite cantilever: stiffness, voltage gain and equivalent
//! mass (paper Eq. 1 and 2; SPEC §6).

use super::params::Cantilever;

/// Derived lumped quantities of the cantilever actuator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CantileverLumped {
    /// Bending stiffness `k_c = 1/a` (N/m), Eq. 1.
    pub k_c: f64,
    /// Free tip deflection per volt `b` (m/V), Eq. 1 (negative: toward the disk for V > 0).
    pub b: f64,
    /// Equivalent tip mass `m` (kg), Eq. 2 with the volume rule of SPEC §6.
    pub m: f64,
    /// Actuator force gain `g = k_c |b|` (N/V), SPEC §6.
    pub g: f64,
}

/// The common factor `αβ(1+β) / (α²β⁴ + 2α(2β + 3β² + 2β³) + 1)` of Eq. 1.
fn shape_factor(c: &Cantilever) -> f64 {
    let alpha = c.e_slider / c.e_pzt;
    let beta = c.t_slider / c.t_pzt;
    let den = alpha * alpha * beta.powi(4) + 2.0 * alpha * (2.0 * beta + 3.0 * beta * beta + 2.0 * beta.powi(3)) + 1.0;
    alpha * beta * (1.0 + beta) / den
}

/// Bending stiffness `k_c = 1/a` (N/m) of Eq. 1.
pub fn stiffness(c: &Cantilever) -> f64 {
    let a = 4.0 * c.length.powi(3) / (c.e_pzt * c.width * c.t_pzt.powi(3)) * shape_factor(c);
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

impl CantileverLumped {
    /// Lumped quantities of the beam `c`, whose equivalent mass follows from the
    /// `nominal` beam by Eq. 2 and the volume rule (SPEC §6, **chosen**):
    /// `m = (k_c⁰ / ω_n²) · V / V⁰`, with `ω_n = 2π f_n` of `c`.
    pub fn new(c: &Cantilever, nominal: &Cantilever) -> Self {
        let k_c = stiffness(c);
        let b = deflection_per_volt(c);
        let omega_n = 2.0 * std::f64::consts::PI * c.f_n;
        let m0 = stiffness(nominal) / (omega_n * omega_n);
        let m = m0 * volume(c) / volume(nominal);
        CantileverLumped { k_c, b, m, g: k_c * b.abs() }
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
