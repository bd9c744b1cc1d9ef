//! Runs to statistics on the lane kernel, the one production integrator:
//! batches of prepared runs in parallel (rayon over batches, rows back in run
//! order), and traced runs as a batch of one with a step observer.

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::RunError;
use crate::integrate::lanes::{simulate_batch, Lane, LaneWidth};
use crate::integrate::{margin, Numerics, StepObserver, TraceRecorder, TraceRow};
use crate::stats::RunStats;
use crate::store::Exposure;
use crate::store::RunRow;
use crate::study::{PreparedRun, Sampler};

/// The lane kernel of `width` on prepared `runs` (at most `width`), with
/// `observer` at every step start; statistics in run order, each with its
/// run's stability margin (docs/model.md §12) and own RK4 check (docs/model.md §9). Each run
/// starts where `num` says (docs/model.md §14): at the equilibrium its margin
/// linearises about, or from rest.
pub fn simulate_runs<O: StepObserver>(
    runs: &mut [PreparedRun],
    width: LaneWidth,
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    // Adaptive steps have no fixed step to be unstable at (step 0).
    let dt = num.fixed_step().unwrap_or(0.0);
    let margins: Vec<_> = runs.iter().map(|r| margin(&r.model)).collect();
    let stability: Vec<_> = margins.iter().map(|m| m.stability(dt, num.start)).collect();
    let mut lanes: Vec<Lane> =
        runs.iter_mut().zip(&margins).map(|(r, m)| Lane::with_margin(&r.model, &mut r.noise, num, m)).collect();
    // The lanes of a kernel batch share their sampled loop (a sample instant
    // is one step for all): runs of sweep points with other loops go in
    // batches of their own. Lanes stay in order.
    let mut stats = Vec::with_capacity(lanes.len());
    let mut rest: &mut [Lane] = &mut lanes;
    while !rest.is_empty() {
        let same = rest.iter().take_while(|l| l.model.digital_loop == rest[0].model.digital_loop).count();
        let (group, tail) = rest.split_at_mut(same);
        stats.extend(simulate_batch(group, width, num, observer));
        rest = tail;
    }
    stats
        .into_iter()
        .zip(&stability)
        .zip(runs.iter())
        .map(|((s, m), r)| if r.design_failed.is_some() { s.design_failed() } else { s.with_stability(m) })
        .collect()
}

/// Runs in one batch of the adaptive kernel, whose lanes take the next run
/// when theirs ends (docs/model.md §9), for `runs` runs on `lanes` lanes and
/// `threads` threads. Two losses pull apart: a batch's lanes idle while its
/// last runs finish (a fraction of a run's time per lane and batch), and a
/// thread idles while another finishes its last batch (a fraction of a
/// batch's time). With `M = runs / (threads · lanes)` runs per lane and
/// thread in `b` batches, they go as `b / M` and `1 / b`, so `⌈√M⌉` batches
/// per thread, at most 16 (enough for the progress display, and for
/// work-stealing to even out runs of unequal length), of at least one run
/// per lane and at most 256. Measured in benches/README.md ("Small
/// studies"). The rows do not depend on it.
pub fn refill_batch(runs: usize, lanes: usize, threads: usize) -> usize {
    let lanes = lanes.max(1);
    let per_thread = runs.div_ceil(threads.max(1) * lanes);
    let batches = ((per_thread as f64).sqrt().ceil() as usize).clamp(1, 16);
    per_thread.div_ceil(batches).clamp(1, 256) * lanes
}

/// Prepare run `id` of `sampler` (`closed_loop = false`: its open-loop twin).
pub fn prepare(sampler: &Sampler, id: u64, closed_loop: bool) -> Result<PreparedRun, RunError> {
    sampler.prepare(id, closed_loop).map_err(|source| RunError::Design { run_id: id, source })
}

/// Simulate runs `ids` of `sampler` in batches of `width`, in parallel; rows in
/// id order. `done` counts finished runs for the progress display.
pub fn simulate_ids(
    sampler: &Sampler,
    ids: &[u64],
    width: LaneWidth,
    done: &AtomicU64,
) -> Result<Vec<RunRow>, RunError> {
    let indices: Vec<usize> = (0..ids.len()).collect();
    simulate_with(sampler, &indices, |i| prepare(sampler, ids[i], true), width, done)
}

/// Simulate the runs `prepare(i)` for each of `indices`, in batches of
/// `width`, in parallel; rows in the order of `indices`.
pub fn simulate_with(
    sampler: &Sampler,
    indices: &[usize],
    prepare: impl Fn(usize) -> Result<PreparedRun, RunError> + Sync,
    width: LaneWidth,
    done: &AtomicU64,
) -> Result<Vec<RunRow>, RunError> {
    let st = sampler.study();
    let num = st.numerics();
    let batch = match num.fixed_step() {
        Some(_) => width.lanes(),
        None => refill_batch(indices.len(), width.lanes(), rayon::current_num_threads()),
    };
    let batches: Vec<Result<Vec<RunRow>, RunError>> = indices
        .par_chunks(batch)
        .map(|chunk| {
            let mut closed: Vec<PreparedRun> = chunk.iter().map(|&i| prepare(i)).collect::<Result<_, _>>()?;
            // The open-loop twin is the same prepared run with the controller
            // removed (as `Sampler::prepare(id, false)` gives), cloned before
            // the closed run consumes its noise stream.
            let mut twins: Option<Vec<PreparedRun>> = st.open_loop_baseline().then(|| {
                closed
                    .iter()
                    .cloned()
                    .map(|mut r| {
                        // No controller, no controller loop (as `prepare(id, false)`).
                        r.model.controller = None;
                        r.model.digital_loop = None;
                        r
                    })
                    .collect()
            });
            let run = |runs: &mut Vec<PreparedRun>| simulate_runs(runs, width, &num, &mut crate::integrate::NoTrace);
            let stats = run(&mut closed);
            let open = twins.as_mut().map(run);
            done.fetch_add(chunk.len() as u64, Ordering::Relaxed);
            Ok(closed
                .into_iter()
                .zip(stats)
                .enumerate()
                .map(|(i, (r, s))| RunRow {
                    id: r.id,
                    exposure: exposure(&r, &num),
                    inputs: r.inputs,
                    stats: s,
                    open: open.as_ref().map(|o| o[i]),
                    rare: None,
                    sobol: r.sobol,
                })
                .collect())
        })
        .collect();
    let mut rows = Vec::with_capacity(indices.len());
    for b in batches {
        rows.extend(b?);
    }
    Ok(rows)
}

/// What run `r` meets over its statistics window (from step `settle_step` to
/// the last step start).
pub fn exposure(r: &PreparedRun, num: &Numerics) -> Exposure {
    let from = num.settle_step as f64 * num.dt * r.model.pads.velocity;
    let to = num.steps as f64 * num.dt * r.model.pads.velocity;
    let disk = &r.model.disk;
    Exposure {
        bumps_met: disk.bumps_under_tip(&r.model.pads, from, to),
        track_mm: (to - from) * 1e3,
        bump_max_nm: disk.tallest_bump_under_tip(&r.model.pads, from, to) * 1e9,
    }
}

/// One traced run: its statistics (equal to its row's, bit for bit) and every
/// `decimate`-th step start, from the lane kernel with a step observer.
#[derive(Clone, Debug)]
pub struct TracedRun {
    /// The run as prepared (its inputs, model and noise stream at the start).
    pub run: PreparedRun,
    /// Its statistics.
    pub stats: RunStats,
    /// Its time series.
    pub rows: Vec<TraceRow>,
}

/// Trace run `id` of `sampler` (`closed_loop = false`: its open-loop twin).
pub fn trace_run(sampler: &Sampler, id: u64, closed_loop: bool, decimate: u64) -> Result<TracedRun, RunError> {
    trace_prepared(sampler, prepare(sampler, id, closed_loop)?, decimate)
}

/// Trace the prepared `run` of `sampler`'s study.
pub fn trace_prepared(sampler: &Sampler, run: PreparedRun, decimate: u64) -> Result<TracedRun, RunError> {
    let mut runs = [run.clone()];
    let mut rec = TraceRecorder::new(1, decimate);
    let stats = simulate_runs(&mut runs, LaneWidth::W1, &sampler.study().numerics(), &mut rec)[0];
    let rows = rec.rows.pop().unwrap_or_default();
    Ok(TracedRun { run, stats, rows })
}

#[cfg(test)]
mod tests {
    use super::refill_batch;

    #[test]
    fn refill_batches_are_whole_lanes_within_their_bounds() {
        for runs in [1, 7, 8, 100, 256, 500, 1000, 10_000, 1_000_000] {
            for lanes in [1, 4, 8, 16] {
                for threads in [1, 2, 64] {
                    let b = refill_batch(runs, lanes, threads);
                    assert_eq!(b % lanes, 0, "{runs} {lanes} {threads}");
                    assert!((lanes..=256 * lanes).contains(&b), "{runs} {lanes} {threads}: {b}");
                }
            }
        }
    }

    #[test]
    fn refill_batches_balance_the_lanes_tail_against_the_threads() {
        // 10,000 runs on 8 lanes and 2 threads: 625 runs per lane and thread,
        // 16 batches per thread (the cap) of 40 runs per lane.
        assert_eq!(refill_batch(10_000, 8, 2), 320);
        // 500 runs (an optimize candidate): 32 per lane and thread, 6 batches of 6.
        assert_eq!(refill_batch(500, 8, 2), 48);
        // 256 runs: 16 per lane and thread, 4 batches of 4 (not 16 of 1,
        // where every batch waits for its slowest run).
        assert_eq!(refill_batch(256, 8, 2), 32);
        // Fewer runs than lanes: one run per lane.
        assert_eq!(refill_batch(5, 8, 2), 8);
    }
}
