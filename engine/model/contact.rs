//! Contact penalty on the tip and the contact-event definition (docs/model.md §5, **chosen**).

use super::params::Contact;
use crate::math::max;

/// Contact penalty prepared for one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactModel {
    /// Threshold gap `h_contact` (m).
    pub h_contact: f64,
    /// Penalty stiffness `k_k` (N/m).
    pub k: f64,
    /// Penalty damping `c_k = 2 ζ sqrt(k_k m)` (N·s/m).
    pub c: f64,
}

crate::lanes!(ContactModel => ContactLanes { h_contact: f64, k: f64, c: f64 });

impl ContactModel {
    /// Penalty for a tip of mass `m` (kg).
    pub fn new(p: &Contact, m: f64) -> Self {
        ContactModel { h_contact: p.h_contact, k: p.k_contact, c: 2.0 * p.zeta * (p.k_contact * m).sqrt() }
    }

    /// `F_k = max(k_k (h_c - h) - c_k ḣ, 0)` while `h < h_c`, else 0 (N).
    #[inline(always)]
    pub fn force(&self, h: f64, hdot: f64) -> f64 {
        let f = max(self.k.mul_add(self.h_contact - h, -(self.c * hdot)), 0.0);
        if h < self.h_contact {
            f
        } else {
            0.0
        }
    }

    /// Whether gap `h` (m) is in contact.
    #[inline(always)]
    pub fn in_contact(&self, h: f64) -> bool {
        h < self.h_contact
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    #[test]
    fn penalty_only_below_threshold_and_never_pulls() {
        let p = Params::default();
        let c = ContactModel::new(&p.contact, 1.478e-7);
        assert_eq!(c.force(0.6e-9, -1.0), 0.0);
        assert!((c.force(0.4e-9, 0.0) - 0.1).abs() < 1e-12);
        assert_eq!(c.force(0.4e-9, 1e3), 0.0);
        assert!((c.c - 2.0 * 0.3 * (1e9f64 * 1.478e-7).sqrt()).abs() < 1e-15);
    }
}
