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
                        "{bar:40.cyan/blue} {pos}/{len} runs  {per_sec}  ETA {eta}  {elapsed}",
                    )
                    .expect("valid template"),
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
                        let rate = d as f64 / start.elapsed().as_secs_f64();
                        eprintln!(
                            "cfp-mc: {d}/{total} runs ({:.1} %), {rate:.0} runs/s",
                            100.0 * d as f64 / total.max(1) as f64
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
