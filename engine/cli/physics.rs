//! The nominal slider of a study under each physics (docs/model.md §13): its
//! cantilever, body, modes and stability margin, as `check` and `modal`
//! print it.

use serde_json::json;

use crate::integrate::{margin, Margin};
use crate::model::cantilever::CantileverLumped;
use crate::model::params::Word;
use crate::study::sample::{design_on, nominal_model};
use crate::study::settings::RunSettings;
use crate::study::Study;

/// The nominal slider of one physics (docs/model.md §13): its cantilever, modes and
/// closed-loop stability margin (docs/model.md §12).
pub struct PhysicsView {
    /// `"paper"`, `"corrected"` or the study's own mix.
    pub label: String,
    /// The four options, as words.
    pub options: [(&'static str, &'static str); 4],
    /// Cantilever lumped quantities.
    pub cantilever: CantileverLumped,
    /// Body mass and inertia the plant carries (kg, kg·m²).
    pub body: (f64, f64),
    /// Modes of the design plant `(f kHz, ζ)`.
    pub modes: Vec<(f64, f64)>,
    /// The nominal run's margin (closed loop when the controller is on).
    pub margin: Margin,
}

impl PhysicsView {
    /// As JSON.
    pub fn json(&self) -> serde_json::Value {
        let c = &self.cantilever;
        json!({
            "physics": self.label,
            "options": self.options.iter().map(|(k, v)| (k.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "cantilever": {"k_c_n_per_m": c.k_c, "b_m": c.b, "m_kg": c.m, "g_n_per_v": c.g, "f_c_khz": c.frequency_hz() / 1e3},
            "body": {"mass_kg": self.body.0, "inertia_kg_m2": self.body.1},
            "modes": self.modes.iter().map(|(f, z)| json!({"f_khz": f, "zeta": z})).collect::<Vec<_>>(),
            "margin": {"margin_per_s": self.margin.margin_per_s, "critical_mode_khz": self.margin.critical_mode_khz,
                       "critical_zeta": self.margin.critical_zeta},
        })
    }

    /// As text lines.
    pub fn text(&self) -> String {
        let c = &self.cantilever;
        let opts: Vec<String> = self.options.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        let modes: Vec<String> = self.modes.iter().map(|(f, z)| format!("{f:.1} kHz (ζ {:.2} %)", z * 100.0)).collect();
        format!(
            "  {:<10} {}
             cantilever k_c {:.4e} N/m, m {:.4e} kg, g {:.4e} N/V, mode {:.0} kHz; body M {:.4e} kg, I {:.4e} kg·m²
             plant modes {}
             margin {:.1} 1/s at {:.1} kHz (ζ {:.2e})
",
            self.label,
            opts.join(", "),
            c.k_c,
            c.m,
            c.g,
            c.frequency_hz() / 1e3,
            self.body.0,
            self.body.1,
            modes.join(", "),
            self.margin.margin_per_s,
            self.margin.critical_mode_khz,
            self.margin.critical_zeta
        )
    }
}

/// The nominal slider of `study` under `settings`' physics.
pub fn physics_view(study: &Study, settings: &RunSettings, label: &str) -> anyhow::Result<PhysicsView> {
    let model = nominal_model(study, settings)?;
    let design = design_on(settings, study.base())?;
    let p = &settings.params;
    Ok(PhysicsView {
        label: label.to_string(),
        options: [
            ("compliance", p.cantilever.compliance.word()),
            ("actuator", p.cantilever.actuator.word()),
            ("tip_mass", p.cantilever.tip_mass.word()),
            ("body_mass", p.slider.body_mass.word()),
        ],
        cantilever: model.plant.cantilever,
        body: (model.plant.m_body, model.plant.inertia),
        modes: design
            .as_ref()
            .map(|d| d.plant_modes.iter().map(|m| (m.freq_hz / 1e3, m.zeta)).collect())
            .unwrap_or_default(),
        margin: margin(&model),
    })
}

/// The nominal slider of `study` as it is, and under the paper's and the
/// corrected physics (docs/model.md §13; damping as given).
pub fn physics_views(study: &Study) -> anyhow::Result<Vec<PhysicsView>> {
    let mut paper = study.base().clone();
    let d = crate::model::Params::default();
    paper.params.cantilever.compliance = d.cantilever.compliance;
    paper.params.cantilever.actuator = d.cantilever.actuator;
    paper.params.cantilever.tip_mass = d.cantilever.tip_mass;
    paper.params.slider.body_mass = d.slider.body_mass;
    let mut corrected = study.base().clone();
    corrected.params.correct();
    let own = physics_view(study, study.base(), "study")?;
    let mut views = Vec::new();
    for (label, s) in [("paper", paper), ("corrected", corrected)] {
        // Another physics of the study's slider is for comparison only: one
        // that cannot be built there (a body lighter than its tip) is left out.
        let Ok(mut v) = physics_view(study, &s, label) else { continue };
        if v.options == own.options {
            v.label = format!("{label} (the study's)");
        }
        views.push(v);
    }
    if views.iter().all(|v| v.options != own.options) {
        views.insert(0, own);
    }
    Ok(views)
}
