//! Helical mesh vector h (SPEC §5, Kubur et al. 2004 without the axial DOF):
//! kinematics of rigid counter-rotation, the closed form against the general
//! form, action = reaction and the torque ratio, and the assembled mesh
//! stiffness of the default model.

use drivetrain::assembly::{dof_index, Assembly};
use drivetrain::elements::dof;
use drivetrain::elements::gear::{CaiStiffness, MeshVector, PairGeometry};
use drivetrain::model::Model;
use std::f64::consts::PI;

fn geometry() -> PairGeometry {
    let m = Model::paper_default();
    PairGeometry::new(&m.gears[0], &m.gears[1])
}

const SIGMAS: [f64; 7] = [0.0, 0.3, PI / 2.0, 1.2, -2.0, PI, 5.5];

fn all_forms(g: &PairGeometry, sigma: f64) -> Vec<(String, MeshVector)> {
    let mut v = vec![("closed".to_string(), MeshVector::closed_form(g, sigma))];
    for flank in [1.0, -1.0] {
        for hand in [1.0, -1.0] {
            v.push((format!("general s={flank} χ={hand}"), MeshVector::new(g, sigma, flank, hand)));
        }
    }
    v
}

// Rigid counter-rotation θz_j = −(r_bi/r_bj) θz_i is pure rolling of the base
// circles: no deflection along the line of action, δ = 0 for every σ, flank
// and hand (to round-off: |δ| < 1e-15 m for 1 rad, the cancelling terms being
// r_b cos β_b ≈ 0.06 m). Rigid
// co-rotation (θz_j = +θz_i) is not rolling: δ = (r_bi + r_bj) cos β_b θ (closed
// form, s = +1), checked to 1e-12, so the zero above is not trivial.
#[test]
fn rigid_counter_rotation_has_no_deflection() {
    let g = geometry();
    let ratio = g.base_radius1 / g.base_radius2;
    for &sigma in &SIGMAS {
        for (name, h) in all_forms(&g, sigma) {
            let qi = [0.0, 0.0, 0.0, 0.0, 1.0];
            let qj = [0.0, 0.0, 0.0, 0.0, -ratio];
            let d = h.deflection(&qi, &qj);
            assert!(d.abs() < 1e-15, "{name} σ={sigma}: δ = {d}");
            // Equal translation of both centres is no deflection either (h_i = −h_j on x, y).
            let t = [0.3, -0.7, 0.0, 0.0, 0.0];
            assert!(h.deflection(&t, &t).abs() < 1e-15, "{name} σ={sigma}: translation gives δ");
        }
        let h = MeshVector::closed_form(&g, sigma);
        let d = h.deflection(&[0.0, 0.0, 0.0, 0.0, 1.0], &[0.0, 0.0, 0.0, 0.0, 1.0]);
        let expect = (g.base_radius1 + g.base_radius2) * g.base_helix_angle.cos();
        assert!((d - expect).abs() < 1e-12 * expect);
    }
}

// The closed form of SPEC §5 is the general form with flank s = +1 and hand
// χ = +1: entry by entry to 1e-14 (both are a few trig products), for several σ.
// Also the geometry of h: its x, y part has norm cos β_b (the transverse share
// of the unit tooth normal), its θz entries are the torque arms r_b cos β_b
// (closed form), and the flank −1 / hand −1 forms differ from it (they must
// not be silently equal).
#[test]
fn closed_form_equals_general_form() {
    let g = geometry();
    let cb = g.base_helix_angle.cos();
    for &sigma in &SIGMAS {
        let c = MeshVector::closed_form(&g, sigma);
        let n = MeshVector::new(&g, sigma, 1.0, 1.0);
        for k in 0..5 {
            assert!((c.driver[k] - n.driver[k]).abs() < 1e-14, "σ={sigma} driver[{k}]: {} vs {}", c.driver[k], n.driver[k]);
            assert!((c.driven[k] - n.driven[k]).abs() < 1e-14, "σ={sigma} driven[{k}]: {} vs {}", c.driven[k], n.driven[k]);
        }
        assert!((c.driver[0].hypot(c.driver[1]) - cb).abs() < 1e-15);
        assert!((c.driver[4] - g.base_radius1 * cb).abs() < 1e-15);
        assert!((c.driven[4] - g.base_radius2 * cb).abs() < 1e-15);
        // Tilting entries: r_b sin β_b in magnitude (the axial force component times the arm).
        let sb = g.base_helix_angle.sin();
        assert!((c.driver[2].hypot(c.driver[3]) - g.base_radius1 * sb).abs() < 1e-15);
        assert!((c.driven[2].hypot(c.driven[3]) - g.base_radius2 * sb).abs() < 1e-15);
        let other_flank = MeshVector::new(&g, sigma, -1.0, 1.0);
        let other_hand = MeshVector::new(&g, sigma, 1.0, -1.0);
        let diff = |a: &MeshVector| (0..5).map(|k| (a.driver[k] - c.driver[k]).abs()).fold(0.0, f64::max);
        assert!(diff(&other_flank) > 1e-3 && diff(&other_hand) > 1e-3);
    }
    // β_b and α_t from their definitions.
    let (an, b) = (20f64.to_radians(), 30f64.to_radians());
    assert!((g.base_helix_angle - (b.sin() * an.cos()).asin()).abs() < 1e-15);
    assert!((g.transverse_pressure_angle - (an.tan() / b.cos()).atan()).abs() < 1e-15);
}

// Newton's third law and the lever rule for the mesh force −k δ h: the
// translational forces on the two gears are equal and opposite (1e-15
// relative), the torques are in the ratio r_bi/r_bj (1e-12), and the torque
// balance about the global Z axis holds including the force couple of the
// centre distance: T_i + T_j + (c_j × F_j)_z = 0 (1e-12 of |T_i|). Checked for
// random-ish displacement states, every flank and hand, several σ.
#[test]
fn mesh_forces_equal_opposite_and_torque_ratio() {
    let g = geometry();
    let k = 3.0e8;
    for &sigma in &SIGMAS {
        for (name, h) in all_forms(&g, sigma) {
            for seed in 0..5 {
                let f = |i: usize| ((seed * 5 + i) as f64 * 1.618).sin() * 1e-5;
                let qi = [f(0), f(1), f(2), f(3), f(4)];
                let qj = [f(5), f(6), f(7), f(8), f(9)];
                let delta = h.deflection(&qi, &qj);
                assert!(delta.abs() > 1e-9);
                let fi: Vec<f64> = h.driver.iter().map(|v| -k * delta * v).collect();
                let fj: Vec<f64> = h.driven.iter().map(|v| -k * delta * v).collect();
                let fs = fi[0].hypot(fi[1]);
                assert!((fi[0] + fj[0]).abs() < 1e-15 * fs && (fi[1] + fj[1]).abs() < 1e-15 * fs, "{name}: forces not opposite");
                let ratio = fi[4] / fj[4];
                let expect = g.base_radius1 / g.base_radius2;
                assert!((ratio - expect).abs() < 1e-12 * expect, "{name}: torque ratio {ratio} vs {expect}");
                // Torque balance about the global Z axis (driver centre at the origin).
                let c = [g.centre_distance * sigma.cos(), g.centre_distance * sigma.sin()];
                let moment = fi[4] + fj[4] + c[0] * fj[1] - c[1] * fj[0];
                assert!(moment.abs() < 1e-12 * fi[4].abs(), "{name} σ={sigma}: net Z moment {moment}");
                // Force magnitude: the line-of-action force k δ, times cos β_b in the transverse plane.
                assert!((fs - k * delta.abs() * g.base_helix_angle.cos()).abs() < 1e-12 * fs);
            }
        }
    }
}

// The direction of the force for positive torque (flank s = +1, closed form,
// σ = 0 as in the default model): when the driver turns counter-clockwise
// against the load (θz_i > 0, θz_j = 0), δ > 0 and the mesh torque on the
// driver is negative (it resists), the torque on the driven gear is also
// negative, i.e. it drives the driven gear clockwise, its sense of rotation.
#[test]
fn loaded_flank_torque_signs() {
    let g = geometry();
    let h = MeshVector::closed_form(&g, 0.0);
    let delta = h.deflection(&[0.0, 0.0, 0.0, 0.0, 1e-4], &[0.0; 5]);
    assert!(delta > 0.0);
    let k = 1e8;
    assert!(-k * delta * h.driver[4] < 0.0);
    assert!(-k * delta * h.driven[4] < 0.0);
}

// Assembly level, default model: the mesh part of the assembled K is exactly
// k_mean h hᵀ on the two gear nodes (K with the mesh minus K with a
// zero-stiffness mesh; 1e-9 of k_mean), with h the σ = 0, s = χ = +1 form and
// k_mean the Cai mean; and the rigid counter-rotation vector (θz = 1 on every
// shaft-1 node, θz = −r_b1/r_b2 = −2.5 on every shaft-2 node) times the full K
// gives only the generator spring reaction k_gen·(−2.5) at θz of node 56:
// every other entry vanishes to 1e-12 of Σ_j |K_ij v_j| (no mesh force, no
// shaft twist, no bearing force).
#[test]
fn assembled_counter_rotation_gives_only_generator_reaction() {
    let model = Model::paper_default();
    let asm = Assembly::new(&model).unwrap();
    let mesh = &asm.meshes[0];
    assert_eq!(mesh.sigma, 0.0);
    let g = mesh.geometry;
    let ratio = g.base_radius1 / g.base_radius2;
    assert!((ratio - 2.5).abs() < 1e-12);
    let k_cai = CaiStiffness::new(&g).mean();
    assert!((mesh.k_mean - k_cai).abs() < 1e-12 * k_cai);
    let h_ref = MeshVector::closed_form(&g, 0.0);
    for k in 0..5 {
        assert!((mesh.h.driver[k] - h_ref.driver[k]).abs() < 1e-14);
        assert!((mesh.h.driven[k] - h_ref.driven[k]).abs() < 1e-14);
    }

    let k_full = asm.dense_at(0.0).k;
    let mut decoupled = model.clone();
    decoupled.meshes[0].constant_stiffness_n_m = Some(0.0);
    let k_free = Assembly::new(&decoupled).unwrap().dense_at(0.0).k;
    let (dofs, h) = (mesh.dofs(), mesh.h10());
    let n = asm.n_dof;
    for i in 0..n {
        for j in 0..n {
            let expect = match (dofs.iter().position(|&d| d == i), dofs.iter().position(|&d| d == j)) {
                (Some(a), Some(b)) => mesh.k_mean * h[a] * h[b],
                _ => 0.0,
            };
            let got = k_full[(i, j)] - k_free[(i, j)];
            assert!((got - expect).abs() < 1e-9 * mesh.k_mean, "mesh K at ({i},{j}): {got} vs {expect}");
        }
    }

    let mut v = vec![0.0; n];
    for node in 1..=asm.topology.n_nodes {
        v[dof_index(node, dof::TZ)] = if asm.topology.shaft_of(node) == 0 { 1.0 } else { -ratio };
    }
    let gen = model.torsional_supports[0];
    assert_eq!(gen.node, 56);
    let gen_dof = dof_index(56, dof::TZ);
    for i in 0..n {
        let kv: f64 = (0..n).map(|j| k_full[(i, j)] * v[j]).sum();
        let scale: f64 = (0..n).map(|j| (k_full[(i, j)] * v[j]).abs()).sum();
        if i == gen_dof {
            let expect = gen.stiffness_n_m_rad * (-ratio);
            assert!((kv - expect).abs() < 1e-9 * expect.abs(), "generator reaction {kv} vs {expect}");
        } else {
            assert!(kv.abs() <= 1e-12 * scale.max(1.0), "DOF {i}: (K v) = {kv} (scale {scale})");
        }
    }
    // And the mesh deflection of that state is zero, while shaft 1 turning alone
    // strains the mesh by r_b1 cos β_b per radian.
    let delta: f64 = (0..10).map(|a| h[a] * v[dofs[a]]).sum();
    assert!(delta.abs() < 1e-15);
    let delta1: f64 = h[4];
    assert!((delta1 - g.base_radius1 * g.base_helix_angle.cos()).abs() < 1e-15);
}
