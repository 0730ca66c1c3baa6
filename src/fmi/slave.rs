//! The contract between the generic FMI instance and the model behind it
//! (the Reference-FMUs' `model.h`): value references in and out, the
//! initialisation, one communication step, and what an FMU state holds.
//! The generic side owns the state machine, the communication time, the
//! logger and the FMU-state frame; an implementation owns everything a
//! value reference names.

use super::instance::FmiState;
use super::logging::{Log, Status};
use serde::{de::DeserializeOwned, Serialize};

/// What a slave sees of its instance during a call.
pub struct Ctx<'a> {
    /// The FMI state the call was made in (setters refuse by causality and state).
    pub state: FmiState,
    pub log: &'a Log,
    /// The instance's communication time [s] (before a step: its start).
    pub time: f64,
}

/// Refuses setting a variable of causality `c` named `name` in `state`
/// (FMI 2.0 §4.2.4: fixed parameters before fmi2ExitInitializationMode,
/// inputs until a step fails, outputs never).
pub fn check_settable(name: &str, c: super::variables::Causality, state: FmiState) -> Result<(), String> {
    use super::variables::Causality;
    match (c, state) {
        (Causality::Output, _) => Err(format!("{name} is an output and cannot be set")),
        (Causality::Parameter, FmiState::Instantiated | FmiState::InitializationMode) => Ok(()),
        (Causality::Parameter, s) => {
            Err(format!("{name} is a fixed parameter: settable only before fmi2ExitInitializationMode (state {s:?})"))
        }
        (Causality::Input, FmiState::Instantiated | FmiState::InitializationMode | FmiState::StepComplete) => Ok(()),
        (Causality::Input, s) => Err(format!("{name}: inputs cannot be set in state {s:?}")),
    }
}

/// Reads resource `file` (JSON) of the FMU whose resource location is
/// `resource_location` (a file URI), for a `kind` FMU; returns it and the
/// resources folder. The errors name the file and the location.
pub fn resource_json<T: DeserializeOwned>(
    resource_location: Option<&str>,
    file: &str,
    kind: &str,
) -> Result<(T, std::path::PathBuf), String> {
    let uri = resource_location.filter(|u| !u.is_empty()).ok_or_else(|| format!("a {kind} FMU needs its resource location"))?;
    let dir = std::path::PathBuf::from(super::drivetrain::file_uri_path(uri).map_err(|e| format!("resource location: {e}"))?);
    let path = dir.join(file);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{} (from resource location {uri:?}): {e}", path.display()))?;
    let value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((value, dir))
}

/// Why a communication step did not complete.
#[derive(Debug)]
pub enum StepError {
    /// Refused before anything changed: the instance stays usable.
    Refused(String),
    /// Failed part-way: the instance goes to the Error state.
    Failed(String),
}

pub trait Slave: Sized {
    /// False for a model whose state lives outside the slave (a DISCON
    /// library's globals): the FMU-state calls are then refused.
    const CAN_GET_AND_SET_STATE: bool = true;

    /// The dynamic part an FMU state restores (in memory).
    type Saved: Clone;
    /// Its serialisable form (fmi2SerializeFMUstate), flattened into the
    /// generic frame's JSON object.
    type Serial: Serialize + DeserializeOwned;
    /// Everything the setters change, for all-or-nothing set calls.
    type Settings;

    /// A new slave from fmi2Instantiate's resource location and GUID.
    fn instantiate(resource_location: Option<&str>, guid: Option<&str>) -> Result<Self, String>;
    /// The GUID of the interface this slave serves (checked on deserialize).
    fn guid(&self) -> String;
    /// Back to the values after [`Slave::instantiate`] (fmi2Reset).
    fn reset(&mut self);
    /// fmi2ExitInitializationMode: build what the steps need.
    fn exit_initialization(&mut self, ctx: &Ctx) -> Result<(), String>;
    /// One communication step from `t` (already checked against the
    /// instance time) of `h` > 0 (finite). Ok: fmi2OK or fmi2Warning.
    fn do_step(&mut self, t: f64, h: f64, ctx: &Ctx) -> Result<Status, StepError>;
    /// fmi2Terminate: release what the run held (a controller's last call).
    fn terminate(&mut self, _ctx: &Ctx) -> Result<(), String> {
        Ok(())
    }
    /// True when a getter would first have to build the numerics (the
    /// generic layer then runs it on a worker thread).
    fn getters_build(&self) -> bool;

    fn get_real(&mut self, vr: u32, ctx: &Ctx) -> Result<f64, String>;
    fn set_real(&mut self, vr: u32, value: f64, ctx: &Ctx) -> Result<(), String>;
    fn get_integer(&mut self, vr: u32, ctx: &Ctx) -> Result<i32, String>;
    fn set_integer(&mut self, vr: u32, value: i32, ctx: &Ctx) -> Result<(), String>;
    fn get_boolean(&mut self, vr: u32, ctx: &Ctx) -> Result<bool, String>;
    fn set_boolean(&mut self, vr: u32, value: bool, ctx: &Ctx) -> Result<(), String>;
    fn get_string(&mut self, vr: u32, ctx: &Ctx) -> Result<String, String>;
    fn set_string(&mut self, vr: u32, value: &str, ctx: &Ctx) -> Result<(), String>;

    fn settings(&self) -> Self::Settings;
    fn restore_settings(&mut self, s: Self::Settings);

    fn save(&self) -> Self::Saved;
    fn restore(&mut self, s: &Self::Saved);
    fn serialize_saved(&self, s: &Self::Saved) -> Self::Serial;
    /// Checks a deserialised state as the setters would and rebuilds what
    /// it needs; the slave itself is left as it was.
    fn deserialize_saved(&mut self, s: Self::Serial, ctx: &Ctx) -> Result<Self::Saved, String>;
}
