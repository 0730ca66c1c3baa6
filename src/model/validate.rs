//! Validation of a [`Model`] and the topology derived from it.
//!
//! Everything the analyses rely on is checked here once, so the element and
//! assembly code can assume a consistent model: every reference names an
//! existing node, every dimension is positive, meshing gears share module,
//! pressure and helix angle and sit at the centre distance of their shafts,
//! and every shaft's speed ratio follows from the meshes without contradiction.

use super::format::{Gear, Model};
use std::collections::HashMap;
use std::fmt;

/// A model refused: the field (as a JSON path), its value and why.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelError {
    pub field: String,
    pub value: String,
    pub reason: String,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid model: `{}` = {}: {}", self.field, self.value, self.reason)
    }
}

impl std::error::Error for ModelError {}

fn err(field: impl Into<String>, value: impl fmt::Display, reason: impl Into<String>) -> ModelError {
    ModelError { field: field.into(), value: value.to_string(), reason: reason.into() }
}

/// What follows from a valid model: node ownership, positions and speed ratios.
#[derive(Debug, Clone)]
pub struct Topology {
    pub n_nodes: usize,
    /// Shaft index (0-based) of each node, indexed by `node - 1`.
    pub node_shaft: Vec<usize>,
    /// Axial position of each node [m], indexed by `node - 1`.
    pub node_z: Vec<f64>,
    /// First and last global node (1-based, inclusive) of each shaft.
    pub shaft_nodes: Vec<(usize, usize)>,
    /// Signed speed ratio η_s = Ω_s/Ω of each shaft.
    pub speed_ratio: Vec<f64>,
    /// Index of the input shaft.
    pub input_shaft: usize,
}

impl Topology {
    pub fn shaft_of(&self, node: usize) -> usize {
        self.node_shaft[node - 1]
    }
    /// Speed ratio of the shaft that owns `node`.
    pub fn eta_of_node(&self, node: usize) -> f64 {
        self.speed_ratio[self.shaft_of(node)]
    }
}

fn finite(field: &str, v: f64) -> Result<f64, ModelError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(field, v, "must be a finite number"))
    }
}
fn positive(field: &str, v: f64) -> Result<f64, ModelError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(err(field, v, "must be a finite number > 0"))
    }
}
fn non_negative(field: &str, v: f64) -> Result<f64, ModelError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(err(field, v, "must be a finite number >= 0"))
    }
}

/// Most nodes a model may have (5 DOF each; the analyses are dense or
/// banded in them, and 100 000 nodes is far beyond any drivetrain).
pub const MAX_NODES: usize = 100_000;

/// Normal module of a gear, `m_n = d cos β / z` [m].
pub fn normal_module(g: &Gear) -> f64 {
    g.pitch_diameter_m * g.helix_angle_rad.cos() / g.teeth as f64
}

impl Model {
    /// Checks the whole model and derives its topology; the first problem
    /// found is returned, naming the field and its value.
    pub fn validate(&self) -> Result<Topology, ModelError> {
        non_negative("gravity_m_s2", self.gravity_m_s2)?;
        if self.shafts.is_empty() {
            return Err(err("shafts", "[]", "a model needs at least one shaft"));
        }
        let mut node_shaft = Vec::new();
        let mut node_z = Vec::new();
        let mut shaft_nodes = Vec::new();
        for (s, sh) in self.shafts.iter().enumerate() {
            let p = format!("shafts[{s}]");
            finite(&format!("{p}.axis_x_m"), sh.axis_x_m)?;
            finite(&format!("{p}.axis_y_m"), sh.axis_y_m)?;
            finite(&format!("{p}.z_start_m"), sh.z_start_m)?;
            positive(&format!("{p}.material.youngs_modulus_pa"), sh.material.youngs_modulus_pa)?;
            positive(&format!("{p}.material.density_kg_m3"), sh.material.density_kg_m3)?;
            let nu = sh.material.poisson_ratio;
            if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
                return Err(err(format!("{p}.material.poisson_ratio"), nu, "must lie in (-1, 0.5)"));
            }
            if let Some(r) = sh.rayleigh_damping {
                non_negative(&format!("{p}.rayleigh_damping.alpha_1_s"), r.alpha_1_s)?;
                non_negative(&format!("{p}.rayleigh_damping.beta_s"), r.beta_s)?;
            }
            if sh.elements.is_empty() {
                return Err(err(format!("{p}.elements"), "[]", "a shaft needs at least one element"));
            }
            let first = node_shaft.len() + 1;
            let mut z = sh.z_start_m;
            node_shaft.push(s);
            node_z.push(z);
            for (e, g) in sh.elements.iter().enumerate() {
                let q = format!("{p}.elements[{e}]");
                if g.count == 0 {
                    return Err(err(format!("{q}.count"), 0, "must be at least 1"));
                }
                // A bound before anything is allocated per node (a typo of
                // 1e12 would otherwise exhaust memory and abort the process).
                if g.count > MAX_NODES || node_shaft.len() + g.count > MAX_NODES {
                    return Err(err(format!("{q}.count"), g.count, format!("the model may have at most {MAX_NODES} nodes")));
                }
                positive(&format!("{q}.length_m"), g.length_m)?;
                positive(&format!("{q}.outer_diameter_m"), g.outer_diameter_m)?;
                non_negative(&format!("{q}.inner_diameter_m"), g.inner_diameter_m)?;
                if g.inner_diameter_m >= g.outer_diameter_m {
                    return Err(err(
                        format!("{q}.inner_diameter_m"),
                        g.inner_diameter_m,
                        format!("must be smaller than outer_diameter_m = {}", g.outer_diameter_m),
                    ));
                }
                for _ in 0..g.count {
                    z += g.length_m;
                    node_shaft.push(s);
                    node_z.push(z);
                }
            }
            shaft_nodes.push((first, node_shaft.len()));
        }
        let n_nodes = node_shaft.len();
        let node_ok = |field: &str, n: usize| -> Result<usize, ModelError> {
            if n >= 1 && n <= n_nodes {
                Ok(n)
            } else {
                Err(err(field, n, format!("no such node (the model has nodes 1..={n_nodes})")))
            }
        };
        node_ok("input_node", self.input_node)?;

        // One rigid body per node keeps the inventory unambiguous.
        let mut body_at: HashMap<usize, String> = HashMap::new();
        let claim = |map: &mut HashMap<usize, String>, node: usize, field: String, what: &str| {
            if let Some(prev) = map.get(&node) {
                return Err(err(format!("{field}.node"), node, format!("node already has {what} (`{prev}`)")));
            }
            map.insert(node, field);
            Ok(())
        };
        for (i, d) in self.disks.iter().enumerate() {
            let p = format!("disks[{i}]");
            node_ok(&format!("{p}.node"), d.node)?;
            positive(&format!("{p}.outer_diameter_m"), d.outer_diameter_m)?;
            non_negative(&format!("{p}.bore_diameter_m"), d.bore_diameter_m)?;
            if d.bore_diameter_m >= d.outer_diameter_m {
                return Err(err(format!("{p}.bore_diameter_m"), d.bore_diameter_m, "must be smaller than outer_diameter_m"));
            }
            positive(&format!("{p}.width_m"), d.width_m)?;
            positive(&format!("{p}.density_kg_m3"), d.density_kg_m3)?;
            claim(&mut body_at, d.node, p, "a body (disk, gear or lumped inertia)")?;
        }
        for (i, b) in self.inertias.iter().enumerate() {
            let p = format!("inertias[{i}]");
            node_ok(&format!("{p}.node"), b.node)?;
            non_negative(&format!("{p}.mass_kg"), b.mass_kg)?;
            non_negative(&format!("{p}.polar_inertia_kg_m2"), b.polar_inertia_kg_m2)?;
            non_negative(&format!("{p}.diametral_inertia_kg_m2"), b.diametral_inertia_kg_m2)?;
            claim(&mut body_at, b.node, p, "a body (disk, gear or lumped inertia)")?;
        }
        if let Some(g) = self.generator_node {
            node_ok("generator_node", g)?;
        }
        if let Some(w) = self.rated_input_speed_rad_s {
            positive("rated_input_speed_rad_s", w)?;
        }
        if let Some(dt) = self.newmark_step_s {
            if !(dt >= 1e-7 && dt <= 1e-3) {
                return Err(err("newmark_step_s", dt, "must lie in [1e-7, 1e-3] s (the FMU's range)"));
            }
        }
        let mut gear_at: HashMap<usize, usize> = HashMap::new();
        for (i, g) in self.gears.iter().enumerate() {
            let p = format!("gears[{i}]");
            node_ok(&format!("{p}.node"), g.node)?;
            if g.teeth < 6 {
                return Err(err(format!("{p}.teeth"), g.teeth, "must be at least 6"));
            }
            positive(&format!("{p}.pitch_diameter_m"), g.pitch_diameter_m)?;
            positive(&format!("{p}.face_width_m"), g.face_width_m)?;
            let an = g.normal_pressure_angle_rad;
            if !(an.is_finite() && an > 0.0 && an < 0.7) {
                return Err(err(format!("{p}.normal_pressure_angle_rad"), an, "must lie in (0, 0.7) rad (radians, not degrees)"));
            }
            let b = g.helix_angle_rad;
            if !(b.is_finite() && (0.0..0.8).contains(&b)) {
                return Err(err(format!("{p}.helix_angle_rad"), b, "must lie in [0, 0.8) rad (radians, not degrees)"));
            }
            non_negative(&format!("{p}.bore_diameter_m"), g.bore_diameter_m)?;
            if g.bore_diameter_m >= g.pitch_diameter_m {
                return Err(err(format!("{p}.bore_diameter_m"), g.bore_diameter_m, "must be smaller than pitch_diameter_m"));
            }
            positive(&format!("{p}.density_kg_m3"), g.density_kg_m3)?;
            claim(&mut body_at, g.node, p, "a body (disk, gear or lumped inertia)")?;
            gear_at.insert(g.node, i);
        }
        let mut lateral_at: HashMap<usize, String> = HashMap::new();
        for (i, b) in self.bearings.iter().enumerate() {
            let p = format!("bearings[{i}]");
            node_ok(&format!("{p}.node"), b.node)?;
            if b.linear.is_none() && b.journal.is_none() {
                return Err(err(p.clone(), format!("node {}", b.node), "a bearing needs `linear` or `journal` data (or both)"));
            }
            if let Some(l) = &b.linear {
                for (name, v) in [("kxy_n_m", l.kxy_n_m), ("kyx_n_m", l.kyx_n_m), ("cxy_n_s_m", l.cxy_n_s_m), ("cyx_n_s_m", l.cyx_n_s_m)] {
                    finite(&format!("{p}.linear.{name}"), v)?;
                }
                for (name, v) in [("kxx_n_m", l.kxx_n_m), ("kyy_n_m", l.kyy_n_m), ("cxx_n_s_m", l.cxx_n_s_m), ("cyy_n_s_m", l.cyy_n_s_m)] {
                    non_negative(&format!("{p}.linear.{name}"), v)?;
                }
            }
            if let Some(j) = &b.journal {
                let q = format!("{p}.journal");
                positive(&format!("{q}.diameter_m"), j.diameter_m)?;
                positive(&format!("{q}.length_m"), j.length_m)?;
                positive(&format!("{q}.radial_clearance_m"), j.radial_clearance_m)?;
                positive(&format!("{q}.viscosity_pa_s"), j.viscosity_pa_s)?;
                // Ocvirk's short-bearing solution drops the circumferential
                // pressure flow: the paper (after Kramer) uses it for L/D ≤ 0.5.
                if j.length_m > 0.5 * j.diameter_m * (1.0 + 1e-12) {
                    return Err(err(
                        format!("{q}.length_m"),
                        j.length_m,
                        format!("short-bearing theory needs L/D <= 0.5; here L/D = {:.4}", j.length_m / j.diameter_m),
                    ));
                }
                // c/D < 0.05, with c/D = 0.05 refused despite the rounding of 0.05·D.
                if j.radial_clearance_m >= 0.05 * j.diameter_m * (1.0 - 1e-12) {
                    return Err(err(
                        format!("{q}.radial_clearance_m"),
                        j.radial_clearance_m,
                        "must be much smaller than the diameter (c/D < 0.05)",
                    ));
                }
            }
            claim(&mut lateral_at, b.node, p, "a bearing on its x, y")?;
        }
        let mut torsion_at: HashMap<usize, String> = HashMap::new();
        for (i, t) in self.torsional_supports.iter().enumerate() {
            let p = format!("torsional_supports[{i}]");
            node_ok(&format!("{p}.node"), t.node)?;
            non_negative(&format!("{p}.stiffness_n_m_rad"), t.stiffness_n_m_rad)?;
            non_negative(&format!("{p}.damping_n_m_s_rad"), t.damping_n_m_s_rad)?;
            claim(&mut torsion_at, t.node, p, "a torsional support on its θz")?;
        }
        let mut unbalance_at: HashMap<usize, String> = HashMap::new();
        for (i, u) in self.unbalances.iter().enumerate() {
            let p = format!("unbalances[{i}]");
            node_ok(&format!("{p}.node"), u.node)?;
            // One per node: combine several into one magnitude and phase.
            claim(&mut unbalance_at, u.node, p.clone(), "an unbalance")?;
            if !body_at.contains_key(&u.node) {
                return Err(err(format!("{p}.node"), u.node, "an unbalance must sit on a node with a disk, gear or lumped inertia"));
            }
            non_negative(&format!("{p}.magnitude_kg_m"), u.magnitude_kg_m)?;
            finite(&format!("{p}.phase_rad"), u.phase_rad)?;
        }

        let mut links: Vec<(usize, usize, f64)> = Vec::new(); // (shaft a, shaft b, η_b/η_a)
        for (i, m) in self.meshes.iter().enumerate() {
            let p = format!("meshes[{i}]");
            let gear = |field: &str, node: usize| -> Result<&Gear, ModelError> {
                node_ok(&format!("{p}.{field}"), node)?;
                gear_at.get(&node).map(|&g| &self.gears[g]).ok_or_else(|| err(format!("{p}.{field}"), node, "no gear on this node"))
            };
            let ga = gear("driver_node", m.driver_node)?;
            let gb = gear("driven_node", m.driven_node)?;
            let (sa, sb) = (node_shaft[m.driver_node - 1], node_shaft[m.driven_node - 1]);
            if sa == sb {
                return Err(err(format!("{p}.driven_node"), m.driven_node, "both gears of a mesh are on the same shaft"));
            }
            // Angles first: the module comparison is meaningless across helix angles.
            if (ga.helix_angle_rad - gb.helix_angle_rad).abs() > 1e-9 {
                return Err(err(
                    format!("{p}.driven_node"),
                    m.driven_node,
                    format!("gears of different helix angle cannot mesh: {} rad vs {} rad", ga.helix_angle_rad, gb.helix_angle_rad),
                ));
            }
            if (ga.normal_pressure_angle_rad - gb.normal_pressure_angle_rad).abs() > 1e-9 {
                return Err(err(
                    format!("{p}.driven_node"),
                    m.driven_node,
                    format!(
                        "gears of different normal pressure angle cannot mesh: {} rad vs {} rad",
                        ga.normal_pressure_angle_rad, gb.normal_pressure_angle_rad
                    ),
                ));
            }
            let (mna, mnb) = (normal_module(ga), normal_module(gb));
            if (mna - mnb).abs() > 1e-6 * mna {
                return Err(err(
                    format!("{p}.driven_node"),
                    m.driven_node,
                    format!("gears of different normal module cannot mesh: {:.6} mm vs {:.6} mm", mna * 1e3, mnb * 1e3),
                ));
            }
            let (a, b) = (&self.shafts[sa], &self.shafts[sb]);
            let dist = (b.axis_x_m - a.axis_x_m).hypot(b.axis_y_m - a.axis_y_m);
            let centre = 0.5 * (ga.pitch_diameter_m + gb.pitch_diameter_m);
            if (dist - centre).abs() > 1e-6 * centre.max(1e-3) {
                return Err(err(
                    format!("{p}.driven_node"),
                    m.driven_node,
                    format!("shaft axes are {dist} m apart but the pitch radii add to {centre} m"),
                ));
            }
            let (za, zb) = (node_z[m.driver_node - 1], node_z[m.driven_node - 1]);
            if (za - zb).abs() > 0.5 * ga.face_width_m.min(gb.face_width_m) {
                return Err(err(
                    format!("{p}.driven_node"),
                    m.driven_node,
                    format!("gear at z = {zb} m does not face the driver at z = {za} m"),
                ));
            }
            if let Some(k) = m.constant_stiffness_n_m {
                non_negative(&format!("{p}.constant_stiffness_n_m"), k)?;
            }
            non_negative(&format!("{p}.damping_n_s_m"), m.damping_n_s_m)?;
            links.push((sa, sb, -(ga.teeth as f64) / gb.teeth as f64));
        }

        // Speed ratios: propagate η from the input shaft across the meshes.
        let input_shaft = node_shaft[self.input_node - 1];
        let mut eta: Vec<Option<f64>> = vec![None; self.shafts.len()];
        eta[input_shaft] = Some(1.0);
        let mut changed = true;
        while changed {
            changed = false;
            for (i, &(a, b, r)) in links.iter().enumerate() {
                for (from, to, ratio) in [(a, b, r), (b, a, 1.0 / r)] {
                    if let Some(ef) = eta[from] {
                        match eta[to] {
                            None => {
                                eta[to] = Some(ef * ratio);
                                changed = true;
                            }
                            Some(et) if (et - ef * ratio).abs() > 1e-9 * et.abs() => {
                                return Err(err(
                                    format!("meshes[{i}]"),
                                    format!("{} -> {}", self.meshes[i].driver_node, self.meshes[i].driven_node),
                                    format!(
                                        "the meshes give shaft `{}` two different speed ratios ({et} and {})",
                                        self.shafts[to].name,
                                        ef * ratio
                                    ),
                                ));
                            }
                            _ => {}
                        }
                    }
                }
            }
        }
        let mut speed_ratio = Vec::new();
        for (s, e) in eta.iter().enumerate() {
            match e {
                Some(v) => speed_ratio.push(*v),
                None => {
                    return Err(err(
                        format!("shafts[{s}]"),
                        &self.shafts[s].name,
                        "not connected to the input shaft by any chain of meshes, so its speed is undefined",
                    ))
                }
            }
        }
        Ok(Topology { n_nodes, node_shaft, node_z, shaft_nodes, speed_ratio, input_shaft })
    }
}
