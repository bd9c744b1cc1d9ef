//! Per-step observation of the lane kernel: a trace is a lane batch with an
//! observer that receives every step start of every active lane (docs/model.md §10's
//! sampling instants), so traces and rows come from one integrator.

/// One time-series sample for `trace` output, taken at a step start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceRow {
    /// Time (µs).
    pub t_us: f64,
    /// Gap h (nm).
    pub gap_nm: f64,
    /// FHM h - FH0ᵈ (nm).
    pub fhm_nm: f64,
    /// Disk height under the tip (nm).
    pub disk_nm: f64,
    /// Cantilever tip displacement z_m (nm).
    pub zm_nm: f64,
    /// Applied control voltage (V).
    pub v_ctrl_v: f64,
    /// Observer estimate x̂5 (nm).
    pub zhat5_nm: f64,
    /// Short-range force (N).
    pub f_short_n: f64,
}

/// Receives the step starts of a lane batch.
pub trait StepObserver {
    /// Whether rows are wanted at all: the kernel builds none when not.
    const ACTIVE: bool;

    /// Step `step` (0-based, at `t = step·dt`) of lane `lane`, which is active.
    fn observe(&mut self, lane: usize, step: u64, row: &TraceRow);
}

/// No observer: what a production batch of rows runs with.
pub struct NoTrace;

impl StepObserver for NoTrace {
    const ACTIVE: bool = false;

    #[inline(always)]
    fn observe(&mut self, _: usize, _: u64, _: &TraceRow) {}
}

/// Keeps every `decimate`-th step start of each lane.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceRecorder {
    /// Keep steps with `step % decimate == 0` (at least 1).
    pub decimate: u64,
    /// Per lane, its rows in time order.
    pub rows: Vec<Vec<TraceRow>>,
}

impl TraceRecorder {
    /// A recorder for `lanes` lanes keeping every `decimate`-th step.
    pub fn new(lanes: usize, decimate: u64) -> Self {
        TraceRecorder { decimate: decimate.max(1), rows: vec![Vec::new(); lanes] }
    }
}

impl StepObserver for TraceRecorder {
    const ACTIVE: bool = true;

    fn observe(&mut self, lane: usize, step: u64, row: &TraceRow) {
        if step.is_multiple_of(self.decimate) {
            self.rows[lane].push(*row);
        }
    }
}
