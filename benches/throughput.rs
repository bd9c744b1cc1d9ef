//! The README's performance table: each scenario's runs per second with RK4
//! at 10 ns and with the default integrator, side by side in one run of the
//! `cfp-mc` binary (every run of a scenario from the same file but for the
//! integrator), with the date and the machine it was measured on.
//!
//! `cargo bench --bench throughput` prints the table; `-- --write` also puts
//! it into `README.md` between its markers (`tests/it/prose.rs` checks the
//! block's form and its ratios). `-- RUNS` sets the runs per scenario
//! (default 1,000; 1 ms each). `cargo test --benches` runs a few runs per
//! scenario as a check and writes nothing.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use cfp_mc::integrate::isa::Isa;

/// The README block's markers (`tests/it/prose.rs` reads the same).
const BEGIN: &str = "<!-- generated: performance (cargo bench --bench throughput -- --write) -->";
const END: &str = "<!-- end: performance -->";

/// A scenario: its name in the table, the shipped spec and the lines added
/// to its `[controller]` section (a design other than the shipped one).
struct Scenario {
    name: &'static str,
    spec: &'static str,
    design: &'static str,
}

const SCENARIOS: [Scenario; 4] = [
    Scenario { name: "yield-baseline (paper physics, shipped design)", spec: "yield-baseline", design: "" },
    Scenario {
        name: "yield-baseline at optimize's design (κ 10, λ = η = 30 kHz)",
        spec: "yield-baseline",
        design: "observer_kappa = 10\nlambda_khz = 30\neta_khz = 30\n",
    },
    Scenario { name: "yield-physical (corrected physics, shipped design)", spec: "yield-physical", design: "" },
    Scenario {
        name: "yield-physical at optimize's design (κ 10, λ = η = 30 kHz)",
        spec: "yield-physical",
        design: "observer_kappa = 10\nlambda_khz = 30\neta_khz = 30\n",
    },
];

/// `spec` with `runs` runs, no traces, the `design` lines in `[controller]`
/// and, for RK4, `dt_ns = 10` (a study that sets `dt_ns` alone runs RK4).
fn variant(spec: &str, runs: u64, design: &str, rk4: bool) -> String {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("specs").join(format!("{spec}.toml")))
            .expect("a shipped spec");
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with("runs = ") {
            out.push_str(&format!("runs = {runs}\n"));
            continue;
        }
        if line.starts_with("trace_runs") {
            out.push_str("trace_runs = []\n");
            continue;
        }
        out.push_str(line);
        out.push('\n');
        if line == "[controller]" {
            out.push_str(design);
        }
        if rk4 && line.starts_with("settle_ms") {
            out.push_str("dt_ns = 10.0\n");
        }
    }
    out
}

/// Wall time (s) of `cfp-mc run` on `text`, written into `dir`.
fn time_run(text: &str, dir: &Path, tag: &str) -> f64 {
    let file = dir.join(format!("{tag}.toml"));
    std::fs::write(&file, text).expect("write the spec");
    let out = dir.join(tag);
    let t0 = Instant::now();
    let status = Command::new(env!("CARGO_BIN_EXE_cfp-mc"))
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .arg("--force")
        .arg("--quiet")
        .status()
        .expect("run cfp-mc");
    let secs = t0.elapsed().as_secs_f64();
    assert!(status.success(), "cfp-mc run {} failed", file.display());
    secs
}

/// The CPU's model name, the kernel level the runs took (`CFP_MC_ISA` or
/// the best this CPU runs) and the threads they used.
fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "an unknown CPU".to_string());
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let level = Isa::from_env().map_or("an unknown level", |i| i.name());
    format!("{cpu} (kernel {level}), {threads} threads")
}

/// Today's date (UTC), as `date` prints it.
fn today() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "an unknown date".to_string())
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` does not, and
    // then a few runs check that the scenarios run, and nothing is written.
    let all: Vec<String> = std::env::args().skip(1).collect();
    let bench = all.iter().any(|a| a == "--bench");
    let write = bench && all.iter().any(|a| a == "--write");
    let runs: u64 = all.iter().find_map(|a| a.parse().ok()).unwrap_or(if bench { 1000 } else { 8 });
    let dir: PathBuf = std::env::temp_dir().join(format!("cfp-mc-throughput-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    let mut rows = String::new();
    for (i, s) in SCENARIOS.iter().enumerate() {
        let rk4 = time_run(&variant(s.spec, runs, s.design, true), &dir, &format!("s{i}-rk4"));
        let def = time_run(&variant(s.spec, runs, s.design, false), &dir, &format!("s{i}-default"));
        let (a, b) = (runs as f64 / rk4, runs as f64 / def);
        let row = format!("| {} | {runs} | {a:.0} | {b:.0} | {:.2} |\n", s.name, b / a);
        eprint!("{row}");
        rows.push_str(&row);
    }
    let _ = std::fs::remove_dir_all(&dir);
    let table = format!(
        "{BEGIN}\n| scenario | runs | RK4 at 10 ns, runs/s | default, runs/s | ratio |\n|---|---|---|---|---|\n{rows}\n\
         Measured on {} with {}, 1 ms per run, one after the other in one session.\n{END}",
        today(),
        machine()
    );
    println!("{table}");
    if write {
        let readme = Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
        let text = std::fs::read_to_string(&readme).expect("README.md");
        let (Some(a), Some(b)) = (text.find(BEGIN), text.find(END)) else {
            panic!("README.md has no performance block ({BEGIN} … {END})");
        };
        let new = format!("{}{table}{}", &text[..a], &text[b + END.len()..]);
        std::fs::write(&readme, new).expect("write README.md");
        eprintln!("wrote the table into {}", readme.display());
    }
}
