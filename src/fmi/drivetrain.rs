//! The drivetrain behind the FMI layer: the adapter from value references
//! to the library's [`Simulator`] (the [`Slave`] the generic instance
//! calls). Parameters, inputs, the plant and its per-step statistics live
//! here; every number comes from the library.

use super::instance::FmiState;
use super::logging::{Log, Status};
use super::slave::{Ctx, Slave, StepError};
use super::variables::{model_identifier, Causality, Role, StartValue, VariableTable};
use crate::analysis::newmark::Scheme;
use crate::analysis::reduced::Truncation;
use crate::analysis::time_response::{InitialCondition, MeshModel, Simulator};
use crate::assembly::{dof_index, Assembly, OperatingPoint};
use crate::elements::bearing::BearingKind;
use crate::elements::dof;
use crate::model::{Drive, Model};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

/// Parameter values (settable until fmi2ExitInitializationMode).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Params {
    pub bearing_model: i32,
    pub mesh_stiffness_model: i32,
    pub newmark_step: f64,
    /// ρ∞ of the internal integrator: 1 Newmark, below 1 generalized-α.
    #[serde(default = "newmark_rho_inf")]
    pub integrator_rho_inf: f64,
    /// Time-step self-check window [s]; 0 off.
    #[serde(default)]
    pub check_dt: f64,
    pub unbalances: Vec<f64>,
    pub gravity: f64,
    pub support_stiffness: Vec<f64>,
    pub support_damping: Vec<f64>,
    pub start_at_equilibrium: bool,
    pub journal_min_speed: f64,
    pub model_file: String,
    /// Torque drive: rotor speed at the start [rad/s].
    #[serde(default)]
    pub initial_rotor_speed: f64,
    /// A communication step needing more internal steps is refused.
    pub max_internal_steps: i32,
    /// 0 full order, else the reduced integrator with this many modes.
    #[serde(default)]
    pub reduced_modes: i32,
}

fn newmark_rho_inf() -> f64 {
    1.0
}

/// Per-communication-step statistics over the internal steps.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    pub force_sq_sum: Vec<f64>,
    pub force_max: Vec<f64>,
    pub samples: usize,
    pub r_max: Vec<f64>,
    /// Per mesh term (external meshes, then stage springs; empty without
    /// backlash): min force [N], steps separated, steps on the back flank,
    /// re-contacts, and the flank before the first step.
    #[serde(default)]
    pub contact: Vec<ContactStats>,
}

/// Contact statistics of one mesh term over a communication step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactStats {
    pub force_min: f64,
    pub separated: u32,
    pub back: u32,
    pub impacts: u32,
    /// The flank of the last recorded step (+1, 0, −1).
    pub flank: i8,
    /// The unsettled-step count of the term when the step began.
    pub unsettled_before: u64,
}

impl Stats {
    /// No samples yet, sized for `n_mesh` meshes and `n_bearing` bearings.
    fn empty(n_mesh: usize, n_bearing: usize) -> Stats {
        Stats {
            force_sq_sum: vec![0.0; n_mesh],
            force_max: vec![f64::NEG_INFINITY; n_mesh],
            samples: 0,
            r_max: vec![0.0; n_bearing],
            contact: Vec::new(),
        }
    }

    /// No samples yet, with the contact statistics starting from the
    /// simulator's current flanks (impacts count against them).
    fn starting_at(sim: &Simulator) -> Stats {
        let asm = sim.assembly();
        let mut st = Stats::empty(asm.meshes.len(), asm.bearings.len());
        if let Some(ct) = sim.contacts() {
            st.contact = (0..ct.flank.len())
                .map(|i| ContactStats {
                    // f64::MAX, not ∞: a saved state is JSON, which has no ∞.
                    force_min: f64::MAX,
                    separated: 0,
                    back: 0,
                    impacts: 0,
                    flank: ct.flank[i],
                    unsettled_before: ct.unsettled[i],
                })
                .collect();
        }
        st
    }

    /// Adds the simulator's current mesh forces (at the mesh stiffnesses
    /// `k(i)`) and bearing orbit radii.
    fn record(&mut self, sim: &Simulator, k: impl Fn(usize) -> f64, bearing_nodes: impl Iterator<Item = usize>) {
        for i in 0..self.force_sq_sum.len() {
            let f = if sim.contact(i).is_some() { sim.mesh_force(i) } else { k(i) * sim.mesh_deflection(i) };
            self.force_sq_sum[i] += f * f;
            self.force_max[i] = self.force_max[i].max(f);
        }
        if let Some(ct) = sim.contacts() {
            for (i, c) in self.contact.iter_mut().enumerate() {
                let fl = ct.flank[i];
                if sim.contact(i).is_none() {
                    continue;
                }
                c.force_min = c.force_min.min(ct.force[i]);
                match fl {
                    0 => c.separated += 1,
                    -1 => c.back += 1,
                    _ => {}
                }
                if fl != 0 && fl != c.flank {
                    c.impacts += 1;
                }
                c.flank = fl;
            }
        }
        self.samples += 1;
        for (j, node) in bearing_nodes.enumerate() {
            // Squares compared, one square root per new maximum.
            let r2 = radius_squared(&sim.state.q, node);
            if r2 > self.r_max[j] * self.r_max[j] {
                self.r_max[j] = r2.sqrt();
            }
        }
    }
}

/// The dynamic part that a saved FMU state must restore.
#[derive(Clone)]
pub struct Plant {
    pub sim: Simulator,
    /// Per mesh term: it has separated in this run (logged once).
    pub separated_once: Vec<bool>,
    /// Per mesh term: its name in messages (`mesh_n17_n22`, `planet_n1_sun_mesh`).
    pub term_names: Arc<Vec<String>>,
    /// The shaft-torque outputs as functionals of the state.
    pub torques: Vec<crate::assembly::TorqueProbe>,
    pub stats: Stats,
    /// Inputs the simulator's operating point was built for.
    pub built_for: (f64, f64),
    /// The time-step self-check under way (`check_dt`), if any.
    pub check: Option<Box<ShadowCheck>>,
}

/// The FMU's time-step self-check: a copy of the plant at half its step,
/// advanced alongside it over the first `check_dt` seconds, and each
/// output's samples at the plant's internal steps in both (docs/time_step.md).
#[derive(Clone)]
pub struct ShadowCheck {
    sim: Simulator,
    plan: crate::analysis::dt_check::DtCheckPlan,
    /// The checked outputs: (variable name, SI unit, role), from the table.
    outputs: Vec<(String, &'static str, Role)>,
    /// Per output: samples at the plant's step / the half-step run's.
    main: Vec<Vec<f64>>,
    half: Vec<Vec<f64>>,
    /// The simulator's time at the check's start [s].
    start_s: f64,
}

impl ShadowCheck {
    /// Refuses a window the check cannot read (shorter than two periods
    /// of the slowest line, …), naming `check_dt`.
    fn new(sim: &Simulator, table: &VariableTable, window_s: f64) -> Result<ShadowCheck, String> {
        use crate::analysis::dt_check::DtCheckOptions;
        use crate::analysis::time_response::SimOptions;
        let asm = sim.assembly().clone();
        let opts = SimOptions {
            op: sim.operating_point(),
            t_end: window_s,
            dt: sim.dt(),
            keep_last: window_s,
            start: InitialCondition::Rest,
            mesh: MeshModel::Cai,
            probes: Vec::new(),
            torques: Default::default(),
            scheme: sim.scheme(),
            order: Default::default(),
        };
        // The samples are kept in memory: 1e6 steps, 8 MB per output.
        if window_s / sim.dt() > 1e6 {
            return Err(format!(
                "check_dt = {window_s}: {:.0} internal steps of {} s, more than the check keeps (1e6); check a shorter window",
                window_s / sim.dt(),
                sim.dt()
            ));
        }
        let plan = asm
            .dt_check_plan(&opts, &DtCheckOptions { window_s: Some(window_s), split_hz: None })
            .map_err(|e| format!("check_dt = {window_s}: {e}"))?;
        let mut half = sim.clone();
        half.set_step(sim.dt() / 2.0).map_err(|e| format!("check_dt = {window_s}: {e}"))?;
        // Every bearing's x and y, each mesh's force and the shaft torques.
        let outputs: Vec<(String, &'static str, Role)> = table
            .variables
            .iter()
            .filter(|v| {
                matches!(
                    v.role,
                    Role::Bearing(_, 0 | 1)
                        | Role::Mesh(_, 1)
                        | Role::InputShaftTorque
                        | Role::GeneratorShaftTorque
                        | Role::GeneratorTorqueOutput
                )
            })
            .map(|v| (v.name.clone(), v.unit.unwrap_or(""), v.role))
            .collect();
        let n = outputs.len();
        Ok(ShadowCheck { sim: half, plan, outputs, main: vec![Vec::new(); n], half: vec![Vec::new(); n], start_s: sim.state.t })
    }

    /// Every checked output of `sim` now, in `outputs` order, onto `out`.
    fn sample(outputs: &[(String, &'static str, Role)], sim: &Simulator, torques: &[crate::assembly::TorqueProbe], out: &mut [Vec<f64>]) {
        for ((_, _, role), col) in outputs.iter().zip(out) {
            col.push(state_output(sim, torques, *role).expect("the check samples state outputs only"));
        }
    }

    /// The check's result over the samples taken (the window's first
    /// samples are the plant's first internal steps).
    fn result(&self, dt: f64, speed: f64) -> crate::analysis::dt_check::DtCheck {
        use crate::analysis::dt_check::{compare_records, DtCheck};
        let samples = self.main.first().map_or(0, |c| c.len());
        let outputs = self
            .outputs
            .iter()
            .zip(self.main.iter().zip(&self.half))
            .map(|((name, unit, _), (x, y))| {
                let mut o = compare_records(name, x, y, dt, self.plan.split_hz, &self.plan.lines);
                o.unit = unit.to_string();
                o
            })
            .collect();
        DtCheck {
            dt_s: dt,
            window_s: samples as f64 * dt,
            window_start_s: self.start_s + dt,
            window_end_s: self.start_s + samples as f64 * dt,
            samples,
            split_hz: self.plan.split_hz,
            split_stated: self.plan.split_stated,
            highest_mesh_hz: self.plan.highest_mesh_hz,
            speed_rad_s: speed,
            lines: self.plan.lines.clone(),
            outputs,
        }
    }
}

/// What an FMU state holds of the drivetrain.
#[derive(Clone)]
pub struct Saved {
    inputs: (f64, f64),
    params: Params,
    plant: Option<Plant>,
    first_step_pending: bool,
}

pub struct Drivetrain {
    table: Arc<VariableTable>,
    /// Speed drive: inputs = (input_speed, input_torque); torque drive:
    /// (rotor_torque, generator_torque).
    drive: Drive,
    base_model: Model,
    /// The FMU's resources folder (relative `model_file` paths resolve here).
    resource_dir: Option<PathBuf>,
    params: Params,
    inputs: (f64, f64),
    plant: Option<Plant>,
    /// No fmi2DoStep yet since fmi2ExitInitializationMode: inputs set in
    /// between recompute the start (SPEC §11.3).
    first_step_pending: bool,
    holding_journal: bool,
    /// Validity warnings reported and still holding (reported once each).
    active_warnings: Vec<String>,
    /// Parameters set by the importer: with a `model_file`, the others take
    /// the file's values, not the packaged model's start values.
    set_by_user: Vec<Role>,
}

/// Parameter start values, all from the variable table (the one place they
/// are declared); the vectors from the model, whose values the table holds too.
fn default_params(model: &Model, table: &VariableTable) -> Params {
    let real = |role: Role| match table.start_of(&[role]) {
        Some(StartValue::Real(x)) => *x,
        other => unreachable!("{role:?} has a Real start in the table, not {other:?}"),
    };
    let int = |role: Role| match table.start_of(&[role]) {
        Some(StartValue::Integer(x)) => *x,
        other => unreachable!("{role:?} has an Integer start in the table, not {other:?}"),
    };
    let boolean = |role: Role| match table.start_of(&[role]) {
        Some(StartValue::Boolean(x)) => *x,
        other => unreachable!("{role:?} has a Boolean start in the table, not {other:?}"),
    };
    let initial_rotor_speed = match table.start_of(&[Role::InitialRotorSpeed]) {
        Some(StartValue::Real(x)) => *x,
        // The speed drive has no such parameter; the value is unused there.
        _ => model.rated_input_speed_rad_s.unwrap_or(100.0),
    };
    Params {
        bearing_model: int(Role::BearingModel),
        mesh_stiffness_model: int(Role::MeshStiffnessModel),
        newmark_step: real(Role::NewmarkStep),
        integrator_rho_inf: real(Role::IntegratorRhoInf),
        check_dt: real(Role::CheckDt),
        unbalances: model.unbalances.iter().map(|u| u.magnitude_kg_m).collect(),
        gravity: real(Role::Gravity),
        support_stiffness: model.torsional_supports.iter().map(|t| t.stiffness_n_m_rad).collect(),
        support_damping: model.torsional_supports.iter().map(|t| t.damping_n_m_s_rad).collect(),
        start_at_equilibrium: boolean(Role::StartAtEquilibrium),
        journal_min_speed: real(Role::JournalMinSpeed),
        model_file: String::new(),
        initial_rotor_speed,
        max_internal_steps: int(Role::MaxInternalSteps),
        reduced_modes: table.start_of(&[Role::ReducedModes]).map_or(0, |s| if let StartValue::Integer(x) = s { *x } else { 0 }),
    }
}

/// The two inputs' start values, from the variable table:
/// (speed or rotor torque, torque or generator torque).
fn default_inputs(table: &VariableTable) -> (f64, f64) {
    let start = |roles: &[Role]| match table.start_of(roles) {
        Some(StartValue::Real(x)) => *x,
        _ => 0.0,
    };
    (start(&[Role::InputSpeed, Role::RotorTorque]), start(&[Role::InputTorque, Role::GeneratorTorqueInput]))
}

/// x² + y² of `node`'s lateral displacement [m²]: the bearing orbit radius
/// squared (no overflow risk at bearing displacements, and cheaper than
/// hypot, which costs as much as a reduced step's load).
fn radius_squared(q: &[f64], node: usize) -> f64 {
    let (x, y) = (q[dof_index(node, dof::X)], q[dof_index(node, dof::Y)]);
    x * x + y * y
}

/// Default bound on the internal steps of one communication step: 1e6
/// (10 s of simulated time at 1e-5 s, a few seconds of wall time).
pub const DEFAULT_MAX_INTERNAL_STEPS: i32 = 1_000_000;

/// Reads the packaged model from `resources/model.json` under the resource
/// URI; the embedded default when there is none.
fn packaged_model(resource_location: Option<&str>) -> Result<(Model, Option<PathBuf>), String> {
    let Some(uri) = resource_location.filter(|u| !u.is_empty()) else { return Ok((Model::paper_default(), None)) };
    let dir = PathBuf::from(file_uri_path(uri).map_err(|e| format!("resource location: {e}"))?);
    let file = dir.join("model.json");
    // A packaged FMU always has its model: never fall back silently to another.
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{} (from resource location {uri:?}): {e}", file.display()))?;
    let model = Model::from_json(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    Ok((model, Some(dir)))
}

/// The path a `file:` URI names on this platform (RFC 8089); anything
/// that is not a `file:` URI unchanged (a plain path).
pub(crate) fn file_uri_path(uri: &str) -> Result<String, String> {
    uri_to_path(uri, cfg!(windows))
}

/// [`file_uri_path`] for Windows (`windows`) or POSIX, so both are tested
/// on either. `file:///p`, `file://localhost/p` and `file:/p` name /p,
/// percent-escapes decoded (UTF-8: spaces and non-ASCII names). On Windows
/// `file:///C:/d` (and the common `file://C:/d`, `file:/C:/d`, `C|`) names
/// `C:\d`, and `file://host/share/d` the UNC path `\\host\share\d`; a POSIX
/// system has no remote hosts in its file names, so that is refused.
fn uri_to_path(uri: &str, windows: bool) -> Result<String, String> {
    let (host, path) = if let Some(rest) = uri.strip_prefix("file://") {
        match rest.find('/') {
            Some(i) => (&rest[..i], &rest[i..]),
            None => (rest, ""),
        }
    } else if let Some(rest) = uri.strip_prefix("file:") {
        ("", rest)
    } else {
        return Ok(uri.to_string());
    };
    let (host, path) = (percent_decode(host), percent_decode(path));
    let drive = |h: &str| {
        let b = h.as_bytes();
        b.len() == 2 && b[0].is_ascii_alphabetic() && (b[1] == b':' || b[1] == b'|')
    };
    let local = host.is_empty() || host.eq_ignore_ascii_case("localhost");
    if !windows {
        return if local { Ok(path) } else { Err(format!("file URI {uri:?} names the host {host:?}: only local files can be read here")) };
    }
    let backslashes = |p: &str| p.replace('/', "\\");
    if drive(&host) {
        // file://C:/d: the drive written where the host goes.
        return Ok(format!("{}:{}", &host[..1], backslashes(&path)));
    }
    if !local {
        return Ok(format!("\\\\{host}{}", backslashes(&path)));
    }
    match path.strip_prefix('/') {
        Some(rest) if rest.get(..2).is_some_and(drive) => Ok(format!("{}:{}", &rest[..1], backslashes(&rest[2..]))),
        _ => Ok(backslashes(&path)),
    }
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let Some(v) = std::str::from_utf8(&b[i + 1..i + 3]).ok().and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

impl Drivetrain {
    pub fn new(model: Model, drive: Drive, resource_dir: Option<PathBuf>) -> Drivetrain {
        let table = Arc::new(VariableTable::for_model(&model, drive));
        Drivetrain {
            params: default_params(&model, &table),
            inputs: default_inputs(&table),
            table,
            drive,
            base_model: model,
            resource_dir,
            plant: None,
            first_step_pending: false,
            holding_journal: false,
            active_warnings: Vec::new(),
            set_by_user: Vec::new(),
        }
    }

    /// Where `model_file` points: a path or `file:` URI; relative paths
    /// resolve against the FMU's resources folder (not the process's
    /// working directory).
    fn model_file_path(&self) -> Result<std::path::PathBuf, String> {
        let p = std::path::PathBuf::from(file_uri_path(&self.params.model_file).map_err(|e| format!("model_file: {e}"))?);
        Ok(match &self.resource_dir {
            Some(dir) if p.is_relative() => dir.join(p),
            _ => p,
        })
    }

    /// The model the parameters describe. With a `model_file`, the file's
    /// unbalances, gravity, torsional supports and Newmark step hold unless
    /// the importer set the matching parameter (which then wins).
    fn configured_model(&self) -> Result<Model, String> {
        let from_file = !self.params.model_file.is_empty();
        let mut m = if !from_file {
            self.base_model.clone()
        } else {
            let path = self.model_file_path()?;
            let text =
                std::fs::read_to_string(&path).map_err(|e| format!("model_file {:?} ({}): {e}", self.params.model_file, path.display()))?;
            let m = Model::from_json(&text).map_err(|e| format!("model_file {:?}: {e}", self.params.model_file))?;
            let sig = |m: &Model| {
                let mut b: Vec<usize> = m.bearings.iter().map(|b| b.node).collect();
                let mut g: Vec<usize> = m.gears.iter().map(|g| g.node).collect();
                let mut me: Vec<(usize, usize)> = m.meshes.iter().map(|x| (x.driver_node, x.driven_node)).collect();
                let u: Vec<usize> = m.unbalances.iter().map(|u| u.node).collect();
                let t: Vec<usize> = m.torsional_supports.iter().map(|t| t.node).collect();
                // A stage's outputs are per planet: the count is part of the interface.
                let st: Vec<(usize, usize, usize, bool)> = m
                    .planetary_stages
                    .iter()
                    .map(|s| (s.sun_node, s.carrier_node, s.planet_count(), s.ring_on_supports.is_some()))
                    .collect();
                b.sort();
                g.sort();
                me.sort();
                (b, g, me, u, t, st)
            };
            if sig(&m) != sig(&self.base_model) {
                return Err(format!(
                    "model_file {:?} does not have the packaged bearing, gear, mesh, unbalance, support nodes and planetary stages (sun, carrier, planets, ring on supports) {:?}",
                    self.params.model_file,
                    sig(&self.base_model)
                ));
            }
            m
        };
        let take = |role: Role| !from_file || self.set_by_user.contains(&role);
        for (i, (u, &v)) in m.unbalances.iter_mut().zip(&self.params.unbalances).enumerate() {
            if take(Role::Unbalance(i)) {
                u.magnitude_kg_m = v;
            }
        }
        if take(Role::Gravity) {
            m.gravity_m_s2 = self.params.gravity;
        }
        for (i, t) in m.torsional_supports.iter_mut().enumerate() {
            if take(Role::SupportStiffness(i)) {
                t.stiffness_n_m_rad = self.params.support_stiffness[i];
            }
            if take(Role::SupportDamping(i)) {
                t.damping_n_m_s_rad = self.params.support_damping[i];
            }
        }
        if take(Role::NewmarkStep) {
            m.newmark_step_s = Some(self.params.newmark_step);
        }
        m.for_drive(self.drive).map_err(|e| format!("{} drive: {e}", self.drive.name()))
    }

    /// The operating point of the current inputs; in the torque drive at
    /// the plant's reference speed (at the start: `initial_rotor_speed`).
    fn operating_point(&self) -> OperatingPoint {
        let kind = if self.params.bearing_model == 2 { BearingKind::Journal } else { BearingKind::Roller };
        let (speed, torque, gen) = match self.drive {
            Drive::Speed => (self.inputs.0, self.inputs.1, 0.0),
            Drive::Torque => {
                let w = self.plant.as_ref().map_or(self.params.initial_rotor_speed, |p| p.sim.operating_point().speed_rad_s);
                (w, self.inputs.0, self.inputs.1)
            }
        };
        OperatingPoint {
            journal_min_speed_rad_s: self.params.journal_min_speed,
            generator_torque_n_m: gen,
            ..OperatingPoint::new(speed, torque, kind)
        }
    }

    /// Builds the plant from the parameters and current inputs.
    fn build_plant(&mut self, log: &Log) -> Result<(), String> {
        let model = self.configured_model()?;
        let asm = Arc::new(Assembly::new(&model).map_err(|e| e.to_string())?);
        let mesh = if self.params.mesh_stiffness_model == 2 { MeshModel::Mean } else { MeshModel::Cai };
        let start = if self.params.start_at_equilibrium { InitialCondition::Steady } else { InitialCondition::Rest };
        let n_mesh = asm.meshes.len();
        let n_b = asm.bearings.len();
        if self.drive == Drive::Speed && asm.torsion_is_free() {
            return Err(format!(
                "speed drive: no torsional support has stiffness ({} = 0 N.m/rad), so nothing reacts the input torque and the twist would grow without bound; give it a stiffness > 0, or use the torque drive ({})",
                if asm.model.torsional_supports.len() == 1 { "generator_stiffness" } else { "every torsional_support_n*_stiffness" },
                model_identifier(Drive::Torque)
            ));
        }
        self.plant = None;
        let dt = asm.model.newmark_step_s.unwrap_or(self.params.newmark_step);
        let mut sim = Simulator::with_drive(asm, self.operating_point(), dt, mesh, start, self.drive)?;
        let rho = self.params.integrator_rho_inf;
        if rho < 1.0 {
            if self.params.reduced_modes > 0 {
                return Err(format!(
                    "integrator_rho_inf = {rho} with reduced_modes = {}: the reduced integrator is Newmark's (rho_inf 1); use one or the other",
                    self.params.reduced_modes
                ));
            }
            sim.set_scheme(Scheme::GeneralizedAlpha { rho_inf: rho }).map_err(|e| format!("integrator_rho_inf = {rho}: {e}"))?;
        }
        if self.params.reduced_modes > 0 {
            let asm = sim.assembly().clone();
            let n = asm.n_dof;
            if self.params.reduced_modes as usize >= n {
                return Err(format!(
                    "reduced_modes = {}: the model has {n} DOFs; use fewer modes, or 0 for the full order",
                    self.params.reduced_modes
                ));
            }
            // The per-step statistics read the bearing displacements (the
            // mesh deflection comes from the reduced state itself).
            let watched: Vec<usize> = asm.bearings.iter().flat_map(|b| [dof_index(b.node, dof::X), dof_index(b.node, dof::Y)]).collect();
            let info = sim
                .reduce(Truncation::Modes(self.params.reduced_modes as usize), &watched)
                .map_err(|e| format!("reduced_modes = {}: {e}", self.params.reduced_modes))?;
            log.log(
                Status::Ok,
                &format!(
                    "reduced order: {} modes (cut-off {:.1} Hz) + {} static vectors = {} DOFs of {n}; basis at {} rad/s, {} N.m",
                    info.modes,
                    info.highest_mode_hz,
                    info.augmented,
                    info.modes + info.augmented,
                    sim.operating_point().speed_rad_s,
                    sim.operating_point().torque_n_m
                ),
            );
        }
        let check = if self.params.check_dt > 0.0 {
            if self.params.reduced_modes > 0 {
                return Err(format!(
                    "check_dt = {} with reduced_modes = {}: the time-step check is of the full-order integrator",
                    self.params.check_dt, self.params.reduced_modes
                ));
            }
            Some(Box::new(ShadowCheck::new(&sim, &self.table, self.params.check_dt)?))
        } else {
            None
        };
        let terms = sim.system().meshes.len();
        let sim_names = sim.assembly().mesh_term_names();
        self.plant = Some(Plant {
            check,
            torques: sim.assembly().torque_probes(),
            sim,
            stats: Stats::empty(n_mesh, n_b),
            built_for: self.inputs,
            separated_once: vec![false; terms],
            term_names: Arc::new(sim_names),
        });
        self.note_journal_hold(log);
        self.reset_stats_to_current();
        Ok(())
    }

    fn note_journal_hold(&mut self, log: &Log) {
        if self.params.bearing_model != 2 {
            return;
        }
        let Some(p) = &self.plant else { return };
        let asm = p.sim.assembly();
        let w = p.sim.operating_point().speed_rad_s;
        let slow = asm.bearings.iter().any(|b| (asm.topology.eta_of_node(b.node) * w).abs() < self.params.journal_min_speed);
        if slow && !self.holding_journal {
            log.log(
                Status::Warning,
                &format!(
                    "input shaft speed {w} rad/s: a journal bearing turns slower than journal_min_speed = {} rad/s; its coefficients are held at that speed",
                    self.params.journal_min_speed
                ),
            );
        }
        self.holding_journal = slow;
    }

    /// Statistics outputs before any step: the current values, as one sample.
    fn reset_stats_to_current(&mut self) {
        let Some(p) = &mut self.plant else { return };
        let asm = p.sim.assembly();
        let mut st = Stats::starting_at(&p.sim);
        st.record(&p.sim, |i| p.sim.mesh_stiffness_of(i), asm.bearings.iter().map(|b| b.node));
        p.stats = st;
    }
    fn check_settable(&self, name: &str, c: Causality, state: FmiState) -> Result<(), String> {
        super::slave::check_settable(name, c, state)
    }

    /// The variable behind `vr` if it has the FMI type `ty`.
    fn variable(&self, vr: u32, ty: &str) -> Result<Arc<VariableTable>, String> {
        self.table.typed(vr, ty)?;
        Ok(Arc::clone(&self.table))
    }
}

impl Slave for Drivetrain {
    type Saved = Saved;
    type Serial = SerialState;
    type Settings = (Params, (f64, f64));

    fn instantiate(resource_location: Option<&str>, guid: Option<&str>) -> Result<Drivetrain, String> {
        let (model, resource_dir) = packaged_model(resource_location).map_err(|e| format!("cannot read the packaged model: {e}"))?;
        model.validate().map_err(|e| format!("packaged model: {e}"))?;
        // One binary serves both drives: the GUID the importer read from
        // modelDescription.xml says which interface it was packaged with.
        let tables: Vec<(Drive, String)> =
            [Drive::Speed, Drive::Torque].into_iter().map(|d| (d, VariableTable::for_model(&model, d).guid())).collect();
        let Some(&(drive, _)) = tables.iter().find(|(_, g)| guid == Some(g.as_str())) else {
            return Err(format!(
                "GUID {guid:?} matches neither this FMU's speed drive ({}, {}) nor its torque drive ({}, {})",
                model_identifier(Drive::Speed),
                tables[0].1,
                model_identifier(Drive::Torque),
                tables[1].1
            ));
        };
        model.for_drive(drive).map_err(|e| format!("packaged model, {} drive: {e}", drive.name()))?;
        Ok(Drivetrain::new(model, drive, resource_dir))
    }

    fn guid(&self) -> String {
        self.table.guid()
    }

    fn reset(&mut self) {
        let table = self.table.clone();
        self.params = default_params(&self.base_model, &table);
        self.inputs = default_inputs(&table);
        self.first_step_pending = false;
        self.plant = None;
        self.holding_journal = false;
        self.set_by_user.clear();
        self.active_warnings.clear();
    }

    fn exit_initialization(&mut self, ctx: &Ctx) -> Result<(), String> {
        self.build_plant(ctx.log)?;
        self.first_step_pending = true;
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, ctx: &Ctx) -> Result<Status, StepError> {
        let log = ctx.log;
        let inputs = self.inputs;
        let op = self.operating_point();
        let Some(plant) = &mut self.plant else { return Err(StepError::Refused("fmi2DoStep: no plant (internal state lost)".into())) };
        // Bounded work per call, checked before anything changes.
        let (dt, internal) = (plant.sim.dt(), (h + plant.sim.carry) / plant.sim.dt());
        if internal > self.params.max_internal_steps as f64 {
            return Err(StepError::Refused(format!(
                "fmi2DoStep: communicationStepSize = {h} s needs {internal:.0} internal steps of {dt} s, more than max_internal_steps = {} (raise it, or take shorter steps)",
                self.params.max_internal_steps
            )));
        }
        let first = std::mem::take(&mut self.first_step_pending);
        if plant.built_for != inputs {
            // Masters that connect inputs only after fmi2ExitInitializationMode
            // (SPEC §11.3) get the start equilibrium of those inputs, not a torque step.
            let restart = first && self.params.start_at_equilibrium;
            let mut result =
                plant.sim.set_operating_point(op).and_then(|_| if restart { plant.sim.start(InitialCondition::Steady) } else { Ok(()) });
            if let (Ok(()), Some(c)) = (&result, plant.check.as_mut()) {
                // The half-step run follows the same inputs.
                result = c.sim.set_operating_point(op).and_then(|_| if restart { c.sim.start(InitialCondition::Steady) } else { Ok(()) });
            }
            if let Err(e) = result {
                return Err(StepError::Failed(format!("fmi2DoStep at t = {t} s: new inputs {} and {}: {e}", inputs.0, inputs.1)));
            }
            plant.built_for = inputs;
            let msg = if restart {
                format!(
                    "t = {t} s: inputs {} and {} set after fmi2ExitInitializationMode: start equilibrium recomputed",
                    inputs.0, inputs.1
                )
            } else {
                format!("t = {t} s: new inputs {} and {}: operating point updated", inputs.0, inputs.1)
            };
            log.log(Status::Ok, &msg);
            if restart {
                self.reset_stats_to_current();
            }
            self.note_journal_hold(log);
        }
        let plant = self.plant.as_mut().expect("checked above");
        let asm = plant.sim.assembly().clone();
        let mut st = Stats::starting_at(&plant.sim);
        let whole = {
            let n = ((h + plant.sim.carry) / dt).round();
            n >= 1.0 && (h + plant.sim.carry - n * dt).abs() <= 1e-9 * dt
        };
        if plant.check.is_some() && !whole {
            plant.check = None;
            log.log(
                Status::Warning,
                &format!("t = {t} s: time-step check abandoned: the communication step {h} s is not a whole multiple of newmark_step = {dt} s, so the two runs share no sample instants"),
            );
        }
        let mut check = plant.check.take();
        let torques = &plant.torques;
        let record = |sim: &Simulator| {
            st.record(sim, |i| sim.last_mesh_stiffness()[i], asm.bearings.iter().map(|b| b.node));
            if let Some(c) = check.as_mut() {
                ShadowCheck::sample(&c.outputs, sim, torques, &mut c.main);
            }
        };
        if let Err(e) = plant.sim.advance(h, record) {
            return Err(StepError::Failed(format!("fmi2DoStep at t = {t} s, step {h} s: {e}")));
        }
        if st.samples > 0 {
            plant.stats = st;
        }
        if let Some(mut c) = check {
            let mut odd = false; // true before every second half step's sample
            let ShadowCheck { sim: half, half: samples, outputs, .. } = &mut *c;
            let advanced = half.advance(h, |s| {
                // Every second half step is at one of the plant's steps.
                if odd {
                    ShadowCheck::sample(outputs, s, &plant.torques, samples);
                }
                odd = !odd;
            });
            match advanced {
                Err(e) => log.log(Status::Warning, &format!("t = {t} s: time-step check abandoned: the run at newmark_step/2 failed: {e}")),
                // Counted in steps: the time summed over 1e5 steps is off by 1e-12 s.
                Ok(()) if c.main.first().map_or(true, |x| x.len() >= c.plan.samples) => {
                    let r = c.result(dt, plant.sim.operating_point().speed_rad_s);
                    log.log(
                        Status::Ok,
                        &format!("t = {} s: time-step check over the first {} s:\n{}", t + h, c.plan.window_s, r.markdown()),
                    );
                    for w in r.warnings() {
                        log.log(Status::Warning, &w);
                    }
                }
                Ok(()) => plant.check = Some(c),
            }
        }
        // A mesh's first separation in the run, logged once (logEvents).
        if let Some(ct) = plant.sim.contacts() {
            let names = plant.term_names.clone();
            for (i, c) in plant.stats.contact.iter().enumerate() {
                if (c.separated > 0 || c.back > 0) && !plant.separated_once[i] {
                    plant.separated_once[i] = true;
                    log.log(
                        Status::Ok,
                        &format!("t = {} s: {} separates for the first time in this run (flank now {})", t + h, names[i], ct.flank[i]),
                    );
                }
            }
        }
        // Every output must be a number: a finite state can still overflow
        // a statistic (force² of a 1e300 N.m torque).
        let plant = self.plant.as_ref().expect("checked above");
        for v in self.table.variables.iter().filter(|v| v.causality == Causality::Output) {
            let x = output(plant, v.role);
            if !x.is_finite() {
                return Err(StepError::Failed(format!(
                    "fmi2DoStep at t = {t} s: output {} = {x} (inputs {} and {})",
                    v.name, inputs.0, inputs.1
                )));
            }
        }
        let warnings = validity_warnings(plant);
        if self.drive == Drive::Torque {
            self.note_journal_hold(log);
        }
        // Each condition is reported (fmi2Warning) when it starts, not at every step.
        let keys: Vec<String> = warnings.iter().map(|(k, _)| k.clone()).collect();
        let new: Vec<&(String, String)> = warnings.iter().filter(|(k, _)| !self.active_warnings.contains(k)).collect();
        for (_, w) in &new {
            log.log(Status::Warning, &format!("t = {} s: {w}", t + h));
        }
        let status = if new.is_empty() { Status::Ok } else { Status::Warning };
        self.active_warnings = keys;
        Ok(status)
    }

    fn getters_build(&self) -> bool {
        self.plant.is_none()
    }

    fn get_real(&mut self, vr: u32, ctx: &Ctx) -> Result<f64, String> {
        let table = self.variable(vr, "Real")?;
        let v = table.get(vr).expect("checked");
        let p = &self.params;
        let value = match v.role {
            Role::InputSpeed | Role::RotorTorque => self.inputs.0,
            Role::InputTorque | Role::GeneratorTorqueInput => self.inputs.1,
            Role::InitialRotorSpeed => p.initial_rotor_speed,
            Role::NewmarkStep => p.newmark_step,
            Role::IntegratorRhoInf => p.integrator_rho_inf,
            Role::CheckDt => p.check_dt,
            Role::Unbalance(i) => p.unbalances[i],
            Role::Gravity => p.gravity,
            Role::SupportStiffness(i) => p.support_stiffness[i],
            Role::SupportDamping(i) => p.support_damping[i],
            Role::JournalMinSpeed => p.journal_min_speed,
            _ => {
                if self.plant.is_none() {
                    // Outputs asked for in initialization mode: build at the current settings.
                    self.build_plant(ctx.log)?;
                }
                output(self.plant.as_ref().expect("built"), v.role)
            }
        };
        if !value.is_finite() {
            // Never hand out NaN or inf with fmi2OK (e.g. in the Error state
            // after a step that overflowed, or at absurd inputs).
            return Err(format!(
                "{} = {value} is not a finite number (state {:?}; inputs {} and {})",
                v.name, ctx.state, self.inputs.0, self.inputs.1
            ));
        }
        Ok(value)
    }

    fn set_real(&mut self, vr: u32, value: f64, ctx: &Ctx) -> Result<(), String> {
        let table = self.variable(vr, "Real")?;
        let v = table.get(vr).expect("checked");
        if !value.is_finite() {
            return Err(format!("{} = {value}: must be a finite number", v.name));
        }
        self.check_settable(&v.name, v.causality, ctx.state)?;
        let p = &mut self.params;
        let non_negative = |x: f64| if x >= 0.0 { Ok(x) } else { Err(format!("{} = {x}: must be >= 0", v.name)) };
        match v.role {
            Role::InputSpeed | Role::RotorTorque => self.inputs.0 = value,
            Role::InputTorque | Role::GeneratorTorqueInput => self.inputs.1 = value,
            Role::InitialRotorSpeed => {
                let limit = 10.0 * self.base_model.rated_input_speed_rad_s.unwrap_or(100.0);
                if value.abs() > limit {
                    return Err(format!("{} = {value}: beyond 10 x the rated speed ({limit} rad/s)", v.name));
                }
                p.initial_rotor_speed = value
            }
            Role::NewmarkStep => {
                let (lo, hi) = NEWMARK_STEP_RANGE;
                if !(value >= lo && value <= hi) {
                    return Err(format!("{} = {value} s: must lie in [{lo}, {hi}] s", v.name));
                }
                p.newmark_step = value
            }
            Role::IntegratorRhoInf => {
                if !(0.0..=1.0).contains(&value) {
                    return Err(format!("{} = {value}: must lie in [0, 1] (1 = Newmark average acceleration)", v.name));
                }
                p.integrator_rho_inf = value
            }
            Role::CheckDt => p.check_dt = non_negative(value)?,
            Role::Unbalance(i) => p.unbalances[i] = non_negative(value)?,
            Role::Gravity => p.gravity = non_negative(value)?,
            Role::SupportStiffness(i) => p.support_stiffness[i] = non_negative(value)?,
            Role::SupportDamping(i) => p.support_damping[i] = non_negative(value)?,
            Role::JournalMinSpeed => p.journal_min_speed = non_negative(value)?,
            _ => return Err(format!("{} is an output and cannot be set", v.name)),
        }
        if v.causality == Causality::Parameter && !self.set_by_user.contains(&v.role) {
            self.set_by_user.push(v.role);
        }
        if ctx.state != FmiState::StepComplete {
            // Settings changed before the run: any provisional plant is stale.
            self.plant = None;
        }
        Ok(())
    }

    fn get_integer(&mut self, vr: u32, ctx: &Ctx) -> Result<i32, String> {
        let table = self.variable(vr, "Integer")?;
        match table.get(vr).expect("checked").role {
            Role::BearingModel => Ok(self.params.bearing_model),
            Role::MeshStiffnessModel => Ok(self.params.mesh_stiffness_model),
            Role::MaxInternalSteps => Ok(self.params.max_internal_steps),
            Role::ReducedModes => Ok(self.params.reduced_modes),
            role @ Role::Contact(..) => {
                if self.plant.is_none() {
                    // Outputs asked for in initialization mode: build at the current settings.
                    self.build_plant(ctx.log)?;
                }
                Ok(output(self.plant.as_ref().expect("built"), role) as i32)
            }
            r => unreachable!("Integer variable without a getter: {r:?}"),
        }
    }

    fn set_integer(&mut self, vr: u32, value: i32, ctx: &Ctx) -> Result<(), String> {
        let table = self.variable(vr, "Integer")?;
        let v = table.get(vr).expect("checked");
        self.check_settable(&v.name, v.causality, ctx.state)?;
        let (lo, hi) = v.int_range();
        if !(lo..=hi).contains(&value) {
            return Err(format!("{} = {value}: must lie in [{lo}, {hi}]", v.name));
        }
        match v.role {
            Role::MaxInternalSteps => self.params.max_internal_steps = value,
            Role::ReducedModes => self.params.reduced_modes = value,
            Role::BearingModel => self.params.bearing_model = value,
            Role::MeshStiffnessModel => self.params.mesh_stiffness_model = value,
            r => unreachable!("Integer variable without a setter: {r:?}"),
        }
        self.plant = None;
        Ok(())
    }

    fn get_boolean(&mut self, vr: u32, _ctx: &Ctx) -> Result<bool, String> {
        let table = self.variable(vr, "Boolean")?;
        match table.get(vr).expect("checked").role {
            Role::StartAtEquilibrium => Ok(self.params.start_at_equilibrium),
            r => unreachable!("Boolean variable without a getter: {r:?}"),
        }
    }

    fn set_boolean(&mut self, vr: u32, value: bool, ctx: &Ctx) -> Result<(), String> {
        let table = self.variable(vr, "Boolean")?;
        let v = table.get(vr).expect("checked");
        self.check_settable(&v.name, v.causality, ctx.state)?;
        self.params.start_at_equilibrium = value;
        self.plant = None;
        Ok(())
    }

    fn get_string(&mut self, vr: u32, _ctx: &Ctx) -> Result<String, String> {
        self.variable(vr, "String")?;
        Ok(self.params.model_file.clone())
    }

    fn set_string(&mut self, vr: u32, value: &str, ctx: &Ctx) -> Result<(), String> {
        let table = self.variable(vr, "String")?;
        let v = table.get(vr).expect("checked");
        self.check_settable(&v.name, v.causality, ctx.state)?;
        self.params.model_file = value.to_string();
        self.plant = None;
        Ok(())
    }

    /// Parameters and inputs: all a setter changes (besides dropping a
    /// provisional plant, which is rebuilt on demand).
    fn settings(&self) -> (Params, (f64, f64)) {
        (self.params.clone(), self.inputs)
    }

    fn restore_settings(&mut self, s: (Params, (f64, f64))) {
        self.params = s.0;
        self.inputs = s.1;
    }

    fn save(&self) -> Saved {
        Saved { inputs: self.inputs, params: self.params.clone(), plant: self.plant.clone(), first_step_pending: self.first_step_pending }
    }

    fn restore(&mut self, s: &Saved) {
        self.inputs = s.inputs;
        self.params = s.params.clone();
        self.plant = s.plant.clone();
        self.first_step_pending = s.first_step_pending;
    }

    fn serialize_saved(&self, s: &Saved) -> SerialState {
        SerialState {
            first_step_pending: s.first_step_pending,
            inputs: s.inputs,
            params: s.params.clone(),
            plant: s.plant.as_ref().map(|p| SerialPlant {
                state: p.sim.state.clone(),
                phase: p.sim.phase,
                reference_speed: p.sim.operating_point().speed_rad_s,
                bearings: p.sim.bearing_record(),
                carry: p.sim.carry,
                built_for: p.built_for,
                stats: p.stats.clone(),
                contact_flanks: p.sim.contacts().map_or(Vec::new(), |c| c.flank.clone()),
                contact_forces: p.sim.contacts().map_or(Vec::new(), |c| c.force.clone()),
                separated_once: p.separated_once.clone(),
            }),
        }
    }

    fn deserialize_saved(&mut self, ser: SerialState, ctx: &Ctx) -> Result<Saved, String> {
        self.check_serial(&ser)?;
        let plant = match ser.plant {
            None => None,
            Some(sp) => {
                // Rebuild the operating point's system, then overwrite the state.
                let saved = (self.params.clone(), self.inputs, self.plant.take());
                self.params = ser.params.clone();
                self.inputs = sp.built_for;
                let built = self.build_plant(ctx.log).and_then(|_| {
                    let p = self.plant.as_mut().expect("built");
                    let op = p.sim.operating_point();
                    p.sim.restore_operating_point(OperatingPoint { speed_rad_s: sp.reference_speed, ..op }, &sp.bearings)
                });
                let mut plant = self.plant.take();
                self.params = saved.0;
                self.inputs = saved.1;
                self.plant = saved.2;
                built?;
                let p = plant.as_mut().expect("built");
                let n = p.sim.assembly().n_dof;
                if sp.state.q.len() != n || sp.state.v.len() != n || sp.state.a.len() != n {
                    return Err(format!("saved state has {} DOFs, the model built from the parameters has {n}", sp.state.q.len()));
                }
                p.sim.phase = sp.phase;
                p.sim.set_state(sp.state)?;
                p.sim.set_contact_flanks(&sp.contact_flanks, &sp.contact_forces)?;
                if sp.separated_once.len() == p.separated_once.len() {
                    p.separated_once = sp.separated_once;
                }
                p.sim.carry = sp.carry;
                p.stats = sp.stats;
                // The half-step run is not part of a state: a restored
                // plant is not checked.
                p.check = None;
                plant
            }
        };
        Ok(Saved { inputs: ser.inputs, params: ser.params, plant, first_step_pending: ser.first_step_pending })
    }
}

/// Where the linear model stops being trustworthy: a mesh deflection over
/// 2 % of the normal module (tooth contact is no longer a small
/// perturbation: 10 kN·m on the default model gives 0.44 mm, 17 %), a
/// journal film's static eccentricity over 0.9 (the refusal is at 0.95).
fn validity_warnings(p: &Plant) -> Vec<(String, String)> {
    let sim = &p.sim;
    let asm = sim.assembly();
    let mut w = Vec::new();
    // Stage springs are numbered over every stage, SPRINGS_PER_PLANET per planet.
    let per = crate::elements::planetary::SPRINGS_PER_PLANET;
    let mut first = 0;
    for (k, st) in asm.stages.iter().enumerate() {
        let mn = st.sun_pair.normal_module;
        for p in 0..st.n_planets() {
            for (j, name) in [(0, "sun"), (1, "ring")] {
                let idx = first + per * p + j;
                let term = asm.meshes.len() + idx;
                let d = match sim.contact(term) {
                    Some(_) => sim.stage_spring_force(idx) / sim.last_mesh_stiffness()[term].max(f64::MIN_POSITIVE),
                    None => sim.stage_spring_deflection(idx),
                };
                if d.abs() > 0.02 * mn {
                    w.push((format!("stage {k} planet {p} {name}"), format!(
                        "{}: planet {} {name} mesh deflection {d:.3e} m is {:.1} % of the normal module {mn} m (over 2 %): the linear mesh model is outside its range",
                        st.name,
                        p + 1,
                        100.0 * d.abs() / mn
                    )));
                }
            }
        }
        first += per * st.n_planets();
    }
    if let Some(ct) = sim.contacts() {
        let names = &p.term_names;
        for (i, c) in p.stats.contact.iter().enumerate() {
            if sim.contact(i).is_some() && ct.unsettled[i] > c.unsettled_before {
                w.push((format!("unsettled {i}"), format!(
                    "{}: the tooth-contact active set did not settle within {} solves in {} internal step(s) of the last communication step; the last state was kept (take a smaller newmark_step)",
                    names[i],
                    crate::analysis::newmark::CONTACT_ITERATION_CAP,
                    ct.unsettled[i] - c.unsettled_before
                )));
            }
        }
    }
    for (i, m) in asm.meshes.iter().enumerate() {
        // A mesh with backlash separates by design: only the compression
        // of the flank in contact is a range question.
        let d = match sim.contact(i) {
            Some(_) => sim.mesh_force(i) / sim.mesh_stiffness_of(i).max(f64::MIN_POSITIVE),
            None => sim.mesh_deflection(i),
        };
        let mn = m.geometry.normal_module;
        if d.abs() > 0.02 * mn {
            w.push((format!("mesh {i}"), format!(
                "mesh {}-{}: deflection {d:.3e} m is {:.1} % of the normal module {mn} m (over 2 %): the linear mesh model is outside its range",
                m.driver_node,
                m.driven_node,
                100.0 * d.abs() / mn
            )));
        }
    }
    if sim.operating_point().bearings == BearingKind::Journal {
        for (site, (_, _, e0)) in asm.bearings.iter().zip(sim.bearing_terms()) {
            if let Some(j) = site.journal {
                let e = e0.norm() / j.radial_clearance_m;
                if e > 0.9 {
                    w.push((
                        format!("journal {}", site.node),
                        format!("journal bearing at node {}: static eccentricity ratio {e:.3} is over 0.9 (refused at 0.95)", site.node),
                    ));
                }
            }
        }
    }
    w
}

/// An output's value from the plant.
fn output(p: &Plant, role: Role) -> f64 {
    if let Some(x) = state_output(&p.sim, &p.torques, role) {
        return x;
    }
    let sim = &p.sim;
    match role {
        Role::Bearing(i, _) => p.stats.r_max[i],
        Role::Mesh(i, 3) => (p.stats.force_sq_sum[i] / p.stats.samples.max(1) as f64).sqrt(),
        Role::Mesh(i, _) => p.stats.force_max[i],
        Role::Contact(i, k) => {
            let Some(c) = p.stats.contact.get(i) else { return f64::NAN };
            let n = p.stats.samples.max(1) as f64;
            match k {
                0 => sim.contact(i).map_or(f64::NAN, f64::from),
                // No internal step yet (before the first fmi2DoStep): the current force.
                1 if p.stats.samples > 0 => c.force_min,
                1 => sim.contacts().map_or(f64::NAN, |ct| ct.force[i]),
                2 => c.separated as f64 / n,
                3 => c.back as f64 / n,
                _ => c.impacts as f64,
            }
        }
        _ => f64::NAN,
    }
}

/// An output that follows from the simulator's state (and the shaft-torque
/// probes) alone, with no per-step statistics: what the time-step check
/// can sample in its half-step run too; `None` for the other roles.
fn state_output(sim: &Simulator, torques: &[crate::assembly::TorqueProbe], role: Role) -> Option<f64> {
    let asm = sim.assembly();
    let q = |node: usize, d: usize| sim.state.q[dof_index(node, d)];
    Some(match role {
        Role::Bearing(i, k @ 0..=3) => {
            let node = asm.bearings[i].node;
            match k {
                0 => q(node, dof::X),
                1 => q(node, dof::Y),
                2 => sim.bearing_force(i).0,
                _ => sim.bearing_force(i).1,
            }
        }
        Role::Gear(node, k) => q(node, [dof::X, dof::Y, dof::TZ][k as usize]),
        Role::Mesh(i, k @ 0..=2) => match k {
            0 => sim.mesh_deflection(i),
            1 => sim.mesh_force(i),
            _ => sim.mesh_stiffness_of(i),
        },
        Role::OutputSpeed => {
            let node = asm.model.generator_node_or_support().expect("the table has output_speed only with a generator node");
            asm.topology.eta_of_node(node) * sim.operating_point().speed_rad_s + sim.state.v[dof_index(node, dof::TZ)]
        }
        Role::InputShaftTorque | Role::GeneratorShaftTorque | Role::GeneratorTorqueOutput => {
            let name = match role {
                Role::InputShaftTorque => "input_shaft_torque",
                Role::GeneratorShaftTorque => "generator_shaft_torque",
                _ => "generator_torque",
            };
            torques.iter().find(|t| t.name == name).map_or(f64::NAN, |t| t.value(&sim.state.q, &sim.state.v))
        }
        Role::StageSpring(j) => sim.stage_spring_force(j),
        Role::RotorSpeed => sim.node_speed(asm.model.input_node),
        Role::RotorAzimuth => sim.input_angle(),
        Role::GeneratorSpeed => {
            let node = asm.model.generator_node_or_support().expect("the torque drive has a generator node");
            sim.node_speed(node)
        }
        Role::TrainSpeed => sim.train_speed(),
        _ => return None,
    })
}

impl Drivetrain {
    /// Everything in a saved state that this instance's model and the
    /// setters would refuse, refused here too (a checksum catches damage,
    /// this catches states written by hand or by another build).
    fn check_serial(&self, s: &SerialState) -> Result<(), String> {
        let finite = |name: &str, v: f64| if v.is_finite() { Ok(()) } else { Err(format!("{name} = {v} is not finite")) };
        let len = |name: &str, got: usize, want: usize| {
            if got == want {
                Ok(())
            } else {
                Err(format!("{name} has {got} entries, the model needs {want}"))
            }
        };
        finite("inputs.0", s.inputs.0)?;
        finite("inputs.1", s.inputs.1)?;
        let p = &s.params;
        check_params(p, &self.base_model)?;
        if let Some(sp) = &s.plant {
            let m = &self.base_model;
            let n_dof = m.validate().map_err(|e| e.to_string())?.n_dof;
            for (name, v) in [("state.q", &sp.state.q), ("state.v", &sp.state.v), ("state.a", &sp.state.a)] {
                len(name, v.len(), n_dof)?;
                if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                    return Err(format!("{name} holds {x}"));
                }
            }
            for (name, v) in [("state.t", sp.state.t), ("phase", sp.phase), ("reference_speed", sp.reference_speed), ("carry", sp.carry)] {
                finite(name, v)?;
            }
            if !(sp.carry >= 0.0 && sp.carry < crate::analysis::time_response::MIN_STEP_FRACTION * p.newmark_step) {
                return Err(format!("carry = {} s is outside [0, 1e-3 x newmark_step)", sp.carry));
            }
            finite("built_for.0", sp.built_for.0)?;
            finite("built_for.1", sp.built_for.1)?;
            len("bearings.terms", sp.bearings.terms.len(), m.bearings.len())?;
            if sp.bearings.terms.iter().flatten().any(|x| !x.is_finite()) {
                return Err("bearing terms hold a non-finite value".into());
            }
            len("stats.force_sq_sum", sp.stats.force_sq_sum.len(), m.meshes.len())?;
            len("stats.force_max", sp.stats.force_max.len(), m.meshes.len())?;
            len("stats.r_max", sp.stats.r_max.len(), m.bearings.len())?;
            if sp.stats.force_sq_sum.iter().chain(&sp.stats.r_max).any(|x| !(x.is_finite() && *x >= 0.0)) {
                return Err("step statistics must be finite and >= 0".into());
            }
            if !sp.stats.contact.is_empty() && sp.stats.contact.len() != sp.contact_flanks.len() {
                return Err(format!("stats.contact has {} entries, contact_flanks {}", sp.stats.contact.len(), sp.contact_flanks.len()));
            }
            if sp.stats.contact.iter().any(|c| !c.force_min.is_finite() || !(-1..=1).contains(&c.flank)) {
                return Err("stats.contact holds a non-finite force or a flank outside -1..=1".into());
            }
            if sp.stats.force_max.iter().any(|x| !x.is_finite() && *x != f64::NEG_INFINITY) {
                return Err("stats.force_max holds a non-finite value".into());
            }
        }
        Ok(())
    }
}

/// The parameter ranges the setters enforce, for states restored whole.
fn check_params(p: &Params, model: &Model) -> Result<(), String> {
    let range = |name: &str, v: f64, lo: f64, hi: f64| {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            Err(format!("{name} = {v} is outside [{lo}, {hi}]"))
        }
    };
    if !(1..=2).contains(&p.bearing_model) {
        return Err(format!("bearing_model = {} must be 1 or 2", p.bearing_model));
    }
    if !(1..=2).contains(&p.mesh_stiffness_model) {
        return Err(format!("mesh_stiffness_model = {} must be 1 or 2", p.mesh_stiffness_model));
    }
    range("newmark_step", p.newmark_step, NEWMARK_STEP_RANGE.0, NEWMARK_STEP_RANGE.1)?;
    range("integrator_rho_inf", p.integrator_rho_inf, 0.0, 1.0)?;
    range("gravity", p.gravity, 0.0, f64::MAX)?;
    range("journal_min_speed", p.journal_min_speed, 0.0, f64::MAX)?;
    range("initial_rotor_speed", p.initial_rotor_speed, -f64::MAX, f64::MAX)?;
    if p.unbalances.len() != model.unbalances.len()
        || p.support_stiffness.len() != model.torsional_supports.len()
        || p.support_damping.len() != model.torsional_supports.len()
    {
        return Err("parameter vectors do not match the model's unbalances and supports".into());
    }
    for (name, v) in p
        .unbalances
        .iter()
        .map(|v| ("unbalance", *v))
        .chain(p.support_stiffness.iter().map(|v| ("support stiffness", *v)))
        .chain(p.support_damping.iter().map(|v| ("support damping", *v)))
    {
        range(name, v, 0.0, f64::MAX)?;
    }
    if p.max_internal_steps < 1 {
        return Err(format!("max_internal_steps = {} must be >= 1", p.max_internal_steps));
    }
    if p.reduced_modes < 0 {
        return Err(format!("reduced_modes = {} must be >= 0", p.reduced_modes));
    }
    Ok(())
}

/// The Newmark steps the FMU accepts [s]: below 1e-7 s a 1 s communication
/// step would take 1e7 internal steps; above 1e-3 s no mesh is resolved.
pub const NEWMARK_STEP_RANGE: (f64, f64) = (1e-7, 1e-3);

/// The drivetrain's part of a serialised FMU state (the generic frame adds
/// the GUID, FMI state and time): enough to rebuild the plant in a fresh
/// instance of the same FMU and continue bit for bit.
#[derive(Serialize, Deserialize)]
pub struct SerialState {
    #[serde(default)]
    pub first_step_pending: bool,
    pub inputs: (f64, f64),
    pub params: Params,
    pub plant: Option<SerialPlant>,
}

#[derive(Serialize, Deserialize)]
pub struct SerialPlant {
    pub state: crate::analysis::newmark::State,
    pub phase: f64,
    /// Input-shaft speed of the operating point (torque drive: Ω_ref) [rad/s].
    pub reference_speed: f64,
    /// The operating point's bearing terms, restored as saved.
    pub bearings: crate::analysis::time_response::BearingRecord,
    /// Time carried into the next step [s].
    pub carry: f64,
    pub built_for: (f64, f64),
    pub stats: Stats,
    /// Each mesh term's contact flank (empty without backlash).
    #[serde(default)]
    pub contact_flanks: Vec<i8>,
    /// Each mesh term's force at the last internal step [N].
    #[serde(default)]
    pub contact_forces: Vec<f64>,
    #[serde(default)]
    pub separated_once: Vec<bool>,
}

#[cfg(test)]
mod uri_tests {
    use super::uri_to_path;

    #[test]
    fn posix_file_uris() {
        for (uri, want) in [
            ("file:///tmp/fmu/resources", "/tmp/fmu/resources"),
            ("file://localhost/tmp/r", "/tmp/r"),
            ("file:/tmp/r", "/tmp/r"),
            ("file:///tmp/with%20space/r%C3%A9sum%C3%A9", "/tmp/with space/résumé"),
            ("/plain/path", "/plain/path"),
            ("relative.json", "relative.json"),
        ] {
            assert_eq!(uri_to_path(uri, false).unwrap(), want, "{uri}");
        }
        let e = uri_to_path("file://server/share/r", false).unwrap_err();
        assert!(e.contains("\"server\""), "{e}");
    }

    #[test]
    fn windows_file_uris() {
        for (uri, want) in [
            ("file:///C:/Users/me/fmu/resources", r"C:\Users\me\fmu\resources"),
            ("file:///c|/x", r"c:\x"),
            ("file://C:/x/y", r"C:\x\y"),
            ("file:/D:/x", r"D:\x"),
            ("file://localhost/C:/x", r"C:\x"),
            ("file://server/share/fmu/resources", r"\\server\share\fmu\resources"),
            ("file:///C:/Program%20Files/%E2%82%AC/r", r"C:\Program Files\€\r"),
            ("file:///%E2%82%AC", r"\€"),
            (r"C:\plain\path", r"C:\plain\path"),
        ] {
            assert_eq!(uri_to_path(uri, true).unwrap(), want, "{uri}");
        }
    }
}
