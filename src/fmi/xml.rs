//! modelDescription.xml, generated from the variable table with quick-xml.

use super::variables::{Causality, FmuKind, StartValue, VariableTable, DISPLAY_UNITS, UNITS};
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;

/// Log categories the FMU declares; fmi2SetDebugLogging takes these names.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "Operating point changes, factorisations and held journal coefficients"),
    ("logStatusWarning", "Calls that return fmi2Warning"),
    ("logStatusError", "Calls that return fmi2Error, with the reason"),
    ("logStatusFatal", "Calls that return fmi2Fatal"),
    ("logCalls", "Every fmi2 function call"),
];

fn fmt_real(v: f64) -> String {
    // Shortest round-trip form; XML Schema accepts 1e-5 and 100.
    let s = format!("{v:?}");
    s.trim_end_matches(".0").to_string()
}

/// The whole modelDescription.xml for `table`.
pub fn model_description(table: &VariableTable, model_name: &str) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    let ok = "writing XML to memory cannot fail";
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None))).expect(ok);
    let guid = table.guid();
    let id = table.model_identifier();
    // The version only: the committed modelDescription/ copy must not change
    // with every commit.
    let tool = format!("drivetrain {}", env!("CARGO_PKG_VERSION"));
    let mut root = BytesStart::new("fmiModelDescription");
    root.push_attribute(("fmiVersion", "2.0"));
    root.push_attribute(("modelName", id));
    root.push_attribute(("guid", guid.as_str()));
    let description = match (table.kind, table.drive) {
        (FmuKind::Rotor, _) => format!("Quasi-steady aerodynamic rotor (Cp/Ct/Cq table over tip-speed ratio and pitch): {model_name}"),
        (FmuKind::Controller, _) => {
            format!("Wind-turbine controller: a Bladed-style DISCON library called through avrSWAP once per sample time: {model_name}")
        }
        (FmuKind::Drivetrain, crate::model::Drive::Speed) => format!(
            "Finite-element multi-shaft helical-geared drivetrain, speed drive (input speed imposed, torque reacted by the generator support): {model_name}"
        ),
        (FmuKind::Drivetrain, crate::model::Drive::Torque) => {
            format!("Finite-element multi-shaft helical-geared drivetrain, torque drive (rotor and generator torques in, free rotation): {model_name}")
        }
    };
    root.push_attribute(("description", description.as_str()));
    root.push_attribute(("generationTool", tool.as_str()));
    root.push_attribute(("variableNamingConvention", "structured"));
    root.push_attribute(("numberOfEventIndicators", "0"));
    w.write_event(Event::Start(root)).expect(ok);

    // A DISCON library keeps its state in its own globals: no FMU state.
    let states = if table.kind == FmuKind::Controller { "false" } else { "true" };
    let mut cs = BytesStart::new("CoSimulation");
    for (k, v) in [
        ("modelIdentifier", id),
        ("needsExecutionTool", "false"),
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canInterpolateInputs", "false"),
        ("maxOutputDerivativeOrder", "0"),
        ("canRunAsynchronuously", "false"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canNotUseMemoryManagementFunctions", "true"),
        ("canGetAndSetFMUstate", states),
        ("canSerializeFMUstate", states),
        ("providesDirectionalDerivative", "false"),
    ] {
        cs.push_attribute((k, v));
    }
    w.write_event(Event::Empty(cs)).expect(ok);

    w.write_event(Event::Start(BytesStart::new("UnitDefinitions"))).expect(ok);
    let used: Vec<&str> = table.variables.iter().filter_map(|v| v.unit).collect();
    for (name, exps) in UNITS.iter().filter(|(n, _)| used.contains(n)) {
        let mut u = BytesStart::new("Unit");
        u.push_attribute(("name", *name));
        w.write_event(Event::Start(u)).expect(ok);
        let mut b = BytesStart::new("BaseUnit");
        for (k, e) in ["kg", "m", "s", "rad"].iter().zip(exps) {
            if *e != 0 {
                b.push_attribute((*k, e.to_string().as_str()));
            }
        }
        w.write_event(Event::Empty(b)).expect(ok);
        for (_, d, factor) in DISPLAY_UNITS.iter().filter(|(si, _, _)| si == name) {
            let mut du = BytesStart::new("DisplayUnit");
            du.push_attribute(("name", *d));
            du.push_attribute(("factor", fmt_real(*factor).as_str()));
            w.write_event(Event::Empty(du)).expect(ok);
        }
        w.write_event(Event::End(BytesEnd::new("Unit"))).expect(ok);
    }
    w.write_event(Event::End(BytesEnd::new("UnitDefinitions"))).expect(ok);

    w.write_event(Event::Start(BytesStart::new("LogCategories"))).expect(ok);
    for (name, d) in LOG_CATEGORIES {
        let mut c = BytesStart::new("Category");
        c.push_attribute(("name", *name));
        c.push_attribute(("description", *d));
        w.write_event(Event::Empty(c)).expect(ok);
    }
    w.write_event(Event::End(BytesEnd::new("LogCategories"))).expect(ok);

    let mut de = BytesStart::new("DefaultExperiment");
    de.push_attribute(("startTime", "0"));
    de.push_attribute(("stopTime", "1"));
    de.push_attribute((
        "stepSize",
        match table.kind {
            FmuKind::Rotor | FmuKind::Controller => "0.01",
            FmuKind::Drivetrain => "0.005",
        },
    ));
    w.write_event(Event::Empty(de)).expect(ok);

    w.write_event(Event::Start(BytesStart::new("ModelVariables"))).expect(ok);
    for v in &table.variables {
        let mut sv = BytesStart::new("ScalarVariable");
        sv.push_attribute(("name", v.name.as_str()));
        sv.push_attribute(("valueReference", v.vr.to_string().as_str()));
        sv.push_attribute(("description", v.description.as_str()));
        sv.push_attribute(("causality", v.causality.as_str()));
        sv.push_attribute(("variability", v.variability()));
        if v.causality == Causality::Parameter {
            sv.push_attribute(("initial", "exact"));
        }
        w.write_event(Event::Start(sv)).expect(ok);
        let mut t = BytesStart::new(v.type_name());
        if let Some(u) = v.unit {
            t.push_attribute(("unit", u));
        }
        if let Some(d) = v.display_unit() {
            t.push_attribute(("displayUnit", d));
        }
        if let Some(n) = v.nominal() {
            t.push_attribute(("nominal", fmt_real(n).as_str()));
        }
        if v.causality != Causality::Output {
            let s = match &v.start {
                StartValue::Real(x) => fmt_real(*x),
                StartValue::Integer(i) => i.to_string(),
                StartValue::Boolean(b) => b.to_string(),
                StartValue::String(s) => s.clone(),
            };
            t.push_attribute(("start", s.as_str()));
        }
        if let (StartValue::Integer(_), Causality::Parameter) = (&v.start, v.causality) {
            let (min, max) = v.int_range();
            t.push_attribute(("min", min.to_string().as_str()));
            t.push_attribute(("max", max.to_string().as_str()));
        }
        w.write_event(Event::Empty(t)).expect(ok);
        w.write_event(Event::End(BytesEnd::new("ScalarVariable"))).expect(ok);
    }
    w.write_event(Event::End(BytesEnd::new("ModelVariables"))).expect(ok);

    w.write_event(Event::Start(BytesStart::new("ModelStructure"))).expect(ok);
    // The rotor is algebraic: every output depends directly on every input
    // (direct feedthrough, declared so masters order the calls).
    let inputs: Vec<String> = table.variables.iter().filter(|v| v.causality == Causality::Input).map(|v| (v.vr + 1).to_string()).collect();
    for section in ["Outputs", "InitialUnknowns"] {
        w.write_event(Event::Start(BytesStart::new(section))).expect(ok);
        for v in table.variables.iter().filter(|v| v.causality == Causality::Output) {
            let mut u = BytesStart::new("Unknown");
            u.push_attribute(("index", (v.vr + 1).to_string().as_str()));
            // Within a step no drivetrain or controller output depends
            // directly on an input (inputs act through the integration, or
            // a step later), so masters find no algebraic loop. Initial
            // values do depend on inputs (the start equilibrium, the initial
            // commands): there the dependencies stay undeclared (= all).
            match table.kind {
                FmuKind::Rotor => u.push_attribute(("dependencies", inputs.join(" ").as_str())),
                FmuKind::Drivetrain | FmuKind::Controller if section == "Outputs" => u.push_attribute(("dependencies", "")),
                FmuKind::Drivetrain | FmuKind::Controller => {}
            }
            w.write_event(Event::Empty(u)).expect(ok);
        }
        w.write_event(Event::End(BytesEnd::new(section))).expect(ok);
    }
    w.write_event(Event::End(BytesEnd::new("ModelStructure"))).expect(ok);
    w.write_event(Event::End(BytesEnd::new("fmiModelDescription"))).expect(ok);
    String::from_utf8(w.into_inner()).expect("UTF-8") + "\n"
}
