//! How numbers are written in sentences, tables and axes: to a given number
//! of significant digits.

/// `v` to `digits` significant digits: fixed notation within [1e-4, 1e7),
/// else scientific (`0.0024`, `6.82e-7`).
pub fn significant(v: f64, digits: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let decimals = (digits - 1 - v.abs().log10().floor() as i32).max(0) as usize;
    if !(1e-4..1e7).contains(&v.abs()) {
        return format!("{v:.*e}", (digits - 1) as usize);
    }
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
