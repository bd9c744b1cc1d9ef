//! Stability margins (docs/model.md §12) against the model's
//! reference values and against growth and decay rates measured in the time
//! domain, and each physics option of docs/model.md §13 against its limit case.

use super::chart;
use super::{study, within, Check, Mark, Section, ValidateError};
use crate::integrate::{margin, TraceRow};
use crate::model::cantilever::{rayleigh_tip_mass, stiffness};
use crate::model::linear::{eigenvalues, Mode};
use crate::model::params::{Actuator, BodyMass, Compliance, Params, TipMass};
use crate::model::plant::DiskInput;
use crate::model::Plant;
use crate::report::chart::Series;
use crate::runner::trace_run;
use crate::study::Sampler;

/// A run of the defaults (closed loop, forces at 0.5 V, flat disk) whose
/// cantilever length is drawn at `factor` × 0.5 mm while the controller is
/// designed on the nominal beam (docs/model.md §12's reference setting), started
/// from rest so that its own transient excites every mode.
fn length_case(factor: f64, duration_ms: f64) -> String {
    format!(
        "[study]\nname = \"validate-margin\"\nintegrator = \"rk4\"\nruns = 1\nduration_ms = {duration_ms}\nsettle_ms = 0.1\nstart = \"rest\"\n\
         [vary]\nlength_mm = {{ dist = \"uniform\", lo = {l}, hi = {l} }}\n",
        l = 0.5 * factor
    )
}

/// The growth (or decay) rate (1/s) of the oscillation envelope over
/// `[t0, t1]` µs: a least-squares line through the log of the largest
/// step-to-step change of the tip displacement |Δz_m| in each 50 µs window
/// (the difference removes the equilibrium; z_m keeps its digits where the
/// gap near 2.35 nm would round them away). Also returns the points.
pub fn envelope_rate(rows: &[TraceRow], t0: f64, t1: f64) -> (f64, Vec<(f64, f64)>) {
    let window = 50.0;
    let mut pts: Vec<(f64, f64)> = Vec::new();
    let mut start = t0;
    while start + window <= t1 {
        let peak = rows
            .windows(2)
            .filter(|w| w[0].t_us >= start && w[1].t_us < start + window)
            .map(|w| (w[1].zm_nm - w[0].zm_nm).abs())
            .fold(0.0, f64::max);
        pts.push(((start + 0.5 * window) * 1e-6, peak.ln()));
        start += window;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxy / sxx, pts)
}

/// docs/model.md §12's reference margins and the time-domain rates.
fn margins(checks: &mut Vec<Check>) -> Result<Vec<Series>, ValidateError> {
    for (f, re, khz) in
        [(1.000, -108.0, 332.1), (0.998, 1514.0, 332.9), (0.990, 8230.0, 336.4), (1.010, -7857.0, 327.7)]
    {
        let st = study("margin reference", &length_case(f, 1.0))?;
        let run = Sampler::new(&st)?.prepare(0, true)?;
        let m = margin(&run.model);
        let got = -m.margin_per_s;
        checks.push(Check::new(
            format!("max Re λ, cantilever length × {f:.3}"),
            "docs/model.md §12 (independent linearisation)",
            format!("{re:+.0} 1/s at {khz} kHz"),
            format!("{got:+.0} 1/s at {:.1} kHz", m.critical_mode_khz),
            "2 % or 20 1/s; 2 % in frequency",
            Mark::of(within(got, re, 0.02, 20.0) && within(m.critical_mode_khz, khz, 0.02, 0.0)),
        ));
    }
    // The time domain: the run starts from rest away from its equilibrium, so
    // its own transient excites every mode; after 1 ms the least-stable one
    // dominates the envelope.
    let mut series = Vec::new();
    for f in [0.996, 0.997, 1.003, 1.004] {
        let st = study("margin growth", &length_case(f, 5.0))?;
        let traced = trace_run(&Sampler::new(&st)?, 0, true, 1)?;
        let m = margin(&traced.run.model);
        let (rate, pts) = envelope_rate(&traced.rows, 1000.0, 5000.0);
        checks.push(Check::new(
            format!("envelope rate over 1–5 ms, length × {f:.3}"),
            "docs/model.md §12 margin of the same run: rate = -margin",
            format!("{:+.0} 1/s", -m.margin_per_s),
            format!("{rate:+.0} 1/s"),
            "10 %",
            Mark::of(within(rate, -m.margin_per_s, 0.1, 0.0)),
        ));
        let first = pts.first().map_or(0.0, |p| p.1);
        let t_first = pts.first().map_or(0.0, |p| p.0);
        series.push(Series::points(
            format!("× {f}: ln max|Δz_m| per 50 µs"),
            pts.iter().map(|p| (p.0 * 1e3, p.1)).collect(),
        ));
        series.push(Series::dashed(
            format!("× {f}: slope -margin = {:+.0} 1/s", -m.margin_per_s),
            [1.0, 5.0].iter().map(|&t_ms| (t_ms, first - m.margin_per_s * (t_ms * 1e-3 - t_first))).collect(),
        ));
    }
    Ok(series)
}

/// docs/model.md §13's options against their limit cases: the cantilever's
/// ([`cantilever_options`]) and the body's ([`body_options`]).
fn options(checks: &mut Vec<Check>) {
    cantilever_options(checks);
    body_options(checks);
}

/// The cantilever's options: the bilayer stiffness and Rayleigh's tip mass
/// against their limits.
fn cantilever_options(checks: &mut Vec<Check>) {
    let p = Params::default();
    let mut c = p.cantilever.clone();
    c.compliance = Compliance::Bilayer;
    let kc = stiffness(&c);
    checks.push(Check::new(
        "bilayer k_c with the defaults",
        "docs/model.md §13",
        "7.704e6 N/m",
        format!("{kc:.4e} N/m"),
        "0.05 %",
        Mark::of(within(kc, 7.704e6, 5e-4, 0.0)),
    ));
    // t_s → 0: the bare PZT beam.
    let mut bare = c.clone();
    bare.t_slider = 1e-15;
    let want = bare.e_pzt * bare.width * bare.t_pzt.powi(3) / (4.0 * bare.length.powi(3));
    checks.push(Check::new(
        "bilayer k_c as t_s → 0 (t_s = 1e-15 m)",
        "docs/model.md §13 limit: bare PZT beam E_p w t_p³/(4L³)",
        format!("{want:.6e} N/m"),
        format!("{:.6e} N/m", stiffness(&bare)),
        "1e-6",
        Mark::of(within(stiffness(&bare), want, 1e-6, 0.0)),
    ));
    // E_s = E_p: the homogeneous beam of thickness t_s + t_p.
    let mut same = c.clone();
    same.e_slider = same.e_pzt;
    let t = same.t_slider + same.t_pzt;
    let want = same.e_pzt * same.width * t.powi(3) / (4.0 * same.length.powi(3));
    checks.push(Check::new(
        "bilayer k_c with E_s = E_p",
        "limit: homogeneous beam E w (t_s+t_p)³/(4L³)",
        format!("{want:.6e} N/m"),
        format!("{:.6e} N/m", stiffness(&same)),
        "1e-12",
        Mark::of(within(stiffness(&same), want, 1e-12, 0.0)),
    ));
    // Rayleigh's tip mass: a homogeneous beam's lumped frequency against the
    // exact Euler–Bernoulli first mode, (1.8751)² sqrt(EI/(μL⁴)).
    let mut homo = same.clone();
    homo.rho_slider = homo.rho_pzt;
    let m = rayleigh_tip_mass(&homo);
    let lumped = (stiffness(&homo) / m).sqrt();
    let mu = homo.rho_pzt * homo.width * t;
    let ei = homo.e_pzt * homo.width * t.powi(3) / 12.0;
    let exact = 1.875_104_068_711_961_f64.powi(2) * (ei / (mu * homo.length.powi(4))).sqrt();
    checks.push(
        Check::new(
            "beam tip mass: lumped first-mode frequency of a homogeneous beam",
            "Euler–Bernoulli first mode 1.8751² sqrt(EI/(μL⁴))",
            format!("{:.1} kHz", exact / (2.0 * std::f64::consts::PI) / 1e3),
            format!("{:.1} kHz ({:+.2} %)", lumped / (2.0 * std::f64::consts::PI) / 1e3, 100.0 * (lumped / exact - 1.0)),
            "0 to +2 % (Rayleigh's bound is from above)",
            Mark::of(lumped >= exact && lumped <= 1.02 * exact),
        )
        .note("Rayleigh's quotient with the static shape overestimates the first frequency, by 1.5 % for a uniform cantilever."),
    );
    let mut beam = c.clone();
    beam.tip_mass = TipMass::Beam;
    let m = rayleigh_tip_mass(&beam);
    let f_kc = (kc / m).sqrt() / (2.0 * std::f64::consts::PI) / 1e3;
    checks.push(Check::new(
        "beam tip mass with the defaults, and the bilayer cantilever's mode",
        "docs/model.md §13",
        "6.658e-8 kg, 1712 kHz",
        format!("{m:.4e} kg, {f_kc:.0} kHz"),
        "0.05 %",
        Mark::of(within(m, 6.658e-8, 5e-4, 0.0) && within(f_kc, 1712.0, 5e-4, 0.0)),
    ));
}

/// The body's options: the actuator, the body mass less the tip, and the
/// structural damping.
fn body_options(checks: &mut Vec<Check>) {
    let p = Params::default();
    // The internal actuator moves no mass centre; the tip force pushes the slider.
    for actuator in [Actuator::Internal, Actuator::TipForce] {
        let mut q = p.clone();
        q.cantilever.tip_mass = TipMass::Beam;
        q.cantilever.actuator = actuator;
        let plant = Plant::new(&q, &q);
        let f_u = 1e-3;
        let d = plant.body_derivatives(&[0.0; 6], &DiskInput::default(), 0.0, f_u);
        let momentum = plant.m_body * d[1] + plant.cantilever.m * d[5];
        let (want, label) = match actuator {
            Actuator::Internal => (0.0, "internal actuator: M z̈_M + m z̈_m under F_u alone"),
            Actuator::TipForce => (f_u, "tip-force actuator: M z̈_M + m z̈_m under F_u alone"),
        };
        checks.push(Check::new(
            label,
            "docs/model.md §13: an internal force pair moves no mass centre",
            format!("{want:.3e} N (F_u = 1e-3 N)"),
            format!("{momentum:.3e} N"),
            "1e-12 of F_u",
            Mark::of((momentum - want).abs() <= 1e-12 * f_u),
        ));
    }
    // less_tip: the body carries M - m; a vanishing tip leaves the whole slider.
    let mut q = p.clone();
    q.slider.body_mass = BodyMass::LessTip;
    q.cantilever.tip_mass = TipMass::Beam;
    let plant = Plant::new(&q, &q);
    let m = plant.cantilever.m;
    checks.push(Check::new(
        "less_tip: body mass and inertia",
        "docs/model.md §13: M - m and I_θ - m l²",
        format!("{:.5e} kg, {:.5e} kg·m²", q.slider.mass - m, q.slider.inertia - m * q.slider.l * q.slider.l),
        format!("{:.5e} kg, {:.5e} kg·m²", plant.m_body, plant.inertia),
        "1e-12",
        Mark::of(
            within(plant.m_body, q.slider.mass - m, 1e-12, 0.0)
                && within(plant.inertia, q.slider.inertia - m * q.slider.l * q.slider.l, 1e-12, 0.0),
        ),
    ));
    q.cantilever.rho_pzt = 1e-9;
    q.cantilever.rho_slider = 1e-9;
    let light = Plant::new(&q, &q);
    checks.push(Check::new(
        "less_tip with a vanishing tip mass",
        "limit: the whole slider",
        format!("{:.5e} kg", q.slider.mass),
        format!("{:.5e} kg", light.m_body),
        "1e-12",
        Mark::of(
            within(light.m_body, q.slider.mass, 1e-12, 0.0) && within(light.inertia, q.slider.inertia, 1e-12, 0.0),
        ),
    ));
    // Structural damping: the isolated cantilever mode has the damping ratio asked for.
    let mut q = p.clone();
    q.cantilever.zeta_c = 0.01;
    let plant = Plant::new(&q, &q);
    let (k, m, cc) = (plant.cantilever.k_c, plant.cantilever.m, plant.c_c);
    let eig = eigenvalues(2, |i, j| [[0.0, 1.0], [-k / m, -cc / m]][i][j]);
    let zeta = eig.iter().find(|e| e.1 > 0.0).map_or(f64::NAN, |e| Mode::from_eigenvalue(e.0, e.1).zeta);
    checks.push(Check::new(
        "zeta_c = 0.01: damping ratio of the cantilever mode alone",
        "docs/model.md §13: c_c = 2 ζ_c sqrt(k_c m)",
        "0.0100",
        format!("{zeta:.6}"),
        "1e-9",
        Mark::of(within(zeta, 0.01, 1e-9, 0.0)),
    ));
}

/// Section 7.
pub fn section() -> Result<Section, ValidateError> {
    let mut checks = Vec::new();
    let series = margins(&mut checks)?;
    options(&mut checks);
    let figure = chart(
        "margin_growth.svg",
        "docs/model.md §12: oscillation envelopes against the margin's slope",
        "t (ms)",
        "ln max|Δz_m| (ln nm)",
    )
    .draw(&series)?;
    Ok(Section {
        title:
            "7. Second-round additions: stability margins (docs/model.md §12) and physics options (docs/model.md §13)"
                .into(),
        intro: "The margin of each run is -max Re λ of the closed loop linearised at its own equilibrium. It is \
                checked against docs/model.md §12's reference values, and against the growth or decay rate of the same \
                run's oscillation envelope, simulated for 5 ms from rest (the least-stable mode dominates after \
                1 ms). Each docs/model.md §13 option is checked against the limit it must reach."
            .into(),
        checks,
        figures: vec![figure],
    })
}
