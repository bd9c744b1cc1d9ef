//! Progress while a study runs: an indicatif bar on a terminal, a log line
//! every 10 s otherwise, nothing when quiet.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// A progress bar on a terminal, plain log lines otherwise.
    Auto,
    /// Nothing.
    Quiet,
}

/// Ticks progress while `work` runs: an indicatif bar on a terminal, a log
/// line every 10 s otherwise, nothing when quiet.
pub(super) fn with_progress<T>(total: u64, mode: Progress, done: Arc<AtomicU64>, work: impl FnOnce() -> T) -> T {
    if mode == Progress::Quiet {
        return work();
    }
    let stop = Arc::new(AtomicBool::new(false));
    let ticker = {
        let (stop, done) = (stop.clone(), done.clone());
        std::thread::spawn(move || {
            let start = Instant::now();
            if std::io::stderr().is_terminal() {
                let bar = indicatif::ProgressBar::new(total);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{bar:40.cyan/blue} {pos}/{len} runs  {rate}  elapsed {elapsed}  ETA {eta}",
                    )
                    .expect("valid template")
                    .with_key(
                        "rate",
                        |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                            let _ = write!(w, "{}", rate_text(s.per_sec()));
                        },
                    ),
                );
                while !stop.load(Ordering::Relaxed) {
                    bar.set_position(done.load(Ordering::Relaxed));
                    std::thread::sleep(Duration::from_millis(100));
                }
                bar.set_position(done.load(Ordering::Relaxed));
                bar.finish();
            } else {
                let mut last = Instant::now();
                while !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(100));
                    if last.elapsed() >= Duration::from_secs(10) {
                        last = Instant::now();
                        let d = done.load(Ordering::Relaxed);
                        let elapsed = start.elapsed().as_secs_f64();
                        eprintln!(
                            "cfp-mc: {d}/{total} runs ({:.1} %), {}, elapsed {elapsed:.0} s",
                            100.0 * d as f64 / total.max(1) as f64,
                            rate_text(d as f64 / elapsed)
                        );
                    }
                }
            }
        })
    };
    let out = work();
    stop.store(true, Ordering::Relaxed);
    let _ = ticker.join();
    out
}

/// A run rate with digits that mean something: `470 runs/s`, `12.3 runs/s`,
/// `0.84 runs/s`.
fn rate_text(per_sec: f64) -> String {
    let digits = if per_sec >= 100.0 {
        0
    } else if per_sec >= 10.0 {
        1
    } else {
        2
    };
    format!("{per_sec:.digits$} runs/s")
}

#[cfg(test)]
mod tests {
    #[test]
    fn rates_have_sensible_digits() {
        assert_eq!(super::rate_text(470.2349), "470 runs/s");
        assert_eq!(super::rate_text(12.345), "12.3 runs/s");
        assert_eq!(super::rate_text(0.8412), "0.84 runs/s");
    }
}
