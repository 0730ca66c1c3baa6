//! `drivetrain static`: the equilibrium under gravity and the input torque.

use super::{json, load, operating_point};
use crate::output::{exact, num, sci, Format, Table};
use crate::Common;
use serde_json::json as j;

pub fn run(c: &Common, w: f64) -> Result<String, String> {
    let asm = load(c)?;
    let st = asm.statics(&operating_point(c, w)?)?;
    let csv = c.format == Format::Csv;
    let f = |v: f64| if csv { exact(v) } else { sci(v) };
    let mut bt = Table::new(&[
        "node",
        "reaction_x_n",
        "reaction_y_n",
        "reaction_n",
        "x_m",
        "y_m",
        "eccentricity_ratio",
        "attitude_angle_rad",
        "shaft_speed_rad_s",
    ]);
    let mut bj = Vec::new();
    for b in &st.bearings {
        let r = b.reaction_x_n.hypot(b.reaction_y_n);
        let (e, a, sp) = match &b.journal {
            Some(js) => (f(js.eccentricity_ratio), f(js.attitude_angle_rad), f(js.speed_rad_s)),
            None => ("-".into(), "-".into(), "-".into()),
        };
        bt.push(vec![b.node.to_string(), f(b.reaction_x_n), f(b.reaction_y_n), f(r), f(b.x_m), f(b.y_m), e, a, sp]);
        bj.push(j!({
            "node": b.node, "reaction_x_n": b.reaction_x_n, "reaction_y_n": b.reaction_y_n, "x_m": b.x_m, "y_m": b.y_m,
            "eccentricity_ratio": b.journal.map(|s| s.eccentricity_ratio),
            "attitude_angle_rad": b.journal.map(|s| s.attitude_angle_rad),
            "shaft_speed_rad_s": b.journal.map(|s| s.speed_rad_s),
        }));
    }
    let mut mt = Table::new(&["driver", "driven", "deflection_m", "force_n", "stiffness_n_m"]);
    for m in &st.meshes {
        mt.push(vec![m.driver_node.to_string(), m.driven_node.to_string(), f(m.deflection_m), f(m.force_n), f(m.stiffness_n_m)]);
    }
    let weight = asm.total_mass() * asm.model.gravity_m_s2;
    let sum_y: f64 = st.bearings.iter().map(|b| b.reaction_y_n).sum();
    let nodes: Vec<_> = (1..=asm.topology.n_nodes)
        .map(|n| {
            let q = |d: usize| st.q[drivetrain::assembly::dof_index(n, d)];
            j!({"node": n, "x_m": q(0), "y_m": q(1), "theta_x_rad": q(2), "theta_y_rad": q(3), "theta_z_rad": q(4)})
        })
        .collect();
    match c.format {
        Format::Json => Ok(json(&j!({
            "speed_rad_s": st.speed_rad_s, "torque_n_m": st.torque_n_m, "bearings_kind": st.bearing_kind,
            "bearings": bj, "meshes": st.meshes, "weight_n": weight, "iterations": st.iterations, "nodes": nodes,
        }))),
        Format::Csv => Ok(bt.to_csv()),
        Format::Table => Ok(format!(
            "Static equilibrium: {:?} bearings, input torque {} N.m, input speed {} rad/s\nweight {:.4} N, sum of vertical bearing reactions {:.4} N\n\nBearings (force of the bearing on the shaft; position from the bearing centre)\n{}\nMeshes (deflection positive in compression)\n{}",
            st.bearing_kind,
            st.torque_n_m,
            num(st.speed_rad_s, 4),
            weight,
            sum_y,
            bt.to_text(),
            mt.to_text()
        )),
    }
}
