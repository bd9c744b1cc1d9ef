//! The instruction-count workload of the single-thread kernel (issue 16):
//! 16 runs of each target scenario (paper and yield, as in `kernel.rs`),
//! two batches of 8 lanes, 1,250 steps each, on the calling thread; and the
//! yield scenario over 50 µs with `integrator = "adaptive"` (`adaptive`,
//! Dormand–Prince); and the corrected physics at κ 10 over 50 µs, whose runs
//! take the Rosenbrock–W method (`rosenbrock`: 8 runs, from rest, four of
//! them into contact, whose penalty no linearisation holds).
//!
//! `.ci/instructions` runs it under valgrind's callgrind, counting only
//! inside [`workload`], and fails on more than 5 % above the stored
//! baseline (`benches/instructions.txt`). Instruction counts do not depend
//! on the machine's load, so a regression shows even when wall time is
//! noisy. `cargo bench` / `cargo test --benches` run both scenarios once.

mod common;

use cfp_mc::integrate::Numerics;
use cfp_mc::study::{parse_study, PreparedRun, Sampler};

fn spec(name: &str) -> String {
    match name {
        "paper" => common::paper_spec(16),
        "adaptive" => common::yield_spec(16, 0.05).replace("integrator = \"rk4\"", "integrator = \"adaptive\""),
        "rosenbrock" => common::fast_observer_spec(8, 0.05),
        _ => common::yield_spec(16, 0.0125),
    }
}

/// The counted work: the kernel over `runs` with their methods and step bounds
/// `bounds`, 8 lanes at a time.
#[inline(never)]
fn workload(runs: &mut [PreparedRun], bounds: &[cfp_mc::integrate::lanes::StepMethod], num: &Numerics) -> usize {
    runs.chunks_mut(8)
        .zip(bounds.chunks(8))
        .map(|(chunk, b)| common::simulate_chunk_bounded::<8>(chunk, b, num).len())
        .sum()
}

fn main() {
    const SCENARIOS: [&str; 4] = ["paper", "yield", "adaptive", "rosenbrock"];
    let asked: Vec<String> = std::env::args().skip(1).filter(|a| SCENARIOS.contains(&a.as_str())).collect();
    let names = if asked.is_empty() { SCENARIOS.map(String::from).to_vec() } else { asked };
    for name in names {
        let study = parse_study(&spec(&name), &name).expect("valid spec");
        let sampler = Sampler::new(&study).expect("designed");
        let mut runs: Vec<PreparedRun> = (0..study.runs()).map(|i| sampler.prepare(i, true).expect("run")).collect();
        let bounds = common::step_methods(&runs);
        let done = workload(&mut runs, &bounds, &study.numerics());
        println!("{name}: {done} runs × {} steps", study.steps());
    }
}
