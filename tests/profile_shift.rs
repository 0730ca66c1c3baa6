//! Profile-shifted gears (issue 28, item 1): the model takes each gear's
//! profile shift and tip alteration, the meshes run at their operating
//! pressure angles and centre distances (ISO 21771,
//! `drivetrain::model::involute`, checked there against the KISSsoft reports
//! of the NREL 5-MW reference gearbox), a planetary stage is coaxial when
//! both its meshes share one operating centre distance, and teeth that do
//! not work are refused by field.

use drivetrain::assembly::Assembly;
use drivetrain::model::Model;

fn model(file: &str) -> Model {
    let path = format!("{}/models/{file}", env!("CARGO_MANIFEST_DIR"));
    Model::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// The planetary example with its stage replaced by the reference
/// gearbox's first stage: 19/17/56 teeth (the ring has 3 more than sun + 2 ×
/// planet), m_n 45 mm, spur, b 491 mm, x 0.6171342559/0.802/−0.5011746547
/// and tip alteration −10.861 mm on sun and planet (KISSsoft stage_01.Z14).
fn reference_stage_1() -> Model {
    let mut m = model("nrel5mw_planetary.json");
    let st = &mut m.planetary_stages[0];
    st.sun_teeth = 19;
    st.planet_teeth = 17;
    st.ring_teeth = 56;
    st.normal_module_m = 0.045;
    st.helix_angle_rad = 0.0;
    st.face_width_m = 0.491;
    st.sun_profile_shift = 0.6171342559;
    st.planet_profile_shift = 0.802;
    st.ring_profile_shift = -0.5011746547;
    let k = -10.861e-3 / 0.045;
    st.sun_tip_alteration = k;
    st.planet_tip_alteration = k;
    st.backlash_m = None;
    m
}

#[test]
fn a_shifted_stage_whose_meshes_share_the_centre_distance_is_a_stage() {
    let m = reference_stage_1();
    m.validate().unwrap();
    let asm = Assembly::new(&m).unwrap();
    let st = &asm.stages[0];
    // the planet circle is the operating centre distance, 863.000 mm
    assert!((st.r_carrier - 0.863).abs() < 2e-8, "{}", st.r_carrier);
    assert!((st.sun_pair.centre_distance - st.ring_pair.centre_distance).abs() < 2e-8);
    // each mesh on its own line of action: α_wt 28.118° and 17.161° (KISSsoft)
    assert!((st.alpha_sun.to_degrees() - 28.118).abs() < 5e-4, "{}", st.alpha_sun.to_degrees());
    assert!((st.alpha_ring.to_degrees() - 17.161).abs() < 5e-4, "{}", st.alpha_ring.to_degrees());
    // the contact ratios of the real tip circles set the number of pairs
    assert!((st.sun_pair.contact_ratio_transverse - 1.115).abs() < 5e-4);
    assert!((st.ring_pair.contact_ratio_transverse - 1.278).abs() < 5e-4);
    assert_eq!((st.sun_cai.pairs, st.ring_cai.pairs), (2, 2));
}

#[test]
fn the_spring_directions_follow_the_operating_pressure_angles() {
    let m = reference_stage_1();
    let asm = Assembly::new(&m).unwrap();
    let st = &asm.stages[0];
    // sun mesh of planet 1 at carrier angle 0 on the driving flank: the
    // planet's radial entry is −sin α_sun cos β_b, the ring mesh's +sin α_ring
    let springs = st.springs(0.0, 1.0);
    let entry = |k: usize, dof: usize| springs[k].dofs.iter().position(|&d| d == dof).map(|i| springs[k].h[i]).unwrap();
    let zeta = st.planet_dof(0, 0);
    assert!((entry(0, zeta) + st.alpha_sun.sin()).abs() < 1e-15);
    assert!((entry(1, zeta) - st.alpha_ring.sin()).abs() < 1e-15);
    assert!((st.alpha_sun - st.alpha_ring).abs() > 0.18, "shifted: the two angles differ by 11°");
}

#[test]
fn unequal_centre_distances_are_refused_naming_both() {
    let mut m = reference_stage_1();
    m.planetary_stages[0].ring_profile_shift = -0.45;
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, "planetary_stages[0].ring_profile_shift");
    assert!(e.reason.contains("862.99999") && e.reason.contains("860.28") && e.reason.contains("operating centre distances differ"), "{e}");
    // unshifted, the old rule speaks: the teeth alone
    let mut m = reference_stage_1();
    let st = &mut m.planetary_stages[0];
    st.sun_profile_shift = 0.0;
    st.planet_profile_shift = 0.0;
    st.ring_profile_shift = 0.0;
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, "planetary_stages[0].ring_teeth");
    assert!(e.reason.contains("sun + 2 × planet = 19 + 2 × 17 = 53"), "{e}");
}

#[test]
fn a_pointed_tooth_is_refused() {
    let mut m = reference_stage_1();
    let st = &mut m.planetary_stages[0];
    // a sun shift of 1.2 without the tip alteration points its tooth (each
    // tooth is checked before the stage's centre distances)
    st.sun_profile_shift = 1.2;
    st.sun_tip_alteration = 0.0;
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, "planetary_stages[0].sun_profile_shift");
    assert!(e.reason.contains("pointed"), "{e}");
}

#[test]
fn an_undercut_tooth_is_refused() {
    let mut m = reference_stage_1();
    // 17 planet teeth need x ≥ 1.25 − 0.38 (1 − sin 20°) − 17 sin²20°/2 = 0.00566
    m.planetary_stages[0].planet_profile_shift = -0.2;
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, "planetary_stages[0].planet_profile_shift");
    assert!(e.reason.contains("undercut below a profile shift of 0.0057"), "{e}");
}

#[test]
fn a_contact_ratio_below_one_is_refused() {
    let mut m = reference_stage_1();
    // tip alterations of −0.6 m_n on sun and planet shorten the sun–planet
    // contact below one pair (ε_α ≈ 0.8), the teeth still sound
    let st = &mut m.planetary_stages[0];
    st.sun_tip_alteration = -0.6;
    st.planet_tip_alteration = -0.6;
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, "planetary_stages[0] sun–planet mesh");
    assert!(e.reason.contains("below 1"), "{e} ({})", e.value);
}

/// A model with its last mesh's gears (driver, driven) shifted by `x`,
/// tip-altered by `k`, and its driven shaft moved out to the pair's
/// operating centre distance (nothing else meshes on that shaft in the 5 MW
/// parallel example or the paper's default). Returns the model, the mesh's
/// index, the operating geometry and the old axis distance.
fn last_mesh_shifted(file: Option<&str>, x: [f64; 2], k: [f64; 2]) -> (Model, usize, drivetrain::model::involute::Operating, f64) {
    use drivetrain::model::involute::{operating, Rack, Tooth};
    let mut m = file.map_or_else(Model::paper_default, model);
    let topo = m.validate().unwrap();
    let last = m.meshes.len() - 1;
    let mesh = m.meshes[last];
    let gi = |node| m.gears.iter().position(|g| g.node == node).unwrap();
    let (i, j) = (gi(mesh.driver_node), gi(mesh.driven_node));
    for (g, x, k) in [(i, x[0], k[0]), (j, x[1], k[1])] {
        m.gears[g].profile_shift = x;
        m.gears[g].tip_alteration = k;
    }
    let rack = Rack::of_gear(&m.gears[i]);
    let op = operating(&rack, &Tooth::of_gear(&m.gears[i], false), &Tooth::of_gear(&m.gears[j], false));
    let (sa, sb) = (topo.node_shaft[mesh.driver_node - 1], topo.node_shaft[mesh.driven_node - 1]);
    let (ax, ay) = (m.shafts[sa].axis_x_m, m.shafts[sa].axis_y_m);
    let (bx, by) = (m.shafts[sb].axis_x_m, m.shafts[sb].axis_y_m);
    let d = (bx - ax).hypot(by - ay);
    let scale = op.centre_distance / d;
    m.shafts[sb].axis_x_m = ax + (bx - ax) * scale;
    m.shafts[sb].axis_y_m = ay + (by - ay) * scale;
    (m, last, op, d)
}

#[test]
fn shifts_that_leave_no_operating_pressure_angle_are_refused() {
    // the paper's 50/20 pair (β 30°): Σx = −2.7 over 70 teeth drives inv α_wt
    // below 0 (each gear sound alone, above its undercut limit)
    let (m, last, op, _) = last_mesh_shifted(None, [-2.0, -0.7], [0.0, 0.0]);
    assert!(op.pressure_angle < 1e-3);
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, format!("meshes[{last}]"));
    assert!(e.reason.contains("operating pressure angle") && e.reason.contains("backlash"), "{e}");
}

#[test]
fn a_tip_that_cuts_into_the_other_root_is_refused_and_a_tip_alteration_cures_it() {
    // the 5 MW example's 133/23 high-speed pair shifted 3 and 1: at the
    // spread-out centre distance the tips reach 0.23 m_n past the roots
    let (m, last, _, _) = last_mesh_shifted(Some("nrel5mw_parallel.json"), [3.0, 1.0], [0.0, 0.0]);
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, format!("meshes[{last}]"));
    assert!(e.reason.contains("cuts") && e.reason.contains("into gear") && e.reason.contains("tip alteration"), "{e}");
    last_mesh_shifted(Some("nrel5mw_parallel.json"), [3.0, 1.0], [-0.3, -0.3]).0.validate().unwrap();
}

#[test]
fn involute_interference_at_the_ring_tip_is_refused() {
    // an unshifted 18/18/54 stage: the ring's tip meets the line of action
    // inside the planet's base circle (ε_α would count contact that cannot be)
    let mut m = model("nrel5mw_planetary.json");
    let st = &mut m.planetary_stages[0];
    st.sun_teeth = 18;
    st.planet_teeth = 18;
    st.ring_teeth = 54;
    st.helix_angle_rad = 0.0;
    st.backlash_m = None;
    let e = m.validate().unwrap_err();
    assert_eq!(e.field, "planetary_stages[0] planet–ring mesh");
    assert!(e.reason.contains("involute interference"), "{e}");
    // the reference gearbox's ring shift of −0.5 is what avoids it
    reference_stage_1().validate().unwrap();
}

#[test]
fn a_shifted_parallel_pair_sits_at_its_operating_centre_distance() {
    // the last (high-speed) mesh: its driven shaft carries no other gear
    let base = model("nrel5mw_parallel.json");
    let last = base.meshes.len() - 1;
    let mesh = base.meshes[last];
    let gi = |node| base.gears.iter().position(|g| g.node == node).unwrap();
    let (i, j) = (gi(mesh.driver_node), gi(mesh.driven_node));
    // equal and opposite shifts keep the centre distance: the same axes hold
    let mut m = base.clone();
    m.gears[i].profile_shift = 0.3;
    m.gears[j].profile_shift = -0.3;
    m.validate().unwrap();
    // a net shift moves it: the axes are refused with the operating distance named
    let mut shifted = base.clone();
    shifted.gears[i].profile_shift = 0.3;
    shifted.gears[j].profile_shift = 0.2;
    let e = shifted.validate().unwrap_err();
    assert_eq!(e.field, format!("meshes[{last}].driven_node"));
    assert!(e.reason.contains("operating centre distance of the shifted pair"), "{e}");
    // ... and accepted once the driven shaft is moved out to it
    let (m, _, op, d) = last_mesh_shifted(Some("nrel5mw_parallel.json"), [0.3, 0.2], [0.0, 0.0]);
    let rack = drivetrain::model::involute::Rack::of_gear(&m.gears[i]);
    m.validate().unwrap();
    assert!(op.centre_distance > d && op.pressure_angle > rack.transverse_pressure_angle());
    // the mesh term's geometry is the operating one
    let asm = Assembly::new(&m).unwrap();
    let g = &asm.meshes[last].geometry;
    assert_eq!(g.operating_pressure_angle, op.pressure_angle);
    assert_eq!(g.centre_distance, op.centre_distance);
}
