//! Linear analysis of the model: the 2-DOF air-bearing modes of paper Eq. 3
//! (Table 1) and the frequency response of the linearised 3-DOF plant to disk
//! waviness (docs/model.md §11 "Linear check").

use nalgebra::{Complex, DMatrix, Matrix3, Schur, Vector3};

use super::plant::Plant;

/// One row of paper Table 2: identified 2-DOF air-bearing parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoDofRow {
    /// Flying height at the pole tip (nm).
    pub fh_nm: f64,
    /// Trailing stiffness `k*` (N/m).
    pub k_star: f64,
    /// Leading stiffness `k_l` (N/m).
    pub k_l: f64,
    /// Trailing damping `c*` (N·s/m).
    pub c_star: f64,
    /// Leading damping `c_l` (N·s/m).
    pub c_l: f64,
    /// `d_l` (m).
    pub d_l: f64,
    /// `d_t` (m).
    pub d_t: f64,
}

/// Paper Table 2 (five flying heights).
pub const TABLE2: [TwoDofRow; 5] = [
    TwoDofRow {
        fh_nm: 0.41,
        k_star: 1.080e6,
        k_l: 0.214400e6,
        c_star: 0.00648,
        c_l: 0.0462,
        d_l: 0.2418e-3,
        d_t: 0.5440e-3,
    },
    TwoDofRow {
        fh_nm: 0.70,
        k_star: 0.960e6,
        k_l: 0.203172e6,
        c_star: 0.0075,
        c_l: 0.0443,
        d_l: 0.2650e-3,
        d_t: 0.5415e-3,
    },
    TwoDofRow {
        fh_nm: 2.35,
        k_star: 0.625e6,
        k_l: 0.194725e6,
        c_star: 0.01554,
        c_l: 0.04386,
        d_l: 0.2717e-3,
        d_t: 0.5358e-3,
    },
    TwoDofRow {
        fh_nm: 3.07,
        k_star: 0.590e6,
        k_l: 0.182977e6,
        c_star: 0.01767,
        c_l: 0.0393,
        d_l: 0.2966e-3,
        d_t: 0.5126e-3,
    },
    TwoDofRow {
        fh_nm: 20.22,
        k_star: 0.310e6,
        k_l: 0.180145e6,
        c_star: 0.025,
        c_l: 0.055,
        d_l: 0.2872e-3,
        d_t: 0.4610e-3,
    },
];

/// Paper Table 1: (FH nm, f1 kHz, f2 kHz, ζ1 %, ζ2 %).
pub const TABLE1: [(f64, f64, f64, f64, f64); 5] = [
    (0.41, 70.0, 232.0, 4.7817, 0.4452),
    (0.70, 70.0, 217.0, 4.7304, 0.6563),
    (2.35, 69.0, 175.0, 4.8100, 1.4600),
    (3.07, 69.0, 165.0, 4.8500, 1.7500),
    (20.22, 68.0, 112.0, 5.2300, 2.6800),
];

/// A mode of a linear system: natural frequency (Hz) and damping ratio, from an
/// eigenvalue `λ` as `|λ|/2π` and `-Re λ/|λ|`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// Natural frequency (Hz).
    pub freq_hz: f64,
    /// Damping ratio (-).
    pub zeta: f64,
}

impl Mode {
    /// The mode of eigenvalue `re + j im` (rad/s).
    pub fn from_eigenvalue(re: f64, im: f64) -> Self {
        let w = re.hypot(im);
        Mode { freq_hz: w / (2.0 * std::f64::consts::PI), zeta: -re / w }
    }
}

/// Eigenvalues of a real square matrix given row by row (nalgebra's real
/// Schur form: Hessenberg reduction and Francis double-shift QR, at most
/// [`SCHUR_ITERATIONS`] sweeps). A matrix with non-finite entries, or one
/// the iteration does not converge on (entries near the f64 limits), gives
/// NaN eigenvalues, which every caller refuses (design, the dt check) or
/// reports (the margin): never a panic, never a hang.
pub fn eigenvalues(n: usize, a: impl Fn(usize, usize) -> f64) -> Vec<(f64, f64)> {
    let m = DMatrix::<f64>::from_fn(n, n, a);
    if !m.iter().all(|v| v.is_finite()) {
        return vec![(f64::NAN, f64::NAN); n];
    }
    match Schur::try_new(m, f64::EPSILON, SCHUR_ITERATIONS) {
        Some(schur) => schur.complex_eigenvalues().iter().map(|c| (c.re, c.im)).collect(),
        None => vec![(f64::NAN, f64::NAN); n],
    }
}

/// The QR sweeps [`eigenvalues`] allows before it gives up (**chosen**: far
/// above what a converging matrix of the model's size, at most 13 × 13,
/// needs; it only bounds one that does not converge).
pub const SCHUR_ITERATIONS: usize = 10_000;

/// Eigenvalues of a real square matrix after balancing it (Parlett–Reinsch:
/// a diagonal similarity `D⁻¹ M D` by powers of two, which is exact, that
/// brings each row's and column's off-diagonal norms together, as LAPACK's
/// `gebal` does before `geev`). A strongly non-normal matrix, such as a
/// high-gain observer's `A - L C`, has eigenvalues that an unbalanced QR
/// iteration finds only to ~1e-5 relative; balanced, to ~1e-11. Same
/// non-finite rule as [`eigenvalues`].
pub fn balanced_eigenvalues(n: usize, a: impl Fn(usize, usize) -> f64) -> Vec<(f64, f64)> {
    let mut m: Vec<f64> = (0..n * n).map(|k| a(k / n, k % n)).collect();
    if m.iter().all(|v| v.is_finite()) {
        balance(n, &mut m);
    }
    eigenvalues(n, |i, j| m[i * n + j])
}

/// Parlett–Reinsch balancing in place of a row-major `n × n` matrix with
/// finite entries (radix 2, so no rounding; at most 100 sweeps): the
/// matrix becomes `D⁻¹ M D`, and the diagonal of `D` is returned.
pub fn balance(n: usize, m: &mut [f64]) -> Vec<f64> {
    const RADIX: f64 = 2.0;
    let mut d = vec![1.0; n];
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let (mut r, mut c) = (0.0, 0.0);
            for j in (0..n).filter(|&j| j != i) {
                r += m[i * n + j].abs();
                c += m[j * n + i].abs();
            }
            if r == 0.0 || c == 0.0 {
                continue;
            }
            let (s, mut f, mut cc) = (r + c, 1.0, c);
            while cc < r / RADIX {
                f *= RADIX;
                cc *= RADIX * RADIX;
            }
            while cc > r * RADIX {
                f /= RADIX;
                cc /= RADIX * RADIX;
            }
            if (cc + r) / f < 0.95 * s {
                done = false;
                // Column i times f, row i divided by f: D⁻¹ M D with D_ii = f.
                for j in 0..n {
                    m[i * n + j] /= f;
                    m[j * n + i] *= f;
                }
                d[i] *= f;
            }
        }
        if done {
            break;
        }
    }
    d
}

/// Underdamped modes (one per complex pair, `Im λ > 0`) sorted by frequency.
pub fn modes_of(eig: &[(f64, f64)]) -> Vec<Mode> {
    let mut modes: Vec<Mode> =
        eig.iter().filter(|(_, im)| *im > 0.0).map(|&(re, im)| Mode::from_eigenvalue(re, im)).collect();
    modes.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
    modes
}

/// Modes of the 2-DOF air bearing of paper Eq. 3 for one Table 2 row, with slider
/// mass `mass` (kg) and inertia `inertia` (kg·m²).
pub fn two_dof_modes(r: &TwoDofRow, mass: f64, inertia: f64) -> Vec<Mode> {
    let k = [
        [r.k_star + r.k_l, -(r.d_t * r.k_star - r.d_l * r.k_l)],
        [-(r.d_t * r.k_star - r.d_l * r.k_l), r.d_t * r.d_t * r.k_star + r.d_l * r.d_l * r.k_l],
    ];
    let c = [
        [r.c_star + r.c_l, -(r.d_t * r.c_star - r.d_l * r.c_l)],
        [-(r.d_t * r.c_star - r.d_l * r.c_l), r.d_t * r.d_t * r.c_star + r.d_l * r.d_l * r.c_l],
    ];
    let minv = [1.0 / mass, 1.0 / inertia];
    let eig = eigenvalues(4, |i, j| match (i, j) {
        (0, 2) | (1, 3) => 1.0,
        (0 | 1, _) => 0.0,
        (i, j) if j < 2 => -minv[i - 2] * k[i - 2][j],
        (i, j) => -minv[i - 2] * c[i - 2][j - 2],
    });
    modes_of(&eig)
}

/// `|H(jω)|`: steady gap-modulation amplitude over disk-waviness amplitude of the
/// plant linearised at `FH0` (centre pad `k(FH0)`, `c(FH0)`, no short-range
/// forces, open loop), for a harmonic of wavelength `wavelength` (m) seen by the
/// three pads with their delays (docs/model.md §11).
pub fn gap_response(p: &Plant, wavelength: f64) -> f64 {
    let fh0_nm = p.fh0 * 1e9;
    let k = p.air.stiffness(fh0_nm);
    let c = p.air.damping(fh0_nm);
    let kc = p.cantilever.k_c;
    let cc = p.c_c;
    let w = 2.0 * std::f64::consts::PI * p.velocity / wavelength;
    let j = Complex::new(0.0, 1.0);
    let s = j * w;
    // Disk phasors at the pads, relative to the disk height under the mass centre.
    let phase = |pos: f64| (j * w * pos / p.velocity).exp();
    let (zl, zt, zd) = (phase(p.d_l), phase(-p.d_t), phase(-p.l));
    // Stiffness and damping matrices in q = [z_M, θ, z_m] (docs/model.md §2 linearised):
    // the same structure with pad, cantilever and centre-pad coefficients.
    let matrix = |t: f64, lead: f64, cant: f64, centre: f64| {
        let cross = -(p.d_t * t - p.d_l * lead + p.l * cant);
        Matrix3::new(
            t + lead + cant,
            cross,
            -cant,
            cross,
            p.d_t * p.d_t * t + p.d_l * p.d_l * lead + p.l * p.l * cant,
            p.l * cant,
            -cant,
            p.l * cant,
            centre + cant,
        )
    };
    let kk = matrix(p.k_t, p.k_l, kc, k);
    let cm = matrix(p.c_t, p.c_l, cc, c);
    let mm = Matrix3::from_diagonal(&Vector3::new(p.m_body, p.inertia, p.cantilever.m));
    let dyn_stiff = mm.map(|v| Complex::new(v, 0.0)) * (s * s)
        + cm.map(|v| Complex::new(v, 0.0)) * s
        + kk.map(|v| Complex::new(v, 0.0));
    let ft = (s * p.c_t + p.k_t) * zt;
    let fl = (s * p.c_l + p.k_l) * zl;
    let f = Vector3::new(ft + fl, -ft * p.d_t + fl * p.d_l, (s * c + k) * zd);
    let q = dyn_stiff.lu().solve(&f).expect("dynamic stiffness is regular");
    (q[2] - zd).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table1_from_table2_within_1_5_percent() {
        for (row, t1) in TABLE2.iter().zip(TABLE1.iter()) {
            let m = two_dof_modes(row, 1.6e-6, 2.2e-13);
            assert_eq!(m.len(), 2);
            let f1 = m[0].freq_hz / 1e3;
            let f2 = m[1].freq_hz / 1e3;
            assert!((f1 / t1.1 - 1.0).abs() < 0.015, "FH {}: f1 {f1} vs {}", t1.0, t1.1);
            assert!((f2 / t1.2 - 1.0).abs() < 0.015, "FH {}: f2 {f2} vs {}", t1.0, t1.2);
        }
    }

    /// The companion matrix of a polynomial with known roots, spread over
    /// four decades and with a lightly damped pair as the model's are.
    fn companion_roots() -> (Vec<f64>, Vec<(f64, f64)>) {
        let roots = [(-1.0, 0.0), (-30.0, 0.0), (-0.5, 400.0), (-0.5, -400.0), (-2e3, 1e3), (-2e3, -1e3), (-1e4, 0.0)];
        // Coefficients of Π (s - r), highest power first, by complex products.
        let mut c = vec![Complex::new(1.0, 0.0)];
        for &(re, im) in &roots {
            let r = Complex::new(re, im);
            let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
            for (k, &ck) in c.iter().enumerate() {
                next[k] += ck;
                next[k + 1] -= ck * r;
            }
            c = next;
        }
        (c.iter().map(|v| v.re).collect(), roots.to_vec())
    }

    #[test]
    fn eigenvalues_of_a_companion_matrix_are_its_roots() {
        let (c, roots) = companion_roots();
        let n = roots.len();
        let m = |i: usize, j: usize| if i == 0 { -c[j + 1] } else { (j + 1 == i) as u8 as f64 };
        for eig in [eigenvalues(n, m), balanced_eigenvalues(n, m)] {
            assert_eq!(eig.len(), n);
            for &(re, im) in &roots {
                let near = eig.iter().map(|&(a, b)| (a - re).hypot(b - im)).fold(f64::INFINITY, f64::min);
                assert!(near < 1e-7 * re.hypot(im), "root {re}{im:+}j: nearest eigenvalue {near:e} away in {eig:?}");
            }
        }
    }

    #[test]
    fn non_finite_entries_give_nan_and_huge_ones_no_panic() {
        for bad in [f64::NAN, f64::INFINITY, 1e308] {
            let eig = eigenvalues(3, |i, j| if (i, j) == (0, 2) { bad } else { (i + 2 * j) as f64 });
            assert_eq!(eig.len(), 3);
            if !bad.is_finite() {
                assert!(eig.iter().all(|(re, im)| re.is_nan() && im.is_nan()), "{bad}: {eig:?}");
            }
        }
    }
}
