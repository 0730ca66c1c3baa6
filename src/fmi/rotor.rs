//! The rotor FMU's model behind the generic FMI layer: value references to
//! [`crate::rotor::RotorTable`]. Algebraic (quasi-steady): the outputs are
//! the table's loads at the current inputs and, with `wind_file`, the wind
//! at the communication time; a step only advances that time and counts
//! the points outside the table. The physics is the library's.

use super::logging::Status;
use super::slave::{check_settable, resource_json, Ctx, Slave, StepError};
use super::variables::{Causality, Role, RotorRole, VariableTable, ROTOR_RESOURCE};
use crate::rotor::{Aero, RotorTable, WindRecord};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

/// Parameters and inputs: everything a setter changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RotorSettings {
    /// wind_speed [m/s], rotor_speed [rad/s], blade_pitch [rad].
    inputs: [f64; 3],
    radius_m: f64,
    air_density: f64,
    wind_file: String,
}

/// What an FMU state holds of the rotor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RotorSaved {
    settings: RotorSettings,
    clamped: i32,
    warned: bool,
}

pub struct RotorSlave {
    table: Arc<VariableTable>,
    rotor: Arc<RotorTable>,
    resource_dir: Option<PathBuf>,
    settings: RotorSettings,
    /// The wind file's record, loaded at fmi2ExitInitializationMode.
    wind: Option<Arc<WindRecord>>,
    clamped: i32,
    /// The first clamped point was reported (once per instance).
    warned: bool,
}

impl RotorSlave {
    fn defaults(table: &VariableTable, rotor: &RotorTable) -> RotorSettings {
        let real = |r: RotorRole| match table.start_of(&[Role::Rotor(r)]) {
            Some(super::variables::StartValue::Real(x)) => *x,
            other => unreachable!("{r:?} has a Real start, not {other:?}"),
        };
        RotorSettings {
            inputs: [real(RotorRole::WindSpeed), real(RotorRole::RotorSpeed), real(RotorRole::BladePitch)],
            radius_m: rotor.radius_m,
            air_density: rotor.air_density_kg_m3,
            wind_file: String::new(),
        }
    }

    /// The wind at communication time `t` [s].
    fn wind_at(&self, t: f64) -> f64 {
        match &self.wind {
            Some(w) => w.at(t),
            None => self.settings.inputs[0],
        }
    }

    fn aero(&self, t: f64) -> Result<Aero, String> {
        let s = &self.settings;
        self.rotor.aero_with(self.wind_at(t), s.inputs[1], s.inputs[2], s.radius_m, s.air_density)
    }

    fn load_wind(&self, file: &str) -> Result<Option<Arc<WindRecord>>, String> {
        if file.is_empty() {
            return Ok(None);
        }
        let p = PathBuf::from(super::drivetrain::file_uri_path(file).map_err(|e| format!("wind_file: {e}"))?);
        let p = match &self.resource_dir {
            Some(dir) if p.is_relative() => dir.join(p),
            _ => p,
        };
        let text = std::fs::read_to_string(&p).map_err(|e| format!("wind_file {file:?} ({}): {e}", p.display()))?;
        Ok(Some(Arc::new(WindRecord::parse(&text, &format!("{file:?}"))?)))
    }

    fn variable(&self, vr: u32, ty: &str) -> Result<(RotorRole, String, Causality), String> {
        let v = self.table.typed(vr, ty)?;
        let Role::Rotor(r) = v.role else { unreachable!("a rotor table holds rotor roles") };
        Ok((r, v.name.clone(), v.causality))
    }
}

/// Reads the rotor table from `resources/rotor.json` under the resource URI.
fn packaged_rotor(resource_location: Option<&str>) -> Result<(RotorTable, PathBuf), String> {
    let (rotor, dir): (RotorTable, PathBuf) = resource_json(resource_location, ROTOR_RESOURCE, "rotor")?;
    rotor.validate().map_err(|e| format!("{}: {e}", dir.join(ROTOR_RESOURCE).display()))?;
    Ok((rotor, dir))
}

impl Slave for RotorSlave {
    type Saved = RotorSaved;
    type Serial = RotorSaved;
    type Settings = RotorSettings;

    fn instantiate(resource_location: Option<&str>, guid: Option<&str>) -> Result<RotorSlave, String> {
        let (rotor, dir) = packaged_rotor(resource_location)?;
        let table = VariableTable::for_rotor(&rotor);
        if let Some(g) = guid.filter(|g| !g.is_empty()) {
            if g != table.guid() {
                return Err(format!(
                    "GUID {g} does not match this rotor FMU's {} (modelDescription.xml and resources disagree)",
                    table.guid()
                ));
            }
        }
        let settings = RotorSlave::defaults(&table, &rotor);
        Ok(RotorSlave {
            table: Arc::new(table),
            rotor: Arc::new(rotor),
            resource_dir: Some(dir),
            settings,
            wind: None,
            clamped: 0,
            warned: false,
        })
    }

    fn guid(&self) -> String {
        self.table.guid()
    }

    fn reset(&mut self) {
        self.settings = RotorSlave::defaults(&self.table, &self.rotor);
        self.wind = None;
        self.clamped = 0;
        self.warned = false;
    }

    fn exit_initialization(&mut self, ctx: &Ctx) -> Result<(), String> {
        self.wind = self.load_wind(&self.settings.wind_file)?;
        self.aero(ctx.time).map(|_| ())
    }

    fn do_step(&mut self, t: f64, h: f64, ctx: &Ctx) -> Result<Status, StepError> {
        let a = self.aero(t + h).map_err(StepError::Refused)?;
        if a.clamped {
            self.clamped += 1;
            if !self.warned {
                self.warned = true;
                ctx.log.log(
                    Status::Warning,
                    &format!(
                        "fmi2DoStep: at t = {} s tip-speed ratio {:.4} and pitch {:.4} rad lie outside the rotor table (its edge values held; clamped_samples counts them)",
                        t + h,
                        a.tsr,
                        self.settings.inputs[2]
                    ),
                );
                return Ok(Status::Warning);
            }
        }
        Ok(Status::Ok)
    }

    fn getters_build(&self) -> bool {
        false
    }

    fn get_real(&mut self, vr: u32, ctx: &Ctx) -> Result<f64, String> {
        let (role, name, _) = self.variable(vr, "Real")?;
        let s = &self.settings;
        use RotorRole::*;
        Ok(match role {
            WindSpeed => s.inputs[0],
            RotorSpeed => s.inputs[1],
            BladePitch => s.inputs[2],
            RotorRadius => s.radius_m,
            AirDensity => s.air_density,
            WindSpeedHub => self.wind_at(ctx.time),
            AeroTorque | Thrust | TipSpeedRatio | PowerCoefficient => {
                let a = self.aero(ctx.time).map_err(|e| format!("{name}: {e}"))?;
                match role {
                    AeroTorque => a.torque_n_m,
                    Thrust => a.thrust_n,
                    TipSpeedRatio => a.tsr,
                    _ => a.cp,
                }
            }
            WindFile | ClampedSamples => unreachable!("not Reals"),
        })
    }

    fn set_real(&mut self, vr: u32, value: f64, ctx: &Ctx) -> Result<(), String> {
        let (role, name, causality) = self.variable(vr, "Real")?;
        check_settable(&name, causality, ctx.state)?;
        let positive = |x: f64| if x.is_finite() && x > 0.0 { Ok(x) } else { Err(format!("{name} = {x}: must be finite and > 0")) };
        let finite = |x: f64| if x.is_finite() { Ok(x) } else { Err(format!("{name} = {x}: must be a finite number")) };
        let s = &mut self.settings;
        use RotorRole::*;
        match role {
            WindSpeed => s.inputs[0] = positive(value)?,
            RotorSpeed => s.inputs[1] = finite(value)?,
            BladePitch => s.inputs[2] = finite(value)?,
            RotorRadius => s.radius_m = positive(value)?,
            AirDensity => s.air_density = positive(value)?,
            _ => unreachable!("outputs refused by causality"),
        }
        Ok(())
    }

    fn get_integer(&mut self, vr: u32, _ctx: &Ctx) -> Result<i32, String> {
        self.variable(vr, "Integer")?;
        Ok(self.clamped)
    }

    fn set_integer(&mut self, vr: u32, _value: i32, ctx: &Ctx) -> Result<(), String> {
        let (_, name, causality) = self.variable(vr, "Integer")?;
        check_settable(&name, causality, ctx.state)
    }

    fn get_boolean(&mut self, vr: u32, _ctx: &Ctx) -> Result<bool, String> {
        self.variable(vr, "Boolean").map(|_| false)
    }

    fn set_boolean(&mut self, vr: u32, _value: bool, _ctx: &Ctx) -> Result<(), String> {
        self.variable(vr, "Boolean").map(|_| ())
    }

    fn get_string(&mut self, vr: u32, _ctx: &Ctx) -> Result<String, String> {
        self.variable(vr, "String")?;
        Ok(self.settings.wind_file.clone())
    }

    fn set_string(&mut self, vr: u32, value: &str, ctx: &Ctx) -> Result<(), String> {
        let (_, name, causality) = self.variable(vr, "String")?;
        check_settable(&name, causality, ctx.state)?;
        self.settings.wind_file = value.to_string();
        Ok(())
    }

    fn settings(&self) -> RotorSettings {
        self.settings.clone()
    }

    fn restore_settings(&mut self, s: RotorSettings) {
        self.settings = s;
    }

    fn save(&self) -> RotorSaved {
        RotorSaved { settings: self.settings.clone(), clamped: self.clamped, warned: self.warned }
    }

    fn restore(&mut self, s: &RotorSaved) {
        if s.settings.wind_file != self.settings.wind_file {
            // A state of this instance: its wind file was loaded before.
            self.wind = self.load_wind(&s.settings.wind_file).unwrap_or(None);
        }
        self.settings = s.settings.clone();
        self.clamped = s.clamped;
        self.warned = s.warned;
    }

    fn serialize_saved(&self, s: &RotorSaved) -> RotorSaved {
        s.clone()
    }

    fn deserialize_saved(&mut self, s: RotorSaved, _ctx: &Ctx) -> Result<RotorSaved, String> {
        let [w, speed, pitch] = s.settings.inputs;
        if !(w.is_finite() && w > 0.0 && speed.is_finite() && pitch.is_finite()) {
            return Err(format!("inputs {:?}: wind > 0 and finite speed and pitch needed", s.settings.inputs));
        }
        if !(s.settings.radius_m > 0.0 && s.settings.air_density > 0.0 && s.clamped >= 0) {
            return Err("radius, air density and clamped count must be positive".into());
        }
        self.load_wind(&s.settings.wind_file)?;
        Ok(s)
    }
}
