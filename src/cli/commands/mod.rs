//! One file per subcommand; shared argument handling here.

pub mod bearing;
pub mod campbell;
pub mod fmu;
pub mod frf;
pub mod mesh_stiffness;
pub mod modal;
pub mod model;
pub mod paper;
pub mod simulate;
pub mod spectrum;
pub mod statics;
pub mod timeseries;
pub mod unbalance;

use crate::Common;
use drivetrain::analysis::campbell::linspace;
use drivetrain::analysis::modal::Solver;
use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::model::Drive;
use drivetrain::model::Model;
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SolverArg {
    Arnoldi,
    Dense,
}

impl From<SolverArg> for Solver {
    fn from(s: SolverArg) -> Solver {
        match s {
            SolverArg::Arnoldi => Solver::Arnoldi,
            SolverArg::Dense => Solver::Dense,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BearingArg {
    Roller,
    Journal,
}

impl From<BearingArg> for BearingKind {
    fn from(b: BearingArg) -> BearingKind {
        match b {
            BearingArg::Roller => BearingKind::Roller,
            BearingArg::Journal => BearingKind::Journal,
        }
    }
}

/// The operating point the options describe, at input speed `speed` [rad/s].
pub fn operating_point(c: &Common, speed: f64) -> Result<OperatingPoint, String> {
    let torque = c.torque.unwrap_or(0.0);
    if !torque.is_finite() {
        return Err(format!("--torque = {torque}: must be a finite number"));
    }
    let mut op = OperatingPoint::new(speed, torque, c.bearings.into());
    match (Drive::from(c.drive), c.generator_torque) {
        (Drive::Speed, Some(_)) => {
            return Err("--generator-torque needs --drive torque (the speed drive's support reacts the torque)".into())
        }
        (Drive::Speed, None) => {}
        (Drive::Torque, Some(t)) if !t.is_finite() => return Err(format!("--generator-torque = {t}: must be a finite number")),
        (Drive::Torque, Some(t)) => op.generator_torque_n_m = t,
        (Drive::Torque, None) => {
            let m = load_model(c)?;
            let topo = m.validate().map_err(|e| e.to_string())?;
            let g = m.generator_node.ok_or("--drive torque: the model has no generator_node")?;
            op.generator_torque_n_m = torque / topo.eta_of_node(g).abs();
        }
    }
    Ok(op)
}

pub const RPM_PER_RAD_S: f64 = 60.0 / (2.0 * PI);

/// The model the user named, or the embedded default.
pub fn load_model(c: &Common) -> Result<Model, String> {
    match &c.model {
        None => Ok(Model::paper_default()),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("cannot read model file {}: {e}", p.display()))?;
            Model::from_json(&text).map_err(|e| format!("{}: {e}", p.display()))
        }
    }
}

pub fn load(c: &Common) -> Result<Assembly, String> {
    let model = load_model(c)?;
    let drive = Drive::from(c.drive);
    let model = model.for_drive(drive).map_err(|e| format!("--drive {}: {e}", drive.name()))?;
    Assembly::new(&model).map_err(|e| match &c.model {
        Some(p) => format!("{}: {e}", p.display()),
        None => e.to_string(),
    })
}

/// A command-line speed in rad/s (converted from rpm with --rpm).
pub fn speed_arg(c: &Common, name: &str, v: f64) -> Result<f64, String> {
    if !v.is_finite() {
        return Err(format!("--{name} = {v}: must be a finite number"));
    }
    Ok(if c.rpm { v / RPM_PER_RAD_S } else { v })
}

/// A speed option [rad/s]: the user's value (rpm with --rpm), else
/// `default_rad_s`: a default is a physical quantity and stays the same
/// whatever unit the user types in.
pub fn speed_or(c: &Common, name: &str, v: Option<f64>, default_rad_s: f64) -> Result<f64, String> {
    v.map_or(Ok(default_rad_s), |v| speed_arg(c, name, v))
}

/// A speed-sweep option: the user's `A:B:N` (rpm with --rpm), else
/// `default_rad_s` (A, B in rad/s, N speeds).
pub fn speeds_or(c: &Common, v: Option<&str>, default_rad_s: (f64, f64, usize)) -> Result<Vec<f64>, String> {
    match v {
        Some(s) => speeds_arg(c, s),
        None => Ok(linspace(default_rad_s.0, default_rad_s.1, default_rad_s.2)),
    }
}

/// The default Campbell sweep [rad/s]: 0 to 1000 rad/s, 101 speeds.
pub const CAMPBELL_SWEEP: (f64, f64, usize) = (0.0, 1000.0, 101);

/// `A:B:N` → N speeds in rad/s from A to B inclusive.
pub fn speeds_arg(c: &Common, s: &str) -> Result<Vec<f64>, String> {
    let parts: Vec<&str> = s.split(':').collect();
    let bad = || format!("--speeds = {s:?}: expected A:B:N (N speeds from A to B inclusive, N >= 1)");
    if parts.len() != 3 {
        return Err(bad());
    }
    let a: f64 = parts[0].trim().parse().map_err(|_| bad())?;
    let b: f64 = parts[1].trim().parse().map_err(|_| bad())?;
    let n: usize = parts[2].trim().parse().map_err(|_| bad())?;
    if n == 0 || !a.is_finite() || !b.is_finite() {
        return Err(bad());
    }
    let (a, b) = (speed_arg(c, "speeds", a)?, speed_arg(c, "speeds", b)?);
    Ok(linspace(a, b, n))
}

/// Wraps a serialisable value as pretty JSON with a trailing newline.
pub fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string_pretty(v).expect("serialisable") + "\n"
}
