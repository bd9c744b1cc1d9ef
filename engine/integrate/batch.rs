//! The batched kernel: `W` runs advance together in structure-of-arrays lanes
//! (SPEC §9 per lane). State and stage derivatives are `[[f64; W]; 12]`;
//! each stage evaluates the same right-hand side lane by lane, and updates are
//! selected by an `active` mask, so a lane that diverges is frozen while its
//! neighbours continue untouched. Nothing is allocated inside the step loop.
//!
//! The per-lane physics is the one of [`RunModel::rhs`], so the batch gives the
//! same statistics as the single-run path ([`super::single::simulate`]); the
//! tests check that they are bit-identical.

use super::system::{Aux, Numerics, RunModel, GAP_LIMITS};
use crate::model::plant::DiskInput;
use crate::stats::{RunStats, Sample, StatsAccumulator};
use crate::study::sample::SensorNoise;

/// Default lane width: 8 f64 fill one AVX-512 register.
pub const DEFAULT_LANES: usize = 8;

/// One lane's inputs: its dynamics and its noise stream.
pub struct Lane<'a> {
    /// The run's dynamics.
    pub model: &'a RunModel,
    /// The run's sensor noise.
    pub noise: &'a mut SensorNoise,
}

type Soa<const W: usize> = [[f64; W]; 12];

/// Simulate up to `W` runs together; returns their statistics in lane order.
/// Fewer than `W` lanes are padded with masked copies of the first lane.
pub fn simulate_batch<const W: usize>(lanes: &mut [Lane<'_>], num: &Numerics) -> Vec<RunStats> {
    let n = lanes.len();
    assert!(n > 0 && n <= W, "1..={W} lanes, got {n}");
    let model: [&RunModel; W] = std::array::from_fn(|l| lanes[l.min(n - 1)].model);
    let dt = num.dt;
    let mut x: Soa<W> = [[0.0; W]; 12];
    let mut k: [Soa<W>; 4] = [[[0.0; W]; 12]; 4];
    let mut stage: Soa<W> = [[0.0; W]; 12];
    let mut aux = [Aux { h: 0.0, v: 0.0, saturated: false, obs_err: 0.0, f_sr: 0.0 }; W];
    let mut active: [bool; W] = std::array::from_fn(|l| l < n);
    let mut acc = [StatsAccumulator::default(); W];
    let mut diverged_at: [Option<f64>; W] = [None; W];
    let mut noise = [0.0; W];
    let disk_at = |t: f64| -> [DiskInput; W] { std::array::from_fn(|l| model[l].disk_at(t)) };
    let mut d0 = disk_at(0.0);
    let eval = |xs: &Soa<W>, d: &[DiskInput; W], w: &[f64; W], out: &mut Soa<W>, aux: &mut [Aux; W]| {
        for l in 0..W {
            let xl: [f64; 12] = std::array::from_fn(|i| xs[i][l]);
            let (f, a) = model[l].rhs(&xl, &d[l], w[l]);
            for i in 0..12 {
                out[i][l] = f[i];
            }
            aux[l] = a;
        }
    };
    for step in 0..=num.steps {
        let t = step as f64 * dt;
        for l in 0..n {
            noise[l] = if active[l] { lanes[l].noise.next_sample() } else { 0.0 };
        }
        eval(&x, &d0, &noise, &mut k[0], &mut aux);
        for l in 0..n {
            let finite = (0..12).all(|i| x[i][l].is_finite());
            let h = aux[l].h;
            if active[l] && !(finite && h >= GAP_LIMITS.0 && h <= GAP_LIMITS.1) {
                active[l] = false;
                diverged_at[l] = Some(t);
            }
        }
        if step == num.steps || !active.iter().any(|&a| a) {
            break;
        }
        if step >= num.settle_step {
            for l in 0..n {
                if active[l] {
                    let a = &aux[l];
                    acc[l].add(&Sample {
                        fhm: a.h - model[l].fh0_design,
                        h: a.h,
                        penetration: model[l].plant.contact.h_contact - a.h,
                        v: a.v,
                        saturated: a.saturated,
                        obs_err: a.obs_err,
                    });
                }
            }
        }
        let dh = disk_at(t + 0.5 * dt);
        let d1 = disk_at(t + dt);
        for (s, (c, d)) in [(1usize, (0.5 * dt, &dh)), (2, (0.5 * dt, &dh)), (3, (dt, &d1))] {
            for i in 0..12 {
                for l in 0..W {
                    stage[i][l] = x[i][l] + c * k[s - 1][i][l];
                }
            }
            let (done, rest) = k.split_at_mut(s);
            let _ = done;
            eval(&stage, d, &noise, &mut rest[0], &mut aux);
        }
        for i in 0..12 {
            for l in 0..W {
                let next = x[i][l] + dt / 6.0 * (k[0][i][l] + 2.0 * k[1][i][l] + 2.0 * k[2][i][l] + k[3][i][l]);
                x[i][l] = if active[l] { next } else { x[i][l] };
            }
        }
        d0 = d1;
    }
    (0..n)
        .map(|l| acc[l].finish(dt, model[l].fh0_design, model[l].controller.is_some(), diverged_at[l]))
        .collect()
}
