//! One FMU instance, generic: the FMI 2.0 Co-Simulation state machine, the
//! communication time, the logger and the FMU-state frame. It knows no
//! drivetrain: everything a value reference names belongs to the
//! [`Slave`] behind it (`drivetrain.rs`), as in the Reference-FMUs.

use super::logging::{Log, Status};
use super::slave::{Ctx, Slave, StepError};
use serde::{Deserialize, Serialize};

/// The instance states of the FMI 2.0 Co-Simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FmiState {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

/// States in which fmi2Get* and fmi2Set* are allowed (FMI 2.0 §4.2.4).
pub const GET_STATES: &[FmiState] =
    &[FmiState::InitializationMode, FmiState::StepComplete, FmiState::StepFailed, FmiState::Terminated, FmiState::Error];
pub const SET_STATES: &[FmiState] = &[FmiState::Instantiated, FmiState::InitializationMode, FmiState::StepComplete];

pub struct Instance<S: Slave> {
    pub name: String,
    pub state: FmiState,
    pub start_time: f64,
    /// The communication time [s]: the last completed step's end.
    pub time: f64,
    pub log: Log,
    pub slave: S,
    /// Strings handed out by the last fmi2GetString (valid until the next).
    pub string_buffer: Vec<std::ffi::CString>,
}

/// What fmi2GetFMUstate saves.
pub struct Snapshot<S: Slave> {
    state: FmiState,
    time: f64,
    slave: S::Saved,
}

impl<S: Slave> Clone for Snapshot<S> {
    fn clone(&self) -> Self {
        Snapshot { state: self.state, time: self.time, slave: self.slave.clone() }
    }
}

/// The serialised FMU state: the generic part and the slave's, one JSON
/// object behind a checksum line.
#[derive(Serialize, Deserialize)]
struct Frame<T> {
    guid: String,
    fmi_state: FmiState,
    time: f64,
    #[serde(flatten)]
    slave: T,
}

/// UUID v5 (SHA-1) of the serialised state, its integrity check.
fn checksum(json: &[u8]) -> String {
    uuid::Uuid::new_v5(&uuid::Uuid::from_bytes(*b"drivetrain-state"), json).to_string()
}

impl<S: Slave> Instance<S> {
    pub fn new(name: &str, slave: S, log: Log) -> Instance<S> {
        Instance {
            name: name.to_string(),
            state: FmiState::Instantiated,
            start_time: 0.0,
            time: 0.0,
            log,
            slave,
            string_buffer: Vec::new(),
        }
    }

    /// Logs `msg` as an error and returns fmi2Error; the state is unchanged.
    pub fn error(&self, msg: &str) -> Status {
        self.log.error(msg)
    }

    /// Refuses a call outside the states it is allowed in.
    pub fn check(&self, func: &str, allowed: &[FmiState]) -> Result<(), Status> {
        if allowed.contains(&self.state) {
            Ok(())
        } else {
            Err(self.error(&format!("{func}: not allowed in state {:?} (allowed: {allowed:?})", self.state)))
        }
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        match self.log.set_debug_logging(on, categories) {
            Ok(()) => Status::Ok,
            Err(e) => self.error(&format!("fmi2SetDebugLogging: {e}")),
        }
    }

    pub fn setup_experiment(&mut self, start_time: f64) -> Status {
        if let Err(s) = self.check("fmi2SetupExperiment", &[FmiState::Instantiated]) {
            return s;
        }
        if !start_time.is_finite() {
            return self.error(&format!("fmi2SetupExperiment: startTime = {start_time} must be finite"));
        }
        self.start_time = start_time;
        self.time = start_time;
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.check("fmi2EnterInitializationMode", &[FmiState::Instantiated]) {
            return s;
        }
        self.state = FmiState::InitializationMode;
        self.time = self.start_time;
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.check("fmi2ExitInitializationMode", &[FmiState::InitializationMode]) {
            return s;
        }
        let ctx = Ctx { state: self.state, log: &self.log, time: self.time };
        if let Err(e) = self.slave.exit_initialization(&ctx) {
            return self.error(&format!("fmi2ExitInitializationMode: {e}"));
        }
        self.state = FmiState::StepComplete;
        Status::Ok
    }

    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.check("fmi2Terminate", &[FmiState::StepComplete, FmiState::StepFailed]) {
            return s;
        }
        let ctx = Ctx { state: self.state, log: &self.log, time: self.time };
        let done = self.slave.terminate(&ctx);
        self.state = FmiState::Terminated;
        match done {
            Ok(()) => Status::Ok,
            Err(e) => self.error(&format!("fmi2Terminate: {e}")),
        }
    }

    pub fn reset(&mut self) {
        self.slave.reset();
        self.state = FmiState::Instantiated;
        self.start_time = 0.0;
        self.time = 0.0;
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if let Err(s) = self.check("fmi2DoStep", &[FmiState::StepComplete]) {
            return s;
        }
        if !(h.is_finite() && h > 0.0) {
            return self.error(&format!("fmi2DoStep: communicationStepSize = {h} must be finite and > 0"));
        }
        if !t.is_finite() || (t - self.time).abs() > 1e-9 * t.abs().max(1.0) {
            return self.error(&format!("fmi2DoStep: currentCommunicationPoint = {t} s differs from the FMU time {} s", self.time));
        }
        let ctx = Ctx { state: self.state, log: &self.log, time: self.time };
        match self.slave.do_step(t, h, &ctx) {
            Ok(status) => {
                self.time = t + h;
                status
            }
            Err(StepError::Refused(e)) => self.error(&e),
            Err(StepError::Failed(e)) => {
                self.state = FmiState::Error;
                self.error(&e)
            }
        }
    }

    /// Reads every value reference into `out` (or none, on the first refusal).
    pub fn get<T>(&mut self, func: &str, vrs: &[u32], out: &mut [T], get: impl Fn(&mut S, u32, &Ctx) -> Result<T, String>) -> Status {
        if let Err(s) = self.check(func, GET_STATES) {
            return s;
        }
        let ctx = Ctx { state: self.state, log: &self.log, time: self.time };
        for (r, o) in vrs.iter().zip(out.iter_mut()) {
            match get(&mut self.slave, *r, &ctx) {
                Ok(v) => *o = v,
                Err(e) => return self.error(&format!("{func}: {e}")),
            }
        }
        Status::Ok
    }

    /// Sets every value, all or nothing: a refused value leaves the
    /// settings as they were before the call.
    pub fn set<T: Copy>(
        &mut self,
        func: &str,
        vrs: &[u32],
        values: &[T],
        set: impl Fn(&mut S, u32, T, &Ctx) -> Result<(), String>,
    ) -> Status {
        if let Err(s) = self.check(func, SET_STATES) {
            return s;
        }
        let before = self.slave.settings();
        let ctx = Ctx { state: self.state, log: &self.log, time: self.time };
        for (r, v) in vrs.iter().zip(values) {
            if let Err(e) = set(&mut self.slave, *r, *v, &ctx) {
                self.slave.restore_settings(before);
                return self.error(&format!("{func}: {e}"));
            }
        }
        Status::Ok
    }

    /// Like [`Instance::get`] for strings: they stay valid in the instance
    /// until its next fmi2GetString.
    pub fn get_strings(&mut self, vrs: &[u32]) -> Result<&[std::ffi::CString], Status> {
        let mut held = vec![std::ffi::CString::default(); vrs.len()];
        let s = self.get("fmi2GetString", vrs, &mut held, |slave, vr, ctx| {
            slave.get_string(vr, ctx).map(|s| std::ffi::CString::new(s.replace('\0', "")).unwrap_or_default())
        });
        if s != Status::Ok {
            return Err(s);
        }
        self.string_buffer = held;
        Ok(&self.string_buffer)
    }

    /// Refuses `func` (an FMU-state call) for a slave that cannot save its state.
    pub fn check_states(&self, func: &str) -> Result<(), Status> {
        if S::CAN_GET_AND_SET_STATE {
            Ok(())
        } else {
            Err(self.error(&format!("{func}: this FMU cannot save its state (canGetAndSetFMUstate = false)")))
        }
    }

    pub fn snapshot(&self) -> Snapshot<S> {
        Snapshot { state: self.state, time: self.time, slave: self.slave.save() }
    }

    pub fn restore(&mut self, s: &Snapshot<S>) {
        self.state = s.state;
        self.time = s.time;
        self.slave.restore(&s.slave);
    }

    pub fn serialize(&self, s: &Snapshot<S>) -> Vec<u8> {
        let frame = Frame { guid: self.slave.guid(), fmi_state: s.state, time: s.time, slave: self.slave.serialize_saved(&s.slave) };
        let json = serde_json::to_vec(&frame).expect("state serialises");
        // A checksum line first: any flipped bit is refused, not integrated.
        let mut out = checksum(&json).into_bytes();
        out.push(b'\n');
        out.extend_from_slice(&json);
        out
    }

    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<Snapshot<S>, String> {
        let corrupt = |why: String| format!("serialized FMU state is corrupt: {why}");
        let nl = bytes.iter().position(|&b| b == b'\n').ok_or_else(|| corrupt("no checksum line".into()))?;
        let (sum, json) = (&bytes[..nl], &bytes[nl + 1..]);
        if sum != checksum(json).as_bytes() {
            return Err(corrupt(format!("checksum mismatch ({} bytes)", bytes.len())));
        }
        // The GUID first, so a state of another FMU is named as such.
        let value: serde_json::Value = serde_json::from_slice(json).map_err(|e| corrupt(e.to_string()))?;
        let guid = value.get("guid").and_then(serde_json::Value::as_str).unwrap_or("");
        if guid != self.slave.guid() {
            return Err(format!("serialized FMU state belongs to another FMU (GUID {guid:?})"));
        }
        let frame: Frame<S::Serial> = serde_json::from_value(value).map_err(|e| corrupt(e.to_string()))?;
        if !frame.time.is_finite() {
            return Err(corrupt(format!("time = {} is not finite", frame.time)));
        }
        let ctx = Ctx { state: frame.fmi_state, log: &self.log, time: frame.time };
        let slave = self.slave.deserialize_saved(frame.slave, &ctx).map_err(corrupt)?;
        Ok(Snapshot { state: frame.fmi_state, time: frame.time, slave })
    }
}
