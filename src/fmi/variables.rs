//! The FMU's variable table — the one place the interface is defined. The
//! modelDescription.xml, the GUID and every get/set go through it. A
//! drivetrain's follows from the model: one group of outputs per bearing,
//! per gear node and per mesh; the rotor's is fixed.

use crate::model::{Drive, Model};
use crate::rotor::RotorTable;

/// The FMUs this library serves: one slave each, one variable table each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmuKind {
    /// The drivetrain, in the drive of its table.
    Drivetrain,
    /// The aerodynamic rotor (`crate::rotor`).
    Rotor,
    /// A Bladed-style DISCON controller library (ROSCO's), `super::controller`.
    Controller,
}

/// The resource a rotor FMU carries (its table); the drivetrain's is `model.json`.
pub const ROTOR_RESOURCE: &str = "rotor.json";
/// The resource a controller FMU carries (its [`ControllerManifest`]).
pub const CONTROLLER_RESOURCE: &str = "controller.json";

/// What a controller FMU packages (`resources/controller.json`): the
/// DISCON library, the libraries it needs, its parameter file and the
/// defaults of its parameters. Paths are relative to the resources folder.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerManifest {
    /// What the controller is (ROSCO's version and tuning).
    pub name: String,
    /// The DISCON library (Linux x86-64 shared object).
    pub library: String,
    /// Shared objects the library needs that are not system libraries
    /// (ROSCO's libgfortran, libquadmath, libmvec), loaded first.
    pub dependencies: Vec<String>,
    /// The default parameter file (DISCON.IN).
    pub discon_file: String,
    /// Generator efficiency [-] (DISCON.IN VS_GenEff / 100): the measured
    /// electrical power handed to the controller.
    pub generator_efficiency: f64,
    /// Default controller sample time [s].
    pub dt_s: f64,
}

impl FmuKind {
    /// The kind an FMU's resource location names: a rotor FMU carries
    /// [`ROTOR_RESOURCE`]; anything else (no location, the drivetrain's
    /// `model.json`, a missing folder) is the drivetrain, which then reports
    /// what is wrong.
    pub fn of_resources(resource_location: Option<&str>) -> FmuKind {
        let Some(uri) = resource_location.filter(|u| !u.is_empty()) else { return FmuKind::Drivetrain };
        match super::drivetrain::file_uri_path(uri) {
            Ok(dir) if std::path::Path::new(&dir).join(ROTOR_RESOURCE).is_file() => FmuKind::Rotor,
            Ok(dir) if std::path::Path::new(&dir).join(CONTROLLER_RESOURCE).is_file() => FmuKind::Controller,
            _ => FmuKind::Drivetrain,
        }
    }
}

/// The rotor FMU's modelIdentifier (and binary name).
pub const ROTOR_MODEL_IDENTIFIER: &str = "TurbineRotor";
/// The controller FMU's modelIdentifier (and binary name).
pub const CONTROLLER_MODEL_IDENTIFIER: &str = "TurbineController";

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

impl Causality {
    pub fn as_str(&self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum StartValue {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// What a variable reads or writes in the instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    InputSpeed,
    InputTorque,
    BearingModel,
    MeshStiffnessModel,
    NewmarkStep,
    IntegratorRhoInf,
    CheckDt,
    /// Unbalance magnitude of the model's unbalance with this index.
    Unbalance(usize),
    Gravity,
    /// Torsional support (generator) stiffness / damping, by index.
    SupportStiffness(usize),
    SupportDamping(usize),
    StartAtEquilibrium,
    JournalMinSpeed,
    MaxInternalSteps,
    ReducedModes,
    ModelFile,
    /// Output of bearing `index` (model order): 0 x, 1 y, 2 fx, 3 fy, 4 r_max.
    Bearing(usize, u8),
    /// Output at a gear node: 0 x, 1 y, 2 θz.
    Gear(usize, u8),
    /// Output of mesh `index`: 0 deflection, 1 force, 2 stiffness, 3 force_rms, 4 force_max.
    Mesh(usize, u8),
    /// Force of a planetary stage's spring, by index over every stage's
    /// springs in order (per planet: sun mesh, ring mesh, bearing radial,
    /// bearing tangential).
    StageSpring(usize),
    OutputSpeed,
    /// Torque drive inputs: rotor torque, generator torque.
    RotorTorque,
    GeneratorTorqueInput,
    InitialRotorSpeed,
    InputShaftTorque,
    GeneratorShaftTorque,
    /// Speed drive: the generator support's reaction, positive opposing the spin.
    GeneratorTorqueOutput,
    RotorSpeed,
    RotorAzimuth,
    GeneratorSpeed,
    TrainSpeed,
    /// Tooth contact of mesh term `index` (external meshes, then every
    /// stage spring, as the integrator orders them): 0 contact state, 1
    /// force_min, 2 separated_fraction, 3 back_flank_fraction, 4 impacts.
    Contact(usize, u8),
    /// The rotor FMU's variables.
    Rotor(RotorRole),
    /// The controller FMU's variables.
    Controller(ControllerRole),
}

/// What a controller FMU variable is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerRole {
    GeneratorSpeed,
    RotorSpeed,
    WindSpeed,
    MeasuredPitch,
    GeneratorTorqueFeedback,
    SampleTime,
    GeneratorEfficiency,
    DisconFile,
    FeedbackFromInputs,
    GeneratorTorque,
    BladePitch,
    MeasuredPower,
    Calls,
}

/// What a rotor FMU variable is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RotorRole {
    WindSpeed,
    RotorSpeed,
    BladePitch,
    RotorRadius,
    AirDensity,
    WindFile,
    AeroTorque,
    Thrust,
    TipSpeedRatio,
    PowerCoefficient,
    WindSpeedHub,
    ClampedSamples,
}

/// The FMU's modelIdentifier (and binary name) for `drive`.
pub fn model_identifier(drive: Drive) -> &'static str {
    match drive {
        Drive::Speed => "GearedDrivetrain",
        Drive::Torque => "GearedDrivetrainTorque",
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    pub vr: u32,
    pub name: String,
    pub description: String,
    pub causality: Causality,
    /// SI unit of a Real, as declared in UnitDefinitions.
    pub unit: Option<&'static str>,
    pub start: StartValue,
    pub role: Role,
}

/// Display units offered for an SI unit: (name, factor, offset) with
/// display = factor·SI + offset (FMI 2.0 DisplayUnit).
pub const DISPLAY_UNITS: &[(&str, &str, f64)] = &[("m", "um", 1e6), ("N", "kN", 1e-3), ("rad/s", "rpm", 30.0 / std::f64::consts::PI)];

impl Variable {
    /// The display unit an importer should show by default, where it helps:
    /// µm for displacements, kN for forces, rpm for speeds.
    pub fn display_unit(&self) -> Option<&'static str> {
        let u = self.unit?;
        if self.causality != Causality::Output {
            return None;
        }
        DISPLAY_UNITS.iter().find(|(si, _, _)| *si == u).map(|(_, d, _)| *d)
    }

    /// Typical magnitude of an output, for importers that scale (nominal):
    /// displacements 1e-5 m, torsional deflections 1e-3 rad.
    pub fn nominal(&self) -> Option<f64> {
        match (self.causality, self.unit) {
            (Causality::Output, Some("m")) => Some(1e-5),
            (Causality::Output, Some("rad")) if matches!(self.role, Role::Gear(..)) => Some(1e-3),
            _ => None,
        }
    }
    /// (min, max) of an Integer parameter.
    pub fn int_range(&self) -> (i32, i32) {
        match self.role {
            Role::MaxInternalSteps => (1, i32::MAX),
            Role::ReducedModes => (0, 5 * crate::model::validate::MAX_NODES as i32),
            _ => (1, 2),
        }
    }
    pub fn type_name(&self) -> &'static str {
        match self.start {
            StartValue::Real(_) => "Real",
            StartValue::Integer(_) => "Integer",
            StartValue::Boolean(_) => "Boolean",
            StartValue::String(_) => "String",
        }
    }
    pub fn variability(&self) -> &'static str {
        match (self.causality, &self.start) {
            (Causality::Parameter, _) => "fixed",
            (_, StartValue::Real(_)) => "continuous",
            _ => "discrete",
        }
    }
}

/// Every unit a variable may carry, with its SI base-unit exponents
/// (kg, m, s, rad) for the UnitDefinitions.
pub const UNITS: &[(&str, [i32; 4])] = &[
    ("1", [0, 0, 0, 0]),
    ("m", [0, 1, 0, 0]),
    ("N", [1, 1, -2, 0]),
    ("rad", [0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 1]),
    ("N.m", [1, 2, -2, 0]),
    ("N/m", [1, 0, -2, 0]),
    ("s", [0, 0, 1, 0]),
    ("kg.m", [1, 1, 0, 0]),
    ("m/s2", [0, 1, -2, 0]),
    ("N.m/rad", [1, 2, -2, -1]),
    ("N.m.s/rad", [1, 2, -1, -1]),
    ("kg/m3", [1, -3, 0, 0]),
    ("m/s", [0, 1, -1, 0]),
    ("W", [1, 2, -3, 0]),
];

#[derive(Debug, Clone, PartialEq)]
pub struct VariableTable {
    pub kind: FmuKind,
    /// The drivetrain's drive (a rotor table keeps the default, unused).
    pub drive: Drive,
    pub variables: Vec<Variable>,
    /// The packaged model in canonical form (compact JSON of the parsed
    /// model), part of the GUID: two FMUs of different models never share it.
    pub model_json: String,
}

impl VariableTable {
    /// The table for `model` in `drive` (its bearings, gears, meshes,
    /// unbalances and torsional supports decide the variables).
    pub fn for_model(model: &Model, drive: Drive) -> VariableTable {
        let mut v: Vec<Variable> = Vec::new();
        let mut push =
            |name: String, description: String, causality: Causality, unit: Option<&'static str>, start: StartValue, role: Role| {
                let vr = v.len() as u32;
                v.push(Variable { vr, name, description, causality, unit, start, role });
            };
        use Causality::*;
        let gen = model.generator_node_or_support();
        match drive {
            Drive::Speed => {
                push(
                    "input_speed".into(),
                    "Input shaft speed (held over a communication step)".into(),
                    Input,
                    Some("rad/s"),
                    StartValue::Real(100.0),
                    Role::InputSpeed,
                );
                push(
                    "input_torque".into(),
                    "Input torque on the input node, reacted by the generator support".into(),
                    Input,
                    Some("N.m"),
                    StartValue::Real(0.0),
                    Role::InputTorque,
                );
            }
            Drive::Torque => {
                push(
                    "rotor_torque".into(),
                    format!(
                        "Rotor torque on node {}, positive driving the input shaft in its spin direction (held over a communication step)",
                        model.input_node
                    ),
                    Input,
                    Some("N.m"),
                    StartValue::Real(0.0),
                    Role::RotorTorque,
                );
                push(
                    "generator_torque".into(),
                    format!(
                        "Generator torque on node {}, positive opposing the generator shaft's rotation (held over a communication step)",
                        gen.unwrap_or(0)
                    ),
                    Input,
                    Some("N.m"),
                    StartValue::Real(0.0),
                    Role::GeneratorTorqueInput,
                );
            }
        }
        push(
            "bearing_model".into(),
            "Bearing model for all bearings: 1 roller (linear), 2 short journal".into(),
            Parameter,
            None,
            StartValue::Integer(1),
            Role::BearingModel,
        );
        push(
            "mesh_stiffness_model".into(),
            "Mesh stiffness: 1 Cai time-varying, 2 constant mean".into(),
            Parameter,
            None,
            StartValue::Integer(1),
            Role::MeshStiffnessModel,
        );
        push(
            "newmark_step".into(),
            "Internal integration step".into(),
            Parameter,
            Some("s"),
            StartValue::Real(model.newmark_step_s.unwrap_or(1e-5)),
            Role::NewmarkStep,
        );
        push(
            "integrator_rho_inf".into(),
            "Internal integrator: 1 Newmark average acceleration (default); below 1 generalized-alpha with this spectral radius at infinite frequency, in [0, 1], damping the modes the step cannot resolve (full order only)".into(),
            Parameter,
            Some("1"),
            StartValue::Real(1.0),
            Role::IntegratorRhoInf,
        );
        push(
            "check_dt".into(),
            "Time-step self-check window: 0 off (default); T > 0: over the first T seconds a second run at newmark_step/2 goes alongside (three times the stepping), and at its end each output's change below and above 1.5 x the highest mesh frequency and at each 1x and mesh line is logged under logEvents, with a Warning for a band below changing by more than 1 % (full order; communication steps whole multiples of newmark_step)".into(),
            Parameter,
            Some("s"),
            StartValue::Real(0.0),
            Role::CheckDt,
        );
        for (i, u) in model.unbalances.iter().enumerate() {
            push(
                format!("unbalance_disk_n{}", u.node),
                format!("Unbalance m*e of the body on node {}", u.node),
                Parameter,
                Some("kg.m"),
                StartValue::Real(u.magnitude_kg_m),
                Role::Unbalance(i),
            );
        }
        push(
            "gravity".into(),
            "Gravitational acceleration along -Y".into(),
            Parameter,
            Some("m/s2"),
            StartValue::Real(model.gravity_m_s2),
            Role::Gravity,
        );
        let single = model.torsional_supports.len() == 1;
        for (i, t) in model.torsional_supports.iter().enumerate() {
            // The torque drive's generator node is free: the rig's spring there is inactive.
            if drive == Drive::Torque && Some(t.node) == gen {
                continue;
            }
            let base = if single { "generator".to_string() } else { format!("torsional_support_n{}", t.node) };
            push(
                format!("{base}_stiffness"),
                format!("Torsional stiffness to ground at node {}", t.node),
                Parameter,
                Some("N.m/rad"),
                StartValue::Real(t.stiffness_n_m_rad),
                Role::SupportStiffness(i),
            );
            push(
                format!("{base}_damping"),
                format!("Torsional damping to ground at node {}", t.node),
                Parameter,
                Some("N.m.s/rad"),
                StartValue::Real(t.damping_n_m_s_rad),
                Role::SupportDamping(i),
            );
        }
        if drive == Drive::Torque {
            push(
                "initial_rotor_speed".into(),
                "Rotor (input shaft) speed at the start".into(),
                Parameter,
                Some("rad/s"),
                StartValue::Real(model.rated_input_speed_rad_s.unwrap_or(100.0)),
                Role::InitialRotorSpeed,
            );
        }
        push(
            "start_at_equilibrium".into(),
            "Start from the static equilibrium plus the steady unbalance response (false: from rest)".into(),
            Parameter,
            None,
            StartValue::Boolean(true),
            Role::StartAtEquilibrium,
        );
        push(
            "journal_min_speed".into(),
            "Below this shaft speed journal coefficients are held at it".into(),
            Parameter,
            Some("rad/s"),
            StartValue::Real(10.0),
            Role::JournalMinSpeed,
        );
        push(
            "max_internal_steps".into(),
            "Most internal Newmark steps one communication step may take; a longer step is refused with fmi2Error (bounds the work of one call)".into(),
            Parameter,
            None,
            StartValue::Integer(1_000_000),
            Role::MaxInternalSteps,
        );
        push(
            "reduced_modes".into(),
            "Integrator: 0 full order (default); N > 0 the modal-reduced integrator with the lowest N modes plus load-dependent Ritz vectors (the static responses to every mesh term, the torques, gravity and the unbalances, and, in the torque drive, two levels of their damping-driven corrections), basis built at the start's operating point; any number of meshes and planetary stages, either drive, not backlash; its cut-off is logged under logEvents. Mesh-force fluctuations above the basis need the full order".into(),
            Parameter,
            None,
            StartValue::Integer(0),
            Role::ReducedModes,
        );
        push(
            "model_file".into(),
            "Model JSON file; empty = the packaged resource".into(),
            Parameter,
            None,
            StartValue::String(String::new()),
            Role::ModelFile,
        );
        for (i, b) in model.bearings.iter().enumerate() {
            let n = b.node;
            for (k, (s, unit, d)) in [
                ("x", "m", "x of the node from the bearing centre (static part included)"),
                ("y", "m", "y of the node from the bearing centre (static part included)"),
                ("fx", "N", "x force of the bearing on the shaft"),
                ("fy", "N", "y force of the bearing on the shaft"),
                ("r_max", "m", "max radial distance from the bearing centre over the internal steps of the last communication step"),
            ]
            .into_iter()
            .enumerate()
            {
                push(format!("bearing_n{n}.{s}"), d.into(), Output, Some(unit), StartValue::Real(0.0), Role::Bearing(i, k as u8));
            }
        }
        let mut gear_nodes: Vec<usize> = model.gears.iter().map(|g| g.node).collect();
        gear_nodes.sort();
        for n in gear_nodes {
            for (k, (s, unit, d)) in [
                ("x", "m", "x of the gear node"),
                ("y", "m", "y of the gear node"),
                ("theta_z", "rad", "torsional deflection relative to the spinning frame"),
            ]
            .into_iter()
            .enumerate()
            {
                push(format!("gear_n{n}.{s}"), d.into(), Output, Some(unit), StartValue::Real(0.0), Role::Gear(n, k as u8));
            }
        }
        let many = model.meshes.len() > 1;
        for (i, m) in model.meshes.iter().enumerate() {
            let base = if many { format!("mesh_n{}_n{}", m.driver_node, m.driven_node) } else { "mesh".to_string() };
            for (k, (s, unit, d)) in [
                ("deflection", "m", "mesh deflection h'q along the tooth normal, static part included"),
                ("force", "N", "mesh force k(t) h'q, positive in compression"),
                ("stiffness", "N/m", "mesh stiffness k(t)"),
                ("force_rms", "N", "RMS of the mesh force over the internal steps of the last communication step"),
                ("force_max", "N", "max of the mesh force over the internal steps of the last communication step"),
            ]
            .into_iter()
            .enumerate()
            {
                push(format!("{base}.{s}"), d.into(), Output, Some(unit), StartValue::Real(0.0), Role::Mesh(i, k as u8));
            }
        }
        let mut j = 0;
        let many_stages = model.planetary_stages.len() > 1;
        for (si, st) in model.planetary_stages.iter().enumerate() {
            let n = st.planet_count();
            let prefix = if many_stages { format!("stage{}_", si + 1) } else { String::new() };
            for p in 1..=n {
                for (s, d) in [
                    ("sun_mesh_force", "sun-planet mesh force k(t) b'q along the line of action, positive in compression"),
                    ("ring_mesh_force", "ring-planet mesh force k(t) b'q along the line of action, positive in compression"),
                    ("bearing_radial_force", "planet bearing: force of the pin on the planet, radially outward (k b'q + c b'q')"),
                    ("bearing_tangential_force", "planet bearing: force of the pin on the planet along its orbit (k b'q + c b'q')"),
                ] {
                    push(format!("{prefix}planet_n{p}.{s}"), d.into(), Output, Some("N"), StartValue::Real(0.0), Role::StageSpring(j));
                    j += 1;
                }
            }
        }
        if let Some(g) = gen {
            push(
                "output_speed".into(),
                format!(
                    "Speed of node {g} (signed): its shaft's ratio times the input shaft's reference speed plus its torsional velocity"
                ),
                Output,
                Some("rad/s"),
                StartValue::Real(0.0),
                Role::OutputSpeed,
            );
        }
        push(
            "input_shaft_torque".into(),
            format!(
                "Torque in the input shaft's element next to node {} (elastic plus damping), positive transmitting drive torque into the train",
                model.input_node
            ),
            Output,
            Some("N.m"),
            StartValue::Real(0.0),
            Role::InputShaftTorque,
        );
        if let Some(g) = gen {
            push(
                "generator_shaft_torque".into(),
                format!(
                    "Torque in the shaft element next to the generator node {g} (elastic plus damping), positive driving the generator"
                ),
                Output,
                Some("N.m"),
                StartValue::Real(0.0),
                Role::GeneratorShaftTorque,
            );
        }
        match drive {
            Drive::Speed => {
                if gen.is_some_and(|g| model.torsional_supports.iter().any(|t| t.node == g)) {
                    push(
                        "generator_torque".into(),
                        "Reaction torque of the generator support, positive opposing the generator shaft's rotation".into(),
                        Output,
                        Some("N.m"),
                        StartValue::Real(0.0),
                        Role::GeneratorTorqueOutput,
                    );
                }
            }
            Drive::Torque => {
                for (name, unit, d, role) in [
                    ("rotor_speed", "rad/s", "Absolute speed of the input (rotor) node", Role::RotorSpeed),
                    ("rotor_azimuth", "rad", "Absolute angle of the input (rotor) node, continuous (not wrapped)", Role::RotorAzimuth),
                    (
                        "generator_speed",
                        "rad/s",
                        "Absolute speed of the generator node, positive in its sense of rotation",
                        Role::GeneratorSpeed,
                    ),
                    (
                        "train_speed",
                        "rad/s",
                        "Rigid-body speed of the whole train referred to the input shaft: its angular momentum over J_eq",
                        Role::TrainSpeed,
                    ),
                ] {
                    push(name.into(), d.into(), Output, Some(unit), StartValue::Real(0.0), role);
                }
            }
        }
        // Meshes that can separate, last (the other references keep their
        // numbers): per external mesh `<mesh>.contact` …, per planet mesh
        // `planet_n<p>.<sun|ring>_mesh_contact` ….
        let contact_outputs: [(&str, &str, Option<&'static str>, StartValue, &str); 5] = [
            (
                "contact",
                "",
                None,
                StartValue::Integer(1),
                "contact state at the communication point: 1 drive flank, 0 separated, -1 back flank",
            ),
            (
                "force_min",
                "",
                Some("N"),
                StartValue::Real(0.0),
                "min of the mesh force over the internal steps of the last communication step (negative: back flank)",
            ),
            (
                "separated_fraction",
                "",
                None,
                StartValue::Real(0.0),
                "fraction of the internal steps of the last communication step with the teeth separated",
            ),
            (
                "back_flank_fraction",
                "",
                None,
                StartValue::Real(0.0),
                "fraction of the internal steps of the last communication step on the back flank",
            ),
            (
                "impacts",
                "",
                None,
                StartValue::Integer(0),
                "re-contacts (a flank reached from separation or from the other flank) in the last communication step",
            ),
        ];
        for (i, m) in model.meshes.iter().enumerate() {
            if m.backlash_m.is_none() {
                continue;
            }
            let base = if many { format!("mesh_n{}_n{}", m.driver_node, m.driven_node) } else { "mesh".to_string() };
            for (k, (s, _, unit, start, d)) in contact_outputs.iter().enumerate() {
                push(
                    format!("{base}.{s}"),
                    format!("Mesh {}-{}: {d}", m.driver_node, m.driven_node),
                    Output,
                    *unit,
                    start.clone(),
                    Role::Contact(i, k as u8),
                );
            }
        }
        let mut term = model.meshes.len();
        for (si, st) in model.planetary_stages.iter().enumerate() {
            let prefix = if many_stages { format!("stage{}_", si + 1) } else { String::new() };
            for p in 1..=st.planet_count() {
                for (j, which) in ["sun_mesh", "ring_mesh", "", ""].into_iter().enumerate() {
                    if st.backlash_m.is_some() && !which.is_empty() {
                        for (k, (s, _, unit, start, d)) in contact_outputs.iter().enumerate() {
                            push(
                                format!("{prefix}planet_n{p}.{which}_{s}"),
                                format!("Planet {p} {}: {d}", which.replace('_', " ")),
                                Output,
                                *unit,
                                start.clone(),
                                Role::Contact(term + j, k as u8),
                            );
                        }
                    }
                }
                term += crate::elements::planetary::SPRINGS_PER_PLANET;
            }
        }
        VariableTable {
            kind: FmuKind::Drivetrain,
            drive,
            variables: v,
            model_json: serde_json::to_string(model).expect("a model always serialises"),
        }
    }

    /// The rotor FMU's table for rotor `rotor` (its radius and density are
    /// the parameters' start values).
    pub fn for_rotor(rotor: &RotorTable) -> VariableTable {
        use Causality::*;
        use RotorRole::*;
        let rows: [(&str, &str, Causality, Option<&'static str>, StartValue, RotorRole); 12] = [
            ("wind_speed", "Hub-height wind speed (held over a communication step; replaced by wind_file when set)", Input, Some("m/s"), StartValue::Real(11.4), WindSpeed),
            ("rotor_speed", "Rotor (low-speed shaft) speed", Input, Some("rad/s"), StartValue::Real(1.2671), RotorSpeed),
            ("blade_pitch", "Collective blade pitch", Input, Some("rad"), StartValue::Real(0.0), BladePitch),
            ("rotor_radius", "Rotor radius R", Parameter, Some("m"), StartValue::Real(rotor.radius_m), RotorRadius),
            ("air_density", "Air density", Parameter, Some("kg/m3"), StartValue::Real(rotor.air_density_kg_m3), AirDensity),
            ("wind_file", "A time_s,wind_m_s CSV (relative to the resources folder, or absolute): when set, the wind at the communication time replaces wind_speed", Parameter, None, StartValue::String(String::new()), WindFile),
            ("aero_torque", "Aerodynamic torque on the low-speed shaft, 1/2 rho pi R^3 Cq v^2", Output, Some("N.m"), StartValue::Real(0.0), AeroTorque),
            ("thrust", "Rotor thrust, 1/2 rho pi R^2 Ct v^2", Output, Some("N"), StartValue::Real(0.0), Thrust),
            ("tip_speed_ratio", "Tip-speed ratio omega R / v", Output, Some("1"), StartValue::Real(0.0), TipSpeedRatio),
            ("power_coefficient", "Power coefficient lambda Cq: the torque's, so aero_torque rotor_speed = 1/2 rho pi R^2 Cp v^3", Output, Some("1"), StartValue::Real(0.0), PowerCoefficient),
            ("wind_speed_hub", "The wind speed used (wind_speed, or wind_file at the communication time)", Output, Some("m/s"), StartValue::Real(0.0), WindSpeedHub),
            ("clamped_samples", "Communication points whose (lambda, pitch) lay outside the table (its edge values held)", Output, None, StartValue::Integer(0), ClampedSamples),
        ];
        VariableTable::fixed(
            FmuKind::Rotor,
            rows.map(|(n, d, c, u, s, r)| (n, d, c, u, s, Role::Rotor(r))),
            serde_json::to_string(rotor).expect("a rotor table serialises"),
        )
    }

    /// The controller FMU's table for `m` (its defaults are the
    /// parameters' start values).
    pub fn for_controller(m: &ControllerManifest) -> VariableTable {
        use Causality::*;
        use ControllerRole::*;
        let rows: [(&str, &str, Causality, Option<&'static str>, StartValue, ControllerRole); 13] = [
            ("generator_speed", "Measured generator (high-speed shaft) speed", Input, Some("rad/s"), StartValue::Real(122.9096), GeneratorSpeed),
            ("rotor_speed", "Measured rotor (low-speed shaft) speed", Input, Some("rad/s"), StartValue::Real(1.2671), RotorSpeed),
            ("wind_speed", "Hub-height wind speed (ROSCO's avrSWAP(27))", Input, Some("m/s"), StartValue::Real(11.4), WindSpeed),
            ("measured_pitch", "Measured collective blade pitch: the command before the first call; every call's measurement only with feedback_from_inputs", Input, Some("rad"), StartValue::Real(0.0), MeasuredPitch),
            ("generator_torque_feedback", "Measured generator torque: the command before the first call; every call's measurement only with feedback_from_inputs", Input, Some("N.m"), StartValue::Real(43093.55), GeneratorTorqueFeedback),
            ("controller_dt", "Controller sample time DT: a communication step must be a whole multiple of it (the controller is called once per DT, inputs held)", Parameter, Some("s"), StartValue::Real(m.dt_s), SampleTime),
            ("generator_efficiency", "Generator efficiency: measured electrical power = efficiency x torque x generator speed", Parameter, Some("1"), StartValue::Real(m.generator_efficiency), GeneratorEfficiency),
            ("discon_file", "The controller's parameter file (relative to the resources folder, or absolute; the rotor-performance file it names is found beside it)", Parameter, None, StartValue::String(m.discon_file.clone()), DisconFile),
            ("feedback_from_inputs", "false: the measured pitch and torque are the controller's own last commands (ideal actuators); true: the measured_pitch and generator_torque_feedback inputs at every call", Parameter, None, StartValue::Boolean(false), FeedbackFromInputs),
            ("generator_torque", "Generator torque command, computed from the inputs at the previous communication point (one step of computation delay)", Output, Some("N.m"), StartValue::Real(0.0), GeneratorTorque),
            ("blade_pitch", "Collective blade pitch command, computed from the inputs at the previous communication point", Output, Some("rad"), StartValue::Real(0.0), BladePitch),
            ("measured_power", "The electrical power of the last call's measurement (avrSWAP(15))", Output, Some("W"), StartValue::Real(0.0), MeasuredPower),
            ("controller_calls", "Calls of the running controller so far (its first call, status 0, included)", Output, None, StartValue::Integer(0), Calls),
        ];
        VariableTable::fixed(
            FmuKind::Controller,
            rows.map(|(n, d, c, u, s, r)| (n, d, c, u, s, Role::Controller(r))),
            serde_json::to_string(m).expect("a manifest serialises"),
        )
    }

    /// The FMU's modelIdentifier (and binary name).
    pub fn model_identifier(&self) -> &'static str {
        match self.kind {
            FmuKind::Drivetrain => model_identifier(self.drive),
            FmuKind::Rotor => ROTOR_MODEL_IDENTIFIER,
            FmuKind::Controller => CONTROLLER_MODEL_IDENTIFIER,
        }
    }

    pub fn get(&self, vr: u32) -> Option<&Variable> {
        self.variables.get(vr as usize)
    }

    /// The variable behind `vr` if it has the FMI type `ty` (what every
    /// getter and setter of every slave checks first).
    pub fn typed(&self, vr: u32, ty: &str) -> Result<&Variable, String> {
        let v = self.get(vr).ok_or_else(|| format!("unknown value reference {vr}"))?;
        if v.type_name() != ty {
            return Err(format!("value reference {vr} ({}) is not a{} {ty}", v.name, if ty == "Integer" { "n" } else { "" }));
        }
        Ok(v)
    }

    /// A fixed interface (the rotor's, the controller's): `rows` in value
    /// reference order, each (name, description, causality, unit, start, role).
    fn fixed(
        kind: FmuKind,
        rows: impl IntoIterator<Item = (&'static str, &'static str, Causality, Option<&'static str>, StartValue, Role)>,
        model_json: String,
    ) -> VariableTable {
        let variables = rows
            .into_iter()
            .enumerate()
            .map(|(vr, (name, d, causality, unit, start, role))| Variable {
                vr: vr as u32,
                name: name.into(),
                description: d.into(),
                causality,
                unit,
                start,
                role,
            })
            .collect();
        VariableTable { kind, drive: Drive::Speed, variables, model_json }
    }

    /// The start value of the first variable with one of `roles` (the
    /// table is where start values are declared; the instance reads them here).
    pub fn start_of(&self, roles: &[Role]) -> Option<&StartValue> {
        self.variables.iter().find(|v| roles.contains(&v.role)).map(|v| &v.start)
    }

    /// A stable fingerprint of the interface: every variable's reference,
    /// name, type, causality and unit.
    pub fn fingerprint(&self) -> String {
        self.variables
            .iter()
            .map(|v| format!("{}|{}|{}|{}|{};", v.vr, v.name, v.type_name(), v.causality.as_str(), v.unit.unwrap_or("")))
            .collect::<String>()
            + self.model_identifier()
    }

    /// GUID derived from the interface and the model (UUID v5 of the
    /// fingerprint and the canonical model JSON): another model, another GUID.
    pub fn guid(&self) -> String {
        let ns = uuid::Uuid::from_bytes(*b"GearedDrivetrain");
        format!("{{{}}}", uuid::Uuid::new_v5(&ns, (self.fingerprint() + "\n" + &self.model_json).as_bytes()))
    }
}
