//! Validation of a [`Model`] and the topology derived from it.
//!
//! Everything the analyses rely on is checked here once, so the element and
//! assembly code can assume a consistent model: every reference names an
//! existing node, every dimension is positive, meshing gears share module,
//! pressure and helix angle and sit at the centre distance of their shafts,
//! and every shaft's speed ratio follows from the meshes without contradiction.

use super::format::{Gear, Model, PlanetaryStageSpec};
use super::involute;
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

/// A profile shift coefficient: finite, within ±3 (beyond, no involute tooth).
fn shift_ok(field: &str, x: f64) -> Result<(), ModelError> {
    if x.is_finite() && x.abs() <= 3.0 {
        Ok(())
    } else {
        Err(err(field, x, "a profile shift coefficient must be finite and within ±3 (× normal module)"))
    }
}

/// A tip alteration coefficient: finite, in [−1, 0.5].
fn tip_alteration_ok(field: &str, k: f64) -> Result<(), ModelError> {
    if k.is_finite() && (-1.0..=0.5).contains(&k) {
        Ok(())
    } else {
        Err(err(field, k, "a tip alteration coefficient must be finite and in [−1, 0.5] (× normal module)"))
    }
}

/// One gear's teeth on `rack`: not undercut (external, cut by the ISO 53 A
/// rack), not pointed (tip thickness > 0), an internal gear's tip circle
/// outside its base circle. `gear` names it in `stage` (or is a field path).
fn tooth_ok(stage: &str, gear: &str, rack: &involute::Rack, t: &involute::Tooth) -> Result<(), ModelError> {
    let field = |what: &str| if stage.is_empty() { format!("{gear}.{what}") } else { format!("{stage}.{gear}_{what}") };
    if !t.internal {
        let limit = rack.undercut_limit(t);
        if t.shift < limit - 1e-9 {
            return Err(err(
                field("profile_shift"),
                t.shift,
                format!("{} teeth are undercut below a profile shift of {limit:.4} (ISO 53 A rack)", t.teeth),
            ));
        }
    } else if rack.tip_radius(t) <= rack.base_radius(t) {
        return Err(err(
            field("profile_shift"),
            t.shift,
            format!(
                "the internal gear's tip circle ({:.6} m) lies inside its base circle ({:.6} m): no involute there",
                2.0 * rack.tip_radius(t),
                2.0 * rack.base_radius(t)
            ),
        ));
    }
    let sa = rack.tip_thickness(t);
    if sa <= 0.0 {
        return Err(err(
            field("profile_shift"),
            t.shift,
            format!(
                "the tooth is pointed: transverse tip thickness {:.4} mm on the tip diameter {:.6} m ({} the shift, or shorten the tip: tip alteration k = {})",
                sa * 1e3,
                2.0 * rack.tip_radius(t),
                if t.internal { "raise" } else { "lower" },
                t.tip_alteration
            ),
        ));
    }
    Ok(())
}

/// A pair whose teeth work together on `rack`: a real operating pressure
/// angle (the shifts' sum can drive inv α_wt to 0 or below: no centre
/// distance closes the backlash), tip–root clearance on both sides (no tip
/// cuts into the other root), for an internal pair no involute interference
/// at the ring's tip (it must meet the line of action outside the pinion's
/// base circle), and a total contact ratio ε_α + ε_β ≥ 1.
fn mesh_ok(
    field: &str,
    rack: &involute::Rack,
    t1: &involute::Tooth,
    t2: &involute::Tooth,
    o: &involute::Operating,
    face_width: f64,
) -> Result<(), ModelError> {
    let shifts = format!("shifts {} and {}", t1.shift, t2.shift);
    if o.pressure_angle < 5f64.to_radians() {
        return Err(err(
            field,
            &shifts,
            format!(
                "the shifts leave an operating pressure angle of {:.3}° (inv α_wt = inv α_t + 2 tan α_n (x₁ + x₂)/(z₁ ± z₂) at or below inv 5°): no centre distance makes these teeth mesh without backlash",
                o.pressure_angle.to_degrees()
            ),
        ));
    }
    let (ra1, rf1, ra2, rf2) = (rack.tip_radius(t1), rack.root_radius(t1), rack.tip_radius(t2), rack.root_radius(t2));
    let aw = o.centre_distance;
    // tip of 1 against root of 2, tip of 2 against root of 1 [m]
    let (c12, c21) = if t2.internal { (rf2 - (aw + ra1), ra2 - (aw + rf1)) } else { (aw - ra1 - rf2, aw - ra2 - rf1) };
    for (c, tip, root) in [(c12, 1, 2), (c21, 2, 1)] {
        if c < 0.0 {
            return Err(err(
                field,
                &shifts,
                format!(
                    "gear {tip}'s tip cuts {:.3} mm into gear {root}'s root (tip–root clearance {:.3} mm at a_w = {:.6} m): shorten the tips with a tip alteration",
                    -c * 1e3,
                    c * 1e3,
                    aw
                ),
            ));
        }
    }
    if t2.internal {
        let (rb2, reach) = (rack.base_radius(t2), aw * o.pressure_angle.sin());
        let ring_tip = (ra2 * ra2 - rb2 * rb2).max(0.0).sqrt();
        if ring_tip < reach {
            return Err(err(
                field,
                &shifts,
                format!(
                    "involute interference: the ring's tip meets the line of action inside the pinion's base circle (√(r_a2² − r_b2²) = {:.3} mm < a_w sin α_wt = {:.3} mm); a negative ring shift or a pinion shift moves it out",
                    ring_tip * 1e3,
                    reach * 1e3
                ),
            ));
        }
    }
    let eb = face_width * rack.helix_angle.sin() / (std::f64::consts::PI * rack.normal_module);
    if o.contact_ratio + eb < 1.0 {
        return Err(err(
            field,
            format!("ε_α {:.4}, ε_β {eb:.4}", o.contact_ratio),
            "the contact ratio ε_α + ε_β is below 1: the teeth lose contact between pairs",
        ));
    }
    Ok(())
}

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
    /// Shafts in the model; the indices after them (up to `speed_ratio`'s
    /// length) are the lumped nodes, one node each, in file order.
    pub n_shafts: usize,
    /// Kinematics of each planetary stage, in model order.
    pub stages: Vec<StageKinematics>,
    /// Degrees of freedom: 5 per node, then each stage's own (3 per
    /// planet, 3 for a ring on supports).
    pub n_dof: usize,
}

/// What the topology knows of a planetary stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageKinematics {
    /// Shaft (or lumped node) index of the sun and of the carrier.
    pub sun_shaft: usize,
    pub carrier_shaft: usize,
    /// True when the input reaches the carrier without passing through the
    /// stage (a wind turbine's rotor on the carrier): the carrier drives.
    pub carrier_drives: bool,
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
/// A total normal backlash: finite, ≥ 0 and at most half the normal
/// module (more is not a gear pair: a standard tooth's flank clearance is a
/// small fraction of the module).
fn backlash(field: &str, b: f64, normal_module_m: f64) -> Result<f64, ModelError> {
    if !b.is_finite() || b < 0.0 {
        return Err(err(field, b, "must be finite and >= 0 [m]"));
    }
    if b > 0.5 * normal_module_m {
        return Err(err(field, b, format!("exceeds half the normal module ({} m): not a gear pair", 0.5 * normal_module_m)));
    }
    Ok(b)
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
        if self.shafts.is_empty() && self.lumped_nodes.is_empty() {
            return Err(err("shafts", "[]", "a model needs at least one shaft (or lumped node)"));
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
        // A lumped node is a one-node "shaft" without elements after the shafts.
        for (i, l) in self.lumped_nodes.iter().enumerate() {
            let p = format!("lumped_nodes[{i}]");
            finite(&format!("{p}.axis_x_m"), l.axis_x_m)?;
            finite(&format!("{p}.axis_y_m"), l.axis_y_m)?;
            finite(&format!("{p}.z_m"), l.z_m)?;
            positive(&format!("{p}.tilt_stiffness_n_m_rad"), l.tilt_stiffness_n_m_rad)?;
            node_shaft.push(self.shafts.len() + i);
            node_z.push(l.z_m);
            shaft_nodes.push((node_shaft.len(), node_shaft.len()));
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
        // A lumped node's only mass is its inertia entry: without one (or with
        // a zero inertia) M is singular.
        for (i, _) in self.lumped_nodes.iter().enumerate() {
            let node = shaft_nodes[self.shafts.len() + i].0;
            let p = format!("lumped_nodes[{i}]");
            match self.inertias.iter().position(|b| b.node == node) {
                None => return Err(err(p, format!("node {node}"), "a lumped node needs an `inertias` entry on its node (its only mass)")),
                Some(k) => {
                    let b = &self.inertias[k];
                    for (name, v) in [
                        ("mass_kg", b.mass_kg),
                        ("polar_inertia_kg_m2", b.polar_inertia_kg_m2),
                        ("diametral_inertia_kg_m2", b.diametral_inertia_kg_m2),
                    ] {
                        positive(&format!("inertias[{k}].{name}"), v)
                            .map_err(|e| ModelError { reason: format!("{} (on lumped node {node}, its only mass)", e.reason), ..e })?;
                    }
                }
            }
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
            shift_ok(&format!("{p}.profile_shift"), g.profile_shift)?;
            tip_alteration_ok(&format!("{p}.tip_alteration"), g.tip_alteration)?;
            if node_shaft[g.node - 1] >= self.shafts.len() {
                return Err(err(format!("{p}.node"), g.node, "a gear of a parallel mesh needs a shaft node, not a lumped node"));
            }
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
            if node_shaft[u.node - 1] >= self.shafts.len() {
                return Err(err(
                    format!("{p}.node"),
                    u.node,
                    "an unbalance on a lumped node is not supported (the harmonic analyses sum per shaft)",
                ));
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
            // The teeth of both gears, and the operating centre distance
            // (the pitch radii's sum unshifted) the shafts must sit at.
            let rack = involute::Rack::of_gear(ga);
            let (ta, tb) = (involute::Tooth::of_gear(ga, false), involute::Tooth::of_gear(gb, false));
            for (node, t) in [(m.driver_node, &ta), (m.driven_node, &tb)] {
                let i = self.gears.iter().position(|g| g.node == node).expect("looked up above");
                tooth_ok("", &format!("gears[{i}]"), &rack, t)?;
            }
            let op = involute::operating(&rack, &ta, &tb);
            let centre = op.centre_distance;
            if (dist - centre).abs() > 1e-6 * centre.max(1e-3) {
                let how = if ga.profile_shift + gb.profile_shift == 0.0 {
                    "the pitch radii add to".to_string()
                } else {
                    format!("the operating centre distance of the shifted pair (x {} + {}) is", ga.profile_shift, gb.profile_shift)
                };
                return Err(err(format!("{p}.driven_node"), m.driven_node, format!("shaft axes are {dist} m apart but {how} {centre} m")));
            }
            mesh_ok(&p, &rack, &ta, &tb, &op, ga.face_width_m.min(gb.face_width_m))?;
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
            if let Some(b) = m.backlash_m {
                backlash(&format!("{p}.backlash_m"), b, mna)?;
            }
            links.push((sa, sb, -(ga.teeth as f64) / gb.teeth as f64));
        }

        let n_mesh_links = links.len();
        let mut stage_shafts = Vec::new();
        for (i, st) in self.planetary_stages.iter().enumerate() {
            let (sun, carrier, ratio) = self.check_stage(i, st, n_nodes, &node_shaft)?;
            stage_shafts.push((sun, carrier));
            // Ring held: ω_s = (1 + z_r/z_s) ω_c, the same sense.
            links.push((carrier, sun, ratio));
        }
        let n_groups = shaft_nodes.len();
        // Whether the input reaches a stage's carrier without crossing that stage.
        let input_shaft = node_shaft[self.input_node - 1];
        let reaches = |skip: usize, target: usize| -> bool {
            let mut seen = vec![false; n_groups];
            seen[input_shaft] = true;
            let mut grown = true;
            while grown {
                grown = false;
                for (k, &(a, b, _)) in links.iter().enumerate() {
                    if k != skip && seen[a] != seen[b] {
                        seen[a] = true;
                        seen[b] = true;
                        grown = true;
                    }
                }
            }
            seen[target]
        };
        let stages = stage_shafts
            .iter()
            .enumerate()
            .map(|(i, &(sun_shaft, carrier_shaft))| StageKinematics {
                sun_shaft,
                carrier_shaft,
                carrier_drives: reaches(n_mesh_links + i, carrier_shaft),
            })
            .collect();

        // Speed ratios: propagate η from the input shaft across the meshes.
        let mut eta: Vec<Option<f64>> = vec![None; n_groups];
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
                                let (field, value) = if i < n_mesh_links {
                                    (format!("meshes[{i}]"), format!("{} -> {}", self.meshes[i].driver_node, self.meshes[i].driven_node))
                                } else {
                                    let st = &self.planetary_stages[i - n_mesh_links];
                                    (
                                        format!("planetary_stages[{}]", i - n_mesh_links),
                                        format!("sun {} carrier {}", st.sun_node, st.carrier_node),
                                    )
                                };
                                return Err(err(
                                    field,
                                    value,
                                    format!(
                                        "the meshes give `{}` two different speed ratios ({et} and {})",
                                        self.group_name(to),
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
                    let field =
                        if s < self.shafts.len() { format!("shafts[{s}]") } else { format!("lumped_nodes[{}]", s - self.shafts.len()) };
                    return Err(err(
                        field,
                        self.group_name(s),
                        "not connected to the input shaft by any chain of meshes, so its speed is undefined",
                    ));
                }
            }
        }
        let n_dof = 5 * n_nodes + self.planetary_stages.iter().map(|st| st.own_dof_count()).sum::<usize>();
        Ok(Topology { n_nodes, node_shaft, node_z, shaft_nodes, speed_ratio, input_shaft, n_shafts: self.shafts.len(), stages, n_dof })
    }

    /// Name of shaft or lumped node `s` (a topology group index).
    pub fn group_name(&self, s: usize) -> &str {
        if s < self.shafts.len() {
            &self.shafts[s].name
        } else {
            &self.lumped_nodes[s - self.shafts.len()].name
        }
    }

    /// Axis (x, y) of shaft or lumped node `s` [m].
    pub fn group_axis(&self, s: usize) -> (f64, f64) {
        if s < self.shafts.len() {
            (self.shafts[s].axis_x_m, self.shafts[s].axis_y_m)
        } else {
            let l = &self.lumped_nodes[s - self.shafts.len()];
            (l.axis_x_m, l.axis_y_m)
        }
    }

    /// Checks planetary stage `i`; returns the sun's and carrier's group
    /// indices and ω_sun/ω_carrier.
    fn check_stage(
        &self,
        i: usize,
        st: &PlanetaryStageSpec,
        n_nodes: usize,
        node_shaft: &[usize],
    ) -> Result<(usize, usize, f64), ModelError> {
        let p = format!("planetary_stages[{i}]");
        for (f, n) in [("sun_node", st.sun_node), ("carrier_node", st.carrier_node)] {
            if n == 0 || n > n_nodes {
                return Err(err(format!("{p}.{f}"), n, format!("no such node (the model has nodes 1..={n_nodes})")));
            }
        }
        let (sun, carrier) = (node_shaft[st.sun_node - 1], node_shaft[st.carrier_node - 1]);
        if sun == carrier {
            return Err(err(format!("{p}.carrier_node"), st.carrier_node, "the sun and the carrier are on the same shaft"));
        }
        let (a, b) = (self.group_axis(sun), self.group_axis(carrier));
        if (a.0 - b.0).hypot(a.1 - b.1) > 1e-9 {
            return Err(err(
                format!("{p}.carrier_node"),
                st.carrier_node,
                format!("the carrier's axis ({}, {}) m is not the sun's ({}, {}) m: a planetary stage is coaxial", b.0, b.1, a.0, a.1),
            ));
        }
        let angles = match (st.planets, &st.planet_angles_rad) {
            (Some(n), None) => {
                if !(1..=64).contains(&n) {
                    return Err(err(format!("{p}.planets"), n, "must lie in 1..=64"));
                }
                super::planetary::equally_spaced(n)
            }
            (None, Some(v)) => {
                if v.is_empty() || v.len() > 64 {
                    return Err(err(format!("{p}.planet_angles_rad"), v.len(), "give 1..=64 planet angles"));
                }
                for (k, a) in v.iter().enumerate() {
                    finite(&format!("{p}.planet_angles_rad[{k}]"), *a)?;
                }
                v.clone()
            }
            _ => return Err(err(format!("{p}.planets"), "-", "give exactly one of `planets` (equally spaced) and `planet_angles_rad`")),
        };
        let teeth = super::planetary::Teeth { sun: st.sun_teeth, planet: st.planet_teeth, ring: st.ring_teeth };
        if st.sun_teeth < 6 || st.planet_teeth < 6 {
            return Err(err(format!("{p}.sun_teeth"), format!("sun {} planet {}", st.sun_teeth, st.planet_teeth), "must be at least 6"));
        }
        let equally = st.planets.is_some();
        let shifted = [st.sun_profile_shift, st.planet_profile_shift, st.ring_profile_shift].iter().any(|&x| x != 0.0);
        for (name, x) in [
            ("sun_profile_shift", st.sun_profile_shift),
            ("planet_profile_shift", st.planet_profile_shift),
            ("ring_profile_shift", st.ring_profile_shift),
        ] {
            shift_ok(&format!("{p}.{name}"), x)?;
        }
        for (name, k) in [
            ("sun_tip_alteration", st.sun_tip_alteration),
            ("planet_tip_alteration", st.planet_tip_alteration),
            ("ring_tip_alteration", st.ring_tip_alteration),
        ] {
            tip_alteration_ok(&format!("{p}.{name}"), k)?;
        }
        // Unshifted, coaxial is sun + 2 × planet teeth; shifted, it is equal
        // operating centre distances (checked with the tooth geometry below).
        let n_check = if equally { angles.len() } else { 1 };
        if shifted {
            teeth.assembles(n_check).map_err(|r| err(format!("{p}.ring_teeth"), st.ring_teeth, r))?;
        } else if equally || st.ring_teeth != st.sun_teeth + 2 * st.planet_teeth {
            teeth.check(n_check).map_err(|r| err(format!("{p}.ring_teeth"), st.ring_teeth, r))?;
        }
        if !equally {
            // A planet meshes with sun and ring at ψ only if (z_s + z_r) ψ/2π is
            // an integer (the carrier turns the sun and ring teeth by that).
            let zsr = (st.sun_teeth + st.ring_teeth) as f64;
            for (k, &a) in angles.iter().enumerate() {
                let turns = zsr * (a - angles[0]) / (2.0 * std::f64::consts::PI);
                if (turns - turns.round()).abs() > 1e-6 {
                    return Err(err(
                        format!("{p}.planet_angles_rad[{k}]"),
                        a,
                        format!(
                            "(z_s + z_r)(ψ − ψ_1)/2π = {zsr} × {:.6} = {turns:.6} is not an integer: the planet does not mesh there (nearest: {:.9} rad)",
                            (a - angles[0]) / (2.0 * std::f64::consts::PI),
                            angles[0] + turns.round() * 2.0 * std::f64::consts::PI / zsr
                        ),
                    ));
                }
            }
        }
        positive(&format!("{p}.normal_module_m"), st.normal_module_m)?;
        let an = st.normal_pressure_angle_rad;
        if !(an.is_finite() && an > 0.0 && an < 0.7) {
            return Err(err(format!("{p}.normal_pressure_angle_rad"), an, "must lie in (0, 0.7) rad (radians, not degrees)"));
        }
        let b = st.helix_angle_rad;
        if !(b.is_finite() && (0.0..0.8).contains(&b)) {
            return Err(err(format!("{p}.helix_angle_rad"), b, "must lie in [0, 0.8) rad (radians, not degrees)"));
        }
        positive(&format!("{p}.face_width_m"), st.face_width_m)?;
        // The teeth: each gear workable, each mesh in continuous contact, both
        // meshes at one operating centre distance.
        let rack = involute::Rack::of_module(st.normal_module_m, an, b);
        let t_sun = rack.tooth(st.sun_teeth, st.sun_profile_shift, st.sun_tip_alteration, false);
        let t_planet = rack.tooth(st.planet_teeth, st.planet_profile_shift, st.planet_tip_alteration, false);
        let t_ring = rack.tooth(st.ring_teeth, st.ring_profile_shift, st.ring_tip_alteration, true);
        for (name, t) in [("sun", &t_sun), ("planet", &t_planet), ("ring", &t_ring)] {
            tooth_ok(&p, name, &rack, t)?;
        }
        let sp = involute::operating(&rack, &t_sun, &t_planet);
        let pr = involute::operating(&rack, &t_planet, &t_ring);
        if shifted && (sp.centre_distance - pr.centre_distance).abs() > 1e-6 * sp.centre_distance {
            return Err(err(
                format!("{p}.ring_profile_shift"),
                st.ring_profile_shift,
                format!(
                    "the sun–planet and planet–ring operating centre distances differ: {:.6} mm and {:.6} mm (shifts sun {}, planet {}, ring {}; operating pressure angles {:.4}° and {:.4}°): a coaxial stage needs them equal",
                    sp.centre_distance * 1e3,
                    pr.centre_distance * 1e3,
                    st.sun_profile_shift,
                    st.planet_profile_shift,
                    st.ring_profile_shift,
                    sp.pressure_angle.to_degrees(),
                    pr.pressure_angle.to_degrees()
                ),
            ));
        }
        for (mesh, (t1, t2), o) in [("sun–planet", (&t_sun, &t_planet), &sp), ("planet–ring", (&t_planet, &t_ring), &pr)] {
            mesh_ok(&format!("{p} {mesh} mesh"), &rack, t1, t2, o, st.face_width_m)?;
        }
        // Planets must not overlap: centre distance 2 a_w sin(Δψ/2) above the tip diameter.
        let r_c = sp.centre_distance;
        let tip = 2.0 * rack.tip_radius(&t_planet);
        for a in 0..angles.len() {
            for b in 0..a {
                let gap = 2.0 * r_c * (0.5 * (angles[a] - angles[b])).sin().abs();
                if gap <= tip {
                    return Err(err(
                        format!("{p}.planet_angles_rad[{a}]"),
                        angles[a],
                        format!("planets {} and {} overlap: centres {gap:.6} m apart, tip diameter {tip:.6} m", b + 1, a + 1),
                    ));
                }
            }
        }
        positive(&format!("{p}.planet_mass_kg"), st.planet_mass_kg)?;
        positive(&format!("{p}.planet_polar_inertia_kg_m2"), st.planet_polar_inertia_kg_m2)?;
        positive(&format!("{p}.planet_bearing_stiffness_n_m"), st.planet_bearing_stiffness_n_m)?;
        non_negative(&format!("{p}.planet_bearing_damping_n_s_m"), st.planet_bearing_damping_n_s_m)?;
        non_negative(&format!("{p}.mesh_damping_n_s_m"), st.mesh_damping_n_s_m)?;
        if let Some(k) = st.sun_mesh_constant_stiffness_n_m {
            positive(&format!("{p}.sun_mesh_constant_stiffness_n_m"), k)?;
        }
        if let Some(k) = st.ring_mesh_constant_stiffness_n_m {
            positive(&format!("{p}.ring_mesh_constant_stiffness_n_m"), k)?;
        }
        if let Some(b) = st.backlash_m {
            backlash(&format!("{p}.backlash_m"), b, st.normal_module_m)?;
        }
        if let Some(r) = &st.ring_on_supports {
            let q = format!("{p}.ring_on_supports");
            positive(&format!("{q}.mass_kg"), r.mass_kg)?;
            positive(&format!("{q}.polar_inertia_kg_m2"), r.polar_inertia_kg_m2)?;
            non_negative(&format!("{q}.support_x_n_m"), r.support_x_n_m)?;
            non_negative(&format!("{q}.support_y_n_m"), r.support_y_n_m)?;
            non_negative(&format!("{q}.support_torsion_n_m_rad"), r.support_torsion_n_m_rad)?;
            if r.support_torsion_n_m_rad == 0.0 {
                return Err(err(
                    format!("{q}.support_torsion_n_m_rad"),
                    0,
                    "the ring must be held in torsion (the stage's kinematics take the ring as fixed)",
                ));
            }
        }
        Ok((sun, carrier, teeth.sun_over_carrier()))
    }
}
