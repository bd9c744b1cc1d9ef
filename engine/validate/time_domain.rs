//! The paper's time-domain cases (Figs. 16–24) regenerated as traces on the
//! production kernel, with the paper's stated outcomes and docs/model.md §11's numbers
//! beside them, and the statistics' convergence in dt (a contact case
//! included).

use super::chart;
use super::{rel_pct, study, within, Check, Figure, Mark, Section, ValidateError};
use crate::integrate::TraceRow;
use crate::report::chart::{thin, Series};
use crate::runner::{trace_run, TracedRun};
use crate::stats::{RunStats, Status};
use crate::study::Sampler;

/// The paper's three waviness wavelengths (mm), Figs. 16, 18, 19.
const LAMBDAS: [f64; 3] = [1.0, 0.5, 0.2];

/// Points kept per trace in a figure.
const FIGURE_POINTS: usize = 2500;

/// One of the paper's cases: harmonic waviness of `pkpk_nm` at `lambda_mm`,
/// docs/model.md §11's 0.5 ms with statistics after 0.2 ms, at step `dt_ns`, from
/// rest with the disk there from `t = 0`, as the paper's time series.
fn case_text(lambda_mm: f64, closed: bool, forces: bool, bias: f64, dt_ns: f64, extra: &str) -> String {
    format!(
        "[study]\nname = \"validate\"\nruns = 1\nduration_ms = 0.5\nsettle_ms = 0.2\ndt_ns = {dt_ns}\n\
         start = \"rest\"\nfade_in_ms = 0.0\n\
         [forces]\nenabled = {forces}\nbias_v = {bias}\n[controller]\nenabled = {closed}\n\
         [[disk.harmonic]]\namplitude_pkpk_nm = 2.0\nwavelength_mm = {lambda_mm}\nphase_rad = 0.0\n{extra}"
    )
}

/// Run a case's one run on the lane kernel, keeping every `decimate`-th step.
fn traced(name: &str, text: &str, decimate: u64) -> Result<TracedRun, ValidateError> {
    let st = study(name, text)?;
    let sampler = Sampler::new(&st)?;
    Ok(trace_run(&sampler, 0, true, decimate)?)
}

/// A paper case at the default step, every step traced.
fn paper_case(lambda_mm: f64, closed: bool, forces: bool, bias: f64) -> Result<TracedRun, ValidateError> {
    let name = format!("λ {lambda_mm} mm, closed {closed}, forces {forces}, bias {bias} V");
    traced(&name, &case_text(lambda_mm, closed, forces, bias, 10.0, ""), 1)
}

/// `f(row)` against time (µs), thinned for a figure.
fn series(rows: &[TraceRow], f: impl Fn(&TraceRow) -> f64) -> Vec<(f64, f64)> {
    thin(rows.iter().map(|r| (r.t_us, f(r))).collect(), FIGURE_POINTS)
}

/// docs/model.md §11's tolerance: 2 % or 0.002 nm; a voltage, which docs/model.md §11 quotes to
/// 0.01 V, 2 % or 0.005 V plus that rounding (as `tests/it/paper.rs`).
fn spec11(item: String, got: f64, want: f64, unit: &str) -> Check {
    let (ok, tol) = if unit == "V" {
        ((got - want).abs() <= (0.02 * want.abs()).max(0.005) + 0.005, "2 % or 0.005 V, + 0.005 V rounding")
    } else {
        (within(got, want, 0.02, 0.002), "2 % or 0.002 nm")
    };
    Check::new(
        item,
        "docs/model.md §11 (independent implementation)",
        format!("{want} {unit}"),
        format!("{got:.4} {unit}"),
        tol,
        Mark::of(ok),
    )
}

/// Section 5: Figs. 16–24.
pub fn paper_figures() -> Result<Section, ValidateError> {
    let mut checks = Vec::new();
    let mut figures = Vec::new();
    let open = without_forces(&mut checks, &mut figures)?;
    let f20 = with_forces(&open, &mut checks, &mut figures)?;
    by_bias(&f20, &mut checks, &mut figures)?;
    Ok(Section {
        title: "5. Figs. 16–24: the paper's time-domain cases".into(),
        intro: "Each case is one run of the production lane kernel (the path of `cfp-mc run`), 0.5 ms at dt = 10 ns, \
                statistics after 0.2 ms, 2 nm pk-pk harmonic waviness, from rest at FH0. The paper's text states \
                outcomes, not numbers, for these figures; the numbers beside them are docs/model.md §11's, from an \
                independent implementation of the model."
            .into(),
        checks,
        figures,
    })
}

/// A time-domain figure of the validation page: `series` against t (µs).
fn time_figure(file: &str, title: &str, y: &str, series: Vec<Series>) -> Result<Figure, ValidateError> {
    Ok(chart(file, title, "t (µs)", y).draw(&series)?)
}

/// One series per wavelength of `runs` (in the order of [`LAMBDAS`]).
fn by_lambda(runs: &[TracedRun], f: &dyn Fn(&TraceRow) -> f64) -> Vec<Series> {
    LAMBDAS.iter().zip(runs).map(|(l, r)| Series::line(format!("λ = {l} mm"), series(&r.rows, f))).collect()
}

/// Figs. 16–19: the open and the closed loop without short-range forces at
/// each wavelength; returns the open-loop runs.
fn without_forces(checks: &mut Vec<Check>, figures: &mut Vec<Figure>) -> Result<Vec<TracedRun>, ValidateError> {
    let open: Vec<TracedRun> = LAMBDAS.iter().map(|&l| paper_case(l, false, false, 0.5)).collect::<Result<_, _>>()?;
    let closed: Vec<TracedRun> = LAMBDAS.iter().map(|&l| paper_case(l, true, false, 0.5)).collect::<Result<_, _>>()?;
    for ((lam, o), want) in LAMBDAS.iter().zip(&open).zip([0.46, 0.86, 3.61]) {
        checks.push(spec11(format!("Fig. 16: open-loop FHM pk-pk, λ {lam} mm"), o.stats.fhm_pkpk_nm, want, "nm"));
    }
    for (((lam, o), c), want) in LAMBDAS.iter().zip(&open).zip(&closed).zip([0.013, 0.020, 0.0084]) {
        checks.push(spec11(format!("Fig. 18: closed-loop FHM pk-pk, λ {lam} mm"), c.stats.fhm_pkpk_nm, want, "nm"));
        let ratio = o.stats.fhm_pkpk_nm / c.stats.fhm_pkpk_nm;
        checks.push(Check::new(
            format!("Fig. 18: FHM suppression (open/closed pk-pk), λ {lam} mm"),
            "paper §3: \"the FHM is reduced almost to zero\"",
            "≥ 10× (reduced by 90 % or more)",
            format!("{ratio:.0}×"),
            "≥ 10×",
            Mark::of(ratio >= 10.0),
        ));
    }
    figures.push(time_figure(
        "fig16_open_loop_fhm.svg",
        "Fig. 16: FHM, open loop, no short-range forces",
        "FHM (nm)",
        by_lambda(&open, &|r| r.fhm_nm),
    )?);
    figures.push(time_figure(
        "fig18_closed_loop_fhm.svg",
        "Fig. 18: FHM with the controller, no short-range forces",
        "FHM (nm)",
        by_lambda(&closed, &|r| r.fhm_nm),
    )?);
    figures.push(time_figure(
        "fig19_control_voltage.svg",
        "Fig. 19: control voltage for the cases of Fig. 18",
        "V_ctrl (V)",
        by_lambda(&closed, &|r| r.v_ctrl_v),
    )?);
    Ok(open)
}

/// Figs. 20–23: the forces on at 0.5 V, λ 0.2 mm: the open loop snaps in,
/// the closed loop holds; returns the closed-loop run.
fn with_forces(
    open: &[TracedRun],
    checks: &mut Vec<Check>,
    figures: &mut Vec<Figure>,
) -> Result<TracedRun, ValidateError> {
    // Forces on: open loop snaps in (§2.4), closed loop holds (Figs. 20–23).
    let snap = paper_case(0.2, false, true, 0.5)?;
    checks.push(
        Check::new(
            "open loop with forces (0.5 V), λ 0.2 mm",
            "paper §2.4: \"severe contacts … could not fly stably\"",
            "contact",
            format!("{} ({:.0} µs of 300 in contact)", snap.stats.status.name(), snap.stats.contact_time_us),
            "status contact",
            Mark::of(snap.stats.status == Status::Contact),
        )
        .note("docs/model.md §11: snaps into contact at every wavelength."),
    );
    let f20 = paper_case(0.2, true, true, 0.5)?;
    checks.push(spec11("Fig. 20: FHM pk-pk, forces at 0.5 V, λ 0.2 mm".into(), f20.stats.fhm_pkpk_nm, 0.0084, "nm"));
    checks.push(spec11("Fig. 20(b): mean V_ctrl, forces at 0.5 V".into(), f20.stats.v_mean_v, 1.00, "V"));
    let ratio = open[2].stats.fhm_pkpk_nm / f20.stats.fhm_pkpk_nm;
    checks.push(Check::new(
        "Fig. 20: suppression with forces (open loop without forces / closed loop with)",
        "paper §3: \"effectively suppressed even with … 0.5 V\"",
        "≥ 10×",
        format!("{ratio:.0}×"),
        "≥ 10×",
        Mark::of(ratio >= 10.0),
    ));
    let settled: Vec<&TraceRow> = f20.rows.iter().filter(|r| r.t_us >= 200.0).collect();
    let mean_f = settled.iter().map(|r| r.f_short_n).sum::<f64>() / settled.len() as f64;
    let p = crate::model::Params::default();
    let h = p.slider.fh0;
    let fs = &p.forces;
    let elec = 0.5 * crate::model::params::EPSILON_0 * fs.k_e * fs.a_eq * 0.25 / (h * h);
    let formula = -fs.a_prime / h.powi(3) + fs.b_prime / h.powi(9) - elec;
    checks.push(Check::new(
        "Fig. 22: mean short-range force, 0.5 V",
        "Eq. 6 + Eq. 7 at FH0 = 2.35 nm",
        format!("{:.4} mN", formula * 1e3),
        format!("{:.4} mN", mean_f * 1e3),
        "0.5 %",
        Mark::of(within(mean_f, formula, 5e-3, 0.0)),
    ));
    let obs = f20.stats.obs_err_rms_nm / f20.stats.fhm_rms_nm;
    checks.push(Check::new(
        "Fig. 23: observer error rms / FHM rms",
        "paper §3: \"the error … is very small\"",
        "< 10 %",
        format!("{:.2} % ({:.2e} nm rms)", 100.0 * obs, f20.stats.obs_err_rms_nm),
        "< 10 %",
        Mark::of(obs < 0.1),
    ));
    figures.push(time_figure(
        "fig20a_fhm_with_forces.svg",
        "Fig. 20(a): FHM with the controller, forces at 0.5 V, λ = 0.2 mm",
        "FHM (nm)",
        vec![Series::line("FHM", series(&f20.rows, |r| r.fhm_nm))],
    )?);
    figures.push(time_figure(
        "fig20b_voltage_with_forces.svg",
        "Fig. 20(b): control voltage, forces at 0.5 V",
        "V_ctrl (V)",
        vec![Series::line("V_ctrl", series(&f20.rows, |r| r.v_ctrl_v))],
    )?);
    figures.push(time_figure(
        "fig21_cantilever_deflection.svg",
        "Fig. 21: cantilever tip displacement z_m, forces at 0.5 V",
        "z_m (nm)",
        vec![Series::line("z_m", series(&f20.rows, |r| r.zm_nm))],
    )?);
    figures.push(time_figure(
        "fig22_short_range_force.svg",
        "Fig. 22: intermolecular and electrostatic force on the tip (0.5 V)",
        "F_sr (mN)",
        vec![Series::line("F_sr", series(&f20.rows, |r| r.f_short_n * 1e3))],
    )?);
    figures.push(time_figure(
        "fig23_observer.svg",
        "Fig. 23: true FHM and the observer's estimate x̂5",
        "FHM (nm)",
        vec![
            Series::line("true FHM", series(&f20.rows, |r| r.fhm_nm)),
            Series::dashed("estimate x̂5", series(&f20.rows, |r| r.zhat5_nm)),
        ],
    )?);
    Ok(f20)
}

/// Fig. 24: the mean control voltage against the bias.
fn by_bias(f20: &TracedRun, checks: &mut Vec<Check>, figures: &mut Vec<Figure>) -> Result<(), ValidateError> {
    // Fig. 24: the mean voltage against the bias.
    let biased: Vec<(f64, TracedRun)> = [0.0, 0.5, 1.0]
        .into_iter()
        .map(|b| Ok((b, if b == 0.5 { f20.clone() } else { paper_case(0.2, true, true, b)? })))
        .collect::<Result<_, ValidateError>>()?;
    for ((b, r), want) in biased.iter().zip([0.18, 1.00, 3.47]) {
        checks.push(spec11(format!("Fig. 24: mean V_ctrl at bias {b} V"), r.stats.v_mean_v, want, "V"));
    }
    let shift = biased[2].1.stats.v_mean_v - biased[0].1.stats.v_mean_v;
    checks.push(
        Check::new(
            "Fig. 24: mean voltage shift from 0 V to 1 V bias",
            "paper §3: \"shifts from 0 to about 3.3 V\"",
            "≈ 3.3 V",
            format!("{shift:.3} V"),
            "± 0.1 V",
            Mark::of((shift - 3.3).abs() <= 0.1),
        )
        .note(
            "A calibration, not an independent check: docs/model.md §4 chose A_eq = 3.3e-9 m² (the paper gives none) so \
             that this shift is the paper's. At 0 V the mean is 0.18 V, not 0: the intermolecular force alone \
             needs it, and the paper's \"from 0\" reads as \"from about 0\".",
        ),
    );
    figures.push(time_figure(
        "fig24_voltage_by_bias.svg",
        "Fig. 24: control voltage for bias potentials 0, 0.5 and 1 V, λ = 0.2 mm",
        "V_ctrl (V)",
        biased.iter().map(|(b, r)| Series::line(format!("bias {b} V"), series(&r.rows, |x| x.v_ctrl_v))).collect(),
    )?);
    Ok(())
}

/// How a statistic's convergence is judged.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Judge {
    /// docs/model.md §9: < 1 % from dt to dt/2 and from dt/2 to dt/4.
    Spec9,
    /// A chaotic case: < 1 % from dt/2 to dt/4 (dt → dt/2 reported).
    Refined,
    /// Converging (observed order > 0.5), with the default step's error reported.
    Converges,
}

/// A statistic of a run, by name, and how it is judged.
type Stat = (&'static str, fn(&RunStats) -> f64, Judge);

/// The contact case of the convergence check, and its extra waviness (on top
/// of the case's 2 nm, in phase: 6 nm pk-pk in all).
const CONTACT_CASE: &str = "contact: open loop, no forces, λ 0.2 mm at 6 nm pk-pk";
const CONTACT_DISK: &str = "[[disk.harmonic]]\namplitude_pkpk_nm = 4.0\nwavelength_mm = 0.2\nphase_rad = 0.0\n";

/// The check of statistic `stat` of case `name` over its runs at dt, dt/2
/// and dt/4 (`runs`), judged as the statistic asks ([`Judge`]).
fn stat_check(name: &str, (stat, f, judge): &Stat, runs: &[RunStats]) -> Check {
    use Judge::{Converges, Refined};
    let [a, b, c] = [f(&runs[0]), f(&runs[1]), f(&runs[2])];
    let (d1, d2) = ((a - b).abs(), (b - c).abs());
    let scale = c.abs().max(1e-300);
    let order = (d1 / d2).log2();
    let order_text = if d1.max(d2) <= 1e-6 * scale {
        "converged to 1e-6 (order not resolved)".to_string()
    } else {
        format!("order {order:.2}")
    };
    // A mean voltage near zero is compared on the voltage's own scale (docs/model.md §9's check).
    let reference = if *stat == "v_mean_v" { scale.max(runs[2].v_rms_v) } else { scale };
    let check = if *judge == Converges {
        // Its error at the default dt, extrapolated with the observed order.
        let err = d1 / (1.0 - 0.5f64.powf(order));
        Check::new(
            format!("{name}: {stat}"),
            "converges as dt → 0",
            format!("{a:.6} / {b:.6} / {c:.6} (dt 10 / 5 / 2.5 ns)"),
            format!("{order_text}; error at dt = 10 ns ≈ {:.0} %", 100.0 * err / scale),
            "order > 0.5 (the change shrinks as dt halves)",
            Mark::of(order > 0.5),
        )
        .note(
            "The penetration is resolved coarsely at the default dt: the penalty contact (k = 1e9 N/m on \
             the tip mass, a 77 ns period) lasts about ten 10 ns steps per touch, and the depth converges \
             at first order. Whether and how long a run touches (the statistics that decide pass) are \
             within 1 %; a study of penetration depths should set dt_ns = 2.5 or less.",
        )
    } else if *judge == Refined {
        // A slider bouncing on the disk is chaotic: the step changes
        // its trajectory impact by impact, and the change from dt to
        // dt/2 carries that sensitivity (reported). Converged means
        // within 1 % from dt/2 to dt/4.
        Check::new(
            format!("{name}: {stat}"),
            "converges as dt → 0",
            format!("{a:.6} / {b:.6} / {c:.6} (dt 10 / 5 / 2.5 ns)"),
            format!("dt→dt/2 {}, dt/2→dt/4 {}; {order_text}", rel_pct(b, a), rel_pct(c, b)),
            "1 % from dt/2 to dt/4",
            Mark::of(d2 <= 0.01 * reference),
        )
        .note(
            "This case is sensitive to the last bits of the arithmetic: each of its touches counts whole \
             steps, and repeated impacts amplify small differences. Contracting the plant's products into \
             multiply-adds moved its contact time at dt = 10 ns by 0.15 %, and writing the 6 nm disk as \
             two tones in phase instead of one by 0.7 %. The change from dt to dt/2 (about 1 %) carries \
             that sensitivity as well as the step's error.",
        )
    } else {
        Check::new(
            format!("{name}: {stat}"),
            "docs/model.md §9: halving dt changes a statistic by < 1 %",
            format!("{a:.6} / {b:.6} / {c:.6} (dt 10 / 5 / 2.5 ns)"),
            format!("dt/2→dt/4 {}; {order_text}", rel_pct(c, b)),
            "1 % from dt to dt/2 and from dt/2 to dt/4",
            Mark::of(d1 <= 0.01 * reference && d2 <= 0.01 * reference),
        )
    };
    check
}

/// A convergence case: name, wavelength (mm), closed loop, forces, extra
/// study text, and the statistics compared.
type Case<'a> = (&'a str, f64, bool, bool, &'a str, &'a [Stat]);

/// Section 6: the statistics at dt, dt/2 and dt/4, with their observed order.
pub fn convergence() -> Result<Section, ValidateError> {
    use Judge::{Converges, Refined, Spec9};
    let pkpk: Stat = ("fhm_pkpk_nm", |s| s.fhm_pkpk_nm, Spec9);
    let rms: Stat = ("fhm_rms_nm", |s| s.fhm_rms_nm, Spec9);
    let open = [pkpk, rms];
    let closed = [pkpk, rms, ("v_rms_v", |s| s.v_rms_v, Spec9)];
    let forces = [pkpk, rms, ("v_mean_v", |s| s.v_mean_v, Spec9)];
    // The penetration lasts about ten steps per touch: first order in dt.
    let contact: [Stat; 4] = [
        ("contact_time_us", |s| s.contact_time_us, Refined),
        ("max_penetration_nm", |s| s.max_penetration_nm, Converges),
        ("gap_min_nm", |s| s.gap_min_nm, Refined),
        ("fhm_rms_nm", |s| s.fhm_rms_nm, Refined),
    ];
    // docs/model.md §11's nine time-domain cases that fly (the open loop with forces
    // snaps in), then the contact case.
    let names: Vec<String> = LAMBDAS
        .iter()
        .flat_map(|l| {
            [
                format!("open loop, no forces, λ {l} mm"),
                format!("closed loop, no forces, λ {l} mm"),
                format!("closed loop, forces at 0.5 V, λ {l} mm"),
            ]
        })
        .collect();
    let mut cases: Vec<Case> = Vec::new();
    for (i, &l) in LAMBDAS.iter().enumerate() {
        cases.push((&names[3 * i], l, false, false, "", &open));
        cases.push((&names[3 * i + 1], l, true, false, "", &closed));
        cases.push((&names[3 * i + 2], l, true, true, "", &forces));
    }
    // Contact: the passive slider without forces over 6 nm pk-pk of 0.2 mm
    // waviness, touching the disk 136 times in the 0.3 ms counted.
    cases.push((CONTACT_CASE, 0.2, false, false, CONTACT_DISK, &contact));
    let mut checks = Vec::new();
    for (name, lam, closed, forces, extra, stats) in cases {
        let runs: Vec<RunStats> = [10.0, 5.0, 2.5]
            .into_iter()
            .map(|dt| Ok(traced(name, &case_text(lam, closed, forces, 0.5, dt, extra), u64::MAX)?.stats))
            .collect::<Result<_, ValidateError>>()?;
        if name == CONTACT_CASE {
            checks.push(Check::new(
                format!("{name}: touches the disk"),
                "the case's purpose",
                "contact events > 0, not diverged",
                format!("{} events, status {}", runs[2].contact_events, runs[2].status.name()),
                "contact",
                Mark::of(runs.iter().all(|r| r.contact_events > 0 && r.status == Status::Contact)),
            ));
        }
        for stat in stats {
            checks.push(stat_check(name, stat, &runs));
        }
    }
    Ok(Section {
        title: "6. Convergence in dt".into(),
        intro: "docs/model.md §11's nine cases that fly and a contact case, each at dt = 10, 5 and 2.5 ns (the default is \
                10 ns). The observed order is \
                log2(|S(dt) - S(dt/2)| / |S(dt/2) - S(dt/4)|). RK4 is fourth order (the closed-loop \
                pk-pk at 0.2 mm shows it), but the statistics are taken at the step starts (docs/model.md §10): a mean or \
                an rms is a step average over the window, a rectangle rule with an O(dt) error; a peak-to-peak \
                or a minimum samples its extremum on the step grid (O(dt²)); a contact time counts steps (O(dt), \
                with the penalty law's kink). All of these are far inside 1 % at the default step. The contact \
                case (docs/model.md §5's penalty, k = 1e9 N/m) is the one the other checks do not cover."
            .into(),
        checks,
        figures: Vec::new(),
    })
}
