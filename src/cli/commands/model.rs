//! `drivetrain model`: what the model holds, and `--dump` of it as JSON.

use super::{json, load, load_model};
use crate::output::{num, sci, Format, Table};
use crate::Common;
use drivetrain::elements::disk::RigidDisk;
use serde_json::json as j;

pub fn run(c: &Common, dump: bool) -> Result<String, String> {
    if dump {
        return Ok(load_model(c)?.to_json_pretty() + "\n");
    }
    let asm = load(c)?;
    let (m, t) = (&asm.model, &asm.topology);
    let mut shafts = Table::new(&["shaft", "name", "nodes", "elements", "length_m", "axis_x_m", "axis_y_m", "speed_ratio"]);
    let mut shafts_json = Vec::new();
    for (s, sh) in m.shafts.iter().enumerate() {
        let (a, b) = t.shaft_nodes[s];
        let length: f64 = sh.elements.iter().map(|g| g.count as f64 * g.length_m).sum();
        shafts.push(vec![
            (s + 1).to_string(),
            sh.name.clone(),
            format!("{a}-{b}"),
            (b - a).to_string(),
            num(length, 4),
            num(sh.axis_x_m, 4),
            num(sh.axis_y_m, 4),
            num(t.speed_ratio[s], 4),
        ]);
        shafts_json.push(j!({"name": sh.name, "first_node": a, "last_node": b, "length_m": length, "speed_ratio": t.speed_ratio[s]}));
    }
    let mut bodies = Table::new(&["node", "kind", "mass_kg", "polar_inertia_kg_m2", "diametral_inertia_kg_m2"]);
    let mut bodies_json = Vec::new();
    let mut push_body = |node: usize, kind: &str, b: RigidDisk| {
        bodies.push(vec![node.to_string(), kind.into(), num(b.mass, 4), sci(b.polar_inertia), sci(b.diametral_inertia)]);
        bodies_json.push(j!({"node": node, "kind": kind, "mass_kg": b.mass, "polar_inertia_kg_m2": b.polar_inertia, "diametral_inertia_kg_m2": b.diametral_inertia}));
    };
    for d in &m.disks {
        push_body(d.node, "disk", RigidDisk::annulus(d.outer_diameter_m, d.bore_diameter_m, d.width_m, d.density_kg_m3));
    }
    for g in &m.gears {
        push_body(g.node, "gear", RigidDisk::annulus(g.pitch_diameter_m, g.bore_diameter_m, g.face_width_m, g.density_kg_m3));
    }
    for b in &m.inertias {
        push_body(
            b.node,
            "lumped inertia",
            RigidDisk { mass: b.mass_kg, polar_inertia: b.polar_inertia_kg_m2, diametral_inertia: b.diametral_inertia_kg_m2 },
        );
    }
    let mut supports =
        Table::new(&["node", "kind", "kxx_n_m", "kyy_n_m", "cxx_n_s_m", "cyy_n_s_m", "k_theta_n_m_rad", "c_theta_n_m_s_rad"]);
    for b in &asm.bearings {
        if let Some(l) = b.linear {
            let (k, cc) = (l.k, l.c);
            supports.push(vec![
                b.node.to_string(),
                "linear bearing".into(),
                sci(k[(0, 0)]),
                sci(k[(1, 1)]),
                sci(cc[(0, 0)]),
                sci(cc[(1, 1)]),
                "-".into(),
                "-".into(),
            ]);
        }
    }
    let mut journals = Table::new(&["node", "diameter_m", "length_m", "radial_clearance_m", "viscosity_pa_s"]);
    for b in &asm.bearings {
        if let Some(j) = b.journal {
            journals.push(vec![
                b.node.to_string(),
                num(j.diameter_m, 4),
                num(j.length_m, 4),
                sci(j.radial_clearance_m),
                num(j.viscosity_pa_s, 4),
            ]);
        }
    }
    for ts in &m.torsional_supports {
        supports.push(vec![
            ts.node.to_string(),
            "torsional".into(),
            "-".into(),
            "-".into(),
            "-".into(),
            "-".into(),
            sci(ts.stiffness_n_m_rad),
            sci(ts.damping_n_m_s_rad),
        ]);
    }
    let mut meshes = Table::new(&["driver", "driven", "ratio", "k_mean_n_m", "mesh_order", "contact_ratio_total", "centre_distance_m"]);
    let mut meshes_json = Vec::new();
    for me in &asm.meshes {
        let g = &me.geometry;
        meshes.push(vec![
            me.driver_node.to_string(),
            me.driven_node.to_string(),
            format!("{}:{}", g.z1, g.z2),
            sci(me.k_mean),
            g.z1.to_string(),
            num(g.contact_ratio_total, 4),
            num(g.centre_distance, 4),
        ]);
        meshes_json.push(j!({"driver_node": me.driver_node, "driven_node": me.driven_node, "teeth": [g.z1, g.z2], "k_mean_n_per_m": me.k_mean, "contact_ratio_total": g.contact_ratio_total}));
    }
    let total_mass = asm.total_mass();
    let k_eq = if m.generator_node.is_some() { Some(asm.torsional_stiffness_to_generator()?) } else { None };
    match c.format {
        Format::Json => Ok(json(&j!({
            "name": m.name, "nodes": t.n_nodes, "dofs": asm.n_dof, "total_mass_kg": total_mass,
            "gravity_m_s2": m.gravity_m_s2, "input_node": m.input_node,
            "generator_node": m.generator_node, "rated_input_speed_rad_s": m.rated_input_speed_rad_s,
            "newmark_step_s": m.newmark_step_s, "train_inertia_kg_m2": asm.train_inertia, "torsion_free": asm.torsion_is_free(),
            "torsional_stiffness_to_generator_n_m_rad": k_eq,
            "shafts": shafts_json, "bodies": bodies_json, "meshes": meshes_json,
        }))),
        f => Ok(format!(
            "{}\n{} nodes, {} DOFs, total mass {:.3} kg, gravity {} m/s2, input torque on node {}{}\ntrain inertia referred to the input shaft J_eq = {} kg.m2{}{}\n\nShafts\n{}\nRigid bodies\n{}\nSupports (roller bearings, torsional)\n{}\nJournal bearings\n{}\nMeshes\n{}",
            m.name,
            t.n_nodes,
            asm.n_dof,
            total_mass,
            m.gravity_m_s2,
            m.input_node,
            m.generator_node.map_or(String::new(), |g| format!(", generator node {g}")),
            sci(asm.train_inertia),
            if asm.torsion_is_free() { " (no torsional support: the train turns freely)" } else { "" },
            k_eq.map_or(String::new(), |k| format!(
                "\ntorsional stiffness input to generator node, referred to the input shaft (static, generator held, lateral flexibility included): {} N.m/rad",
                sci(k)
            )),
            shafts.render(f),
            bodies.render(f),
            supports.render(f),
            journals.render(f),
            meshes.render(f)
        )),
    }
}
