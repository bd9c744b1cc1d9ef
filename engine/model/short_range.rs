//! Intermolecular and electrostatic forces on the tip (paper Eq. 6, 7; docs/model.md §4).

use super::params::{ShortRange, EPSILON_0};
use crate::math::max;

/// Short-range force law prepared for one run (and, separately, for the
/// controller's model of it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShortRangeModel {
    /// `A'` (N·m); 0 when the forces are disabled.
    pub a_prime: f64,
    /// `B'` (N·m⁷); 0 when disabled.
    pub b_prime: f64,
    /// `½ ε₀ k_e A_eq V_b²` (N·m²); 0 when disabled.
    pub elec: f64,
    /// Saturation gap `h_contact` (m): the force is evaluated at `max(h, h_contact)`.
    pub h_sat: f64,
}

crate::lanes!(ShortRangeModel => ShortRangeLanes { a_prime: f64, b_prime: f64, elec: f64, h_sat: f64 });

impl ShortRangeModel {
    /// The force law of `p` at bias `bias_v` (V), saturated below `h_contact` (m).
    pub fn new(p: &ShortRange, bias_v: f64, h_contact: f64) -> Self {
        if !p.enabled {
            return ShortRangeModel { a_prime: 0.0, b_prime: 0.0, elec: 0.0, h_sat: h_contact };
        }
        ShortRangeModel {
            a_prime: p.a_prime,
            b_prime: p.b_prime,
            elec: 0.5 * EPSILON_0 * p.k_e * p.a_eq * bias_v * bias_v,
            h_sat: h_contact,
        }
    }

    /// `F_sr = -A'/h³ + B'/h⁹ - ½ ε₀ k_e A_eq V_b²/h²` (N) at `h_eff = max(h, h_contact)`, `h` in m.
    #[inline(always)]
    pub fn force(&self, h: f64) -> f64 {
        let inv = 1.0 / max(h, self.h_sat);
        let inv2 = inv * inv;
        let inv3 = inv2 * inv;
        let inv9 = inv3 * inv3 * inv3;
        // -A' h⁻³ + B' h⁻⁹ - e h⁻² as multiply-adds.
        self.b_prime.mul_add(inv9, (-self.a_prime).mul_add(inv3, -(self.elec * inv2)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    #[test]
    fn attractive_at_the_operating_point_and_saturated() {
        let p = Params::default();
        let m = ShortRangeModel::new(&p.forces, 0.5, p.contact.h_contact);
        let f = m.force(2.35e-9);
        // A'/h³ = 1.387e-4 N, electrostatic 6.61e-4 N at 0.5 V.
        assert!((f + 8.0e-4).abs() < 0.05e-4, "{f}");
        assert_eq!(m.force(0.1e-9), m.force(0.5e-9));
        let mut off = p.forces.clone();
        off.enabled = false;
        assert_eq!(ShortRangeModel::new(&off, 0.5, 0.5e-9).force(1e-9), 0.0);
    }
}
