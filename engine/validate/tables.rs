//! The paper's tables and static figures: Table 1 from Table 2 (Eq. 3),
//! Table 3 against the fits of Eq. 4 and 5, Fig. 5 (Eq. 1's deflection per
//! volt), Fig. 9 (k(h), c(h)), and the paper's inconsistencies in its
//! cantilever (Eq. 1's compliance, Eq. 2's ω_n).

use super::chart;
use super::{rel_pct, within, Check, Mark, Section, ValidateError};
use crate::model::air_bearing::AirBearingModel;
use crate::model::cantilever::{deflection_per_volt, stiffness};
use crate::model::linear::{two_dof_modes, TwoDofRow, TABLE1, TABLE2};
use crate::model::params::{Compliance, Params};
use crate::report::chart::Series;

/// Paper Table 2 as printed (k*, k_l in MN/m; c*, c_l in N·s/m; d_l, d_t in
/// mm): the printed digits bound what the table can reproduce.
const TABLE2_PRINTED: [[&str; 6]; 5] = [
    ["1.080", "0.214400", "0.00648", "0.0462", "0.2418", "0.5440"],
    ["0.960", "0.203172", "0.0075", "0.0443", "0.2650", "0.5415"],
    ["0.625", "0.194725", "0.01554", "0.04386", "0.2717", "0.5358"],
    ["0.590", "0.182977", "0.01767", "0.0393", "0.2966", "0.5126"],
    ["0.310", "0.180145", "0.025", "0.055", "0.2872", "0.4610"],
];

/// A printed number and half a unit of its last digit.
fn printed(s: &str) -> (f64, f64) {
    let decimals = s.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
    (s.parse().expect("a printed number"), 0.5 * 10f64.powi(-decimals))
}

/// Table 2 row `i` with each printed entry moved by `sign[j]` half units, SI.
fn table2_row(i: usize, sign: [f64; 6]) -> TwoDofRow {
    let v: [f64; 6] = std::array::from_fn(|j| {
        let (x, half) = printed(TABLE2_PRINTED[i][j]);
        x + sign[j] * half
    });
    TwoDofRow {
        fh_nm: TABLE2[i].fh_nm,
        k_star: v[0] * 1e6,
        k_l: v[1] * 1e6,
        c_star: v[2],
        c_l: v[3],
        d_l: v[4] * 1e-3,
        d_t: v[5] * 1e-3,
    }
}

/// The range of (ζ1, ζ2) over every rounding corner of a Table 2 row and of
/// M = 1.6 mg, I_θ = 2.2e-13 kg·m² (each printed to two digits).
fn zeta_range(i: usize, mass: f64, inertia: f64) -> [(f64, f64); 2] {
    let mut r = [(f64::INFINITY, f64::NEG_INFINITY); 2];
    for corner in 0..256u32 {
        let s = |bit: u32| if corner >> bit & 1 == 1 { 1.0 } else { -1.0 };
        let row = table2_row(i, std::array::from_fn(|j| s(j as u32)));
        let m = two_dof_modes(&row, mass + s(6) * 0.05e-6, inertia + s(7) * 0.05e-13);
        for k in 0..2 {
            r[k] = (r[k].0.min(m[k].zeta), r[k].1.max(m[k].zeta));
        }
    }
    r
}

/// Section 1: Table 1's frequencies and damping ratios from Table 2 (Eq. 3).
pub fn table1() -> Result<Section, ValidateError> {
    let p = Params::default();
    let (mass, inertia) = (p.slider.mass, p.slider.inertia);
    let mut checks = Vec::new();
    for (i, (row, t1)) in TABLE2.iter().zip(TABLE1).enumerate() {
        debug_assert_eq!(table2_row(i, [0.0; 6]), *row, "TABLE2 is the printed table");
        let modes = two_dof_modes(row, mass, inertia);
        for (k, f_paper) in [t1.1, t1.2].into_iter().enumerate() {
            let f = modes[k].freq_hz / 1e3;
            checks.push(Check::new(
                format!("f{} at {} nm", k + 1, row.fh_nm),
                "paper Table 1",
                format!("{f_paper} kHz"),
                format!("{f:.1} kHz ({})", rel_pct(f, f_paper)),
                "1.5 %",
                Mark::of(within(f, f_paper, 0.015, 0.0)),
            ));
        }
        let range = zeta_range(i, mass, inertia);
        for (k, z_paper) in [t1.3, t1.4].into_iter().enumerate() {
            let z = 100.0 * modes[k].zeta;
            let (lo, hi) = (100.0 * range[k].0, 100.0 * range[k].1);
            let close = within(z, z_paper, 0.05, 0.0);
            let rounding = (lo..=hi).contains(&z_paper);
            let check = Check::new(
                format!("ζ{} at {} nm", k + 1, row.fh_nm),
                "paper Table 1",
                format!("{z_paper} %"),
                format!("{z:.2} % ({})", rel_pct(z, z_paper)),
                "5 %, or inside Table 2's rounding",
                Mark::or_paper(close || rounding),
            );
            checks.push(if close {
                check
            } else {
                check.note(format!(
                    "Table 2's entries moved by half a unit of their last printed digit (and M, I_θ by half of \
                     their second digit) give ζ{} between {lo:.2} % and {hi:.2} %; {}",
                    k + 1,
                    if rounding {
                        "the paper's value is inside, so the table's rounding explains the difference."
                    } else {
                        "the paper's value is outside, so Table 2 as printed does not reproduce Table 1's damping \
                         under Eq. 3. The frequencies agree within 1.5 %, so the modes are the same; Table 1's \
                         damping ratios were presumably identified from the simulator's impulse responses \
                         (Figs. 10–13) rather than computed from Table 2's fitted parameters."
                    }
                ))
            });
        }
    }
    Ok(Section {
        title: "1. Table 1: modes of the 2-DOF air bearing".into(),
        intro: "The eigenvalues of Eq. 3 (the 2-DOF air bearing of Fig. 7(a)) with each row of Table 2 and the \
                slider's M = 1.6e-6 kg and I_θ = 2.2e-13 kg·m² (§2.2), beside Table 1. Frequencies are |λ|/2π, \
                damping ratios -Re λ/|λ|. The paper prints the frequencies to 1 kHz (hence 1.5 %) and the \
                damping ratios to four or five digits."
            .into(),
        checks,
        figures: Vec::new(),
    })
}

/// Paper Table 3: flying height (nm), centre-pad k (N/m) and c (N·s/m).
pub const TABLE3: [(f64, f64, f64); 6] = [
    (0.41, 0.69e6, 0.00650),
    (1.75, 0.35e6, 0.01300),
    (2.35, 0.28e6, 0.01554),
    (3.07, 0.225e6, 0.01800),
    (5.75, 0.105e6, 0.01900),
    (9.02, 0.04e6, 0.01900),
];

/// The operating range (nm) over which Eq. 4 is the paper's "best fit within
/// the range of interest": the Table 3 points that bracket FH0 = 2.35 nm.
const FIT_RANGE_NM: (f64, f64) = (1.75, 3.07);

/// The default air bearing at FH0 (the laws do not depend on FH0 except the
/// integrated force's origin).
fn air() -> AirBearingModel {
    let p = Params::default();
    AirBearingModel::new(&p.air_bearing, p.slider.fh0, p.contact.h_contact)
}

/// Section 2: Table 3 against Eq. 4 (k) and Eq. 5 (c), point by point.
pub fn table3() -> Result<Section, ValidateError> {
    let ab = air();
    let mut checks = Vec::new();
    for (h, k_t3, c_t3) in TABLE3 {
        let k = ab.stiffness(h);
        let raw = -211_456.0 * h.ln() + 460_671.0;
        let in_range = (FIT_RANGE_NM.0..=FIT_RANGE_NM.1).contains(&h);
        let ok = within(k, k_t3, 0.05, 0.0);
        let mark = if in_range { Mark::of(ok) } else { Mark::or_paper(ok) };
        let mut check = Check::new(
            format!("k at {h} nm (Eq. 4)"),
            "paper Table 3",
            format!("{:.3} MN/m", k_t3 / 1e6),
            format!("{:.4} MN/m ({})", k / 1e6, rel_pct(k, k_t3)),
            "5 %",
            mark,
        );
        if raw < ab.fit.k_floor + 1.0 {
            check = check.note(format!(
                "Eq. 4 itself gives {:.4} MN/m here (the log fit turns negative above 8.8 nm); the engine takes \
                 docs/model.md §3's floor k_floor = 0.04 MN/m, Table 3's value at 9.02 nm.",
                raw / 1e6
            ));
        } else if !ok {
            check = check.note(format!(
                "Eq. 4 is a fit \"within the range of interest\", the flying heights around FH0; at {h} nm it is \
                 {} off Table 3's identified value. The engine follows Eq. 4 (docs/model.md §3); Fig. 9 below shows both.",
                rel_pct(k, k_t3)
            ));
        }
        checks.push(check);
        let c = ab.damping(h);
        let mut check = Check::new(
            format!("c at {h} nm (Eq. 5)"),
            "paper Table 3",
            format!("{c_t3} N·s/m"),
            format!("{c:.5} N·s/m ({})", rel_pct(c, c_t3)),
            "5 %",
            Mark::of(within(c, c_t3, 0.05, 0.0)),
        );
        if h >= 3.0 {
            check =
                check.note("Above 3 nm the engine holds c at its 3 nm value (docs/model.md §3: \"almost constant\").");
        }
        checks.push(check);
    }
    // The operating point, where the table and the fits must agree closest.
    let (h0, k0, c0) = TABLE3[2];
    checks.push(
        Check::new(
            "c at FH0 = 2.35 nm: Eq. 5 against Table 3 (and Table 2's c*)",
            "paper Table 3, Table 2",
            format!("{c0} N·s/m"),
            format!("{:.5} N·s/m ({})", ab.damping(h0), rel_pct(ab.damping(h0), c0)),
            "0.1 %",
            Mark::or_paper(within(ab.damping(h0), c0, 1e-3, 0.0)),
        )
        .note(
            "Eq. 5's coefficients (0.0044, 0.005) give 0.01534 at 2.35 nm, while Tables 2 and 3 give 0.01554. \
             The engine follows Eq. 5 (docs/model.md §3); the other reading changes the nominal damping by 1.3 %.",
        ),
    );
    checks.push(Check::new(
        "k at FH0 = 2.35 nm: Eq. 4 against Table 3",
        "paper Table 3",
        format!("{:.3} MN/m", k0 / 1e6),
        format!("{:.5} MN/m", ab.stiffness(h0) / 1e6),
        "0.1 %",
        Mark::of(within(ab.stiffness(h0), k0, 1e-3, 0.0)),
    ));
    Ok(Section {
        title: "2. Table 3 against the fits of Eq. 4 and Eq. 5".into(),
        intro: format!(
            "Eq. 4, k = -211456 ln(FH) + 460671 N/m (with docs/model.md §3's floor of 0.04 MN/m), and Eq. 5, \
             c = 0.0044 FH + 0.005 N·s/m below 3 nm and constant above, at Table 3's flying heights. The residuals \
             are the fits' own: Eq. 4 is \"the best fit within the range of interest\", checked at 5 % over \
             {}–{} nm (the Table 3 points around FH0); outside that range a larger residual is marked, not \
             failed, and the engine follows the fit. A least-squares refit of the log law to all six Table 3 \
             points gives β_k = -213025, α_k = 480233: the paper fitted more points (Fig. 9) than the table lists.",
            FIT_RANGE_NM.0, FIT_RANGE_NM.1
        ),
        checks,
        figures: Vec::new(),
    })
}

/// The PZT thickness (m) that maximises |b| at substrate thickness `t_s` (m),
/// by golden-section search over 5–300 µm (|b| is unimodal in t_p).
pub fn optimal_t_pzt(t_s: f64) -> f64 {
    let mut c = Params::default().cantilever;
    c.t_slider = t_s;
    let mut f = |t: f64| {
        c.t_pzt = t;
        -deflection_per_volt(&c).abs()
    };
    let (mut a, mut b) = (5e-6, 300e-6);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (f(x1), f(x2));
    while b - a > 1e-10 {
        if f1 < f2 {
            b = x2;
            (x2, f2) = (x1, f1);
            x1 = b - g * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            (x1, f1) = (x2, f2);
            x2 = a + g * (b - a);
            f2 = f(x2);
        }
    }
    0.5 * (a + b)
}

/// Section 3: Fig. 5, the free tip deflection per volt against the PZT
/// thickness for the three slider thicknesses.
pub fn fig5() -> Result<Section, ValidateError> {
    let base = Params::default().cantilever;
    let mut series = Vec::new();
    let mut checks = Vec::new();
    for (t_s_mm, name) in [(0.3, "pico"), (0.23, "femto"), (0.2, "femto")] {
        let mut c = base.clone();
        c.t_slider = t_s_mm * 1e-3;
        let pts: Vec<(f64, f64)> = (10..=200)
            .map(|um| {
                c.t_pzt = um as f64 * 1e-6;
                (um as f64, deflection_per_volt(&c).abs() * 1e9)
            })
            .collect();
        series.push(Series::line(format!("t_s = {t_s_mm} mm ({name})"), pts));
        let opt = optimal_t_pzt(t_s_mm * 1e-3) * 1e6;
        c.t_pzt = opt * 1e-6;
        let peak = deflection_per_volt(&c).abs() * 1e9;
        if t_s_mm == 0.3 {
            checks.push(Check::new(
                "optimal t_p at t_s = 0.3 mm",
                "paper Fig. 5 (read off the figure)",
                "≈ 48 µm",
                format!("{opt:.1} µm ({peak:.4} nm/V)"),
                "± 2 µm",
                Mark::of((opt - 48.0).abs() <= 2.0),
            ));
        } else {
            checks.push(
                Check::new(
                    format!("optimal t_p at t_s = {t_s_mm} mm"),
                    "Eq. 1: the optimum scales with t_s",
                    format!("{:.1} µm (48 µm × {t_s_mm}/0.3)", 48.0 * t_s_mm / 0.3),
                    format!("{opt:.1} µm ({peak:.4} nm/V)"),
                    "± 2 µm",
                    Mark::of((opt - 48.0 * t_s_mm / 0.3).abs() <= 2.0),
                )
                .note("b depends on t_s and t_p through β = t_s/t_p and 1/t_p² only, so its optimum is a fixed ratio t_p/t_s."),
            );
        }
    }
    let b80 = deflection_per_volt(&base) * 1e9;
    checks.push(Check::new(
        "b at t_p = 80 µm, t_s = 0.3 mm (the model's cantilever)",
        "docs/model.md §6",
        "-0.4756 nm/V",
        format!("{b80:.4} nm/V"),
        "0.05 %",
        Mark::of(within(b80, -0.4756, 5e-4, 0.0)),
    ));
    let figure = chart(
        "fig05_deflection_per_volt.svg",
        "Fig. 5: free tip deflection under 1 V (Eq. 1), E_p 62 GPa, E_s 398 GPa, d31 -360 pm/V",
        "PZT thickness t_p (µm)",
        "|b| (nm/V)",
    )
    .draw(&series)?;
    Ok(Section {
        title: "3. Fig. 5: tip deflection per volt against PZT thickness".into(),
        intro: "|b| of Eq. 1 for the pico (0.3 mm) and femto (0.23, 0.2 mm) slider thicknesses, L = 0.5 mm. The \
                paper's figure has no numbers in its text; its optimum for the pico slider is read off the \
                figure. b does not depend on the compliance reading of docs/model.md §13 (its form is right)."
            .into(),
        checks,
        figures: vec![figure],
    })
}

/// Section 4: Fig. 9, k(h) and c(h) with Table 3's points, and the
/// integrated law's tangent stiffness against k(h).
pub fn fig9() -> Result<Section, ValidateError> {
    let ab = air();
    let hs: Vec<f64> = (30..=1000).map(|i| i as f64 * 0.01).collect();
    let k_fig = chart(
        "fig09a_stiffness.svg",
        "Fig. 9(a): centre-pad stiffness k(FH), Eq. 4 with the floor of docs/model.md §3",
        "FH at the pole tip (nm)",
        "k (MN/m)",
    )
    .draw(&[
        Series::line("Eq. 4 (engine)", hs.iter().map(|&h| (h, ab.stiffness(h) / 1e6)).collect()),
        Series::dashed(
            "Eq. 4 without the floor",
            hs.iter().map(|&h| (h, (-211_456.0 * h.ln() + 460_671.0) / 1e6)).collect(),
        ),
        Series::points("Table 3", TABLE3.iter().map(|&(h, k, _)| (h, k / 1e6)).collect()),
    ])?;
    let c_fig = chart(
        "fig09b_damping.svg",
        "Fig. 9(b): centre-pad damping c(FH), Eq. 5, constant above 3 nm",
        "FH at the pole tip (nm)",
        "c (N·s/m)",
    )
    .draw(&[
        Series::line("Eq. 5 (engine)", hs.iter().map(|&h| (h, ab.damping(h))).collect()),
        Series::points("Table 3", TABLE3.iter().map(|&(h, _, c)| (h, c)).collect()),
    ])?;
    // The integrated law's force has tangent stiffness k(h) (docs/model.md §3).
    let mut checks = Vec::new();
    for h_nm in [0.41, 1.0, 2.35, 5.75, 9.02] {
        let (h, dh) = (h_nm * 1e-9, 1e-15);
        let tangent = -(ab.elastic_force(h + dh) - ab.elastic_force(h - dh)) / (2.0 * dh);
        let k = ab.stiffness(h_nm);
        checks.push(Check::new(
            format!("-dF/dh of the integrated law at {h_nm} nm"),
            "docs/model.md §3: tangent stiffness k(h)",
            format!("{:.5} MN/m", k / 1e6),
            format!("{:.5} MN/m", tangent / 1e6),
            "1e-5",
            Mark::of(within(tangent, k, 1e-5, 0.0)),
        ));
    }
    Ok(Section {
        title: "4. Fig. 9: k(h) and c(h)".into(),
        intro: "The laws the engine evaluates at every stage, against Table 3's identified points (the paper's \
                Fig. 9 plots these laws). The integrated air-bearing force (docs/model.md §3, the default) is checked \
                against its definition: its tangent stiffness is k(h), by central differences."
            .into(),
        checks,
        figures: vec![k_fig, c_fig],
    })
}

/// Section 8: the paper's inconsistencies in the cantilever, both readings.
pub fn inconsistencies() -> Result<Section, ValidateError> {
    let p = Params::default();
    let c = p.cantilever.clone();
    let k_paper = stiffness(&c);
    let mut bi = c.clone();
    bi.compliance = Compliance::Bilayer;
    let k_bilayer = stiffness(&bi);
    let k_substrate = c.e_slider * c.width * c.t_slider.powi(3) / (4.0 * c.length.powi(3));
    let omega_text = 3380.0;
    let omega_fig6 = 2.0 * std::f64::consts::PI * c.f_n;
    let m_text = k_paper / (omega_text * omega_text);
    let m_fig6 = k_paper / (omega_fig6 * omega_fig6);
    let checks = vec![
        Check::new(
            "Eq. 1 compliance: k_c = 1/a (t_p 80 µm, t_s 300 µm, L 0.5 mm, w 0.3 mm)",
            "paper Eq. 1 as printed",
            format!("{:.4e} N/m", k_paper),
            format!("bilayer beam {:.4e} N/m; substrate alone {:.4e} N/m", k_bilayer, k_substrate),
            "k_c ≥ the substrate alone",
            Mark::or_paper(k_paper >= k_substrate),
        )
        .note(format!(
            "Eq. 1 prints αβ(1+β) in the numerator of a, copied from b; the Euler–Bernoulli two-layer beam has \
             (1+αβ). As printed, the composite is {:.1}× softer than its own 300 µm substrate, which cannot be. \
             The paper specs keep the printed law (docs/model.md §13 default); cantilever.compliance = \"bilayer\" \
             (and physics = \"corrected\") takes the beam's.",
            k_substrate / k_paper
        )),
        Check::new(
            "Eq. 2 tip mass m = k_c/ω_n² with the text's ω_n",
            "paper §2.1 text: ω_n ≈ 3380 rad/s",
            format!("m = {m_text:.3e} kg (ω_n = 3380 rad/s)"),
            format!("m = {m_fig6:.4e} kg (ω_n = 2π·{:.0} kHz, Fig. 6)", c.f_n / 1e3),
            "m below the slider's 1.6e-6 kg",
            Mark::or_paper(m_text < p.slider.mass),
        )
        .note(format!(
            "3380 rad/s is 538 Hz and makes the tip {:.0e} times heavier than the whole slider; Fig. 6's 538 kHz \
             and the text's \"about 500 kHz\" bandwidth mean 3.38e6 rad/s. The engine takes 2π·538 kHz (docs/model.md §6).",
            m_text / p.slider.mass
        )),
    ];
    Ok(Section {
        title: "8. The paper's inconsistencies in the cantilever".into(),
        intro: "Where the paper contradicts itself, both readings are shown and the engine's choice is named. \
                Table 1's damping against Table 2 (section 1) and Eq. 4/5 against Table 3 (section 2) are marked \
                in their sections."
            .into(),
        checks,
        figures: Vec::new(),
    })
}
