//! How far the reduced integrator is from the full order on a run: the
//! check behind `simulate --reduced --check-time` and the paper report's
//! reduced section. Both integrators run through the one simulation loop
//! ([`Assembly::simulate`]); this compares their outputs.

use super::reduced::Truncation;
use super::time_response::{Order, SimOptions};
use crate::assembly::Assembly;
use std::sync::Arc;

/// Error of the reduced integration against the full order over a check
/// run, on the part that vibrates: each signal minus its mean over the
/// window. (Against max|full| the static offset would hide it: a mesh-force
/// fluctuation off by 100 % can read as 5e-4.)
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReductionError {
    pub check_time_s: f64,
    /// Every output: the probes, each mesh's force, the shaft torques.
    pub signals: Vec<SignalError>,
    /// Largest relative RMS error of the fluctuating part over the signals.
    pub worst_rms: f64,
    /// Largest relative line-amplitude error over the listed lines that
    /// count (see [`LINE_FLOOR`]).
    pub worst_line: f64,
    /// Lines off by more than [`LINE_TOLERANCE`]: "signal: line".
    pub lines_off: Vec<String>,
}

/// A listed line is flagged when its reduced amplitude is off by more than this.
pub const LINE_TOLERANCE: f64 = 0.01;
/// Lines weaker than this fraction of the signal's strongest listed line
/// are listed but not flagged (their relative error is noise).
pub const LINE_FLOOR: f64 = 0.01;

#[derive(Debug, Clone, serde::Serialize)]
pub struct SignalError {
    pub name: String,
    /// RMS of the full order's fluctuating part (the scale) [signal unit].
    pub rms_full: f64,
    /// RMS of the difference of the fluctuating parts / `rms_full`.
    pub rms: f64,
    /// max |difference of the fluctuating parts| / max |full fluctuation|.
    pub max: f64,
    /// The reference's own error: the full order at Δt against Δt/2, RMS
    /// of the difference of the fluctuating parts / `rms_full`. A reduced
    /// error below it is below what the full order itself resolves.
    pub full_dt_rms: f64,
    pub lines: Vec<LineError>,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct LineError {
    pub line: String,
    pub frequency_hz: f64,
    /// Amplitudes (Hann-windowed DFT at the line's exact frequency).
    pub full: f64,
    pub reduced: f64,
    /// |reduced − full| / full.
    pub rel: f64,
    /// |full at Δt/2 − full| / full: the reference's own error at the line.
    pub full_dt_rel: f64,
    /// Whether the line is strong enough to be flagged ([`LINE_FLOOR`]).
    pub counts: bool,
}

/// Amplitude of the component at `f` [Hz] of `x` sampled at `dt`: a
/// Hann-windowed DFT evaluated at f itself (not at the nearest bin), so a
/// line is measured where it is; 2|Σ w x e^{−iωt}| / Σ w.
pub fn line_amplitude(x: &[f64], dt: f64, f: f64) -> f64 {
    let n = x.len();
    if n < 2 {
        return 0.0;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let (mut re, mut im, mut sw) = (0.0, 0.0, 0.0);
    for (k, &v) in x.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos();
        let ph = 2.0 * std::f64::consts::PI * f * k as f64 * dt;
        re += w * (v - mean) * ph.cos();
        im -= w * (v - mean) * ph.sin();
        sw += w;
    }
    2.0 * (re * re + im * im).sqrt() / sw
}

impl Assembly {
    /// The lines a reduced run is checked at, at input speed `speed` [rad/s]:
    /// 1x of every shaft and the first three harmonics of every mesh.
    pub fn check_lines(&self, speed: f64) -> Vec<(String, f64)> {
        let mut lines = Vec::new();
        for (s, eta) in self.topology.speed_ratio.iter().enumerate() {
            lines.push((format!("1x shaft {}", s + 1), (eta * speed).abs() / (2.0 * std::f64::consts::PI)));
        }
        for (i, m) in self.meshes.iter().enumerate() {
            let fm = m.geometry.mesh_frequency_hz(speed);
            for h in 1..=3 {
                let name = if self.meshes.len() == 1 { format!("{h}x mesh") } else { format!("{h}x mesh {}", i + 1) };
                lines.push((name, h as f64 * fm));
            }
        }
        lines
    }

    /// Runs the full and the reduced model side by side for `check_time`
    /// seconds (same options otherwise) and compares every output's
    /// fluctuating part and its lines ([`Assembly::check_lines`]; lines with
    /// fewer than four periods in the window are left out).
    pub fn reduction_error(self: &Arc<Self>, opts: &SimOptions, trunc: Truncation, check_time: f64) -> Result<ReductionError, String> {
        let short = SimOptions { t_end: check_time, keep_last: check_time, ..opts.clone() };
        let full = self.simulate(&SimOptions { order: Order::Full, ..short.clone() }, |_| {})?;
        let red = self.simulate(&SimOptions { order: Order::Reduced(trunc), ..short.clone() }, |_| {})?;
        // The full order at Δt/2, sampled at the same times (every second step).
        let fine = self.simulate(&SimOptions { dt: opts.dt / 2.0, order: Order::Full, ..short.clone() }, |_| {})?;
        let every2 = |x: &[f64]| -> Vec<f64> { x.iter().skip(1).step_by(2).copied().collect() };
        let mut fine_cols: Vec<Vec<f64>> = fine.values.iter().map(|v| every2(v)).collect();
        if !full.mesh_force.is_empty() {
            fine_cols.push(every2(&fine.mesh_force));
        }
        for (_, t) in &fine.torques {
            fine_cols.push(every2(t));
        }
        let lines: Vec<(String, f64)> = self.check_lines(opts.op.speed_rad_s).into_iter().filter(|(_, f)| *f * check_time >= 4.0).collect();
        let mut pairs: Vec<(String, &[f64], &[f64])> = Vec::new();
        for (k, p) in short.probes.iter().enumerate() {
            pairs.push((p.column(), &full.values[k], &red.values[k]));
        }
        if !full.mesh_force.is_empty() {
            pairs.push(("mesh_force_n".into(), &full.mesh_force, &red.mesh_force));
        }
        for ((name, a), (_, b)) in full.torques.iter().zip(&red.torques) {
            pairs.push((name.clone(), a, b));
        }
        let mut signals = Vec::new();
        let (mut worst_rms, mut worst_line, mut lines_off) = (0.0_f64, 0.0_f64, Vec::new());
        for ((name, a, b), c) in pairs.into_iter().zip(&fine_cols) {
            let n = a.len().min(b.len()).min(c.len());
            let (a, b, c) = (&a[..n], &b[..n], &c[..n]);
            let (ma, mb) = (a.iter().sum::<f64>() / n as f64, b.iter().sum::<f64>() / n as f64);
            let (mut ss_a, mut ss_d, mut max_a, mut max_d) = (0.0, 0.0, 0.0_f64, 0.0_f64);
            for (x, y) in a.iter().zip(b) {
                let (fa, d) = (x - ma, (y - mb) - (x - ma));
                ss_a += fa * fa;
                ss_d += d * d;
                max_a = max_a.max(fa.abs());
                max_d = max_d.max(d.abs());
            }
            let rms_full = (ss_a / n as f64).sqrt();
            let rel = |num: f64, den: f64| if den > 0.0 { num / den } else { num };
            let rms = rel((ss_d / n as f64).sqrt(), rms_full);
            let max = rel(max_d, max_a);
            let mc = c.iter().sum::<f64>() / n as f64;
            let ss_c: f64 = a.iter().zip(c).map(|(x, y)| ((y - mc) - (x - ma)).powi(2)).sum();
            let full_dt_rms = rel((ss_c / n as f64).sqrt(), rms_full);
            let mut le: Vec<LineError> = lines
                .iter()
                .map(|(line, f)| {
                    let (fa, fr, fc) = (line_amplitude(a, full.dt, *f), line_amplitude(b, red.dt, *f), line_amplitude(c, full.dt, *f));
                    LineError {
                        line: line.clone(),
                        frequency_hz: *f,
                        full: fa,
                        reduced: fr,
                        rel: rel((fr - fa).abs(), fa),
                        full_dt_rel: rel((fc - fa).abs(), fa),
                        counts: false,
                    }
                })
                .collect();
            let strongest = le.iter().fold(0.0_f64, |m, l| m.max(l.full));
            for l in &mut le {
                l.counts = strongest > 0.0 && l.full >= LINE_FLOOR * strongest;
                if l.counts {
                    worst_line = worst_line.max(l.rel);
                    if l.rel > LINE_TOLERANCE {
                        lines_off.push(format!("{name}: {} ({:.1} Hz) off by {:.1} %", l.line, l.frequency_hz, 100.0 * l.rel));
                    }
                }
            }
            worst_rms = worst_rms.max(rms);
            signals.push(SignalError { name, rms_full, rms, max, full_dt_rms, lines: le });
        }
        Ok(ReductionError { check_time_s: check_time, signals, worst_rms, worst_line, lines_off })
    }
}

impl ReductionError {
    /// The error table as Markdown: per output, the fluctuating part's RMS
    /// and max error, and each line's amplitudes and error.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "Reduced against full order over {} s, on the fluctuating part (signal minus its mean); \"full Δt/2\": the full order at half the step against the full order, the reference's own error:\n\n| output | RMS of fluctuation | RMS error | max error | full Δt/2: RMS | lines: full → reduced (error; full Δt/2) |\n|---|---|---|---|---|---|\n",
            self.check_time_s
        );
        for sig in &self.signals {
            let lines: Vec<String> = sig
                .lines
                .iter()
                .map(|l| {
                    format!(
                        "{} {:.3e} → {:.3e} ({:.2} %; {:.2} %{})",
                        l.line,
                        l.full,
                        l.reduced,
                        100.0 * l.rel,
                        100.0 * l.full_dt_rel,
                        if l.counts { "" } else { ", weak" }
                    )
                })
                .collect();
            s += &format!(
                "| {} | {:.3e} | {:.2} % | {:.2} % | {:.2} % | {} |\n",
                sig.name,
                sig.rms_full,
                100.0 * sig.rms,
                100.0 * sig.max,
                100.0 * sig.full_dt_rms,
                lines.join("; ")
            );
        }
        s += &format!(
            "\nWorst: RMS error {:.2} % of the fluctuation; line error {:.2} % (lines at least {} % of the signal's strongest; tolerance {} %).\n",
            100.0 * self.worst_rms,
            100.0 * self.worst_line,
            100.0 * LINE_FLOOR,
            100.0 * LINE_TOLERANCE
        );
        if let Some(w) = self.warning() {
            s += &format!("\n{w}");
        }
        s
    }

    /// The warning for the lines off by more than [`LINE_TOLERANCE`], one
    /// per line, if any.
    pub fn warning(&self) -> Option<String> {
        if self.lines_off.is_empty() {
            return None;
        }
        let mut s = format!("WARNING: {} listed line(s) off by more than {} %:\n", self.lines_off.len(), 100.0 * LINE_TOLERANCE);
        for l in &self.lines_off {
            s += &format!("- {l}\n");
        }
        Some(s)
    }
}
