//! `cfp-mc keys`: every study-file key with its unit, default, valid range and
//! meaning, printed as an annotated study file that is itself valid (the
//! defaults commented out), straight from the key table (`study/keys.rs`), so
//! it cannot drift from what the engine accepts.

use clap::Args;

use crate::control::{DesignMode, Law};
use crate::model::params::{Actuator, BodyMass, Compliance, TipMass, Word};
use crate::model::AirBearingLaw;
use crate::study::keys::{describe_range, Key, ParamKey, Section};
use crate::study::settings::RunSettings;

/// `keys` arguments.
#[derive(Debug, Args)]
pub struct KeysArgs {}

/// The spellings of `T`'s words.
fn all<T: Word>(w: &'static [(&'static str, T)]) -> Vec<&'static str> {
    w.iter().map(|(n, _)| *n).collect()
}

/// The word options of `section`: `(key, valid words, default, meaning)`.
fn words(section: Section) -> Vec<(&'static str, Vec<&'static str>, &'static str, &'static str)> {
    match section {
        Section::Slider => vec![(
            "body_mass",
            all(BodyMass::WORDS),
            BodyMass::default().word(),
            "what M and I_θ stand for: the whole slider, or the body less the tip (docs/model.md §13)",
        )],
        Section::AirBearing => vec![(
            "law",
            all(AirBearingLaw::WORDS),
            AirBearingLaw::default().word(),
            "centre-pad force: ∫k(h)dh (chosen) or the paper's k(h)·(h - FH0) (docs/model.md §3)",
        )],
        Section::Cantilever => vec![
            (
                "compliance",
                all(Compliance::WORDS),
                Compliance::default().word(),
                "Eq. 1 as printed, or the two-layer beam (docs/model.md §13)",
            ),
            (
                "actuator",
                all(Actuator::WORDS),
                Actuator::default().word(),
                "F_u on the tip only, or also -F_u on the body (docs/model.md §13)",
            ),
            (
                "tip_mass",
                all(TipMass::WORDS),
                TipMass::default().word(),
                "Eq. 2 with f_n, or Rayleigh's uniform-beam tip mass (docs/model.md §13)",
            ),
        ],
        Section::Controller => vec![
            (
                "design",
                all(DesignMode::WORDS),
                "nominal",
                "design on the nominal parameters (the robustness question), on each run's own (docs/model.md §8), or on them as a calibration measured them ([calibration])",
            ),
            (
                "law",
                all(Law::WORDS),
                "paper",
                "Eq. 14, Slotine's boundary layer, integral sliding mode, or an extended-state (disturbance) observer (engine/control/README.md)",
            ),
        ],
        _ => Vec::new(),
    }
}

/// The annotated study file.
pub fn annotated() -> String {
    let base = RunSettings::default();
    let mut o = String::from(
        "# Every cfp-mc study key, with its default, unit and valid range (from engine/study/keys.rs).\n\
         # This file is a valid study as it stands: uncomment a key to set it. A numeric key may also\n\
         # be drawn per run under [vary] or swept under [sweep], by its bare name; the words\n\
         # controller.law and controller.design may be swept too, by their words.\n\n\
         [study]\n\
         name = \"my-study\"           # required: results go to results/<name>/\n\
         # runs = 1000               # runs per sweep point\n\
         # seed = 1                  # master seed of every random stream\n\
         # duration_ms = 1.0         # simulated time per run (ms)\n\
         # settle_ms = 0.2           # statistics from here on (ms)\n\
         # dt_ns = 10.0              # RK4 step (ns), checked against RK4's stability limit; setting it alone means rk4\n\
         # integrator = \"adaptive\"  # \"adaptive\" | \"rk4\": Dormand-Prince 5(4) per run, or fixed steps (default adaptive; rk4 where dt_ns is set, docs/model.md §9)\n\
         # rtol = 1e-6               # adaptive only: relative tolerance of every state\n\
         # atol_nm = 0.03            # adaptive only: absolute tolerance of the displacements (nm)\n\
         # open_loop_baseline = false  # also run each run with the controller off (open_* columns)\n\
         # start = \"equilibrium\"     # \"equilibrium\" | \"rest\": each run starts in steady flight, or from rest\n\
         # fade_in_ms = 0.1          # the disk ramps in over this time (default settle_ms / 2, at most settle_ms)\n\
         # common_random_numbers = true  # replicate r of every sweep point draws the same tolerances and disk\n\
         # physics = \"paper\"         # \"paper\" | \"corrected\": every docs/model.md §13 correction at once\n\
         # method = \"mc\"            # \"mc\" | \"importance\" | \"subset\" | \"form\": how P(fail) is estimated (runs = budget); \"sobol\": Saltelli's design (runs = base samples)\n\
         # target_rel_ci = 0.2       # stop once the 95 % half-width is this fraction of P(fail)\n\
         # level_runs = 1000         # runs per subset level / importance batch (a multiple of 10)\n",
    );
    let mut section: Option<Section> = None;
    for &p in ParamKey::ALL {
        let def = p.def();
        if section != Some(def.section) {
            section = Some(def.section);
            o.push_str(&format!("\n[{}]\n", def.section.name()));
            if def.section == Section::Controller {
                o.push_str("# enabled = true            # the closed loop; false: the passive slider\n");
            }
            if def.section == Section::Forces {
                o.push_str("# enabled = true            # short-range forces in plant and controller alike\n");
            }
            for (k, valid, default, doc) in words(def.section) {
                let choices: Vec<String> = valid.iter().map(|w| format!("\"{w}\"")).collect();
                o.push_str(&format!("# {k} = \"{default}\"  # {}: {doc}\n", choices.join(" | ")));
            }
        }
        let v = base.get(Key::Param(p));
        let value = if v.is_finite() { format!("{v:?}") } else { "(none)".to_string() };
        let b = def.bounds;
        o.push_str(&format!(
            "# {} = {value}  # {} Valid: {}{}\n",
            p.name(),
            def.doc,
            describe_range(b.min, b.max, b.min_open, b.integer),
            if b.per_bump { "; drawn per bump under [vary]" } else { "" }
        ));
        if def.section == Section::Disk {
            o.push_str(
                "# [[disk.harmonic]]          # harmonic waviness, one table per component (docs/model.md §7)\n\
                 # amplitude_pkpk_nm = 2.0    # peak-to-peak amplitude (nm)\n\
                 # wavelength_mm = 0.2        # wavelength (mm)\n\
                 # phase_rad = 0.0            # phase (rad), or \"random\" per run\n",
            );
        }
    }
    o.push_str(
        "\n[output]\n\
         # dir = \"results/my-study\"  # the study folder (default results/<name>)\n\
         # trace_runs = [0]           # runs whose time series go to traces/traces.parquet\n\
         # trace_decimate = 10        # keep every n-th step in traces\n\
         # maps = [[\"length_mm\", \"t_pzt_um\"]]  # failure maps the report draws besides the top two inputs\n\n\
         # [vary]                     # per-run draws, e.g.\n\
         # length_mm = { dist = \"uniform\", rel = 0.02 }\n\
         # k_t_n_per_m = { dist = \"normal\", rel_sd = 0.05, clip = [2.4e5, 3.6e5] }\n\
         # bias_v = { dist = \"choice\", values = [0.0, 1.0], weights = [3.0, 1.0] }\n\
         # waviness_rms_nm = { dist = \"lognormal\", median = 0.3, sigma = 0.4 }\n\n\
         # [sweep]                    # a design per point, e.g.\n\
         # zeta_c = [0.0, 0.01]\n\n\
         # [sobol]                    # with method = \"sobol\" (docs/guide.md \"Which tolerance to tighten\")\n\
         # outputs = [\"pass\", \"fhm_rms_nm\", \"v_peak_v\", \"margin_per_s\"]  # the row columns whose variance is decomposed\n\
         # sequence = \"sobol\"        # \"sobol\" (Owen-scrambled, at most 65536 base samples) | \"random\"\n\
         # resamples = 1000          # bootstrap resamples of the 95 % intervals\n\n\
         # [optimize]                 # which design to build: cfp-mc optimize (docs/guide.md \"Which design to build\")\n\
         # objective = \"yield\"        # \"yield\" (maximised) | \"failure_probability\" | \"contact_rate\" | \"p99:<column>\" | \"mean:<column>\" (minimised)\n\
         # keys = { observer_kappa = [1.5, 10.0], lambda_khz = [30.0, 400.0] }  # design keys and their bounds (file units)\n\
         # choices = { law = [\"paper\", \"disturbance_observer\"] }  # word keys, each word searched on its own\n\
         # constraints = [\"p99:v_peak_v <= 35\"]  # on the same quantities, <= or >=\n\
         # runs_per_candidate = 1000  # every candidate flies the same sliders (default: study.runs)\n\
         # budget_runs = 100000      # every run, the fresh replicate of the start and the best included (default 100 candidates)\n\
         # population = 6            # candidates per CMA-ES generation (default 4 + 3 ln k)\n",
    );
    o
}

/// Run `keys`.
pub fn run(_: &KeysArgs) -> anyhow::Result<String> {
    Ok(annotated())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_annotated_file_is_a_valid_study_naming_every_key() {
        let text = annotated();
        let study = crate::study::parse_study(&text, "keys").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(study.name(), "my-study");
        for &p in ParamKey::ALL {
            assert!(text.contains(&format!("# {} = ", p.name())), "{} missing", p.name());
        }
        // Uncommenting every default still gives a valid study.
        let all: String = text
            .lines()
            .map(|l| match l.strip_prefix("# ") {
                Some(rest) if !rest.contains("(none)") && rest.contains(" = ") && !rest.starts_with('[') => {
                    let (kv, _) = rest.split_once("  #").unwrap_or((rest, ""));
                    format!("{kv}\n")
                }
                _ if l.starts_with('[') => format!("{l}\n"),
                _ => String::new(),
            })
            .filter(|l| !l.starts_with("amplitude") && !l.starts_with("wavelength") && !l.starts_with("phase"))
            .filter(|l| {
                !l.starts_with("trace_runs")
                    && !l.starts_with("length_mm")
                    && !l.starts_with("k_t_n")
                    && !l.starts_with("bias_v = {")
                    && !l.starts_with("waviness_rms_nm = {")
                    && !l.starts_with("zeta_c = [")
                    // (stops at part boundaries, so it takes no sweep)
                    && !l.starts_with("target_rel_ci")
                    // (apply to integrator = "adaptive" only, refused with rk4)
                    && !l.starts_with("rtol")
                    && !l.starts_with("atol_nm")
                    // (the [optimize] example needs its own study: no [sweep])
                    && ![
                        "objective",
                        "keys = {",
                        "choices",
                        "constraints",
                        "runs_per_candidate",
                        "budget_runs",
                        "population",
                        "outputs",
                        "maps",
                        "sequence",
                        "resamples",
                    ]
                        .iter()
                        .any(|k| l.starts_with(k))
            })
            .collect();
        // Every key at once: the calibration errors need a calibrated design,
        // and each law's own keys a point that runs that law.
        let mut name = all
            .replacen("[study]\n", "[study]\nname = \"all\"\n", 1)
            .replacen("name = \"my-study\"\n", "", 1)
            .replacen("design = \"nominal\"", "design = \"calibrated\"", 1);
        let laws = "law = [\"boundary_layer\", \"integral\", \"disturbance_observer\"]\n";
        if name.contains("\n[sweep]\n") {
            name = name.replacen("\n[sweep]\n", &format!("\n[sweep]\n{laws}"), 1);
        } else {
            name.push_str(&format!("\n[sweep]\n{laws}"));
        }
        crate::study::parse_study(&name, "all").unwrap_or_else(|e| panic!("{e}\n{name}"));
    }
}
