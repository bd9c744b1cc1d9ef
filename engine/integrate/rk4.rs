//! Classical RK4 (docs/model.md §9): the update of one state element, shared by the
//! lane kernel and the oracle so that both round alike.

/// The RK4 update of one state element, `x + dt/6 (k1 + 2 k2 + 2 k3 + k4)`
/// (`dt_6` = dt/6), as multiply-adds; the batched kernel uses the same.
#[inline(always)]
pub fn rk4_combine(x: f64, dt_6: f64, k1: f64, k2: f64, k3: f64, k4: f64) -> f64 {
    dt_6.mul_add(2.0f64.mul_add(k3, 2.0f64.mul_add(k2, k1)) + k4, x)
}
