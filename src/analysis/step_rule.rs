//! The default internal step from the model (issue 22): the largest round
//! step at which Newmark's error in the band below the time-step check's
//! split (1.5 × the highest mesh frequency) is predicted to stay within a
//! tolerance, from the modes and the forcing lines at an operating point,
//! without a simulation (docs/time_step.md, "The step rule").
//!
//! **Why.** Average-acceleration Newmark is the trapezoidal rule on the
//! state equation: in a steady forced response at ω it gives the exact
//! transfer function at the warped frequency ω' = (2/Δt)·tan(ωΔt/2), i.e.
//! ω raised by δ = tan(x)/x − 1 ≈ (ωΔt)²/12 (x = ωΔt/2), the same relative
//! amount as its period error. The response of mode n (natural frequency
//! ω_n, damping ratio ζ_n) at a line ω then changes by the log-derivative
//! of H_n = 1/(ω_n² − ω² + 2iζ_nω_nω), the sensitivity
//!
//!   S_n(r) = |d ln H_n / d ln ω| = |2r² − 2iζ_n r| / |1 − r² + 2iζ_n r|,  r = ω/ω_n,
//!
//! times δ: the relative error of that line's response is S·δ. On
//! resonance S = 1/ζ (a phase turn at nearly the same amplitude: the
//! amplitude alone changes by at most δ/(2ζ), at the half-power points);
//! far above a mode S → 2 (the mass line), below it S ≈ 2r²/(1 − r²) for
//! ζ ≪ r (the static response barely moves). The rule bounds every line l the check
//! reads below the split (each shaft's 1x, each mesh's and planetary
//! stage's tooth pass, the planet pass) against every mode up to
//! [`MODE_SPAN`] × the split:
//!
//!   Δt ≤ min over (l, n) of √(12 ε / S_n(ω_l/ω_n)) / ω_l
//!
//! and takes the largest step of {1, 2, 2.5, 5} × 10^k below that bound
//! and below the ceiling (at most [`MAX_STEP_S`], at least
//! [`MIN_STEPS_PER_PERIOD`] steps per period of the fastest line), and not
//! below [`MIN_STEP_S`]. The (line, mode) pair that decides is reported,
//! so a caller can say why.
//!
//! What it does not see: how strongly each line is excited (an output
//! dominated by the deciding mode at the deciding line errs by up to S·δ;
//! others less), harmonics of the slower meshes below the split, the
//! sidebands, and the free vibration of a start transient (its phase error
//! grows as δω_n t up to ≈ δ/ζ_n). A mode that sits on no line at this
//! speed is not resolved by the step unless a line moves onto it:
//! [`StepRule::resonant_bound_s`] gives the step that would take.

use super::dt_check::{self, compare_records, CheckLine, LineKind, OutputCheck, SPLIT_PER_MESH};
use super::modal::{ModalOptions, Solver, Whirl};
use super::newmark::Scheme;
use super::time_response::{SimOptions, TimeResponse};
use crate::assembly::{Assembly, OperatingPoint};
use serde::Serialize;
use std::f64::consts::PI;
use std::fmt;
use std::sync::Arc;

/// The tolerance the FMU's default step is chosen for: 1 % RMS error of
/// each output below the split.
pub const DEFAULT_TOLERANCE: f64 = 0.01;
/// The smallest step the rule returns [s] (the FMU's lower `newmark_step` limit).
pub const MIN_STEP_S: f64 = 1e-7;
/// The largest step the rule returns [s].
pub const MAX_STEP_S: f64 = 1e-4;
/// The step resolves the fastest line (the highest mesh frequency) with at
/// least this many steps per period (the check's split, 1.5 × that line,
/// then sits at ≤ 0.15 × Nyquist).
pub const MIN_STEPS_PER_PERIOD: f64 = 20.0;
/// Modes up to this × the split enter the rule: a mode further above a
/// line (r ≤ 1/2) has S ≤ 2r²/(1 − r²) ≤ 2/3 there, below the mass line's
/// 2 that any mode under the line gives.
pub const MODE_SPAN: f64 = 2.0;
/// The round steps: these × 10^k [s] (each divides 1e-3 s and 1e-4 s
/// communication steps below it a whole number of times).
pub const LADDER: [f64; 4] = [1.0, 2.0, 2.5, 5.0];

/// Why the rule cannot give a step.
#[derive(Debug, Clone, PartialEq)]
pub enum StepRuleError {
    /// The tolerance is not finite and in (0, 1].
    Tolerance(f64),
    /// No mesh line at this speed (speed 0, or no mesh): no band to bound.
    NoMeshLine { speed_rad_s: f64 },
    /// The scheme is not valid (ρ∞ outside [0, 1]).
    Scheme(String),
    /// The modal analysis failed.
    Modal(String),
}

impl fmt::Display for StepRuleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepRuleError::Tolerance(t) => write!(f, "step rule: the tolerance {t} must be finite and in (0, 1]"),
            StepRuleError::NoMeshLine { speed_rad_s } => write!(
                f,
                "step rule: at input speed {speed_rad_s} rad/s the model has no mesh line (its band below {SPLIT_PER_MESH} × the highest mesh frequency is empty): state the step"
            ),
            StepRuleError::Scheme(s) => write!(f, "step rule: {s}"),
            StepRuleError::Modal(s) => write!(f, "step rule: modal analysis failed: {s}"),
        }
    }
}

impl std::error::Error for StepRuleError {}

/// Which bound decided the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepLimit {
    /// The accuracy bound (rounded down to the ladder).
    Accuracy,
    /// The ceiling: [`MAX_STEP_S`] or [`MIN_STEPS_PER_PERIOD`] of the fastest line.
    Ceiling,
    /// The floor [`MIN_STEP_S`]: the bound lies below it and the tolerance
    /// is not met (see `predicted_error`).
    Floor,
}

/// A mode as the rule uses it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RuleMode {
    /// As `modal` numbers it at the operating point (1-based, by damped frequency).
    pub number: usize,
    pub natural_frequency_hz: f64,
    pub damped_frequency_hz: f64,
    pub damping_ratio: f64,
    pub whirl: Whirl,
}

/// One line below the split and the mode it is most sensitive to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineSensitivity {
    pub line: CheckLine,
    pub mode: RuleMode,
    /// S of that mode at the line (the largest over the modes).
    pub sensitivity: f64,
    /// The line's own bound √(12ε/S)/ω_l [s] (scaled by the scheme's period-error coefficient).
    pub bound_s: f64,
}

/// The rule's step and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRule {
    /// The step [s]: the largest of [`LADDER`] × 10^k at or below
    /// min(`bound_s`, `ceiling_s`), and at least [`MIN_STEP_S`].
    pub step_s: f64,
    /// The accuracy bound before rounding [s] (the deciding line's).
    pub bound_s: f64,
    /// The ceiling [s]: min([`MAX_STEP_S`], 1/([`MIN_STEPS_PER_PERIOD`] × the fastest line)).
    pub ceiling_s: f64,
    pub limit: StepLimit,
    pub tolerance: f64,
    /// The predicted RMS error below the split at `step_s` (the largest S·δ over the lines, exact warp).
    pub predicted_error: f64,
    pub scheme: Scheme,
    /// The split [Hz]: [`SPLIT_PER_MESH`] × the highest mesh frequency.
    pub split_hz: f64,
    pub speed_rad_s: f64,
    /// The deciding line and mode: `lines[decider]`.
    pub decider: usize,
    /// Every line below the split, in [`Assembly::dt_check_lines`] order.
    pub lines: Vec<LineSensitivity>,
    /// Modes up to [`MODE_SPAN`] × the split that entered the rule.
    pub modes_considered: usize,
    /// The step a line sitting on the worst mode below the split would need
    /// (S = 1/ζ at resonance, min over the modes of √(12εζ_n)/ω_n) [s]: what
    /// a speed moving a line onto that mode asks for. Informational; not
    /// rounded.
    pub resonant_bound_s: f64,
    pub resonant_mode: Option<RuleMode>,
}

impl StepRule {
    /// The deciding line and mode.
    pub fn deciding(&self) -> &LineSensitivity {
        &self.lines[self.decider]
    }

    /// The predicted RMS error below the split at step `dt` [s]: max over
    /// the lines of S · δ(ω_l Δt), δ the scheme's relative frequency warp.
    pub fn predicted_error_at(&self, dt: f64) -> f64 {
        self.lines.iter().map(|l| l.sensitivity * warp(&self.scheme, 2.0 * PI * l.line.frequency_hz * dt)).fold(0.0, f64::max)
    }

    /// One line for a log: the step, the deciding line and mode, the bound
    /// and the predicted error.
    pub fn summary(&self) -> String {
        let d = self.deciding();
        let why = match self.limit {
            StepLimit::Accuracy => "accuracy bound",
            StepLimit::Ceiling => "ceiling",
            StepLimit::Floor => "floor: the tolerance is not met",
        };
        format!(
            "step rule: newmark_step = {:e} s ({why}; bound {:.3e} s, ceiling {:.3e} s) for {} % below {:.1} Hz ({SPLIT_PER_MESH} × the highest mesh frequency) at {} rad/s: decided by the line {} at {:.3} Hz on mode {} ({:.3} Hz, {}, ζ = {:.3e}; sensitivity S = {:.1}); predicted error {:.2} % ({} steps per second)",
            self.step_s,
            self.bound_s,
            self.ceiling_s,
            100.0 * self.tolerance,
            self.split_hz,
            self.speed_rad_s,
            d.line.name,
            d.line.frequency_hz,
            d.mode.number,
            d.mode.natural_frequency_hz,
            d.mode.whirl.as_str(),
            d.mode.damping_ratio,
            d.sensitivity,
            100.0 * self.predicted_error,
            (1.0 / self.step_s).round()
        )
    }
}

/// S of a mode (natural frequency `f_n`, damping ratio `zeta`) at a line
/// `f` [Hz]: |d ln H / d ln ω| of H = 1/(ω_n² − ω² + 2iζω_nω).
pub fn sensitivity(f: f64, f_n: f64, zeta: f64) -> f64 {
    let r = f / f_n;
    let num = (4.0 * r.powi(4) + 4.0 * zeta * zeta * r * r).sqrt();
    let den = ((1.0 - r * r).powi(2) + 4.0 * zeta * zeta * r * r).sqrt();
    num / den
}

/// The scheme's relative period-error coefficient c, δ ≈ c (ωΔt)²:
/// Newmark's 1/12; generalized-α's (11ρ² − 14ρ + 11)/(24(1 + ρ)²).
pub fn period_error_coefficient(scheme: &Scheme) -> f64 {
    let r = scheme.rho_inf();
    (11.0 * r * r - 14.0 * r + 11.0) / (24.0 * (1.0 + r).powi(2))
}

/// The relative frequency warp at Ω = ωΔt: Newmark's exact tan(Ω/2)/(Ω/2) − 1
/// (≈ Ω²/12); for generalized-α that scaled by its period-error coefficient
/// over Newmark's (its numerical damping, which only helps, is left out).
fn warp(scheme: &Scheme, omega_dt: f64) -> f64 {
    let x = 0.5 * omega_dt;
    let newmark = if x.abs() < 1e-4 { x * x / 3.0 } else { x.tan() / x - 1.0 };
    newmark * 12.0 * period_error_coefficient(scheme)
}

/// The largest of [`LADDER`] × 10^k at or below `x` (> 0), as the decimal
/// literal would be written (2.5e-6, not 2.5 × 10⁻⁶ in binary).
pub fn round_step_down(x: f64) -> f64 {
    let mut k = x.log10().floor() as i32;
    loop {
        for &m in LADDER.iter().rev() {
            let v: f64 = format!("{m}e{k}").parse().expect("a decimal literal");
            if v <= x * (1.0 + 1e-12) {
                return v;
            }
        }
        k -= 1;
    }
}

impl Assembly {
    /// The default internal step at `op` for Newmark ([`Assembly::default_time_step_with`]).
    pub fn default_time_step(&self, op: &OperatingPoint, tolerance: f64) -> Result<StepRule, StepRuleError> {
        self.default_time_step_with(op, tolerance, &Scheme::Newmark)
    }

    /// The default internal step at `op` for `scheme`: the step rule of
    /// this module, from the modes at `op` (modal analysis of the
    /// linearised system: journal coefficients at `op`'s speed and load)
    /// and the lines of [`Assembly::dt_check_lines`] at `op`'s speed.
    /// `tolerance` is the RMS error allowed below the split (0.01: 1 %).
    pub fn default_time_step_with(&self, op: &OperatingPoint, tolerance: f64, scheme: &Scheme) -> Result<StepRule, StepRuleError> {
        if !(tolerance.is_finite() && tolerance > 0.0 && tolerance <= 1.0) {
            return Err(StepRuleError::Tolerance(tolerance));
        }
        scheme.validate().map_err(StepRuleError::Scheme)?;
        let speed = op.speed_rad_s;
        let lines: Vec<CheckLine> = self.dt_check_lines(speed).into_iter().filter(|l| l.frequency_hz > 0.0).collect();
        let highest_mesh = lines.iter().filter(|l| l.kind == LineKind::Mesh).map(|l| l.frequency_hz).fold(0.0, f64::max);
        if !(highest_mesh > 0.0 && highest_mesh.is_finite()) {
            return Err(StepRuleError::NoMeshLine { speed_rad_s: speed });
        }
        let split_hz = SPLIT_PER_MESH * highest_mesh;
        let lines: Vec<CheckLine> = lines.into_iter().filter(|l| l.frequency_hz < split_hz).collect();
        let modes = self.modes_up_to(op, MODE_SPAN * split_hz)?;
        let c = period_error_coefficient(scheme);
        let mut out = Vec::with_capacity(lines.len());
        for line in lines {
            // The mode this line is most sensitive to (none: a model with no
            // vibration mode in reach; the mass-line S = 2 stands in).
            let best = modes
                .iter()
                .map(|m| (sensitivity(line.frequency_hz, m.natural_frequency_hz, m.damping_ratio), m))
                .max_by(|a, b| a.0.total_cmp(&b.0));
            let Some((s, m)) = best else { continue };
            let bound_s = (tolerance / (c * s)).sqrt() / (2.0 * PI * line.frequency_hz);
            out.push(LineSensitivity { line, mode: m.clone(), sensitivity: s, bound_s });
        }
        if out.is_empty() {
            return Err(StepRuleError::Modal(format!("no vibration mode below {:.1} Hz at {speed} rad/s", MODE_SPAN * split_hz)));
        }
        let decider = (0..out.len()).min_by(|&a, &b| out[a].bound_s.total_cmp(&out[b].bound_s)).expect("a line");
        let bound_s = out[decider].bound_s;
        let ceiling_s = MAX_STEP_S.min(1.0 / (MIN_STEPS_PER_PERIOD * highest_mesh));
        let (step_s, limit) = if bound_s <= ceiling_s {
            let s = round_step_down(bound_s);
            if s < MIN_STEP_S {
                (MIN_STEP_S, StepLimit::Floor)
            } else {
                (s, StepLimit::Accuracy)
            }
        } else {
            (round_step_down(ceiling_s).max(MIN_STEP_S), StepLimit::Ceiling)
        };
        let resonant = modes
            .iter()
            .filter(|m| m.natural_frequency_hz < split_hz)
            .map(|m| ((tolerance * m.damping_ratio.max(0.0) / c).sqrt() / (2.0 * PI * m.natural_frequency_hz), m))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let mut rule = StepRule {
            step_s,
            bound_s,
            ceiling_s,
            limit,
            tolerance,
            predicted_error: 0.0,
            scheme: *scheme,
            split_hz,
            speed_rad_s: speed,
            decider,
            lines: out,
            modes_considered: modes.len(),
            resonant_bound_s: resonant.map_or(f64::INFINITY, |r| r.0),
            resonant_mode: resonant.map(|r| r.1.clone()),
        };
        rule.predicted_error = rule.predicted_error_at(step_s);
        Ok(rule)
    }

    /// Every vibration mode at `op` with natural frequency up to `limit_hz`
    /// (the Arnoldi solve widened until its highest mode passes the limit
    /// or it holds every DOF).
    fn modes_up_to(&self, op: &OperatingPoint, limit_hz: f64) -> Result<Vec<RuleMode>, StepRuleError> {
        let mut n = 40.min(self.n_dof);
        loop {
            let res = self.modal_at(op, &ModalOptions { n_modes: n, solver: Solver::Arnoldi }).map_err(StepRuleError::Modal)?;
            let top = res.modes.iter().map(|m| m.natural_frequency_hz).fold(0.0, f64::max);
            if top > limit_hz || n >= self.n_dof {
                return Ok(res
                    .modes
                    .iter()
                    .filter(|m| m.natural_frequency_hz <= limit_hz)
                    .map(|m| RuleMode {
                        number: m.number,
                        natural_frequency_hz: m.natural_frequency_hz,
                        damped_frequency_hz: m.damped_frequency_hz,
                        damping_ratio: m.damping_ratio,
                        whirl: m.whirl,
                    })
                    .collect());
            }
            n = (2 * n).min(self.n_dof);
        }
    }

    /// The run of `opts` (at `opts.dt`) against the same run at
    /// `opts.dt / refine`, over the last `window_s` seconds, sampled at the
    /// same instants: per output (every column the time-step check reads)
    /// the change of the fluctuating part below and above `split_hz`
    /// (default [`SPLIT_PER_MESH`] × the highest mesh frequency) and at each
    /// line, as [`OutputCheck`]s whose `change_below` is the RMS of
    /// (fine − coarse) over the fine run's RMS: the coarse run's error
    /// against the fine one (their Richardson fields assume refine = 2 and
    /// do not apply). No window length rule beyond 16 samples: a window
    /// shorter than two periods of the slowest line reads that line poorly.
    pub fn step_convergence(
        self: &Arc<Self>,
        opts: &SimOptions,
        refine: usize,
        window_s: f64,
        split_hz: Option<f64>,
    ) -> Result<StepConvergence, String> {
        let dt = opts.dt;
        if refine < 2 {
            return Err(format!("refine = {refine}: must be at least 2"));
        }
        if !(dt.is_finite() && dt > 0.0 && window_s.is_finite() && window_s > 0.0 && window_s <= opts.t_end * (1.0 + 1e-9)) {
            return Err(format!("time step {dt} s and window {window_s} s (end time {} s) describe no comparison", opts.t_end));
        }
        let n = (window_s / dt).round() as usize;
        if n < dt_check::MIN_SAMPLES {
            return Err(format!("the window {window_s} s holds {n} samples of {dt} s; at least {} are needed", dt_check::MIN_SAMPLES));
        }
        let t_end = (opts.t_end / dt).round() * dt;
        let fine_dt = dt / refine as f64;
        let coarse = self.simulate(&SimOptions { t_end, keep_last: n as f64 * dt, ..opts.clone() }, |_| {})?;
        let fine = self.simulate(&SimOptions { t_end, dt: fine_dt, keep_last: (refine * n) as f64 * fine_dt, ..opts.clone() }, |_| {})?;
        self.compare_responses(&coarse, &fine, n, opts.op.speed_rad_s, split_hz)
    }

    /// The last `samples` samples of `coarse` against `fine`, a response of
    /// the same run at a whole fraction of its step ending at the same time
    /// (its stored window must hold those instants): as
    /// [`Assembly::step_convergence`], with the lines at input speed
    /// `speed` [rad/s].
    pub fn compare_responses(
        &self,
        coarse: &TimeResponse,
        fine: &TimeResponse,
        samples: usize,
        speed: f64,
        split_hz: Option<f64>,
    ) -> Result<StepConvergence, String> {
        let (dt, n) = (coarse.dt, samples);
        let refine = (dt / fine.dt).round();
        if !(refine >= 1.0 && (refine * fine.dt - dt).abs() <= 1e-9 * dt) || coarse.probes != fine.probes {
            return Err(format!(
                "a response of step {} s is not one of step {dt} s refined a whole number of times, with the same outputs",
                fine.dt
            ));
        }
        let refine = refine as usize;
        if n < dt_check::MIN_SAMPLES || n > coarse.len() {
            return Err(format!("{n} samples: at least {} and at most the {} stored", dt_check::MIN_SAMPLES, coarse.len()));
        }
        let lines: Vec<CheckLine> = self.dt_check_lines(speed).into_iter().filter(|l| l.frequency_hz > 0.0).collect();
        let highest_mesh = lines.iter().filter(|l| l.kind == LineKind::Mesh).map(|l| l.frequency_hz).fold(0.0, f64::max);
        let split_hz = match split_hz {
            Some(s) => s,
            None if highest_mesh > 0.0 => SPLIT_PER_MESH * highest_mesh,
            None => return Err(format!("at input speed {speed} rad/s there is no mesh line to place the split: state it")),
        };
        let first = coarse.len() - n;
        let t_start = coarse.time(first);
        let j0 = ((t_start - fine.t0) / fine.dt).round();
        if !(j0 >= 0.0) || (fine.t0 + j0 * fine.dt - t_start).abs() > 1e-6 * dt || j0 as usize + refine * (n - 1) + 1 != fine.len() {
            return Err(format!(
                "the Δt samples from t = {t_start} s do not fall on the Δt/{refine} run's (from t = {} s, {} samples): the runs must end at the same time",
                fine.t0,
                fine.len()
            ));
        }
        let j0 = j0 as usize;
        let (a, b) = (dt_check::columns(coarse), dt_check::columns(fine));
        let outputs = a
            .iter()
            .zip(&b)
            .map(|((name, x), (_, y))| {
                let x = &x[first..first + n];
                let y: Vec<f64> = (0..n).map(|i| y[j0 + refine * i]).collect();
                compare_records(name, x, &y, dt, split_hz, &lines)
            })
            .collect();
        Ok(StepConvergence {
            dt_s: dt,
            refine,
            window_start_s: t_start,
            window_end_s: coarse.time(first + n - 1),
            samples: n,
            split_hz,
            outputs,
        })
    }
}

/// A run against the same run at a `refine` times smaller step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepConvergence {
    pub dt_s: f64,
    pub refine: usize,
    pub window_start_s: f64,
    pub window_end_s: f64,
    pub samples: usize,
    pub split_hz: f64,
    /// `change_below`: the Δt run's RMS error below the split against the Δt/refine run.
    pub outputs: Vec<OutputCheck>,
}

impl StepConvergence {
    /// The output with the largest error below the split.
    pub fn worst_below(&self) -> Option<&OutputCheck> {
        self.outputs.iter().filter(|o| o.change_below.is_finite()).max_by(|a, b| a.change_below.total_cmp(&b.change_below))
    }
}
