//! The lumped planetary stage of Lin & Parker (J. Vib. Acoust. 121:316,
//! 1999), SPEC §12: the element group a planetary stage contributes, in its
//! own DOF order, before the assembly couples its sun and carrier to shaft
//! nodes.
//!
//! DOFs, in a frame turning with the carrier: three per member, carrier,
//! ring, sun, then planets 1…N: `[x, y, u]` for the central members and
//! `[ζ, η, u]` (radial, tangential, rotation) for a planet, with u = r·θ (r
//! the base radius of sun, ring and planets, the planet-circle radius of
//! the carrier), so every DOF is a length [m] and `M = diag(m, m, I/r²)`.
//! Every spring is `k b bᵀ` with δ = bᵀq its deflection. The carrier-speed
//! terms (Coriolis, centripetal) are left out, as in the published tables.

use nalgebra::{DMatrix, DVector};

/// Mass and rotational inertia over radius squared of one member [kg, kg].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Member {
    pub mass_kg: f64,
    pub inertia_over_r2_kg: f64,
}

/// Support of a central member to ground [N/m]: x, y and u (torsion as a
/// tangential stiffness at its radius).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Support {
    pub kx_n_m: f64,
    pub ky_n_m: f64,
    pub ku_n_m: f64,
}

/// A planetary stage: members, meshes, planet bearings, supports.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanetaryStage {
    pub carrier: Member,
    pub ring: Member,
    pub sun: Member,
    pub planet: Member,
    /// Planet angles ψ_n from the carrier's x axis [rad].
    pub planet_angles_rad: Vec<f64>,
    /// Sun–planet and ring–planet mesh stiffness [N/m].
    pub k_sun_planet_n_m: f64,
    pub k_ring_planet_n_m: f64,
    /// Planet bearing stiffness, radial and tangential alike [N/m].
    pub k_planet_bearing_n_m: f64,
    pub carrier_support: Support,
    pub ring_support: Support,
    pub sun_support: Support,
    /// Sun–planet and ring–planet transverse pressure angles [rad].
    pub alpha_sun_rad: f64,
    pub alpha_ring_rad: f64,
}

/// First DOF of each central member in the stage's order.
pub const CARRIER: usize = 0;
pub const RING: usize = 3;
pub const SUN: usize = 6;

impl PlanetaryStage {
    /// Planets at ψ_n = 2π(n−1)/N.
    pub fn equally_spaced(n: usize) -> Vec<f64> {
        crate::model::planetary::equally_spaced(n)
    }

    pub fn n_planets(&self) -> usize {
        self.planet_angles_rad.len()
    }

    pub fn n_dof(&self) -> usize {
        3 * (3 + self.n_planets())
    }

    /// First DOF of planet `n` (0-based).
    pub fn planet(n: usize) -> usize {
        9 + 3 * n
    }

    pub fn mass(&self) -> DMatrix<f64> {
        let mut m = DVector::zeros(self.n_dof());
        let members = [(CARRIER, self.carrier), (RING, self.ring), (SUN, self.sun)]
            .into_iter()
            .chain((0..self.n_planets()).map(|n| (Self::planet(n), self.planet)));
        for (at, mb) in members {
            m[at] = mb.mass_kg;
            m[at + 1] = mb.mass_kg;
            m[at + 2] = mb.inertia_over_r2_kg;
        }
        DMatrix::from_diagonal(&m)
    }

    /// The deflection vectors b and stiffnesses k of every spring: sun–planet
    /// and ring–planet meshes, planet bearings (radial, tangential), in that
    /// order per planet (SPEC §12).
    pub fn springs(&self) -> Vec<(f64, DVector<f64>)> {
        let n_dof = self.n_dof();
        let (a_s, a_r) = (self.alpha_sun_rad, self.alpha_ring_rad);
        let mut out = Vec::new();
        for (n, &psi) in self.planet_angles_rad.iter().enumerate() {
            let p = Self::planet(n);
            let (psn, prn) = (psi - a_s, psi + a_r);
            let mut b = DVector::zeros(n_dof);
            b[SUN] = -psn.sin();
            b[SUN + 1] = psn.cos();
            b[SUN + 2] = 1.0;
            b[p] = -a_s.sin();
            b[p + 1] = -a_s.cos();
            b[p + 2] = 1.0;
            out.push((self.k_sun_planet_n_m, b));
            let mut b = DVector::zeros(n_dof);
            b[RING] = -prn.sin();
            b[RING + 1] = prn.cos();
            b[RING + 2] = 1.0;
            b[p] = a_r.sin();
            b[p + 1] = -a_r.cos();
            b[p + 2] = -1.0;
            out.push((self.k_ring_planet_n_m, b));
            let mut b = DVector::zeros(n_dof);
            b[CARRIER] = psi.cos();
            b[CARRIER + 1] = psi.sin();
            b[p] = -1.0;
            out.push((self.k_planet_bearing_n_m, b));
            let mut b = DVector::zeros(n_dof);
            b[CARRIER] = -psi.sin();
            b[CARRIER + 1] = psi.cos();
            b[CARRIER + 2] = 1.0;
            b[p + 1] = -1.0;
            out.push((self.k_planet_bearing_n_m, b));
        }
        out
    }

    pub fn stiffness(&self) -> DMatrix<f64> {
        let n = self.n_dof();
        let mut k = DMatrix::zeros(n, n);
        for (kk, b) in self.springs() {
            k += kk * &b * b.transpose();
        }
        for (at, s) in [(CARRIER, self.carrier_support), (RING, self.ring_support), (SUN, self.sun_support)] {
            k[(at, at)] += s.kx_n_m;
            k[(at + 1, at + 1)] += s.ky_n_m;
            k[(at + 2, at + 2)] += s.ku_n_m;
        }
        k
    }

    /// Undamped natural frequencies [Hz], ascending, with their mode shapes
    /// (columns, unit modal mass), from K φ = ω² M φ.
    pub fn modes(&self) -> (Vec<f64>, DMatrix<f64>) {
        let m = self.mass();
        let k = self.stiffness();
        // M is diagonal and positive: the symmetric form M^-½ K M^-½.
        let s = DVector::from_iterator(m.nrows(), (0..m.nrows()).map(|i| 1.0 / m[(i, i)].sqrt()));
        let a = DMatrix::from_fn(k.nrows(), k.ncols(), |i, j| s[i] * k[(i, j)] * s[j]);
        let eig = a.symmetric_eigen();
        let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let freqs = order.iter().map(|&i| eig.eigenvalues[i].max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
        let shapes = DMatrix::from_fn(k.nrows(), order.len(), |r, c| s[r] * eig.eigenvectors[(r, order[c])]);
        (freqs, shapes)
    }
}

/// What a mode of an equally spaced stage is (Lin & Parker's structure).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum ModeKind {
    /// Central members rotate only (x = y = 0); multiplicity 1.
    Rotational,
    /// Central members translate only (u = 0); multiplicity 2.
    Translational,
    /// Central members still; multiplicity N − 3.
    Planet,
}

/// The kind of mode `phi` (a column of [`PlanetaryStage::modes`]) by the
/// central members' motion, with `tol` relative to the largest DOF.
pub fn classify(phi: &[f64], tol: f64) -> Option<ModeKind> {
    let top = phi.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let small = |i: usize| phi[i].abs() <= tol * top;
    let central = [CARRIER, RING, SUN];
    let still_xy = central.iter().all(|&c| small(c) && small(c + 1));
    let still_u = central.iter().all(|&c| small(c + 2));
    match (still_xy, still_u) {
        (true, true) => Some(ModeKind::Planet),
        (true, false) => Some(ModeKind::Rotational),
        (false, true) => Some(ModeKind::Translational),
        (false, false) => None,
    }
}

pub use crate::model::planetary::Teeth;

use crate::elements::gear::{CaiStiffness, PairGeometry};
use crate::model::{Gear, PlanetaryStageSpec, RingOnSupports};

/// What a spring of a coupled stage is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpringKind {
    SunMesh,
    RingMesh,
    /// Planet bearing along the carrier's radius to the planet.
    BearingRadial,
    /// Planet bearing along the planet's orbit.
    BearingTangential,
}

impl SpringKind {
    /// A tooth mesh (sun–planet or ring–planet), not a planet bearing.
    pub fn is_mesh(self) -> bool {
        matches!(self, SpringKind::SunMesh | SpringKind::RingMesh)
    }
    /// Per planet, in [`StageCoupling::springs`] order.
    pub const ALL: [SpringKind; 4] = [SpringKind::SunMesh, SpringKind::RingMesh, SpringKind::BearingRadial, SpringKind::BearingTangential];

    pub fn name(&self) -> &'static str {
        match self {
            SpringKind::SunMesh => "sun_mesh",
            SpringKind::RingMesh => "ring_mesh",
            SpringKind::BearingRadial => "bearing_radial",
            SpringKind::BearingTangential => "bearing_tangential",
        }
    }
}

/// One spring of a coupled stage: δ = hᵀq over ten global DOFs (unused
/// slots carry h = 0), so it enters every analysis as a mesh does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageSpring {
    pub kind: SpringKind,
    /// Planet (0-based).
    pub planet: usize,
    pub dofs: [usize; 10],
    pub h: [f64; 10],
}

/// Springs per planet, in [`StageCoupling::springs`] order.
pub const SPRINGS_PER_PLANET: usize = 4;

/// A planetary stage coupled to the global system (SPEC §12).
///
/// Sun and carrier are nodes: their x, y, θz take part (u = r θz), their
/// tilts do not. Each planet has three DOFs of its own, radial ζ and
/// tangential η in the frame turning with the carrier and its rotation θ
/// [m, m, rad]; a ring on supports has x, y, θ in the fixed frame. Global
/// DOFs from [`StageCoupling::first_dof`]: planets 1…N, then the ring. The
/// carrier-speed (Coriolis, centripetal) terms are left out, as in the
/// published tables; the helix's axial force component is dropped (the
/// in-plane model), its in-plane part kept as cos β_b on every mesh entry.
#[derive(Debug, Clone)]
pub struct StageCoupling {
    pub name: String,
    pub sun_node: usize,
    pub carrier_node: usize,
    /// Global x, y, θz DOFs of the sun's and the carrier's nodes.
    pub sun_dofs: [usize; 3],
    pub carrier_dofs: [usize; 3],
    pub first_dof: usize,
    pub ring: Option<RingOnSupports>,
    /// ψ_n at carrier angle 0 [rad].
    pub planet_angles_rad: Vec<f64>,
    pub teeth: Teeth,
    /// Operating transverse pressure angles of the sun and ring meshes
    /// [rad] (both α_t unshifted).
    pub alpha_sun: f64,
    pub alpha_ring: f64,
    /// cos β_b.
    pub cos_base_helix: f64,
    /// Base radii of sun, planet, ring and the planet-circle radius [m].
    pub r_sun_base: f64,
    pub r_planet_base: f64,
    pub r_ring_base: f64,
    pub r_carrier: f64,
    pub sun_cai: CaiStiffness,
    pub ring_cai: CaiStiffness,
    pub sun_pair: PairGeometry,
    pub ring_pair: PairGeometry,
    /// Model constants overriding Cai [N/m].
    pub k_sun_constant: Option<f64>,
    pub k_ring_constant: Option<f64>,
    pub k_sun_mean: f64,
    pub k_ring_mean: f64,
    pub k_bearing: f64,
    pub c_bearing: f64,
    pub c_mesh: f64,
    /// Mesh phases against planet 1 [mesh periods] (Parker & Lin 2004).
    pub sun_phase: Vec<f64>,
    pub ring_phase: Vec<f64>,
    /// Speed ratios to the input: carrier, sun, planet (absolute spin).
    pub eta_carrier: f64,
    pub eta_sun: f64,
    pub eta_planet: f64,
    pub carrier_drives: bool,
    pub planet_mass_kg: f64,
    pub planet_inertia_kg_m2: f64,
    /// Total normal backlash of every planet mesh [m]; `None`: linear meshes.
    pub backlash_m: Option<f64>,
}

impl StageCoupling {
    /// Couples `spec` with its sun and carrier at the given global DOFs.
    /// The spec is validated (`Model::validate`).
    pub fn new(
        spec: &PlanetaryStageSpec,
        first_dof: usize,
        sun_dofs: [usize; 3],
        carrier_dofs: [usize; 3],
        eta_carrier: f64,
        carrier_drives: bool,
    ) -> StageCoupling {
        let teeth = Teeth { sun: spec.sun_teeth, planet: spec.planet_teeth, ring: spec.ring_teeth };
        let angles = spec.planet_angles();
        let (beta, an) = (spec.helix_angle_rad, spec.normal_pressure_angle_rad);
        let mt = spec.normal_module_m / beta.cos();
        let gear = |z: u32, profile_shift: f64, tip_alteration: f64| Gear {
            node: 0,
            teeth: z,
            pitch_diameter_m: mt * z as f64,
            face_width_m: spec.face_width_m,
            normal_pressure_angle_rad: an,
            helix_angle_rad: beta,
            bore_diameter_m: 0.0,
            density_kg_m3: 7850.0,
            profile_shift,
            tip_alteration,
        };
        let sun = gear(teeth.sun, spec.sun_profile_shift, spec.sun_tip_alteration);
        let planet = gear(teeth.planet, spec.planet_profile_shift, spec.planet_tip_alteration);
        let ring = gear(teeth.ring, spec.ring_profile_shift, spec.ring_tip_alteration);
        let sun_pair = PairGeometry::new(&sun, &planet);
        let ring_pair = PairGeometry::internal(&planet, &ring);
        let (sun_cai, ring_cai) = (CaiStiffness::new(&sun_pair), CaiStiffness::new(&ring_pair));
        // Each mesh's line of action at its operating pressure angle (they
        // differ once the gears are shifted).
        let (alpha_sun, alpha_ring) = (sun_pair.operating_pressure_angle, ring_pair.operating_pressure_angle);
        let (sun_phase, ring_phase) = teeth.mesh_phases(&angles);
        let eta_sun = eta_carrier * teeth.sun_over_carrier();
        // Ring held: the planet's absolute spin is ω_c (1 − z_r/z_p).
        let eta_planet = eta_carrier * (1.0 - teeth.ring as f64 / teeth.planet as f64);
        StageCoupling {
            name: spec.name.clone(),
            sun_node: spec.sun_node,
            carrier_node: spec.carrier_node,
            sun_dofs,
            carrier_dofs,
            first_dof,
            ring: spec.ring_on_supports,
            planet_angles_rad: angles,
            teeth,
            alpha_sun,
            alpha_ring,
            cos_base_helix: sun_pair.base_helix_angle.cos(),
            r_sun_base: sun_pair.base_radius1,
            r_planet_base: sun_pair.base_radius2,
            r_ring_base: ring_pair.base_radius2,
            // The operating centre distance (validation: the ring mesh's too).
            r_carrier: sun_pair.centre_distance,
            backlash_m: spec.backlash_m,
            k_sun_constant: spec.sun_mesh_constant_stiffness_n_m,
            k_ring_constant: spec.ring_mesh_constant_stiffness_n_m,
            k_sun_mean: spec.sun_mesh_constant_stiffness_n_m.unwrap_or_else(|| sun_cai.mean()),
            k_ring_mean: spec.ring_mesh_constant_stiffness_n_m.unwrap_or_else(|| ring_cai.mean()),
            sun_cai,
            ring_cai,
            sun_pair,
            ring_pair,
            k_bearing: spec.planet_bearing_stiffness_n_m,
            c_bearing: spec.planet_bearing_damping_n_s_m,
            c_mesh: spec.mesh_damping_n_s_m,
            sun_phase,
            ring_phase,
            eta_carrier,
            eta_sun,
            eta_planet,
            carrier_drives,
            planet_mass_kg: spec.planet_mass_kg,
            planet_inertia_kg_m2: spec.planet_polar_inertia_kg_m2,
        }
    }

    pub fn n_planets(&self) -> usize {
        self.planet_angles_rad.len()
    }

    /// DOFs of the stage's own: 3 per planet, 3 for a ring on supports.
    pub fn n_own_dof(&self) -> usize {
        3 * self.n_planets() + if self.ring.is_some() { 3 } else { 0 }
    }

    /// Global DOF `d` (0 ζ, 1 η, 2 θ) of planet `n` (0-based).
    pub fn planet_dof(&self, n: usize, d: usize) -> usize {
        self.first_dof + 3 * n + d
    }

    /// Global DOF `d` (0 x, 1 y, 2 θ) of a ring on supports.
    pub fn ring_dof(&self, d: usize) -> Option<usize> {
        self.ring.map(|_| self.first_dof + 3 * self.n_planets() + d)
    }

    /// The loaded flank for input torque `torque`: +1 is Lin & Parker's
    /// (sun driving counter-clockwise), mirrored when the carrier drives
    /// or the train turns the other way or the torque reverses.
    pub fn flank(&self, torque: f64) -> f64 {
        let t = if torque < 0.0 { -1.0 } else { 1.0 };
        let driver = if self.carrier_drives { -1.0 } else { 1.0 };
        let sense = if self.eta_carrier < 0.0 { -1.0 } else { 1.0 };
        t * driver * sense
    }

    /// Fixed-frame angle of planet `n` at carrier angle `phi_c` [rad].
    pub fn planet_angle(&self, n: usize, phi_c: f64) -> f64 {
        self.planet_angles_rad[n] + phi_c
    }

    /// Every spring at carrier angle `phi_c` on flank `s`, per planet: sun
    /// mesh, ring mesh, bearing radial, bearing tangential.
    pub fn springs(&self, phi_c: f64, s: f64) -> Vec<StageSpring> {
        let blank = StageSpring { kind: SpringKind::SunMesh, planet: 0, dofs: [0; 10], h: [0.0; 10] };
        let mut out = vec![blank; SPRINGS_PER_PLANET * self.n_planets()];
        self.springs_into(phi_c, s, &mut out);
        out
    }

    /// [`StageCoupling::springs`] into `out` without allocating.
    pub fn springs_into(&self, phi_c: f64, s: f64, out: &mut [StageSpring]) {
        let (sa, ca) = self.alpha_sun.sin_cos();
        let (ra, rc) = self.alpha_ring.sin_cos();
        let cb = self.cos_base_helix;
        for n in 0..self.n_planets() {
            let psi = self.planet_angle(n, phi_c);
            let p = |d: usize| self.planet_dof(n, d);
            let spring = |kind, pairs: &[(usize, f64)]| {
                let mut sp = StageSpring { kind, planet: n, dofs: [pairs[0].0; 10], h: [0.0; 10] };
                for (k, &(d, v)) in pairs.iter().enumerate() {
                    sp.dofs[k] = d;
                    sp.h[k] = v;
                }
                sp
            };
            // Sun mesh: line of action s(−sin(ψ − sα), cos(ψ − sα)).
            let a = psi - s * self.alpha_sun;
            let [sx, sy, sz] = self.sun_dofs;
            out[4 * n] = spring(
                SpringKind::SunMesh,
                &[
                    (sx, -s * a.sin() * cb),
                    (sy, s * a.cos() * cb),
                    (sz, s * self.r_sun_base * cb),
                    (p(0), -sa * cb),
                    (p(1), -s * ca * cb),
                    (p(2), s * self.r_planet_base * cb),
                ],
            );
            // Ring mesh: line of action s(−sin(ψ + sα), cos(ψ + sα)).
            let a = psi + s * self.alpha_ring;
            let planet_terms = [(p(0), ra * cb), (p(1), -s * rc * cb), (p(2), -s * self.r_planet_base * cb)];
            out[4 * n + 1] = match (self.ring_dof(0), self.ring_dof(1), self.ring_dof(2)) {
                (Some(rx), Some(ry), Some(rz)) => {
                    let [a0, a1, a2] = planet_terms;
                    spring(
                        SpringKind::RingMesh,
                        &[a0, a1, a2, (rx, -s * a.sin() * cb), (ry, s * a.cos() * cb), (rz, s * self.r_ring_base * cb)],
                    )
                }
                _ => spring(SpringKind::RingMesh, &planet_terms),
            };
            let [cx, cy, cz] = self.carrier_dofs;
            let (sp, cp) = psi.sin_cos();
            out[4 * n + 2] = spring(SpringKind::BearingRadial, &[(cx, cp), (cy, sp), (p(0), -1.0)]);
            out[4 * n + 3] = spring(SpringKind::BearingTangential, &[(cx, -sp), (cy, cp), (cz, self.r_carrier), (p(1), -1.0)]);
        }
    }

    /// The fixed-frame (x, y) force a held ring puts on planet `n` per unit
    /// compression of its ring mesh, at carrier angle `phi_c` on flank `s`:
    /// the line of action times cos β_b (the ring's entries the held ring
    /// does not have). Summed with the mesh forces it is the ring's reaction.
    pub fn ring_reaction_direction(&self, n: usize, phi_c: f64, s: f64) -> (f64, f64) {
        let a = self.planet_angle(n, phi_c) + s * self.alpha_ring;
        (-s * a.sin() * self.cos_base_helix, s * a.cos() * self.cos_base_helix)
    }

    /// Mean (or the model's constant) stiffness of a spring kind [N/m].
    pub fn mean_stiffness(&self, kind: SpringKind) -> f64 {
        match kind {
            SpringKind::SunMesh => self.k_sun_mean,
            SpringKind::RingMesh => self.k_ring_mean,
            _ => self.k_bearing,
        }
    }

    /// Damping along a spring [N·s/m].
    pub fn damping(&self, kind: SpringKind) -> f64 {
        match kind {
            SpringKind::SunMesh | SpringKind::RingMesh => self.c_mesh,
            _ => self.c_bearing,
        }
    }

    /// Stiffness [N/m] of `kind` for `planet` when the input has turned by
    /// `phi` [rad]: each mesh's Cai stiffness at its own phase (SPEC §12),
    /// mesh n lagging mesh 1 by its phase in mesh periods.
    pub fn stiffness_at(&self, kind: SpringKind, planet: usize, phi: f64) -> f64 {
        match kind {
            SpringKind::SunMesh => self.k_sun_constant.unwrap_or_else(|| {
                let rel = (self.eta_sun - self.eta_carrier).abs() * phi;
                self.sun_cai.at_angle(rel - self.sun_phase[planet] * self.sun_cai.period_angle())
            }),
            SpringKind::RingMesh => self.k_ring_constant.unwrap_or_else(|| {
                let rel = (self.eta_planet - self.eta_carrier).abs() * phi;
                self.ring_cai.at_angle(rel - self.ring_phase[planet] * self.ring_cai.period_angle())
            }),
            _ => self.k_bearing,
        }
    }

    /// Mesh frequency [Hz] at input speed `omega`: z_s |ω_s − ω_c| / 2π.
    pub fn mesh_frequency_hz(&self, omega: f64) -> f64 {
        self.teeth.sun as f64 * ((self.eta_sun - self.eta_carrier) * omega).abs() / (2.0 * std::f64::consts::PI)
    }

    /// The stage's own entries of the train's rigid rotation (SPEC §11.2):
    /// (DOF, value) for each planet's η (it orbits with the carrier) and θ.
    pub fn rigid_mode_entries(&self) -> Vec<(usize, f64)> {
        (0..self.n_planets())
            .flat_map(|n| [(self.planet_dof(n, 1), self.r_carrier * self.eta_carrier), (self.planet_dof(n, 2), self.eta_planet)])
            .collect()
    }

    /// Planet `n`'s weight (along −Y, acceleration `g`) on its radial and
    /// tangential DOFs at carrier angle `phi_c` [N]: the planets' frame turns.
    pub fn planet_weight(&self, n: usize, g: f64, phi_c: f64) -> (f64, f64) {
        let (sp, cp) = self.planet_angle(n, phi_c).sin_cos();
        let w = self.planet_mass_kg * g;
        (-w * sp, -w * cp)
    }

    /// Gravity on the stage's own DOFs at carrier angle `phi_c`
    /// (acceleration `g` along −Y): (DOF, force [N]).
    pub fn gravity_entries(&self, g: f64, phi_c: f64) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        for n in 0..self.n_planets() {
            let (fz, fe) = self.planet_weight(n, g, phi_c);
            out.push((self.planet_dof(n, 0), fz));
            out.push((self.planet_dof(n, 1), fe));
        }
        if let (Some(r), Some(y)) = (self.ring, self.ring_dof(1)) {
            out.push((y, -r.mass_kg * g));
        }
        out
    }

    /// Diagonal mass of the stage's own DOFs: (DOF, value).
    pub fn mass_entries(&self) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        for n in 0..self.n_planets() {
            out.push((self.planet_dof(n, 0), self.planet_mass_kg));
            out.push((self.planet_dof(n, 1), self.planet_mass_kg));
            out.push((self.planet_dof(n, 2), self.planet_inertia_kg_m2));
        }
        if let Some(r) = self.ring {
            let d = |k| self.ring_dof(k).expect("ring on supports");
            out.extend([(d(0), r.mass_kg), (d(1), r.mass_kg), (d(2), r.polar_inertia_kg_m2)]);
        }
        out
    }

    /// The ring's supports to ground on its own DOFs: (DOF, stiffness).
    pub fn support_entries(&self) -> Vec<(usize, f64)> {
        match self.ring {
            Some(r) => {
                let d = |k| self.ring_dof(k).expect("ring on supports");
                vec![(d(0), r.support_x_n_m), (d(1), r.support_y_n_m), (d(2), r.support_torsion_n_m_rad)]
            }
            None => vec![],
        }
    }

    /// Name of the stage's own DOF `i` (global), if it is one.
    pub fn dof_name(&self, i: usize) -> Option<String> {
        if i < self.first_dof || i >= self.first_dof + self.n_own_dof() {
            return None;
        }
        let k = i - self.first_dof;
        if k < 3 * self.n_planets() {
            Some(format!("planet{}_{}", k / 3 + 1, ["zeta", "eta", "theta"][k % 3]))
        } else {
            Some(format!("ring_{}", ["x", "y", "theta"][k - 3 * self.n_planets()]))
        }
    }
}
