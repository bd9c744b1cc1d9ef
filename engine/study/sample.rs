//! Sampling: each run's draws and the assembly of its [`RunModel`].
//!
//! Random streams are keyed by `(seed, replicate)` with common random numbers
//! (`(seed, run_id)` without) and by the purpose of the draw (one stream per
//! varied key, one for random waviness, one for bumps, one for sensor noise),
//! never by thread, batch or shard (docs/reference.md "Reproducibility"). Adding a
//! varied key therefore does not change the draws of the others.

use super::keys::{Key, ParamKey};
use super::settings::RunSettings;
use super::stream::stream;
use super::validated::Study;
use rand::RngExt;

use crate::control::{Controller, ControllerDesign, DesignError, DesignMode, DigitalLoop};
use crate::disk::bumps::{sample_bumps, BUMP_REACH_SIGMAS};
use crate::disk::waviness::RandomWaviness;
use crate::disk::{DiskProfile, PadGeometry, Tone};
use crate::integrate::RunModel;
use crate::integrate::SensorNoise;
use crate::model::Plant;

/// Which run of its study a run is: the identity its row carries in every
/// file (`run_id`, `point`, `replicate` columns).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RunIndex {
    /// Global run index: `point · runs + replicate`.
    pub run_id: u64,
    /// Sweep point.
    pub point: u64,
    /// Replicate within the point.
    pub replicate: u64,
}

/// One run ready to simulate.
#[derive(Clone, Debug)]
pub struct PreparedRun {
    /// Which run it is.
    pub id: RunIndex,
    /// Values of [`Study::input_columns`] for this run (file units).
    pub inputs: Vec<f64>,
    /// The run's dynamics.
    pub model: RunModel,
    /// The run's sensor noise.
    pub noise: SensorNoise,
    /// Why the run's own controller design failed (`design = "per_run"`);
    /// such a run is written with status `design_failed`.
    pub design_failed: Option<DesignError>,
    /// Its place in Saltelli's design, with `method = "sobol"`.
    pub sobol: Option<SobolTag>,
}

/// A run's place in Saltelli's design (the `sobol_block` and `sobol_index` columns).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SobolTag {
    /// `A`, `B` or `AB_<group>`.
    pub block: String,
    /// The base sample.
    pub index: u64,
}

/// Where a run's `[vary]` values come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Draws<'u> {
    /// From their streams, keyed by (seed, replicate or run id): plain Monte Carlo.
    Streams,
    /// From a standard normal vector, one component per per-run `[vary]`
    /// key in registry order, through [`super::dist::Dist::from_normal`]
    /// (the rare-event methods). The disk, per-bump values, calibration
    /// errors and sensor noise come from the streams of `index`.
    Normal {
        /// The standard normal point.
        u: &'u [f64],
        /// The stream index of everything else random.
        index: u64,
    },
}

/// Per-point design state shared by the point's runs.
#[derive(Clone, Debug)]
struct PointDesign {
    settings: RunSettings,
    design: Option<ControllerDesign>,
}

/// Turns run ids into prepared runs. Designs the controller once per sweep
/// point (`design = "nominal"`) or per run (`"per_run"`).
#[derive(Clone, Debug)]
pub struct Sampler<'a> {
    study: &'a Study,
    points: Vec<PointDesign>,
    columns: Vec<Key>,
}

/// The controller designed on `settings` (volume-rule reference `nominal`).
pub fn design_on(settings: &RunSettings, nominal: &RunSettings) -> Result<Option<ControllerDesign>, DesignError> {
    if !settings.controller.enabled {
        return Ok(None);
    }
    let plant = Plant::new(&settings.params, &nominal.params);
    ControllerDesign::new(&plant, &settings.params.forces, &settings.controller).map(Some)
}

fn pads(s: &RunSettings) -> PadGeometry {
    let sl = &s.params.slider;
    PadGeometry { d_l: sl.d_l, d_t: sl.d_t, l: sl.l, velocity: s.params.velocity }
}

/// The nominal (undrawn) run of `settings`, for design and dt checks; random
/// phases are taken as 0.
pub fn nominal_model(study: &Study, settings: &RunSettings) -> Result<RunModel, DesignError> {
    let design = design_on(settings, &study.base)?;
    let plant = Plant::new(&settings.params, &study.base.params);
    Ok(RunModel {
        controller: design.as_ref().map(|d| Controller::new(d, settings.params.forces.bias_v)),
        fh0_design: settings.params.slider.fh0,
        disk: DiskProfile {
            tones: settings
                .harmonics
                .iter()
                .map(|h| Tone::harmonic(h.amplitude_pkpk, h.wavelength, if h.phase.is_nan() { 0.0 } else { h.phase }))
                .collect(),
            bumps: Vec::new(),
        },
        pads: pads(settings),
        plant,
        digital_loop: design.as_ref().and_then(|_| DigitalLoop::new(&settings.digital_loop, study.dt)),
    })
}

/// The run `s` as its calibration measured it (`design = "calibrated"`):
/// each calibrated quantity times `1 + ε`, `ε ~ N(0, sd²)` from its own
/// stream keyed by (seed, quantity, replicate or run).
fn calibrated(st: &Study, s: &RunSettings, index: u64) -> RunSettings {
    let c = &s.calibration;
    let mut m = s.clone();
    for (key, sd) in [
        (ParamKey::length_mm, c.length_rel_sd),
        (ParamKey::t_pzt_um, c.t_pzt_rel_sd),
        (ParamKey::k_t_n_per_m, c.k_t_rel_sd),
        (ParamKey::k_l_n_per_m, c.k_l_rel_sd),
        (ParamKey::fh0_nm, c.fh0_rel_sd),
    ] {
        if sd == 0.0 {
            // Measured exactly (and no unit round trip of the value).
            continue;
        }
        let mut rng = stream(st.seed, &format!("calibration:{}", key.name()), index);
        let eps: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, &mut rng);
        m.set(Key::Param(key), s.get(Key::Param(key)) * sd.mul_add(eps, 1.0));
    }
    m
}

impl<'a> Sampler<'a> {
    /// Prepare the per-point designs of `study`.
    pub fn new(study: &'a Study) -> Result<Self, DesignError> {
        let mut points = Vec::new();
        for p in 0..study.points() {
            let settings = study.point_settings(p);
            let design = match settings.controller.design {
                DesignMode::Nominal => design_on(&settings, &study.base)?,
                DesignMode::PerRun | DesignMode::Calibrated => None,
            };
            points.push(PointDesign { settings, design });
        }
        Ok(Sampler { study, points, columns: study.input_columns() })
    }

    /// The study being sampled.
    pub fn study(&self) -> &Study {
        self.study
    }

    /// The design used by the runs of point `p` (None for per-run designs or open loop).
    pub fn point_design(&self, p: u64) -> Option<&ControllerDesign> {
        self.points[p as usize].design.as_ref()
    }

    /// Draw and assemble run `run_id`; `closed_loop = false` gives its open-loop
    /// twin (same draws, controller off).
    pub fn prepare(&self, run_id: u64, closed_loop: bool) -> Result<PreparedRun, DesignError> {
        let Some(design) = self.study.sobol() else {
            return self.prepare_with(run_id, closed_loop, Draws::Streams);
        };
        // Saltelli's design: the run's block of its base sample.
        let d = design.run(run_id, self.study.seed);
        let z: Vec<f64> = d.unit.iter().map(|&u| crate::rare::normal::quantile(u)).collect();
        let mut run = self.prepare_with(run_id, closed_loop, Draws::Normal { u: &z, index: d.disk })?;
        run.sobol = Some(SobolTag { block: design.block_name(d.block), index: d.index });
        Ok(run)
    }

    /// The number of per-run `[vary]` inputs: the dimension of [`Draws::Normal`].
    pub fn normal_dim(&self) -> usize {
        self.study.vary.iter().filter(|v| !v.key.per_bump()).count()
    }

    /// Assemble run `run_id` with its `[vary]` values from `draws`. Rare-event
    /// runs (`Draws::Normal`) belong to point 0 with replicate = run id.
    pub fn prepare_with(&self, run_id: u64, closed_loop: bool, draws: Draws) -> Result<PreparedRun, DesignError> {
        let st = self.study;
        let (point, replicate, index) = match draws {
            Draws::Streams => {
                let (point, replicate) = (run_id / st.runs, run_id % st.runs);
                (point, replicate, if st.common_random_numbers { replicate } else { run_id })
            }
            Draws::Normal { u, index } => {
                debug_assert_eq!(u.len(), self.normal_dim());
                (0, run_id, index)
            }
        };
        let pd = &self.points[point as usize];
        let mut s = pd.settings.clone();
        let per_run: Vec<&super::varied::Varied> = st.vary.iter().filter(|v| !v.key.per_bump()).collect();
        let vary_stream = |v: &super::varied::Varied| stream(st.seed, &format!("vary:{}", v.key.name()), index);
        // Standard normals for the keys that go through `from_normal`: every
        // key of a rare method's point, and the copula's keys, each from its
        // own stream; the copula mixes its keys' normals (docs/model.md §15).
        let copula = st.copula.as_ref();
        let normal = |v: &super::varied::Varied| {
            rand_distr::Distribution::<f64>::sample(&rand_distr::StandardNormal, &mut vary_stream(v))
        };
        let z: Option<Vec<f64>> = match draws {
            Draws::Normal { u, .. } => Some(u.to_vec()),
            Draws::Streams => copula
                .map(|c| per_run.iter().enumerate().map(|(j, v)| if c.has(j) { normal(v) } else { 0.0 }).collect()),
        };
        let z = z.map(|z| st.key_normals(z));
        let through_normal = |j: usize| matches!(draws, Draws::Normal { .. }) || copula.is_some_and(|c| c.has(j));
        for (j, v) in per_run.iter().enumerate() {
            let value = match &z {
                Some(z) if through_normal(j) => v.dist.from_normal(z[j]),
                _ => v.dist.sample(&mut vary_stream(v)),
            };
            s.set(v.key, value);
        }
        // A measured slider, whole: one row of the table from its own stream.
        if let Some(m) = &st.measured {
            let row = stream(st.seed, "measured", index).random_range(0..m.rows.len());
            for (&k, &v) in m.keys.iter().zip(&m.rows[row]) {
                s.set(k, v);
            }
        }
        let inputs = self.columns.iter().map(|k| s.get(*k)).collect();
        let plant = Plant::new(&s.params, &st.base.params);
        let mut design_failed = None;
        let controller = if closed_loop && s.controller.enabled {
            match s.controller.design {
                DesignMode::Nominal => {
                    Some(Controller::new(pd.design.as_ref().expect("designed per point"), s.params.forces.bias_v))
                }
                // One drawn run whose own design fails is a row of its own
                // (status `design_failed`), not the end of the study.
                DesignMode::PerRun | DesignMode::Calibrated => {
                    let measured = if s.controller.design == DesignMode::Calibrated {
                        calibrated(st, &s, index)
                    } else {
                        s.clone()
                    };
                    match design_on(&measured, &st.base) {
                        Ok(d) => Some(Controller::new(&d.expect("controller enabled"), s.params.forces.bias_v)),
                        Err(e) => {
                            design_failed = Some(e);
                            None
                        }
                    }
                }
            }
        } else {
            None
        };
        let disk = self.disk(&s, index);
        // A noise density is white up to the step's Nyquist rate: per step rms S / sqrt(2 dt).
        let rms = if s.digital_loop.sensor_density > 0.0 {
            s.digital_loop.sensor_density / (2.0 * st.dt).sqrt()
        } else {
            s.noise_rms
        };
        let noise = SensorNoise::new(rms, stream(st.seed, "sensor.noise", index));
        let digital_loop = controller.as_ref().and_then(|_| DigitalLoop::new(&s.digital_loop, st.dt));
        Ok(PreparedRun {
            id: RunIndex { run_id, point, replicate },
            inputs,
            model: RunModel {
                plant,
                controller,
                fh0_design: pd.settings.params.slider.fh0,
                disk,
                pads: pads(&s),
                digital_loop,
            },
            noise,
            design_failed,
            sobol: None,
        })
    }

    fn disk(&self, s: &RunSettings, index: u64) -> DiskProfile {
        let st = self.study;
        let mut tones = Vec::with_capacity(s.harmonics.len() + s.waviness_tones as usize);
        for (i, h) in s.harmonics.iter().enumerate() {
            let phase = if h.phase.is_nan() {
                let mut rng = stream(st.seed, &format!("harmonic{i}_phase"), index);
                2.0 * std::f64::consts::PI * rng.random::<f64>()
            } else {
                h.phase
            };
            tones.push(Tone::harmonic(h.amplitude_pkpk, h.wavelength, phase));
        }
        // A measured track from the run's place along it, and a random track
        // of a measured spectrum, each from its own stream (docs/model.md §7).
        if let Some(p) = &st.measured_disk.profile {
            let offset = p
                .offset
                .unwrap_or_else(|| p.series.length * stream(st.seed, "disk.profile.offset", index).random::<f64>());
            p.series.tones_at(offset, &mut tones);
        }
        if let Some(p) = &st.measured_disk.psd {
            p.spectrum.sample(&mut stream(st.seed, "disk.psd", index), &mut tones);
        }
        if s.waviness_rms > 0.0 {
            let w = RandomWaviness {
                rms: s.waviness_rms,
                tones: s.waviness_tones as usize,
                lambda_min: s.waviness_lambda_min,
                lambda_max: s.waviness_lambda_max,
                slope: s.waviness_slope,
            };
            w.sample(&mut stream(st.seed, "disk.random", index), &mut tones);
        }
        let mut bumps = Vec::new();
        if s.bumps_per_m > 0.0 {
            let find =
                |p: ParamKey| st.vary.iter().find(|v| v.key == Key::Param(p)).map(|v| (v.dist.clone(), p.def().to_si));
            let (hd, sd) = (find(ParamKey::bump_height_nm), find(ParamKey::bump_sigma_um));
            let sigma_max = sd.as_ref().map_or(s.bump_sigma, |(d, si)| d.support().1 * si);
            let reach = BUMP_REACH_SIGMAS * sigma_max;
            let sl = &s.params.slider;
            let lo = -sl.l.max(sl.d_t) - reach;
            let hi = s.params.velocity * st.duration + sl.d_l + reach;
            let (h0, s0) = (s.bump_height, s.bump_sigma);
            sample_bumps(
                &mut stream(st.seed, "disk.bumps", index),
                s.bumps_per_m,
                lo,
                hi,
                |r| hd.as_ref().map_or(h0, |(d, si)| d.sample(r) * si),
                |r| sd.as_ref().map_or(s0, |(d, si)| d.sample(r) * si),
                &mut bumps,
            );
        }
        DiskProfile { tones, bumps }
    }
}
