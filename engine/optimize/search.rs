//! The search: CMA-ES (the `cmaes` crate) over the unit box of the design
//! keys, minimising a fitness, each candidate evaluated once.
//!
//! - **Coordinates.** Each key's `[lo, hi]` is mapped to `[0, 1]`. CMA-ES
//!   samples in the plane; a sample outside the box is mirrored back into it
//!   (reflection at each face), so no penalty is needed and the box's faces
//!   can be reached. Coordinates are rounded to [`RESOLUTION`] of the range:
//!   a design is never specified finer, and a repeated design (the search
//!   converging, or mirrored onto a face twice) costs no runs.
//! - **Plateaus.** On common random numbers the yield is piecewise constant
//!   in the design. CMA-ES ranks candidates and adapts its step size from
//!   the evolution path, so a plateau neither stalls it at once nor misleads
//!   it; the fitness also carries a tie-breaker below one run's worth of
//!   yield (`candidate.rs`).
//! - **Stopping.** Before the budget: when CMA-ES itself stops (its step
//!   size below the resolution, no change of the fitness, a flat history),
//!   or when CMA-ES searches locally ([`LOCAL_STEP`]), the best candidate
//!   has not changed for [`PATIENCE`] generations and the judge cannot tell
//!   it from the runner-up (its paired advantage is inside its 95 %
//!   interval): what is left to find is below what the runs resolve.
//! - **Refinement.** A fifth of the candidates ([`REFINE_SHARE`]) is kept
//!   back from CMA-ES, which can stall on a plateau or stop short of a
//!   face of the box. With them a compass search polls the best's
//!   neighbours one key at a time, `±step` of its range, clamped to the
//!   box, so that at a bound it searches along that face; it moves to the
//!   first better one and halves the step when none is better, down to
//!   the resolution.
//! - **Where it starts.** Generation 0 is the start, the box's corners (up
//!   to [`MAX_FACTORIAL_KEYS`] keys) and one population of an
//!   Owen-scrambled Sobol design of the box; CMA-ES begins at the best.
//! - **Determinism.** The generator is seeded from the study's seed, and
//!   candidates are evaluated in the order CMA-ES samples them, so the same
//!   study gives the same candidates on any thread count and after resume.

use std::cell::RefCell;
use std::rc::Rc;

use cmaes::{CMAESOptions, DVector, TerminationReason};

/// Unit-box coordinates are rounded to this fraction of each key's range.
pub const RESOLUTION: f64 = 1e-3;

/// Up to this many keys, generation 0 holds the box's corners (2^k of them).
pub const MAX_FACTORIAL_KEYS: usize = 3;

/// Generations without a better candidate before an indistinct best stops the search.
pub const PATIENCE: usize = 2;

/// The step size below which CMA-ES searches locally (**chosen**: a
/// twentieth of each range). Only then may an indistinct best stop the
/// search: on a plateau far from the optimum every candidate ties, and that
/// says nothing about the optimum.
pub const LOCAL_STEP: f64 = 0.05;

/// The share of the candidates kept back from CMA-ES for the local
/// refinement around its best (**chosen**: a fifth; measured on the 8 × 8
/// grid test, `tests/it/optimize.rs`).
pub const REFINE_SHARE: f64 = 0.2;

/// The refinement's first step, a fraction of each range (**chosen**: an
/// eighth, the spacing of an 8-point grid).
pub const REFINE_STEP: f64 = 0.125;

/// The initial step size of CMA-ES in the unit box (**chosen**: a third of
/// each range, the usual advice for a box).
pub const INITIAL_STEP: f64 = 0.3;

/// Why the search stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stopped {
    /// The next generation would have spent more than the budget.
    Budget,
    /// CMA-ES converged (its own termination test).
    Converged,
    /// The search was local, the best unchanged for [`PATIENCE`] generations
    /// and indistinct from the runner-up.
    Indistinct,
}

impl Stopped {
    /// As written in `optimize.json`.
    pub fn name(self) -> &'static str {
        match self {
            Stopped::Budget => "budget",
            Stopped::Converged => "converged",
            Stopped::Indistinct => "indistinct",
        }
    }
}

/// One evaluated candidate.
#[derive(Clone, Debug)]
pub struct Trial<T> {
    /// Its coordinates in the unit box.
    pub unit: Vec<f64>,
    /// The generation that sampled it (0: the start).
    pub generation: usize,
    /// Lower is better.
    pub fitness: f64,
    /// What the evaluation found.
    pub result: T,
}

/// What to search.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The start, in the unit box.
    pub start: Vec<f64>,
    /// Candidates per generation.
    pub population: usize,
    /// Most candidates to evaluate, the start included.
    pub max_candidates: usize,
    /// Seed of CMA-ES's generator.
    pub seed: u64,
}

/// The outcome: every candidate in evaluation order, and why it stopped.
#[derive(Clone, Debug)]
pub struct Outcome<T> {
    /// Every candidate, in evaluation order.
    pub trials: Vec<Trial<T>>,
    /// Why the search stopped.
    pub stopped: Stopped,
}

impl<T> Outcome<T> {
    /// The index of the best trial (lowest fitness; the earliest on ties).
    pub fn best(&self) -> usize {
        best_two(&self.trials).0
    }
}

/// The best and runner-up trials (the runner-up is the best itself when there is one trial).
fn best_two<T>(trials: &[Trial<T>]) -> (usize, usize) {
    let mut order: Vec<usize> = (0..trials.len()).collect();
    order.sort_by(|&a, &b| trials[a].fitness.total_cmp(&trials[b].fitness).then(a.cmp(&b)));
    (order[0], *order.get(1).unwrap_or(&order[0]))
}

/// `x` mirrored into `[0, 1]` and rounded to [`RESOLUTION`].
pub fn into_box(x: f64) -> f64 {
    let m = x.rem_euclid(2.0);
    let u = if m > 1.0 { 2.0 - m } else { m };
    ((u / RESOLUTION).round() * RESOLUTION).clamp(0.0, 1.0)
}

struct Shared<T, E> {
    trials: Vec<Trial<T>>,
    generation: usize,
    error: Option<E>,
    full: bool,
}

/// Minimise: evaluate the start, then generations of CMA-ES, until a stop
/// rule holds. `evaluate(unit, generation)` gives a candidate's fitness and
/// result; `indistinct(best, runner_up)` whether the judge cannot tell them
/// apart. An error from `evaluate` stops the search and is returned.
pub fn minimise<T: Clone, E>(
    problem: &Problem,
    evaluate: impl FnMut(&[f64], usize) -> Result<(f64, T), E>,
    indistinct: impl Fn(&Trial<T>, &Trial<T>) -> bool,
) -> Result<Outcome<T>, E> {
    let evaluate = Rc::new(RefCell::new(evaluate));
    let shared: Rc<RefCell<Shared<T, E>>> =
        Rc::new(RefCell::new(Shared { trials: Vec::new(), generation: 0, error: None, full: false }));
    let start: Vec<f64> = problem.start.iter().map(|&x| into_box(x)).collect();
    // Generation 0: the start, the box's corners (up to 3 keys: a two-level
    // factorial), then a space-filling design of the box (an Owen-scrambled
    // Sobol sequence, one population's worth), so that CMA-ES begins from
    // the best of them, not only from where the file stands: an optimum at
    // a bound of the box (the fastest observer allowed) is then found, not
    // walked to.
    let mut first: Vec<Vec<f64>> = vec![start.clone()];
    if start.len() <= MAX_FACTORIAL_KEYS {
        for c in 0..1usize << start.len() {
            let corner: Vec<f64> = (0..start.len()).map(|d| ((c >> d) & 1) as f64).collect();
            if !first.contains(&corner) && first.len() < problem.max_candidates / 2 {
                first.push(corner);
            }
        }
    }
    for i in 0..problem.population.min((problem.max_candidates / 2).saturating_sub(first.len())) {
        let u: Vec<f64> = (0..start.len())
            .map(|d| into_box(sobol_burley::sample(i as u32, d as u32, problem.seed as u32) as f64))
            .collect();
        if !first.contains(&u) {
            first.push(u);
        }
    }
    for u in first {
        let (fitness, result) = (evaluate.borrow_mut())(&u, 0)?;
        shared.borrow_mut().trials.push(Trial { unit: u, generation: 0, fitness, result });
    }
    let mean = shared.borrow().trials[best_two(&shared.borrow().trials).0].unit.clone();
    // What CMA-ES may spend: the rest is the refinement's.
    let reserve = (problem.max_candidates as f64 * REFINE_SHARE).floor() as usize;
    let cma_max = problem.max_candidates - reserve;
    let objective = {
        let (shared, evaluate) = (shared.clone(), evaluate.clone());
        let max = cma_max;
        move |x: &DVector<f64>| -> f64 {
            let unit: Vec<f64> = x.iter().map(|&v| into_box(v)).collect();
            let mut s = shared.borrow_mut();
            if s.error.is_some() || s.full {
                return f64::MAX;
            }
            if let Some(t) = s.trials.iter().find(|t| t.unit == unit) {
                return t.fitness;
            }
            if s.trials.len() >= max {
                s.full = true;
                return f64::MAX;
            }
            let generation = s.generation;
            drop(s);
            let outcome = (evaluate.borrow_mut())(&unit, generation);
            let mut s = shared.borrow_mut();
            match outcome {
                Ok((fitness, result)) => {
                    s.trials.push(Trial { unit, generation, fitness, result });
                    fitness
                }
                Err(e) => {
                    s.error = Some(e);
                    f64::MAX
                }
            }
        }
    };
    let mut cmaes = CMAESOptions::new(mean, INITIAL_STEP)
        .population_size(problem.population)
        .seed(problem.seed)
        .tol_x(RESOLUTION / 2.0)
        .build(objective)
        .expect("valid CMA-ES options: population ≥ 2, finite start");
    let mut unchanged = 0usize;
    let mut best_before = best_two(&shared.borrow().trials).0;
    let stopped = loop {
        // A generation must fit whole in what is left of the budget.
        if shared.borrow().trials.len() + problem.population > cma_max {
            break Stopped::Budget;
        }
        shared.borrow_mut().generation += 1;
        let reasons = cmaes.next();
        let mut s = shared.borrow_mut();
        if let Some(e) = s.error.take() {
            return Err(e);
        }
        if s.full {
            break Stopped::Budget;
        }
        if let Some(data) = reasons {
            let budget = data.reasons.iter().any(|r| matches!(r, TerminationReason::MaxFunctionEvals));
            break if budget { Stopped::Budget } else { Stopped::Converged };
        }
        let (best, runner_up) = best_two(&s.trials);
        unchanged = if best == best_before { unchanged + 1 } else { 0 };
        best_before = best;
        let local = cmaes.sigma() < LOCAL_STEP;
        if local && unchanged >= PATIENCE && best != runner_up && indistinct(&s.trials[best], &s.trials[runner_up]) {
            break Stopped::Indistinct;
        }
    };
    drop(cmaes);
    let generation = shared.borrow().generation + 1;
    let mut s = Rc::try_unwrap(shared).ok().expect("CMA-ES is gone").into_inner();
    let mut evaluate = Rc::try_unwrap(evaluate).ok().expect("CMA-ES is gone").into_inner();
    refine(&mut s.trials, problem.max_candidates, generation, &mut evaluate)?;
    Ok(Outcome { trials: s.trials, stopped })
}

/// The compass search around the best of `trials` (module docs), adding
/// its candidates to `trials` (generation `generation`) until the step is
/// below the resolution or `trials` holds `max`.
fn refine<T: Clone, E>(
    trials: &mut Vec<Trial<T>>,
    max: usize,
    generation: usize,
    evaluate: &mut impl FnMut(&[f64], usize) -> Result<(f64, T), E>,
) -> Result<(), E> {
    let mut step = REFINE_STEP;
    while step >= 2.0 * RESOLUTION {
        let best = best_two(trials).0;
        let (centre, f0) = (trials[best].unit.clone(), trials[best].fitness);
        let mut moved = false;
        'poll: for d in 0..centre.len() {
            for sign in [1.0, -1.0] {
                let mut u = centre.clone();
                u[d] = into_box((u[d] + sign * step).clamp(0.0, 1.0));
                if u == centre {
                    continue;
                }
                let fitness = match trials.iter().find(|t| t.unit == u) {
                    Some(t) => t.fitness,
                    None => {
                        if trials.len() >= max {
                            return Ok(());
                        }
                        let (fitness, result) = evaluate(&u, generation)?;
                        trials.push(Trial { unit: u, generation, fitness, result });
                        fitness
                    }
                };
                if fitness < f0 {
                    moved = true;
                    break 'poll;
                }
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A SplitMix hash of `(seed, x)`: a reproducible "noise" of a design.
    fn noise(seed: u64, unit: &[f64]) -> f64 {
        let mut z = seed;
        for &x in unit {
            z ^= (x / RESOLUTION).round() as u64;
            z = z.wrapping_add(0x9e3779b97f4a7c15);
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
            z ^= z >> 31;
        }
        (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    fn problem(seed: u64) -> Problem {
        Problem { start: vec![0.1, 0.9], population: 6, max_candidates: 300, seed }
    }

    #[test]
    fn a_noisy_quadratic_is_minimised_near_its_centre() {
        // f = |u - c|² + 0.002 ξ: the noise is that of a yield on 2,000 sliders.
        let c = [0.62, 0.35];
        for seed in 0..5 {
            let out = minimise(
                &problem(seed),
                |u: &[f64], _| -> Result<(f64, ()), ()> {
                    let d2: f64 = u.iter().zip(c).map(|(x, c)| (x - c).powi(2)).sum();
                    Ok((d2 + 0.002 * noise(seed, u), ()))
                },
                |_, _| false,
            )
            .unwrap();
            let best = &out.trials[out.best()].unit;
            let d = ((best[0] - c[0]).powi(2) + (best[1] - c[1]).powi(2)).sqrt();
            assert!(d < 0.06, "seed {seed}: best {best:?} is {d:.3} from the centre ({:?})", out.stopped);
            assert!(out.trials.len() <= 300);
        }
    }

    #[test]
    fn a_plateaued_step_is_climbed_to_its_top_step() {
        // A staircase of yields: 0.5 below u₀ = 0.7, then 0.8, and 1.0 in the
        // corner u₀ > 0.7, u₁ < 0.3. Far from the start; flat between steps.
        for seed in 0..5 {
            let out = minimise(
                &problem(seed),
                |u: &[f64], _| -> Result<(f64, ()), ()> {
                    let y = if u[0] <= 0.7 {
                        0.5
                    } else if u[1] >= 0.3 {
                        0.8
                    } else {
                        1.0
                    };
                    Ok((-y, ()))
                },
                |a, b| a.fitness == b.fitness,
            )
            .unwrap();
            let best = &out.trials[out.best()];
            assert_eq!(
                best.fitness,
                -1.0,
                "seed {seed}: best {:?} after {} ({:?})",
                best.unit,
                out.trials.len(),
                out.stopped
            );
        }
    }

    /// The best lies on a face of the box: a staircase in u₀ whose top step
    /// is the bound u₀ = 1, and a smooth optimum in u₁ along that face. The
    /// refinement walks the face to it.
    #[test]
    fn a_best_on_a_bound_is_refined_along_the_face() {
        for seed in 0..5 {
            let out = minimise(
                &Problem { start: vec![0.3, 0.9], population: 6, max_candidates: 80, seed },
                |u: &[f64], _| -> Result<(f64, ()), ()> {
                    Ok((-(8.0 * u[0]).floor() / 8.0 + (u[1] - 0.37).powi(2), ()))
                },
                |a, b| a.fitness == b.fitness,
            )
            .unwrap();
            let best = &out.trials[out.best()].unit;
            assert!(best[0] == 1.0 && (best[1] - 0.37).abs() < 0.02, "seed {seed}: best {best:?} ({:?})", out.stopped);
            assert!(out.trials.len() <= 80);
        }
    }

    #[test]
    fn the_budget_bounds_the_candidates_and_repeats_cost_nothing() {
        let mut evaluated = Vec::new();
        let out = minimise(
            &Problem { start: vec![0.5], population: 4, max_candidates: 9, seed: 3 },
            |u: &[f64], _| -> Result<(f64, ()), ()> {
                evaluated.push(u.to_vec());
                Ok(((u[0] - 0.2).abs(), ()))
            },
            |_, _| false,
        )
        .unwrap();
        assert!(out.trials.len() <= 9);
        assert_eq!(out.stopped, Stopped::Budget);
        let mut unique = evaluated.clone();
        unique.sort_by(|a, b| a[0].total_cmp(&b[0]));
        unique.dedup();
        assert_eq!(unique.len(), evaluated.len(), "a design was evaluated twice");
    }

    #[test]
    fn samples_outside_the_box_are_mirrored_onto_the_grid() {
        assert_eq!(into_box(0.25), 0.25);
        assert_eq!(into_box(-0.25), 0.25);
        assert_eq!(into_box(1.25), 0.75);
        assert_eq!(into_box(2.1), 0.1);
        assert_eq!(into_box(0.12345), 0.123);
    }

    #[test]
    fn the_same_seed_gives_the_same_candidates() {
        let run = || {
            minimise(&problem(7), |u: &[f64], _| -> Result<(f64, ()), ()> { Ok((u[0] * u[1], ())) }, |_, _| false)
                .unwrap()
                .trials
                .iter()
                .map(|t| t.unit.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
    }
}
