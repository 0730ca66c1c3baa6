//! The model description: what a JSON model file holds, field for field.
//!
//! Every quantity is SI and every field name carries its unit, so a file is
//! unambiguous without the documentation. Unknown fields are refused
//! (`deny_unknown_fields`) so a typo never silently falls back to a default.
//! Node numbers are global and 1-based: shaft 1 owns nodes `1..=n1`, shaft 2
//! the next `n2` nodes, and so on, in file order.

use serde::{Deserialize, Serialize};

/// A whole drivetrain: shafts, the bodies and supports on their nodes, and
/// the gear meshes that couple the shafts.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Model {
    /// Free text naming the model in reports.
    pub name: String,
    /// Gravitational acceleration along -Y [m/s²]; 0 switches gravity off.
    pub gravity_m_s2: f64,
    /// Node whose θz receives the input torque. Its shaft is the input shaft
    /// (speed ratio +1); every other shaft's ratio follows from the meshes.
    pub input_node: usize,
    pub shafts: Vec<Shaft>,
    #[serde(default)]
    pub disks: Vec<Disk>,
    #[serde(default)]
    pub gears: Vec<Gear>,
    #[serde(default)]
    pub bearings: Vec<Bearing>,
    #[serde(default)]
    pub torsional_supports: Vec<TorsionalSupport>,
    #[serde(default)]
    pub meshes: Vec<Mesh>,
    #[serde(default)]
    pub unbalances: Vec<Unbalance>,
    /// Lumped rigid bodies given by their inertias (a wind rotor, a
    /// generator rotor), SPEC §11.4.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inertias: Vec<LumpedInertia>,
    /// Node where the generator torque acts (torque drive, SPEC §11.1); its
    /// torsional support, if any, is the speed-drive rig's generator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator_node: Option<usize>,
    /// Rated speed of the input shaft [rad/s]: the torque drive's default
    /// start speed and the scale of its runaway guard.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rated_input_speed_rad_s: Option<f64>,
    /// Newmark step the FMU uses by default for this model [s] (1e-5 when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newmark_step_s: Option<f64>,
    /// Nodes of bodies without a shaft (SPEC §12's lumped sun, carrier):
    /// numbered after every shaft's nodes, in file order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lumped_nodes: Vec<LumpedNode>,
    /// Planetary stages (SPEC §12) coupling a sun node and a carrier node.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub planetary_stages: Vec<PlanetaryStageSpec>,
}

/// A node of a body on supports without a shaft: its mass is an `inertias`
/// entry on it, its x, y supports a `bearings` entry, its θz support a
/// `torsional_supports` entry; its tilts θx, θy are held by
/// `tilt_stiffness_n_m_rad` (an in-plane body has no tilt of interest, and
/// a free tilt would be a rigid-body mode).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LumpedNode {
    pub name: String,
    pub axis_x_m: f64,
    pub axis_y_m: f64,
    pub z_m: f64,
    pub tilt_stiffness_n_m_rad: f64,
}

/// A planetary stage (SPEC §12): sun, N planets on the carrier, ring. The
/// sun's and carrier's bodies are whatever sits on their nodes; the
/// planets (and a ring on supports) are the stage's own DOFs.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanetaryStageSpec {
    pub name: String,
    pub sun_node: usize,
    pub carrier_node: usize,
    /// Equally spaced planets, ψ_n = 2π(n−1)/N (or give `planet_angles_rad`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planets: Option<usize>,
    /// Planet angles from the carrier's x axis [rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planet_angles_rad: Option<Vec<f64>>,
    pub sun_teeth: u32,
    pub planet_teeth: u32,
    pub ring_teeth: u32,
    pub normal_module_m: f64,
    pub normal_pressure_angle_rad: f64,
    #[serde(default)]
    pub helix_angle_rad: f64,
    pub face_width_m: f64,
    pub planet_mass_kg: f64,
    pub planet_polar_inertia_kg_m2: f64,
    /// Planet bearing, radial and tangential alike [N/m].
    pub planet_bearing_stiffness_n_m: f64,
    #[serde(default)]
    pub planet_bearing_damping_n_s_m: f64,
    /// Damping along each mesh's line of action [N·s/m].
    #[serde(default)]
    pub mesh_damping_n_s_m: f64,
    /// A ring on supports (its x, y, θz become DOFs of the stage); absent,
    /// the ring is held rigidly.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ring_on_supports: Option<RingOnSupports>,
    /// Constant sun–planet and ring–planet mesh stiffnesses [N/m] instead of
    /// Cai's time-varying ones (the published lumped example).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sun_mesh_constant_stiffness_n_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ring_mesh_constant_stiffness_n_m: Option<f64>,
    /// Total normal backlash [m] of every sun–planet and ring–planet mesh
    /// (see [`Mesh::backlash_m`]); absent, the planet meshes are linear.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_m: Option<f64>,
    /// Profile shift coefficients of sun, planet and ring (ISO 21771: a
    /// positive ring shift thickens its teeth); the two meshes then run at
    /// their own operating pressure angles, at one operating centre distance.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub sun_profile_shift: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub planet_profile_shift: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ring_profile_shift: f64,
    /// Tip alteration coefficients (k·m_n shortens the addendum).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub sun_tip_alteration: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub planet_tip_alteration: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ring_tip_alteration: f64,
}

/// A ring gear on supports to ground.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RingOnSupports {
    pub mass_kg: f64,
    pub polar_inertia_kg_m2: f64,
    pub support_x_n_m: f64,
    pub support_y_n_m: f64,
    pub support_torsion_n_m_rad: f64,
}

/// A rigid body on one node given by its inertias: `M = diag(m, m, Id, Id, Ip)`,
/// gyroscopic coupling from Ip (SPEC §3, §11.4).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LumpedInertia {
    pub node: usize,
    pub mass_kg: f64,
    pub polar_inertia_kg_m2: f64,
    pub diametral_inertia_kg_m2: f64,
}

/// Isotropic linear-elastic material.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub youngs_modulus_pa: f64,
    pub poisson_ratio: f64,
    pub density_kg_m3: f64,
}

/// A shaft: a chain of Timoshenko elements along +Z, its axis at (X, Y).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Shaft {
    pub name: String,
    /// Axis position in the XY plane [m].
    pub axis_x_m: f64,
    pub axis_y_m: f64,
    /// Z of the shaft's first node [m].
    pub z_start_m: f64,
    pub material: Material,
    /// Element groups in order from the first node; each group repeats one
    /// section `count` times.
    pub elements: Vec<ElementGroup>,
    /// Rayleigh material damping `C = αM + βK` of this shaft (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rayleigh_damping: Option<RayleighDamping>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ElementGroup {
    pub count: usize,
    pub length_m: f64,
    pub outer_diameter_m: f64,
    #[serde(default)]
    pub inner_diameter_m: f64,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RayleighDamping {
    /// Mass-proportional coefficient α [1/s].
    pub alpha_1_s: f64,
    /// Stiffness-proportional coefficient β [s].
    pub beta_s: f64,
}

/// A rigid disk (annulus of given width) on one node.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Disk {
    pub node: usize,
    pub outer_diameter_m: f64,
    /// Bore; normally the shaft diameter so the shaft's mass is not counted twice.
    pub bore_diameter_m: f64,
    pub width_m: f64,
    pub density_kg_m3: f64,
}

/// A helical gear on one node. Its body is a rigid disk whose outer diameter
/// is the pitch diameter (paper Eq. 9) and whose width is the face width.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gear {
    pub node: usize,
    pub teeth: u32,
    pub pitch_diameter_m: f64,
    pub face_width_m: f64,
    pub normal_pressure_angle_rad: f64,
    pub helix_angle_rad: f64,
    pub bore_diameter_m: f64,
    pub density_kg_m3: f64,
    /// Profile shift coefficient x (ISO 21771; × m_n): the operating
    /// pressure angle and centre distance follow from the pair's shifts.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub profile_shift: f64,
    /// Tip alteration coefficient k (k·m_n, usually negative, shortens the addendum).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub tip_alteration: f64,
}

/// Serde's skip test for shift-like fields: absent means 0, and a model
/// without them serialises (and digests) as before they existed.
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// A radial bearing on one node; the force on the shaft is `-K q - C q'`
/// (about the static equilibrium for a journal bearing). A bearing can carry
/// both descriptions; the analysis picks one for all bearings
/// (`--bearings roller|journal`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Bearing {
    pub node: usize,
    /// Linear (roller) coefficients, paper Table 2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear: Option<LinearBearing>,
    /// Short plain journal bearing, paper Table 3.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub journal: Option<JournalBearing>,
}

/// Short plain journal bearing (Ocvirk short-bearing theory, SPEC §4).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JournalBearing {
    pub diameter_m: f64,
    pub length_m: f64,
    pub radial_clearance_m: f64,
    /// Dynamic (absolute) viscosity of the oil [Pa·s].
    pub viscosity_pa_s: f64,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinearBearing {
    pub kxx_n_m: f64,
    pub kxy_n_m: f64,
    pub kyx_n_m: f64,
    pub kyy_n_m: f64,
    pub cxx_n_s_m: f64,
    pub cxy_n_s_m: f64,
    pub cyx_n_s_m: f64,
    pub cyy_n_s_m: f64,
}

/// A torsional spring and damper from a node's θz to ground (e.g. the generator).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TorsionalSupport {
    pub node: usize,
    pub stiffness_n_m_rad: f64,
    pub damping_n_m_s_rad: f64,
}

/// Right- or left-hand helix of the driving gear.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Hand {
    #[default]
    Right,
    Left,
}

/// A helical mesh between two gears on different shafts.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    pub driver_node: usize,
    pub driven_node: usize,
    #[serde(default)]
    pub driver_hand: Hand,
    /// Mesh damping along the line of action [N·s/m] (default 0).
    #[serde(default)]
    pub damping_n_s_m: f64,
    /// A constant stiffness [N/m] instead of Cai's time-varying one; 0
    /// decouples the shafts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constant_stiffness_n_m: Option<f64>,
    /// Total normal backlash [m] along the line of action: with
    /// it the teeth can separate and hit the back flank, and the mesh never
    /// pulls; absent, the mesh is linear (a spring in tension too).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_m: Option<f64>,
}

/// A static unbalance `U = m·e` on a disk or gear node, at a phase angle.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Unbalance {
    pub node: usize,
    pub magnitude_kg_m: f64,
    #[serde(default)]
    pub phase_rad: f64,
}
