//! The controller FMU's model behind the generic FMI layer: a Bladed-style
//! DISCON library (ROSCO's, by default) called through the avrSWAP array
//! exactly as ROSCO's own Python `ControllerInterface` calls it (the same
//! records, in single precision, the array kept between calls).
//!
//! Timing: the controller samples its inputs at the start of a
//! communication step and is called once per sample time `controller_dt`
//! inside it (inputs held); its commands are the outputs after the step.
//! So a command computed from the measurements at t_k acts from t_k+1:
//! one step of computation delay, and no output depends directly on an
//! input (no algebraic loop for any master). Before the first step the
//! commands are the measured values (`generator_torque_feedback`,
//! `measured_pitch`): the operating point the run starts from.
//!
//! Initialisation: fmi2ExitInitializationMode loads the library and makes
//! its first call (status 0: it reads DISCON.IN), so a bad file or a
//! refusal is reported there; that copy is then closed, and the first
//! step starts a fresh one with status 0 on the inputs of that step, then
//! its first regular call. So the controller starts from what its inputs
//! are when the run starts, whatever a master's initialisation passes set
//! (an FMU container sets the inputs it cannot order yet to 0 during
//! initialisation).
//!
//! A DISCON library keeps its state in its own globals, so each load is a
//! private copy of the library in the instance's temporary folder (which
//! also receives the controller's output files, e.g. ROSCO's `.RO.dbg`),
//! removed with the instance. No FMU state can be saved.

use super::logging::Status;
use super::slave::{check_settable, resource_json, Ctx, Slave, StepError};
use super::variables::{Causality, ControllerManifest, ControllerRole, Role, StartValue, VariableTable, CONTROLLER_RESOURCE};
use std::ffi::{c_char, CString};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// avrSWAP length: ROSCO's extended interface (Ext_Interface = 1) reads
/// records 1001–1018 on every call; 3000 also covers its cable and StC
/// records (2601+, 2801+). ROSCO's Python default of 500 would make those
/// out-of-bounds reads.
const AVR_SIZE: usize = 3000;
/// The message buffer, and the length declared to the library (avrSWAP(49)).
const MSG_BUFFER: usize = 1000;
const MSG_DECLARED: f32 = 500.0;

/// avrSWAP records, numbered from 1 as the Bladed interface and ROSCO do.
mod rec {
    pub const STATUS: usize = 1;
    pub const TIME: usize = 2;
    pub const DT: usize = 3;
    pub const PITCH_1: usize = 4;
    pub const POWER: usize = 15;
    pub const GENERATOR_SPEED: usize = 20;
    pub const ROTOR_SPEED: usize = 21;
    pub const GENERATOR_TORQUE: usize = 23;
    pub const YAW_ERROR: usize = 24;
    pub const WIND_SPEED: usize = 27;
    pub const PITCH_CONTROL: usize = 28;
    pub const PITCH_2: usize = 33;
    pub const PITCH_3: usize = 34;
    pub const NACELLE_HEADING: usize = 37;
    pub const PITCH_COMMAND: usize = 42;
    pub const TORQUE_COMMAND: usize = 47;
    pub const MSG_LENGTH: usize = 49;
    pub const INFILE_LENGTH: usize = 50;
    pub const OUTNAME_LENGTH: usize = 51;
    pub const CHAR_BUFFER: usize = 52;
    pub const TOWER_TOP_ACCELERATION: usize = 53;
    pub const BLADES: usize = 61;
    pub const NACELLE_ACCELERATION: usize = 83;
}

type DisconFn = unsafe extern "C" fn(*mut f32, *mut i32, *const c_char, *const c_char, *mut c_char);

/// One loaded copy of the DISCON library.
struct Discon {
    _lib: libloading::Library,
    _deps: Vec<libloading::Library>,
    call: DisconFn,
    avr: Vec<f32>,
    infile: CString,
    outname: CString,
    msg: Vec<u8>,
    /// The measurements of the last call while the library's run is open
    /// (between its status-0 and status-(-1) calls).
    open: Option<Measured>,
}

impl Drop for Discon {
    /// Closes the library's run (status -1: ROSCO closes its output files)
    /// before the library goes: a Fortran unit left open in the shared
    /// runtime would refuse the next copy's file.
    fn drop(&mut self) {
        if let Some(m) = self.open {
            self.call(-1, &m);
        }
    }
}

/// What one DISCON call measured.
#[derive(Debug, Clone, Copy)]
struct Measured {
    time_s: f64,
    dt_s: f64,
    generator_speed: f64,
    rotor_speed: f64,
    wind_speed: f64,
    pitch: f64,
    generator_torque: f64,
    efficiency: f64,
}

impl Discon {
    /// Loads private copy number `n` of `library` (after `deps`) from `dir`.
    fn load(library: &Path, deps: &[PathBuf], infile: &Path, dir: &Path, n: u32) -> Result<Discon, String> {
        let _deps = load_dependencies(deps)?;
        let stem = library.file_stem().ok_or_else(|| format!("controller library {}: no file name", library.display()))?;
        // A new name (a new file) per load: the loader never hands back a
        // copy that is still mapped, with its old globals.
        let copy = dir.join(format!("{}-{n}.so", stem.to_string_lossy()));
        std::fs::copy(library, &copy)
            .map_err(|e| format!("cannot copy the controller library {} to {}: {e}", library.display(), copy.display()))?;
        // SAFETY: the packaged DISCON library; its initialisers are a Fortran
        // runtime's, run once for this private copy.
        let lib = unsafe { libloading::Library::new(&copy) }
            .map_err(|e| format!("cannot load the controller library {}: {e}", library.display()))?;
        // Mapped now: the file can go (resets do not fill the folder; its
        // inode lives until the copy is unloaded, so no later copy reuses it).
        let _ = std::fs::remove_file(&copy);
        // SAFETY: the Bladed interface's signature (ROSCO's DISCON.F90, BIND(C)).
        let call: DisconFn = unsafe { lib.get::<DisconFn>(b"DISCON\0") }
            .map(|f| *f)
            .map_err(|e| format!("controller library {}: no DISCON function: {e}", library.display()))?;
        let text = |p: &Path, what: &str| {
            CString::new(p.to_string_lossy().as_bytes()).map_err(|_| format!("{what} {} contains a NUL byte", p.display()))
        };
        Ok(Discon {
            infile: text(infile, "discon_file")?,
            outname: text(&dir.join("controller"), "working folder")?,
            _lib: lib,
            _deps,
            call,
            avr: vec![0.0; AVR_SIZE],
            msg: vec![0; MSG_BUFFER],
            open: None,
        })
    }

    fn set(&mut self, record: usize, value: f64) {
        self.avr[record - 1] = value as f32;
    }

    fn get(&self, record: usize) -> f64 {
        f64::from(self.avr[record - 1])
    }

    /// One call with status `status` (0 first, 1 running, -1 last); returns
    /// aviFAIL and the library's message.
    fn call(&mut self, status: i32, m: &Measured) -> (i32, String) {
        use rec::*;
        if status == 0 {
            // ControllerInterface.init_discon's records.
            self.set(BLADES, 3.0);
            self.set(PITCH_CONTROL, 1.0);
            self.set(MSG_LENGTH, f64::from(MSG_DECLARED));
            self.set(INFILE_LENGTH, self.infile.as_bytes().len() as f64);
            self.set(OUTNAME_LENGTH, self.outname.as_bytes().len() as f64);
            self.set(CHAR_BUFFER, f64::from(MSG_DECLARED));
        }
        self.set(STATUS, f64::from(status));
        self.set(TIME, m.time_s);
        self.set(DT, m.dt_s);
        for r in [PITCH_1, PITCH_2, PITCH_3] {
            self.set(r, m.pitch);
        }
        self.set(POWER, m.generator_speed * m.generator_torque * m.efficiency);
        self.set(GENERATOR_TORQUE, m.generator_torque);
        self.set(GENERATOR_SPEED, m.generator_speed);
        self.set(ROTOR_SPEED, m.rotor_speed);
        self.set(YAW_ERROR, 0.0);
        self.set(WIND_SPEED, m.wind_speed);
        self.set(NACELLE_HEADING, 0.0);
        self.set(NACELLE_ACCELERATION, 0.0);
        self.set(TOWER_TOP_ACCELERATION, 0.0);
        self.msg.fill(0);
        let mut fail: i32 = 0;
        // SAFETY: avrSWAP holds AVR_SIZE records (ROSCO reads at most 2800 or
        // so), the strings are NUL-terminated and as long as declared, the
        // message buffer is MSG_BUFFER > MSG_DECLARED bytes.
        unsafe {
            (self.call)(self.avr.as_mut_ptr(), &mut fail, self.infile.as_ptr(), self.outname.as_ptr(), self.msg.as_mut_ptr() as *mut c_char)
        };
        // A failed call leaves no run to close (ROSCO opens its files only
        // after a successful one, and a half-read parameter file must not
        // be called again).
        self.open = if status < 0 || fail < 0 { None } else { Some(*m) };
        let end = self.msg.iter().position(|&b| b == 0).unwrap_or(self.msg.len());
        (fail, String::from_utf8_lossy(&self.msg[..end]).trim().to_string())
    }
}

/// Loads the libraries a DISCON library needs, each by its packaged path,
/// in whatever order resolves (a library is retried once those it needs are
/// loaded): the library's own dependencies then resolve by soname.
fn load_dependencies(deps: &[PathBuf]) -> Result<Vec<libloading::Library>, String> {
    let mut loaded = Vec::new();
    let mut pending: Vec<&PathBuf> = deps.iter().collect();
    while !pending.is_empty() {
        let mut last = String::new();
        let before = pending.len();
        pending.retain(|p| {
            // SAFETY: runtime libraries packaged with the controller.
            match unsafe { libloading::Library::new(p) } {
                Ok(l) => {
                    loaded.push(l);
                    false
                }
                Err(e) => {
                    last = format!("{}: {e}", p.display());
                    true
                }
            }
        });
        if pending.len() == before {
            return Err(format!("cannot load the controller library's dependencies: {last}"));
        }
    }
    Ok(loaded)
}

/// Parameters and inputs: everything a setter changes.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSettings {
    /// generator_speed [rad/s], rotor_speed [rad/s], wind_speed [m/s],
    /// measured_pitch [rad], generator_torque_feedback [N.m].
    inputs: [f64; 5],
    dt_s: f64,
    efficiency: f64,
    discon_file: String,
    feedback_from_inputs: bool,
}

pub struct ControllerSlave {
    table: Arc<VariableTable>,
    manifest: Arc<ControllerManifest>,
    resource_dir: PathBuf,
    settings: ControllerSettings,
    /// The library, its dependencies and the parameter file, resolved at
    /// fmi2ExitInitializationMode.
    paths: Option<(PathBuf, Vec<PathBuf>, PathBuf)>,
    /// The running copy (from the first step on). Declared before `dir`:
    /// fields drop in order, so the library is closed before its folder goes.
    discon: Option<Discon>,
    /// The working folder, made at the first initialisation.
    dir: Option<tempfile::TempDir>,
    /// Copies loaded so far (each gets its own file name).
    loads: u32,
    /// The commands in force: generator torque [N.m], pitch [rad].
    commands: Option<(f64, f64)>,
    /// The last call's measured electrical power [W].
    power_w: f64,
    calls: i32,
}

impl ControllerSlave {
    fn defaults(table: &VariableTable, m: &ControllerManifest) -> ControllerSettings {
        let real = |r: ControllerRole| match table.start_of(&[Role::Controller(r)]) {
            Some(StartValue::Real(x)) => *x,
            other => unreachable!("{r:?} has a Real start, not {other:?}"),
        };
        use ControllerRole::*;
        ControllerSettings {
            inputs: [real(GeneratorSpeed), real(RotorSpeed), real(WindSpeed), real(MeasuredPitch), real(GeneratorTorqueFeedback)],
            dt_s: m.dt_s,
            efficiency: m.generator_efficiency,
            discon_file: m.discon_file.clone(),
            feedback_from_inputs: false,
        }
    }

    /// A resources-relative (or absolute, or file URI) path.
    fn resource_path(&self, what: &str, file: &str) -> Result<PathBuf, String> {
        let p = PathBuf::from(super::drivetrain::file_uri_path(file).map_err(|e| format!("{what}: {e}"))?);
        Ok(if p.is_relative() { self.resource_dir.join(p) } else { p })
    }

    /// The commands in force (the measured values before the first call).
    fn commands(&self) -> (f64, f64) {
        self.commands.unwrap_or((self.settings.inputs[4], self.settings.inputs[3]))
    }

    fn measured(&self, time_s: f64) -> Measured {
        let s = &self.settings;
        let (torque, pitch) = if s.feedback_from_inputs { (s.inputs[4], s.inputs[3]) } else { self.commands() };
        Measured {
            time_s,
            dt_s: s.dt_s,
            generator_speed: s.inputs[0],
            rotor_speed: s.inputs[1],
            wind_speed: s.inputs[2],
            pitch,
            generator_torque: torque,
            efficiency: s.efficiency,
        }
    }

    /// One call; a failure (aviFAIL < 0) is the library's message.
    fn call(&mut self, status: i32, time_s: f64, ctx: &Ctx) -> Result<(), String> {
        let m = self.measured(time_s);
        let discon = self.discon.as_mut().expect("loaded at fmi2ExitInitializationMode");
        let (fail, msg) = discon.call(status, &m);
        self.calls += 1;
        self.power_w = m.generator_speed * m.generator_torque * m.efficiency;
        if fail < 0 {
            return Err(format!("the controller failed at t = {time_s} s (aviFAIL = {fail}): {msg}"));
        }
        if fail > 0 && !msg.is_empty() {
            ctx.log.log(Status::Warning, &format!("controller at t = {time_s} s: {msg}"));
        }
        if status == 1 {
            let (torque, pitch) = (discon.get(rec::TORQUE_COMMAND), discon.get(rec::PITCH_COMMAND));
            if !(torque.is_finite() && pitch.is_finite()) {
                return Err(format!("the controller returned generator torque {torque} N.m and pitch {pitch} rad at t = {time_s} s"));
            }
            self.commands = Some((torque, pitch));
        }
        Ok(())
    }

    /// Loads a fresh copy and makes its first call (status 0) at `time_s`.
    fn start(&mut self, time_s: f64, ctx: &Ctx) -> Result<(), String> {
        self.discon = None;
        let (library, deps, infile) = self.paths.as_ref().expect("resolved at fmi2ExitInitializationMode");
        let dir = self.dir.as_ref().expect("made at fmi2ExitInitializationMode").path();
        self.loads += 1;
        self.discon = Some(Discon::load(library, deps, infile, dir, self.loads)?);
        if let Err(e) = self.call(0, time_s, ctx) {
            self.discon = None;
            return Err(e);
        }
        Ok(())
    }

    fn variable(&self, vr: u32, ty: &str) -> Result<(ControllerRole, String, Causality), String> {
        let v = self.table.typed(vr, ty)?;
        let Role::Controller(r) = v.role else { unreachable!("a controller table holds controller roles") };
        Ok((r, v.name.clone(), v.causality))
    }
}

/// Reads the manifest from `resources/controller.json` under the resource URI.
fn packaged_manifest(resource_location: Option<&str>) -> Result<(ControllerManifest, PathBuf), String> {
    resource_json(resource_location, CONTROLLER_RESOURCE, "controller")
}

impl Slave for ControllerSlave {
    const CAN_GET_AND_SET_STATE: bool = false;
    type Saved = ();
    type Serial = ();
    type Settings = ControllerSettings;

    fn instantiate(resource_location: Option<&str>, guid: Option<&str>) -> Result<ControllerSlave, String> {
        let (manifest, dir) = packaged_manifest(resource_location)?;
        let table = VariableTable::for_controller(&manifest);
        if let Some(g) = guid.filter(|g| !g.is_empty()) {
            if g != table.guid() {
                return Err(format!(
                    "GUID {g} does not match this controller FMU's {} (modelDescription.xml and resources disagree)",
                    table.guid()
                ));
            }
        }
        let settings = ControllerSlave::defaults(&table, &manifest);
        Ok(ControllerSlave {
            table: Arc::new(table),
            manifest: Arc::new(manifest),
            resource_dir: dir,
            settings,
            paths: None,
            discon: None,
            dir: None,
            loads: 0,
            commands: None,
            power_w: 0.0,
            calls: 0,
        })
    }

    fn guid(&self) -> String {
        self.table.guid()
    }

    fn reset(&mut self) {
        self.settings = ControllerSlave::defaults(&self.table, &self.manifest);
        // A fresh copy at the next initialisation: the old globals go with it.
        self.discon = None;
        self.paths = None;
        self.commands = None;
        self.power_w = 0.0;
        self.calls = 0;
    }

    fn exit_initialization(&mut self, ctx: &Ctx) -> Result<(), String> {
        let infile = self.resource_path("discon_file", &self.settings.discon_file)?;
        std::fs::File::open(&infile).map_err(|e| format!("discon_file {:?} ({}): {e}", self.settings.discon_file, infile.display()))?;
        let library = self.resource_path("controller library", &self.manifest.library)?;
        let deps = self.manifest.dependencies.iter().map(|d| self.resource_path("controller library", d)).collect::<Result<Vec<_>, _>>()?;
        self.discon = None;
        self.commands = None;
        self.calls = 0;
        if self.dir.is_none() {
            let dir = tempfile::Builder::new()
                .prefix("turbine-controller-")
                .tempdir()
                .map_err(|e| format!("cannot make the controller's working folder in {}: {e}", std::env::temp_dir().display()))?;
            self.dir = Some(dir);
        }
        self.paths = Some((library, deps, infile));
        // The checking call: the library reads its parameter file now.
        self.start(ctx.time, ctx)?;
        self.discon = None;
        self.calls = 0;
        let folder = self.dir.as_ref().map_or(String::new(), |d| d.path().display().to_string());
        ctx.log.log(Status::Ok, &format!("fmi2ExitInitializationMode: the controller read its parameter file; working folder {folder}"));
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, ctx: &Ctx) -> Result<Status, StepError> {
        let dt = self.settings.dt_s;
        let n = (h / dt).round();
        if n < 1.0 || (n * dt - h).abs() > 1e-9 * h || n > 1e7 {
            return Err(StepError::Refused(format!(
                "fmi2DoStep: communicationStepSize = {h} s is not a whole multiple of controller_dt = {dt} s (the controller is called once per controller_dt)"
            )));
        }
        let wind = self.settings.inputs[2];
        if wind <= 0.0 {
            return Err(StepError::Refused(format!("fmi2DoStep: wind_speed = {wind} m/s: must be > 0")));
        }
        if self.discon.is_none() {
            self.start(t, ctx).map_err(|e| StepError::Failed(format!("fmi2DoStep: {e}")))?;
        }
        for j in 0..n as u64 {
            self.call(1, t + j as f64 * dt, ctx).map_err(|e| StepError::Failed(format!("fmi2DoStep: {e}")))?;
        }
        Ok(Status::Ok)
    }

    fn terminate(&mut self, ctx: &Ctx) -> Result<(), String> {
        // The last call (status -1): the controller closes its files.
        if self.discon.is_some() {
            let commands = self.commands;
            let r = self.call(-1, ctx.time, ctx);
            self.commands = commands;
            return r;
        }
        Ok(())
    }

    fn getters_build(&self) -> bool {
        false
    }

    fn get_real(&mut self, vr: u32, _ctx: &Ctx) -> Result<f64, String> {
        let (role, _, _) = self.variable(vr, "Real")?;
        let s = &self.settings;
        use ControllerRole::*;
        Ok(match role {
            GeneratorSpeed => s.inputs[0],
            RotorSpeed => s.inputs[1],
            WindSpeed => s.inputs[2],
            MeasuredPitch => s.inputs[3],
            GeneratorTorqueFeedback => s.inputs[4],
            SampleTime => s.dt_s,
            GeneratorEfficiency => s.efficiency,
            GeneratorTorque => self.commands().0,
            BladePitch => self.commands().1,
            MeasuredPower => self.power_w,
            DisconFile | FeedbackFromInputs | Calls => unreachable!("not Reals"),
        })
    }

    fn set_real(&mut self, vr: u32, value: f64, ctx: &Ctx) -> Result<(), String> {
        let (role, name, causality) = self.variable(vr, "Real")?;
        check_settable(&name, causality, ctx.state)?;
        let positive = |x: f64| if x.is_finite() && x > 0.0 { Ok(x) } else { Err(format!("{name} = {x}: must be finite and > 0")) };
        let finite = |x: f64| if x.is_finite() { Ok(x) } else { Err(format!("{name} = {x}: must be a finite number")) };
        let s = &mut self.settings;
        use ControllerRole::*;
        match role {
            GeneratorSpeed => s.inputs[0] = finite(value)?,
            RotorSpeed => s.inputs[1] = finite(value)?,
            // A master may set 0 while it initialises (an FMU container does for
            // inputs it cannot order yet): a non-positive wind is refused by
            // the step that would use it.
            WindSpeed => s.inputs[2] = finite(value)?,
            MeasuredPitch => s.inputs[3] = finite(value)?,
            GeneratorTorqueFeedback => s.inputs[4] = finite(value)?,
            SampleTime => s.dt_s = positive(value)?,
            GeneratorEfficiency => {
                s.efficiency =
                    if value > 0.0 && value <= 1.0 { value } else { return Err(format!("{name} = {value}: must lie in (0, 1]")) }
            }
            _ => unreachable!("outputs refused by causality"),
        }
        Ok(())
    }

    fn get_integer(&mut self, vr: u32, _ctx: &Ctx) -> Result<i32, String> {
        self.variable(vr, "Integer")?;
        Ok(self.calls)
    }

    fn set_integer(&mut self, vr: u32, _value: i32, ctx: &Ctx) -> Result<(), String> {
        let (_, name, causality) = self.variable(vr, "Integer")?;
        check_settable(&name, causality, ctx.state)
    }

    fn get_boolean(&mut self, vr: u32, _ctx: &Ctx) -> Result<bool, String> {
        self.variable(vr, "Boolean")?;
        Ok(self.settings.feedback_from_inputs)
    }

    fn set_boolean(&mut self, vr: u32, value: bool, ctx: &Ctx) -> Result<(), String> {
        let (_, name, causality) = self.variable(vr, "Boolean")?;
        check_settable(&name, causality, ctx.state)?;
        self.settings.feedback_from_inputs = value;
        Ok(())
    }

    fn get_string(&mut self, vr: u32, _ctx: &Ctx) -> Result<String, String> {
        self.variable(vr, "String")?;
        Ok(self.settings.discon_file.clone())
    }

    fn set_string(&mut self, vr: u32, value: &str, ctx: &Ctx) -> Result<(), String> {
        let (_, name, causality) = self.variable(vr, "String")?;
        check_settable(&name, causality, ctx.state)?;
        if value.is_empty() {
            return Err(format!("{name} is empty: name the controller's parameter file"));
        }
        self.settings.discon_file = value.to_string();
        Ok(())
    }

    fn settings(&self) -> ControllerSettings {
        self.settings.clone()
    }

    fn restore_settings(&mut self, s: ControllerSettings) {
        self.settings = s;
    }

    fn save(&self) {}

    fn restore(&mut self, _s: &()) {}

    fn serialize_saved(&self, _s: &()) {}

    fn deserialize_saved(&mut self, _s: (), _ctx: &Ctx) -> Result<(), String> {
        Err("this FMU cannot restore a state (canGetAndSetFMUstate = false)".into())
    }
}
