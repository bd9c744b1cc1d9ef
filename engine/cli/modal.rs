//! `cfp-mc modal`: paper Table 1 from Table 2's parameters, the nominal 3-DOF
//! modes and the observer poles, and the nominal slider under the paper's and
//! the corrected physics (docs/model.md §13) with its stability margin (docs/model.md §12).

use clap::Args;
use serde_json::json;

use crate::control::{ControllerDesign, ControllerSettings};
use crate::model::linear::{two_dof_modes, TABLE1, TABLE2};
use crate::model::{Params, Plant};

/// `modal` arguments.
#[derive(Debug, Args)]
pub struct ModalArgs {
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// Run `modal`, returning what to print.
pub fn run(args: &ModalArgs) -> anyhow::Result<String> {
    let default = crate::study::parse_study(super::DEFAULT_STUDY, "<embedded specs/default.toml>")?;
    let views = super::physics::physics_views(&default)?;
    let p = Params::default();
    let plant = Plant::new(&p, &p);
    let design = ControllerDesign::new(&plant, &p.forces, &ControllerSettings::default())?;
    let rows: Vec<_> = TABLE2
        .iter()
        .zip(TABLE1)
        .map(|(r, t)| (r.fh_nm, two_dof_modes(r, p.slider.mass, p.slider.inertia), t))
        .collect();
    if args.json {
        let two: Vec<_> = rows
            .iter()
            .map(|(fh, m, _)| json!({"fh_nm": fh, "f1_khz": m[0].freq_hz / 1e3, "f2_khz": m[1].freq_hz / 1e3, "zeta1": m[0].zeta, "zeta2": m[1].zeta}))
            .collect();
        let v = json!({
            "two_dof": two,
            "three_dof": {
                "f_khz": design.plant_modes.iter().map(|m| m.freq_hz / 1e3).collect::<Vec<_>>(),
                "zeta": design.plant_modes.iter().map(|m| m.zeta).collect::<Vec<_>>(),
            },
            "observer_poles": design.observer_eigenvalues.iter().map(|(re, im)| json!({"re": re, "im": im})).collect::<Vec<_>>(),
            "physics": views.iter().map(super::physics::PhysicsView::json).collect::<Vec<_>>(),
        });
        return Ok(serde_json::to_string_pretty(&v).expect("plain JSON") + "\n");
    }
    let mut out = String::from("2-DOF air bearing (paper Eq. 3 on Table 2), beside paper Table 1\n");
    out.push_str("  FH nm   f1 kHz (paper)   f2 kHz (paper)   ζ1 % (paper)     ζ2 % (paper)\n");
    for (fh, m, t) in &rows {
        out.push_str(&format!(
            "  {fh:>5.2}   {:>6.1} ({:>3.0})     {:>6.1} ({:>3.0})     {:>5.2} ({:>5.2})    {:>5.2} ({:>5.2})\n",
            m[0].freq_hz / 1e3,
            t.1,
            m[1].freq_hz / 1e3,
            t.2,
            100.0 * m[0].zeta,
            t.3,
            100.0 * m[1].zeta,
            t.4
        ));
    }
    out.push_str("\n3-DOF nominal plant (A of Eq. 9 at FH0 = 2.35 nm)\n  mode   f kHz     ζ\n");
    for (i, m) in design.plant_modes.iter().enumerate() {
        out.push_str(&format!("  {:>4}   {:>6.1}   {:.4}\n", i + 1, m.freq_hz / 1e3, m.zeta));
    }
    out.push_str("\nObserver poles (eigenvalues of A - LC; κ = 3, ζ = 0.7)\n  re rad/s        im rad/s        f kHz\n");
    for (re, im) in &design.observer_eigenvalues {
        out.push_str(&format!(
            "  {re:>13.6e}  {im:>13.6e}  {:>7.1}\n",
            re.hypot(*im) / (2.0 * std::f64::consts::PI) / 1e3
        ));
    }
    out.push_str(
        "\nThe default study's nominal slider under each physics (docs/model.md §13), closed loop, with its margin (docs/model.md §12)\n",
    );
    for v in &views {
        out.push_str(&v.text());
    }
    Ok(out)
}
