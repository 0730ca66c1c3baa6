//! The FMI layer from Rust: the variable table follows SPEC §9, the
//! committed modelDescription.xml is the generated one, and the C ABI
//! refuses bad calls without unwinding.

use drivetrain::fmi::abi::*;
use drivetrain::fmi::variables::{Causality, VariableTable};
use drivetrain::fmi::xml::model_description;
use drivetrain::model::{Drive, Model};
use std::ffi::CString;

#[test]
fn table_has_the_spec_interface() {
    let t = VariableTable::for_model(&Model::paper_default(), Drive::Speed);
    let names: Vec<&str> = t.variables.iter().map(|v| v.name.as_str()).collect();
    for n in [
        "input_speed",
        "input_torque",
        "bearing_model",
        "mesh_stiffness_model",
        "newmark_step",
        "unbalance_disk_n1",
        "unbalance_disk_n56",
        "gravity",
        "generator_stiffness",
        "generator_damping",
        "start_at_equilibrium",
        "journal_min_speed",
        "model_file",
        "bearing_n3.x",
        "bearing_n54.fy",
        "bearing_n30.r_max",
        "gear_n23.theta_z",
        "gear_n34.y",
        "mesh.deflection",
        "mesh.force",
        "mesh.stiffness",
        "mesh.force_rms",
        "mesh.force_max",
        "output_speed",
        "input_shaft_torque",
        "generator_shaft_torque",
        "generator_torque",
    ] {
        assert!(names.contains(&n), "missing {n}");
    }
    // 4 bearings × 5 + 2 gears × 3 + 5 mesh + output_speed + 3 torques (SPEC §11.1).
    assert_eq!(t.variables.iter().filter(|v| v.causality == Causality::Output).count(), 20 + 6 + 5 + 1 + 3);
    // Every Real has a unit; value references are the table index.
    for (i, v) in t.variables.iter().enumerate() {
        assert_eq!(v.vr as usize, i);
        if v.type_name() == "Real" {
            assert!(v.unit.is_some(), "{} has no unit", v.name);
        }
    }
    // The GUID follows the interface: another model, another GUID.
    let mut m = Model::paper_default();
    m.bearings.pop();
    assert_ne!(VariableTable::for_model(&m, Drive::Speed).guid(), t.guid());
    assert_eq!(VariableTable::for_model(&Model::paper_default(), Drive::Speed).guid(), t.guid());
}

// SPEC §11.1: the torque drive's interface from the same table code.
#[test]
fn torque_drive_table() {
    let t = VariableTable::for_model(&Model::paper_default(), Drive::Torque);
    let names: Vec<&str> = t.variables.iter().map(|v| v.name.as_str()).collect();
    let inputs: Vec<&str> = t.variables.iter().filter(|v| v.causality == Causality::Input).map(|v| v.name.as_str()).collect();
    assert_eq!(inputs, ["rotor_torque", "generator_torque"]);
    for n in [
        "initial_rotor_speed",
        "rotor_speed",
        "rotor_azimuth",
        "generator_speed",
        "input_shaft_torque",
        "generator_shaft_torque",
        "output_speed",
        "mesh.force_rms",
        "bearing_n3.fx",
    ] {
        assert!(names.contains(&n), "missing {n}");
    }
    // The rig's generator spring is not part of the torque drive.
    for n in ["generator_stiffness", "generator_damping", "input_speed", "input_torque"] {
        assert!(!names.contains(&n), "{n} must not be in the torque drive");
    }
    assert_ne!(t.guid(), VariableTable::for_model(&Model::paper_default(), Drive::Speed).guid());
    let xml = model_description(&t, "x");
    assert!(xml.contains(r#"modelIdentifier="GearedDrivetrainTorque""#));
    // No output depends directly on an input within a step (ModelStructure).
    let outputs = &xml[xml.find("<Outputs>").unwrap()..xml.find("</Outputs>").unwrap()];
    assert_eq!(outputs.matches("<Unknown").count(), outputs.matches(r#"dependencies="""#).count());
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription/torque/modelDescription.xml"))
        .expect("modelDescription/torque/modelDescription.xml (scripts/build-fmu writes it)");
    assert_eq!(committed, model_description(&t, &Model::paper_default().name), "modelDescription/torque is stale: run scripts/build-fmu");
}

#[test]
fn committed_model_description_is_the_generated_one() {
    let model = Model::paper_default();
    let xml = model_description(&VariableTable::for_model(&model, Drive::Speed), &model.name);
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription/modelDescription.xml"))
        .expect("modelDescription/modelDescription.xml (scripts/build-fmu writes it)");
    assert_eq!(committed, xml, "modelDescription/modelDescription.xml is stale: run scripts/build-fmu");
    // 32 outputs of SPEC §9 plus the 3 torques of §11.1, in Outputs and InitialUnknowns.
    assert!(xml.contains("<Outputs>") && xml.matches("<Unknown index=").count() == 2 * 35);
}

#[test]
fn abi_refuses_bad_calls() {
    let t = VariableTable::for_model(&Model::paper_default(), Drive::Speed);
    let name = CString::new("test").unwrap();
    let guid = CString::new(t.guid()).unwrap();
    let bad = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    unsafe {
        // Wrong GUID or Model Exchange: no instance.
        assert!(fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, bad.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0).is_null());
        assert!(fmi2Instantiate(name.as_ptr(), fmi2ModelExchange, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0).is_null());
        let c = fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0);
        assert!(!c.is_null());
        // Out of sequence, unknown vr, NaN, NULL instance.
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), 3);
        let vr = [9999u32];
        let mut v = [0.0];
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2GetReal(c, vr.as_ptr(), 1, v.as_mut_ptr()), 3);
        let nan = [f64::NAN];
        assert_eq!(fmi2SetReal(c, [0u32].as_ptr(), 1, nan.as_ptr()), 3);
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 1e-3, 1), 3);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        assert_eq!(fmi2DoStep(c, 0.0, -1e-3, 1), 3);
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), 0);
        assert_eq!(fmi2Terminate(c), 0);
        assert_eq!(fmi2Terminate(c), 3);
        fmi2FreeInstance(c);
    }
}

// A remainder far below Δt is folded into the last internal step: steps of
// 5 ms + 1e-12 s must track steps of exactly 5 ms (an exact 1e-12 s Newmark
// step would amplify rounding by 4/rest² and diverge).
#[test]
fn tiny_remainders_stay_stable() {
    let t = VariableTable::for_model(&Model::paper_default(), Drive::Speed);
    let name = CString::new("tiny").unwrap();
    let guid = CString::new(t.guid()).unwrap();
    let vr_x = t.variables.iter().find(|v| v.name == "gear_n23.x").unwrap().vr;
    let run = |h: f64| -> f64 {
        unsafe {
            let c = fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0);
            assert_eq!(fmi2EnterInitializationMode(c), 0);
            assert_eq!(fmi2ExitInitializationMode(c), 0);
            let mut time = 0.0;
            for _ in 0..40 {
                assert_eq!(fmi2DoStep(c, time, h, 1), 0);
                time += h;
            }
            let mut x = [0.0];
            assert_eq!(fmi2GetReal(c, [vr_x].as_ptr(), 1, x.as_mut_ptr()), 0);
            fmi2FreeInstance(c);
            x[0]
        }
    };
    let (exact, tiny) = (run(0.005), run(0.005 + 1e-12));
    assert!(tiny.is_finite());
    // The folded step (Δt + 1e-12 s, its own factorisation) perturbs the
    // discrete solution by ~1e-8 relative (measured 1.2e-8); the exact tiny
    // step it replaces diverged to errors of 10× the vibration within 10
    // steps. 1e-6 separates the two by orders of magnitude.
    assert!((tiny - exact).abs() < 1e-6 * exact.abs(), "{tiny} vs {exact}");
}

// A resource location without the packaged model is refused, not replaced
// by the built-in model.
#[test]
fn missing_packaged_model_is_refused() {
    let t = VariableTable::for_model(&Model::paper_default(), Drive::Speed);
    let name = CString::new("nores").unwrap();
    let guid = CString::new(t.guid()).unwrap();
    let uri = CString::new("file:///nonexistent/resources").unwrap();
    let c = unsafe { fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), uri.as_ptr(), std::ptr::null(), 0, 0) };
    assert!(c.is_null());
}

// Pointers the importer got elsewhere, or already freed, are refused with
// fmi2Error and never dereferenced (the registries in abi.rs): a foreign
// or freed component, a state of another instance, a freed state, and a
// double free of either.
#[test]
fn foreign_and_freed_pointers_are_refused() {
    let t = VariableTable::for_model(&Model::paper_default(), Drive::Speed);
    let name = CString::new("ptr").unwrap();
    let guid = CString::new(t.guid()).unwrap();
    unsafe {
        let new = || fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0);
        let (a, b) = (new(), new());
        assert!(!a.is_null() && !b.is_null());
        // A foreign component: a pointer to some other memory.
        let mut junk = [0u64; 64];
        let foreign = junk.as_mut_ptr() as fmi2Component;
        assert_eq!(fmi2EnterInitializationMode(foreign), 3);
        assert_eq!(fmi2Reset(foreign), 3);
        fmi2FreeInstance(foreign); // ignored, not freed
        assert_eq!(junk, [0u64; 64], "a foreign component was written through");
        // States: b's state is foreign to a; junk is foreign to both.
        let mut sb: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(b, &mut sb), 0);
        assert_eq!(fmi2SetFMUstate(a, sb), 3);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(a, sb, &mut size), 3);
        let mut sj = junk.as_mut_ptr() as fmi2FMUstate;
        assert_eq!(fmi2SetFMUstate(a, sj), 3);
        assert_eq!(fmi2GetFMUstate(a, &mut sj), 3, "fmi2GetFMUstate must not overwrite a foreign state");
        assert_eq!(fmi2FreeFMUstate(a, &mut sj), 3);
        assert_eq!(junk, [0u64; 64], "a foreign state was written through");
        // Freed states: refused afterwards, and freeing NULL is a no-op.
        let mut sa: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(a, &mut sa), 0);
        let stale = sa;
        assert_eq!(fmi2FreeFMUstate(a, &mut sa), 0);
        assert!(sa.is_null());
        assert_eq!(fmi2FreeFMUstate(a, &mut sa), 0);
        assert_eq!(fmi2SetFMUstate(a, stale), 3);
        let mut again = stale;
        assert_eq!(fmi2FreeFMUstate(a, &mut again), 3);
        // a is still usable; b is freed with its state still allocated
        // (fmi2FreeInstance frees it), and then refused.
        assert_eq!(fmi2EnterInitializationMode(a), 0);
        assert_eq!(fmi2ExitInitializationMode(a), 0);
        assert_eq!(fmi2DoStep(a, 0.0, 1e-3, 1), 0);
        fmi2FreeInstance(b);
        assert_eq!(fmi2SetFMUstate(b, sb), 3);
        assert_eq!(fmi2EnterInitializationMode(b), 3);
        fmi2FreeInstance(b); // a double free is ignored
        fmi2FreeInstance(a);
        assert_eq!(fmi2DoStep(a, 1e-3, 1e-3, 1), 3);
    }
}
