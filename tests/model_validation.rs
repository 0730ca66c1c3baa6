//! Malformed or inconsistent models are refused with a message that names
//! the field and the value; the default model round-trips through JSON.

use drivetrain::assembly::Assembly;
use drivetrain::model::Model;
use serde_json::Value;

fn default_json() -> Value {
    serde_json::from_str(drivetrain::model::DEFAULT_MODEL_JSON).unwrap()
}

/// Applies `edit` to the default model's JSON and returns the error text.
fn refused(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = default_json();
    edit(&mut v);
    let text = serde_json::to_string(&v).unwrap();
    match Model::from_json(&text).and_then(|m| m.validate().map(|_| ())) {
        Ok(()) => panic!("model was accepted"),
        Err(e) => e.to_string(),
    }
}

fn assert_names(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} should contain {p:?}");
    }
}

#[test]
fn default_model_is_valid_and_round_trips() {
    let m = Model::paper_default();
    let t = m.validate().unwrap();
    assert_eq!(t.n_nodes, 56);
    assert_eq!(t.shaft_nodes, vec![(1, 28), (29, 56)]);
    assert_eq!(t.speed_ratio, vec![1.0, -2.5]);
    // Gears face each other at z = 1.1 m, as SPEC §8 lays out.
    assert!((t.node_z[22] - 1.1).abs() < 1e-12 && (t.node_z[33] - 1.1).abs() < 1e-12);
    let again = Model::from_json(&m.to_json_pretty()).unwrap();
    assert_eq!(again, m);
}

#[test]
fn unknown_field_is_refused_by_name() {
    let msg = refused(|v| {
        v["shafts"][0]["materail"] = Value::from(1.0);
    });
    assert_names(&msg, &["materail", "line"]);
}

#[test]
fn negative_diameter_is_refused() {
    let msg = refused(|v| v["shafts"][1]["elements"][0]["outer_diameter_m"] = Value::from(-0.05));
    assert_names(&msg, &["shafts[1].elements[0].outer_diameter_m", "-0.05"]);
}

#[test]
fn inner_diameter_not_below_outer_is_refused() {
    let msg = refused(|v| v["shafts"][0]["elements"][0]["inner_diameter_m"] = Value::from(0.06));
    assert_names(&msg, &["shafts[0].elements[0].inner_diameter_m", "0.06"]);
}

#[test]
fn gear_on_missing_node_is_refused() {
    let msg = refused(|v| v["gears"][1]["node"] = Value::from(99));
    assert_names(&msg, &["gears[1].node", "99", "1..=56"]);
}

#[test]
fn mesh_between_different_modules_is_refused() {
    // 21 teeth on the same pitch diameter: a different normal module.
    let msg = refused(|v| v["gears"][1]["teeth"] = Value::from(21));
    assert_names(&msg, &["meshes[0].driven_node", "34", "normal module"]);
}

#[test]
fn mesh_between_different_helix_angles_is_refused() {
    let msg = refused(|v| v["gears"][1]["helix_angle_rad"] = Value::from(0.4));
    assert_names(&msg, &["meshes[0]", "helix angle"]);
}

#[test]
fn helix_angle_in_degrees_is_refused() {
    let msg = refused(|v| {
        v["gears"][0]["helix_angle_rad"] = Value::from(30.0);
    });
    assert_names(&msg, &["gears[0].helix_angle_rad", "30", "radians"]);
}

#[test]
fn two_bearings_on_one_node_are_refused() {
    let msg = refused(|v| {
        let b = v["bearings"][0].clone();
        v["bearings"].as_array_mut().unwrap().push(b);
    });
    assert_names(&msg, &["bearings[4].node", "3", "bearings[0]"]);
}

#[test]
fn two_torsional_supports_on_one_node_are_refused() {
    let msg = refused(|v| {
        let t = v["torsional_supports"][0].clone();
        v["torsional_supports"].as_array_mut().unwrap().push(t);
    });
    assert_names(&msg, &["torsional_supports[1].node", "56"]);
}

#[test]
fn mesh_on_node_without_gear_is_refused() {
    let msg = refused(|v| v["meshes"][0]["driven_node"] = Value::from(35));
    assert_names(&msg, &["meshes[0].driven_node", "35", "no gear"]);
}

#[test]
fn wrong_centre_distance_is_refused() {
    let msg = refused(|v| v["shafts"][1]["axis_x_m"] = Value::from(0.11));
    assert_names(&msg, &["meshes[0].driven_node", "0.11", "0.105"]);
}

#[test]
fn unbalance_without_body_is_refused() {
    let msg = refused(|v| v["unbalances"][0]["node"] = Value::from(5));
    assert_names(&msg, &["unbalances[0].node", "5", "disk, gear or lumped inertia"]);
}

#[test]
fn shaft_not_connected_by_meshes_is_refused() {
    let msg = refused(|v| {
        v["meshes"] = Value::Array(vec![]);
    });
    assert_names(&msg, &["shafts[1]", "output", "not connected"]);
}

#[test]
fn poisson_ratio_out_of_range_is_refused() {
    let msg = refused(|v| v["shafts"][0]["material"]["poisson_ratio"] = Value::from(0.5));
    assert_names(&msg, &["shafts[0].material.poisson_ratio", "0.5"]);
}

#[test]
fn malformed_json_names_the_line() {
    let e = Model::from_json("{\n  \"name\": \"x\",\n  \"gravity_m_s2\": ,\n}").unwrap_err();
    assert!(e.to_string().contains("line 3"), "{e}");
}

#[test]
fn assembly_reports_validation_errors() {
    let mut m = Model::paper_default();
    m.disks[0].width_m = 0.0;
    let e = Assembly::new(&m).err().expect("refused");
    assert!(e.to_string().contains("disks[0].width_m"), "{e}");
}

#[test]
fn two_unbalances_on_one_node_are_refused() {
    let msg = refused(|v| {
        let u = v["unbalances"][0].clone();
        v["unbalances"].as_array_mut().unwrap().push(u);
    });
    assert_names(&msg, &["unbalances[2].node", "1", "unbalances[0]"]);
}

/// The short-bearing theory's limits the README states: L/D ≤ 0.5 (the
/// default film is at exactly 0.5 and accepted) and c/D < 0.05.
#[test]
fn journal_outside_short_bearing_theory_is_refused() {
    let msg = refused(|v| v["bearings"][0]["journal"]["length_m"] = Value::from(0.0251));
    assert_names(&msg, &["bearings[0].journal.length_m", "0.0251", "L/D <= 0.5", "0.5020"]);
    let msg = refused(|v| v["bearings"][0]["journal"]["radial_clearance_m"] = Value::from(0.0025));
    assert_names(&msg, &["bearings[0].journal.radial_clearance_m", "0.0025", "c/D < 0.05"]);
    // Just inside both limits: accepted.
    let mut v = default_json();
    v["bearings"][0]["journal"]["length_m"] = Value::from(0.025);
    v["bearings"][0]["journal"]["radial_clearance_m"] = Value::from(0.00249);
    let m = Model::from_json(&serde_json::to_string(&v).unwrap()).unwrap();
    assert!(m.validate().is_ok());
}
