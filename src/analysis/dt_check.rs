//! Time-step self-check of the full-order Newmark integration: the same run
//! at Δt and at Δt/2, sampled at the same instants over a check window at
//! the end of the run, and per output the change of the fluctuating part
//! (signal minus its mean over the window) from the Δt run to the Δt/2 run:
//! in the band below a split frequency, in the band above it, and at each
//! shaft's 1x line and each mesh line.
//!
//! Average-acceleration Newmark is second order: a run at step h errs by
//! about C·h² where the error is smooth in h (the asymptotic range), so the
//! change c = x(Δt/2) − x(Δt) ≈ −¾CΔt², and by Richardson the Δt run errs
//! by ≈ 4/3·|c| and the Δt/2 run by ≈ 1/3·|c|. That holds below the split
//! (default 1.5 × the highest mesh frequency); above it sit the undamped
//! high modes, whose ωΔt is not small and whose free vibration never
//! converges, so the change there is reported without an estimate.
//!
//! Band powers: each record is mean-removed, multiplied by a periodic Hann
//! window and transformed (rustfft); a band's mean square is its share of
//! Σ|X_k|² by Parseval over Σw². The window keeps a strong line's leakage
//! (sidelobes −31 dB, falling 18 dB/octave) out of the other band; without
//! it the record's end discontinuity would spread a 1/f tail across the
//! split. Lines are read as a Hann-windowed DFT at each line's exact
//! frequency (not the nearest bin), amplitude-correct (2|Σwxe^{−iωt}|/Σw).

use super::spectrum::Window;
use super::time_response::{SimOptions, TimeResponse};
use crate::assembly::Assembly;
use rustfft::{num_complex::Complex, FftPlanner};
use serde::Serialize;
use std::f64::consts::PI;
use std::fmt;
use std::sync::Arc;

/// Richardson factor for the Δt run's error: |error(Δt)| ≈ this × |change|.
pub const RICHARDSON_DT: f64 = 4.0 / 3.0;
/// Richardson factor for the Δt/2 run's error: |error(Δt/2)| ≈ this × |change|.
pub const RICHARDSON_HALF: f64 = 1.0 / 3.0;
/// A WARNING line is written for an output whose band below the split
/// changes by more than this (relative).
pub const WARNING_CHANGE: f64 = 0.01;
/// Default split: this × the highest mesh frequency.
pub const SPLIT_PER_MESH: f64 = 1.5;
/// The check window must hold at least this many periods of the slowest line.
pub const MIN_PERIODS: f64 = 2.0;
/// Fewest samples of Δt a check window may hold.
pub const MIN_SAMPLES: usize = 16;
/// A line weaker than this fraction of the output's strongest listed line
/// is marked weak: its relative change is mostly leakage and noise.
pub const WEAK_LINE: f64 = 0.01;

/// What the check is asked for.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DtCheckOptions {
    /// Length of the check window at the end of the run [s]; `None`: the
    /// whole stored window (`keep_last`, at most `t_end`).
    pub window_s: Option<f64>,
    /// Split between the two bands [Hz]; `None`: [`SPLIT_PER_MESH`] × the
    /// highest mesh frequency at the run's speed.
    pub split_hz: Option<f64>,
}

/// Why a check cannot be made; each names the value at fault.
#[derive(Debug, Clone, PartialEq)]
pub enum DtCheckError {
    /// The window is not finite and positive [s].
    WindowNotPositive(f64),
    /// The window is longer than the stored window of the run [s].
    WindowTooLong { window_s: f64, stored_s: f64 },
    /// The window holds fewer than [`MIN_PERIODS`] periods of the slowest line.
    WindowTooShort { window_s: f64, line: String, frequency_hz: f64 },
    /// The window holds fewer than [`MIN_SAMPLES`] samples of Δt.
    TooFewSamples { window_s: f64, samples: usize },
    /// The split is not finite and positive [Hz].
    SplitNotPositive(f64),
    /// The split is at or above the Nyquist frequency 1/(2Δt): no band above.
    SplitAboveNyquist { split_hz: f64, nyquist_hz: f64 },
    /// No mesh line at the run's speed to place the default split.
    NoDefaultSplit { speed_rad_s: f64 },
    /// A given Δt response does not match the options.
    Mismatch(String),
    /// One of the two runs failed.
    Simulation(String),
}

impl fmt::Display for DtCheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DtCheckError::WindowNotPositive(w) => write!(f, "the check window {w} s must be finite and > 0"),
            DtCheckError::WindowTooLong { window_s, stored_s } => {
                write!(f, "the check window {window_s} s is longer than the run's stored window {stored_s} s")
            }
            DtCheckError::WindowTooShort { window_s, line, frequency_hz } => write!(
                f,
                "the check window {window_s} s is shorter than {MIN_PERIODS} periods ({:.4} s) of the slowest line, {line} at {frequency_hz:.3} Hz",
                MIN_PERIODS / frequency_hz
            ),
            DtCheckError::TooFewSamples { window_s, samples } => {
                write!(f, "the check window {window_s} s holds {samples} samples of the time step; at least {MIN_SAMPLES} are needed")
            }
            DtCheckError::SplitNotPositive(s) => write!(f, "the split frequency {s} Hz must be finite and > 0"),
            DtCheckError::SplitAboveNyquist { split_hz, nyquist_hz } => write!(
                f,
                "the split frequency {split_hz} Hz is at or above the Nyquist frequency {} Hz of the time step: no band above it",
                // 0.5/1e-5 is 49999.99999999999 in binary: shown to 1e-6 Hz.
                (nyquist_hz * 1e6).round() / 1e6
            ),
            DtCheckError::NoDefaultSplit { speed_rad_s } => write!(
                f,
                "at input speed {speed_rad_s} rad/s the model has no mesh line to place the default split ({SPLIT_PER_MESH} × the highest mesh frequency): state a split frequency"
            ),
            DtCheckError::Mismatch(s) => write!(f, "the given Δt response does not match the options: {s}"),
            DtCheckError::Simulation(s) => write!(f, "{s}"),
        }
    }
}

impl std::error::Error for DtCheckError {}

/// What a line is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LineKind {
    /// A shaft's rotation frequency.
    OneX,
    /// A gear mesh's (or a planetary stage's) tooth-pass frequency.
    Mesh,
    /// A planetary carrier's planet-pass frequency.
    PlanetPass,
}

/// A line the check reads.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckLine {
    /// As [`Assembly::reference_lines`] names it: `1x input`, `mesh`, ….
    pub name: String,
    pub kind: LineKind,
    pub frequency_hz: f64,
}

/// One output's change at one line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineChange {
    pub line: String,
    pub frequency_hz: f64,
    /// Amplitude in the Δt/2 run [output's unit].
    pub amplitude: f64,
    /// (A(Δt/2) − A(Δt)) / A(Δt/2), signed: > 0 when the amplitude grows as the step halves.
    pub amplitude_change: f64,
    /// |X(Δt/2) − X(Δt)| / |X(Δt/2)| of the complex line values: amplitude and phase.
    pub phasor_change: f64,
    /// Below [`WEAK_LINE`] of the output's strongest listed line.
    pub weak: bool,
}

/// One output's change from Δt to Δt/2.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutputCheck {
    /// CSV column name (with its unit suffix).
    pub name: String,
    /// SI unit of the output: m, rad, N, N·m.
    pub unit: String,
    /// RMS of the Δt/2 run's fluctuating part below the split [unit].
    pub rms_below: f64,
    /// RMS of the Δt/2 run's fluctuating part above the split [unit].
    pub rms_above: f64,
    /// RMS of the change (Δt/2 run − Δt run) below the split / `rms_below`.
    pub change_below: f64,
    /// RMS of the change above the split / `rms_above`.
    pub change_above: f64,
    pub lines: Vec<LineChange>,
}

impl OutputCheck {
    /// Richardson estimate of the Δt run's relative error below the split,
    /// [`RICHARDSON_DT`] × `change_below` (second order, asymptotic range).
    pub fn error_below_dt(&self) -> f64 {
        RICHARDSON_DT * self.change_below
    }
    /// Richardson estimate of the Δt/2 run's relative error below the split.
    pub fn error_below_half(&self) -> f64 {
        RICHARDSON_HALF * self.change_below
    }
    /// Whether the band below changes by more than [`WARNING_CHANGE`].
    pub fn flagged(&self) -> bool {
        self.change_below > WARNING_CHANGE
    }
}

/// The check's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DtCheck {
    /// The checked step [s]; the other run used half of it.
    pub dt_s: f64,
    /// Check window: its length as asked for (`samples` whole steps of Δt),
    /// its first and last sample time [s].
    pub window_s: f64,
    pub window_start_s: f64,
    pub window_end_s: f64,
    pub samples: usize,
    /// Split between the bands [Hz], and whether it was stated (else the default).
    pub split_hz: f64,
    pub split_stated: bool,
    /// Highest mesh frequency at the run's speed [Hz] (0 without a mesh).
    pub highest_mesh_hz: f64,
    /// Input speed the lines are computed at [rad/s].
    pub speed_rad_s: f64,
    pub lines: Vec<CheckLine>,
    pub outputs: Vec<OutputCheck>,
}

/// The resolved window and split of a check (validated before any run).
#[derive(Debug, Clone, PartialEq)]
pub struct DtCheckPlan {
    /// Samples of Δt in the window (its length rounded to whole steps).
    pub samples: usize,
    /// The window as asked for [s].
    pub window_s: f64,
    pub split_hz: f64,
    pub split_stated: bool,
    pub highest_mesh_hz: f64,
    pub lines: Vec<CheckLine>,
}

impl Assembly {
    /// The lines the check reads at input speed `speed` [rad/s]: the same
    /// as [`Assembly::reference_lines`] (each shaft's 1x, each mesh's tooth
    /// pass, each planetary stage's mesh and planet pass), with their kind.
    pub fn dt_check_lines(&self, speed: f64) -> Vec<CheckLine> {
        let hz = |order: f64| order.abs() * speed.abs() / (2.0 * PI);
        let mut out: Vec<CheckLine> = self
            .model
            .shafts
            .iter()
            .zip(&self.topology.speed_ratio)
            .map(|(s, eta)| CheckLine { name: format!("1x {}", s.name), kind: LineKind::OneX, frequency_hz: hz(*eta) })
            .collect();
        for m in &self.meshes {
            let eta = self.topology.eta_of_node(m.driver_node);
            let name = if self.meshes.len() == 1 { "mesh".to_string() } else { format!("mesh n{}-n{}", m.driver_node, m.driven_node) };
            out.push(CheckLine { name, kind: LineKind::Mesh, frequency_hz: hz(eta * m.geometry.z1 as f64) });
        }
        for st in &self.stages {
            out.push(CheckLine { name: format!("mesh {}", st.name), kind: LineKind::Mesh, frequency_hz: st.mesh_frequency_hz(speed) });
            out.push(CheckLine {
                name: format!("planet pass {}", st.name),
                kind: LineKind::PlanetPass,
                frequency_hz: hz(st.n_planets() as f64 * st.eta_carrier),
            });
        }
        out
    }

    /// Resolves and validates the check of a run with `opts`: the window
    /// (default the stored window; at most it, at least [`MIN_PERIODS`]
    /// periods of the slowest line and [`MIN_SAMPLES`] samples) and the
    /// split (default [`SPLIT_PER_MESH`] × the highest mesh frequency;
    /// below the Nyquist frequency of Δt). Lines at 0 Hz (a shaft at rest)
    /// are left out.
    pub fn dt_check_plan(&self, opts: &SimOptions, check: &DtCheckOptions) -> Result<DtCheckPlan, DtCheckError> {
        let dt = opts.dt;
        if !(dt.is_finite() && dt > 0.0 && opts.t_end.is_finite() && opts.t_end >= dt && opts.keep_last > 0.0) {
            return Err(DtCheckError::Mismatch(format!(
                "time step {dt} s, end time {} s and stored window {} s describe no run",
                opts.t_end, opts.keep_last
            )));
        }
        let steps = (opts.t_end / dt).round() as usize;
        let stored = ((opts.keep_last.min(opts.t_end) / dt).round() as usize).min(steps);
        // As given (not stored × Δt), so a message repeats the user's number.
        let stored_s = opts.keep_last.min(opts.t_end);
        let window = match check.window_s {
            None => stored_s,
            Some(w) if !(w.is_finite() && w > 0.0) => return Err(DtCheckError::WindowNotPositive(w)),
            Some(w) if w > stored_s * (1.0 + 1e-9) => return Err(DtCheckError::WindowTooLong { window_s: w, stored_s }),
            Some(w) => w,
        };
        let samples = ((window / dt).round() as usize).min(stored);
        if samples < MIN_SAMPLES {
            return Err(DtCheckError::TooFewSamples { window_s: window, samples });
        }
        let lines: Vec<CheckLine> = self.dt_check_lines(opts.op.speed_rad_s).into_iter().filter(|l| l.frequency_hz > 0.0).collect();
        if let Some(slow) = lines.iter().min_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz)) {
            if (samples as f64 * dt) * slow.frequency_hz < MIN_PERIODS * (1.0 - 1e-9) {
                return Err(DtCheckError::WindowTooShort { window_s: window, line: slow.name.clone(), frequency_hz: slow.frequency_hz });
            }
        }
        let highest_mesh_hz = lines.iter().filter(|l| l.kind == LineKind::Mesh).map(|l| l.frequency_hz).fold(0.0, f64::max);
        let split_hz = match check.split_hz {
            Some(s) if !(s.is_finite() && s > 0.0) => return Err(DtCheckError::SplitNotPositive(s)),
            Some(s) => s,
            None if highest_mesh_hz > 0.0 => SPLIT_PER_MESH * highest_mesh_hz,
            None => return Err(DtCheckError::NoDefaultSplit { speed_rad_s: opts.op.speed_rad_s }),
        };
        let nyquist_hz = 0.5 / dt;
        if split_hz >= nyquist_hz {
            return Err(DtCheckError::SplitAboveNyquist { split_hz, nyquist_hz });
        }
        Ok(DtCheckPlan { samples, window_s: window, split_hz, split_stated: check.split_hz.is_some(), highest_mesh_hz, lines })
    }

    /// Runs `opts` at Δt and at Δt/2 and compares them ([`Assembly::dt_check_with`]);
    /// `progress` sees the fraction of the two runs' steps done.
    pub fn dt_check(
        self: &Arc<Self>,
        opts: &SimOptions,
        check: &DtCheckOptions,
        mut progress: impl FnMut(f64),
    ) -> Result<DtCheck, DtCheckError> {
        let plan = self.dt_check_plan(opts, check)?;
        let coarse = self.simulate(&check_options(opts, opts.dt, plan.samples), |f| progress(f / 3.0)).map_err(DtCheckError::Simulation)?;
        self.dt_check_planned(opts, &plan, &coarse, |f| progress((1.0 + 2.0 * f) / 3.0))
    }

    /// The check against `coarse`, the response of `opts` itself (the run
    /// the user already has: only the Δt/2 run is made). Its stored
    /// window must hold the check window. `progress` sees the fraction of
    /// the Δt/2 run done.
    pub fn dt_check_with(
        self: &Arc<Self>,
        opts: &SimOptions,
        check: &DtCheckOptions,
        coarse: &TimeResponse,
        progress: impl FnMut(f64),
    ) -> Result<DtCheck, DtCheckError> {
        let plan = self.dt_check_plan(opts, check)?;
        self.dt_check_planned(opts, &plan, coarse, progress)
    }

    fn dt_check_planned(
        self: &Arc<Self>,
        opts: &SimOptions,
        plan: &DtCheckPlan,
        coarse: &TimeResponse,
        progress: impl FnMut(f64),
    ) -> Result<DtCheck, DtCheckError> {
        let dt = opts.dt;
        let n = plan.samples;
        if coarse.dt != dt || coarse.len() < n || coarse.probes != opts.probes {
            return Err(DtCheckError::Mismatch(format!(
                "a response of step {} s with {} samples and {} probes, the check needs step {dt} s, {n} samples and {} probes",
                coarse.dt,
                coarse.len(),
                coarse.probes.len(),
                opts.probes.len()
            )));
        }
        let fine = self.simulate(&check_options(opts, dt / 2.0, 2 * n), progress).map_err(DtCheckError::Simulation)?;
        // The Δt sample at t is the Δt/2 sample at the same t: located by
        // time, not assumed, so a response stored otherwise is refused.
        let first = coarse.len() - n;
        let t_start = coarse.time(first);
        let j0 = ((t_start - fine.t0) / fine.dt).round();
        // Both runs end at the same time: the last samples coincide too.
        if !(j0 >= 0.0) || (fine.t0 + j0 * fine.dt - t_start).abs() > 1e-6 * dt || j0 as usize + 2 * (n - 1) + 1 != fine.len() {
            return Err(DtCheckError::Mismatch(format!(
                "the Δt samples from t = {t_start} s do not fall on the Δt/2 run's (from t = {} s, {} samples)",
                fine.t0,
                fine.len()
            )));
        }
        let j0 = j0 as usize;
        let a = columns(coarse);
        let b = columns(&fine);
        let mut outputs = Vec::with_capacity(a.len());
        let mut fft = Fft::new(n);
        for ((name, x), (_, y)) in a.iter().zip(&b) {
            let x = &x[first..first + n];
            let y: Vec<f64> = (0..n).map(|i| y[j0 + 2 * i]).collect();
            outputs.push(compare_output(name, x, &y, dt, plan.split_hz, &plan.lines, &mut fft));
        }
        Ok(DtCheck {
            dt_s: dt,
            window_s: plan.window_s,
            window_start_s: t_start,
            window_end_s: coarse.time(first + n - 1),
            samples: n,
            split_hz: plan.split_hz,
            split_stated: plan.split_stated,
            highest_mesh_hz: plan.highest_mesh_hz,
            speed_rad_s: opts.op.speed_rad_s,
            lines: plan.lines.clone(),
            outputs,
        })
    }
}

/// `opts` at step `dt`, ending where the Δt run ends (a whole number of
/// Δt steps, so both runs end at the same time) and storing `keep` samples.
fn check_options(opts: &SimOptions, dt: f64, keep: usize) -> SimOptions {
    let steps = (opts.t_end / opts.dt).round();
    SimOptions { dt, t_end: steps * opts.dt, keep_last: keep as f64 * dt, ..opts.clone() }
}

/// Every output column of a response, named as its CSV column: the probes,
/// the first mesh's force, the shaft torques and each contact mesh's force
/// (the applied torques are inputs and the contact states integers: left out).
pub(crate) fn columns(r: &TimeResponse) -> Vec<(String, &[f64])> {
    let mut out: Vec<(String, &[f64])> = r.probes.iter().zip(&r.values).map(|(p, v)| (p.column(), v.as_slice())).collect();
    if !r.mesh_force.is_empty() {
        out.push(("mesh_force_n".into(), &r.mesh_force));
    }
    for (name, v) in &r.torques {
        out.push((name.clone(), v));
    }
    for c in &r.contacts {
        out.push((format!("{}_force_n", c.name), &c.force_n));
    }
    out
}

/// SI unit of a column from its name's suffix.
fn unit_of(name: &str) -> &'static str {
    if name.ends_with("_n_m") {
        "N·m"
    } else if name.ends_with("_rad") {
        "rad"
    } else if name.ends_with("_n") {
        "N"
    } else if name.ends_with("_m") {
        "m"
    } else {
        "-"
    }
}

/// A planned forward FFT of one length with its Hann window.
struct Fft {
    plan: Arc<dyn rustfft::Fft<f64>>,
    window: Vec<f64>,
    buf: Vec<Complex<f64>>,
}

impl Fft {
    fn new(n: usize) -> Fft {
        Fft { plan: FftPlanner::new().plan_fft_forward(n), window: Window::Hann.coefficients(n), buf: vec![Complex::new(0.0, 0.0); n] }
    }

    /// Mean squares of mean-removed `x` below and above `split_hz`:
    /// Hann-weighted, Σ_band |X_k|² / (N Σw²) (Parseval), each frequency
    /// counted at ±f.
    fn band_mean_squares(&mut self, x: &[f64], dt: f64, split_hz: f64) -> (f64, f64) {
        let n = x.len();
        let mean = x.iter().sum::<f64>() / n as f64;
        for ((b, v), w) in self.buf.iter_mut().zip(x).zip(&self.window) {
            *b = Complex::new((v - mean) * w, 0.0);
        }
        self.plan.process(&mut self.buf);
        let df = 1.0 / (n as f64 * dt);
        let (mut lo, mut hi) = (0.0, 0.0);
        for (k, b) in self.buf.iter().enumerate() {
            let f = k.min(n - k) as f64 * df;
            if f < split_hz {
                lo += b.norm_sqr();
            } else {
                hi += b.norm_sqr();
            }
        }
        let scale = n as f64 * self.window.iter().map(|w| w * w).sum::<f64>();
        (lo / scale, hi / scale)
    }
}

/// Hann-windowed DFT of mean-removed `x` at `f` [Hz], amplitude-correct:
/// a sinusoid a·cos(2πft + φ) reads a·e^{iφ}.
pub fn line_phasor(x: &[f64], dt: f64, f: f64) -> Complex<f64> {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let w = Window::Hann.coefficients(n);
    let mut acc = Complex::new(0.0, 0.0);
    // The rotation e^{−iωΔt} applied step by step, renormalised every
    // 1024 samples so its rounding does not grow over a long record.
    let step = Complex::from_polar(1.0, -2.0 * PI * f * dt);
    let mut rot = Complex::new(1.0, 0.0);
    for (k, (v, wk)) in x.iter().zip(&w).enumerate() {
        if k % 1024 == 0 {
            rot = Complex::from_polar(1.0, -2.0 * PI * f * dt * k as f64);
        }
        acc += rot * ((v - mean) * wk);
        rot *= step;
    }
    acc * (2.0 / w.iter().sum::<f64>())
}

/// RMS of mean-removed `x` (sampled every `dt` seconds) below and above
/// `split_hz` [unit of x], Hann-weighted as the check's bands.
pub fn band_rms(x: &[f64], dt: f64, split_hz: f64) -> (f64, f64) {
    if x.len() < 2 {
        return (0.0, 0.0);
    }
    let (lo, hi) = Fft::new(x.len()).band_mean_squares(x, dt, split_hz);
    (lo.sqrt(), hi.sqrt())
}

/// The check of one output from two records sampled at the same instants
/// `dt` apart: `x` from the run at Δt, `y` from the run at Δt/2 (any pair
/// of records of one output, e.g. a co-simulation's, compares the same way).
pub fn compare_records(name: &str, x: &[f64], y: &[f64], dt: f64, split_hz: f64, lines: &[CheckLine]) -> OutputCheck {
    let n = x.len().min(y.len());
    if n < 2 {
        // Nothing fluctuates in fewer than two samples: no change to report.
        let lines = lines
            .iter()
            .map(|l| LineChange {
                line: l.name.clone(),
                frequency_hz: l.frequency_hz,
                amplitude: 0.0,
                amplitude_change: 0.0,
                phasor_change: 0.0,
                weak: true,
            })
            .collect();
        return OutputCheck {
            name: name.into(),
            unit: unit_of(name).into(),
            rms_below: 0.0,
            rms_above: 0.0,
            change_below: 0.0,
            change_above: 0.0,
            lines,
        };
    }
    compare_output(name, &x[..n], &y[..n], dt, split_hz, lines, &mut Fft::new(n))
}

/// The change of one output from `x` (Δt) to `y` (Δt/2), sampled at the
/// same instants `dt` apart.
fn compare_output(name: &str, x: &[f64], y: &[f64], dt: f64, split_hz: f64, lines: &[CheckLine], fft: &mut Fft) -> OutputCheck {
    let d: Vec<f64> = y.iter().zip(x).map(|(b, a)| b - a).collect();
    let (y_lo, y_hi) = fft.band_mean_squares(y, dt, split_hz);
    let (d_lo, d_hi) = fft.band_mean_squares(&d, dt, split_hz);
    let mut lc: Vec<LineChange> = lines
        .iter()
        .map(|l| {
            let (px, py) = (line_phasor(x, dt, l.frequency_hz), line_phasor(y, dt, l.frequency_hz));
            let a = py.norm();
            LineChange {
                line: l.name.clone(),
                frequency_hz: l.frequency_hz,
                amplitude: a,
                amplitude_change: ratio(a - px.norm(), a),
                phasor_change: ratio((py - px).norm(), a),
                weak: false,
            }
        })
        .collect();
    let strongest = lc.iter().map(|l| l.amplitude).fold(0.0, f64::max);
    for l in &mut lc {
        l.weak = !(l.amplitude >= WEAK_LINE * strongest && l.amplitude > 0.0);
    }
    OutputCheck {
        name: name.to_string(),
        unit: unit_of(name).to_string(),
        rms_below: y_lo.sqrt(),
        rms_above: y_hi.sqrt(),
        change_below: ratio(d_lo.sqrt(), y_lo.sqrt()),
        change_above: ratio(d_hi.sqrt(), y_hi.sqrt()),
        lines: lc,
    }
}

/// num/den; 0 when both are 0 (an output that does not move, in both runs).
fn ratio(num: f64, den: f64) -> f64 {
    if num == 0.0 {
        0.0
    } else {
        num / den
    }
}

/// A percentage with two decimals, `inf` for a change of a signal that was zero.
fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.2}", 100.0 * x)
    } else {
        "inf".into()
    }
}

impl DtCheck {
    /// The outputs whose band below the split changes by more than [`WARNING_CHANGE`].
    pub fn flagged(&self) -> impl Iterator<Item = &OutputCheck> {
        self.outputs.iter().filter(|o| o.flagged())
    }

    /// One `WARNING:` line per flagged output.
    pub fn warnings(&self) -> Vec<String> {
        self.flagged()
            .map(|o| {
                format!(
                    "WARNING: {} below {:.1} Hz changes by {} % from Δt = {} s to Δt/2 (more than {} %); estimated error of the Δt run {} %: a smaller time step resolves it",
                    o.name,
                    self.split_hz,
                    pct(o.change_below),
                    self.dt_s,
                    100.0 * WARNING_CHANGE,
                    pct(o.error_below_dt())
                )
            })
            .collect()
    }

    /// The report as Markdown: what was compared, the band table, the line
    /// table, and the WARNING lines.
    pub fn markdown(&self) -> String {
        let split = if self.split_stated {
            format!("{:.3} Hz (stated)", self.split_hz)
        } else {
            format!("{:.3} Hz ({SPLIT_PER_MESH} × the highest mesh frequency, {:.3} Hz)", self.split_hz, self.highest_mesh_hz)
        };
        let mut s = format!(
            "Time-step check over the last {} s of the run (t = {:.6} to {:.6} s, {} samples): the run at Δt = {} s against the same run at Δt/2 = {} s, sampled at the same instants. Per output, the fluctuating part (signal minus its mean over the window), Hann-windowed, split at {split}: rms_below/rms_above are the Δt/2 run's RMS in each band (in the output's unit), change_below/change_above the RMS of (Δt/2 run − Δt run) in that band over that RMS. Richardson for a second-order scheme in its asymptotic range: error of the Δt run ≈ {:.4} × the change, of the Δt/2 run ≈ {:.4} × it (error_dt_below_est). Above the split the undamped high modes need not converge: no estimate there.\n\n",
            self.window_s,
            self.window_start_s,
            self.window_end_s,
            self.samples,
            self.dt_s,
            self.dt_s / 2.0,
            RICHARDSON_DT,
            RICHARDSON_HALF
        );
        s += "| output | unit | rms_below_unit | change_below_% | error_dt_below_est_% | rms_above_unit | change_above_% |\n|---|---|---|---|---|---|---|\n";
        for o in &self.outputs {
            s += &format!(
                "| {} | {} | {:.4e} | {} | {} | {:.4e} | {} |\n",
                o.name,
                o.unit,
                o.rms_below,
                pct(o.change_below),
                pct(o.error_below_dt()),
                o.rms_above,
                pct(o.change_above)
            );
        }
        if !self.lines.is_empty() {
            s += &format!(
                "\nLines at {} rad/s (Hann-windowed DFT at the line's exact frequency X, over the same window): amplitude_unit is the Δt/2 run's |X| in the output's unit; amplitude_change_% = (|X(Δt/2)| − |X(Δt)|) / |X(Δt/2)|, signed; phasor_change_% = |X(Δt/2) − X(Δt)| / |X(Δt/2)|, amplitude and phase (a line on a lightly damped mode turns in phase at nearly the same amplitude); the Δt run's error ≈ {:.4} × either. `weak`: below {} % of the output's strongest line here, its change is mostly leakage.\n\n",
                self.speed_rad_s,
                RICHARDSON_DT,
                100.0 * WEAK_LINE
            );
            let mut head = String::from("| output | unit |");
            for l in &self.lines {
                head += &format!(" {0} {1:.3} Hz amplitude_unit | {0} amplitude_change_% | {0} phasor_change_% |", l.name, l.frequency_hz);
            }
            s += &format!("{head}\n|---|---|{}\n", "---|---|---|".repeat(self.lines.len()));
            for o in &self.outputs {
                s += &format!("| {} | {} |", o.name, o.unit);
                for l in &o.lines {
                    let weak = if l.weak { " (weak)" } else { "" };
                    let signed = if l.amplitude_change.is_finite() { format!("{:+.2}", 100.0 * l.amplitude_change) } else { "inf".into() };
                    s += &format!(" {:.4e} | {signed}{weak} | {}{weak} |", l.amplitude, pct(l.phasor_change));
                }
                s += "\n";
            }
        }
        let warnings = self.warnings();
        if warnings.is_empty() {
            s += &format!("\nNo output's band below the split changes by more than {} %.\n", 100.0 * WARNING_CHANGE);
        } else {
            s += "\n";
            for w in warnings {
                s += &w;
                s += "\n";
            }
        }
        s
    }
}
