//! Global assembly: places every element's matrices at its nodes' DOFs.
//!
//! Invariants of an [`Assembly`]:
//! - global DOF of `(node, d)` is `5 (node - 1) + d`, `d` in `[x, y, θx, θy, θz]`;
//!   after every node's DOFs come the planetary stages' own (planets, a
//!   ring on supports), stage by stage ([`StageCoupling::first_dof`]);
//! - `mass`, `stiffness` are symmetric; `gyroscopic` is skew-symmetric and
//!   already scaled per node by its shaft's signed speed ratio η, so the
//!   equation of motion at input speed Ω is
//!   `M q'' + (C + Ω G) q' + (K + K_b + Σ k h hᵀ) q = F`;
//! - `stiffness` and `damping` hold shafts, bodies and torsional supports
//!   only: bearings (whose coefficients may depend on the operating point)
//!   and meshes (whose stiffness varies in time) are kept apart, and so are
//!   a planetary stage's springs (meshes and planet bearings, whose
//!   directions turn with the carrier).

use crate::elements::bearing::{BearingCoefficients, BearingKind};
use crate::elements::disk::RigidDisk;
use crate::elements::gear::{CaiStiffness, MeshVector, PairGeometry};
use crate::elements::planetary::{StageCoupling, StageSpring};
use crate::elements::shaft::ShaftElement;
use crate::elements::{dof, Mat10, Mat5};
use crate::linalg::banded::BandMatrix;
use crate::model::{Hand, JournalBearing, Model, ModelError, Topology};
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use std::collections::BTreeMap;

pub const DOF_PER_NODE: usize = 5;

/// Global index of DOF `d` of the 1-based `node`.
pub fn dof_index(node: usize, d: usize) -> usize {
    DOF_PER_NODE * (node - 1) + d
}

/// Accumulates entries (summing duplicates) into a sparse matrix.
#[derive(Default)]
struct Builder {
    entries: BTreeMap<(usize, usize), f64>,
}

impl Builder {
    fn add(&mut self, i: usize, j: usize, v: f64) {
        if v != 0.0 {
            *self.entries.entry((j, i)).or_insert(0.0) += v;
        }
    }
    fn add_block<const N: usize>(&mut self, dofs: &[usize; N], m: &nalgebra::SMatrix<f64, N, N>, scale: f64) {
        for a in 0..N {
            for b in 0..N {
                self.add(dofs[a], dofs[b], scale * m[(a, b)]);
            }
        }
    }
    fn build(self, n: usize) -> SparseColMat<usize, f64> {
        let t: Vec<_> = self.entries.into_iter().map(|((j, i), v)| Triplet::new(i, j, v)).collect();
        SparseColMat::try_new_from_triplets(n, n, &t).expect("indices are within the DOF count")
    }
}

/// A bearing site: its node and the descriptions the model gives for it.
#[derive(Debug, Clone, Copy)]
pub struct BearingSite {
    pub node: usize,
    pub linear: Option<BearingCoefficients>,
    pub journal: Option<JournalBearing>,
}

/// Where the system is linearised: input speed, input torque, bearing kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPoint {
    /// Input-shaft speed Ω [rad/s].
    pub speed_rad_s: f64,
    /// Input torque on the input node's θz [N·m], reacted by the torsional supports.
    pub torque_n_m: f64,
    pub bearings: BearingKind,
    /// Below this |Ω_s| [rad/s] a journal film uses its coefficients at this
    /// speed (same sign), so a run can start from rest; 0 = never.
    pub journal_min_speed_rad_s: f64,
    /// Generator torque on the generator node's θz [N·m], positive opposing
    /// its shaft's sense of rotation sgn(η_g) (torque drive; 0 in the speed
    /// drive, whose torsional supports react the input torque).
    pub generator_torque_n_m: f64,
}

impl OperatingPoint {
    pub fn new(speed_rad_s: f64, torque_n_m: f64, bearings: BearingKind) -> OperatingPoint {
        OperatingPoint { speed_rad_s, torque_n_m, bearings, journal_min_speed_rad_s: 0.0, generator_torque_n_m: 0.0 }
    }
    /// Roller (linear) bearings at zero torque.
    pub fn roller(speed_rad_s: f64) -> OperatingPoint {
        OperatingPoint::new(speed_rad_s, 0.0, BearingKind::Roller)
    }
}

/// A gear mesh in the global system.
#[derive(Debug, Clone)]
pub struct MeshCoupling {
    pub driver_node: usize,
    pub driven_node: usize,
    pub geometry: PairGeometry,
    pub cai: CaiStiffness,
    /// Angle from driver to driven centre in the XY plane [rad].
    pub sigma: f64,
    pub hand: Hand,
    /// h on the flank a driver turning in +Z loads when it drives (s = +1).
    pub h: MeshVector,
    /// h on the other flank (s = −1).
    pub h_reverse: MeshVector,
    /// Sense of rotation of the driver's shaft, sgn(η_driver).
    pub driver_sense: f64,
    /// The stiffness the modal analyses use [N/m]: the Cai mean, or the
    /// model's constant override.
    pub k_mean: f64,
    /// Set when the model overrides Cai with a constant stiffness.
    pub constant_stiffness: Option<f64>,
    pub damping: f64,
}

impl MeshCoupling {
    /// The 10 global DOFs of the mesh, driver node first.
    pub fn dofs(&self) -> [usize; 10] {
        let mut d = [0; 10];
        for k in 0..5 {
            d[k] = dof_index(self.driver_node, k);
            d[5 + k] = dof_index(self.driven_node, k);
        }
        d
    }
    /// h as a 10-vector over [`Self::dofs`] (positive-torque flank).
    pub fn h10(&self) -> [f64; 10] {
        self.h10_for_torque(0.0)
    }
    /// h over [`Self::dofs`] for the flank loaded by input torque `torque`:
    /// s = sign(T)·sgn(η_driver) (+1 for T = 0 on a driver turning in +Z).
    /// A driver that turns in −Z (the second stage of a train) drives with
    /// its other flank: its drive torque points along −Z (SPEC §5).
    pub fn h10_for_torque(&self, torque: f64) -> [f64; 10] {
        let s = if torque < 0.0 { -1.0 } else { 1.0 } * self.driver_sense;
        let h = if s < 0.0 { &self.h_reverse } else { &self.h };
        let mut v = [0.0; 10];
        v[..5].copy_from_slice(&h.driver);
        v[5..].copy_from_slice(&h.driven);
        v
    }
    /// Mesh stiffness [N/m] at driver rotation `phi1` [rad].
    pub fn stiffness_at_angle(&self, phi1: f64) -> f64 {
        self.constant_stiffness.unwrap_or_else(|| self.cai.at_angle(phi1))
    }
}

/// The mesh deflection δ = hᵀq over the mesh's 10 global DOFs (the one
/// place it is written: statics, the Newmark update and every output).
pub fn mesh_dot(h: &[f64; 10], dofs: &[usize; 10], q: &[f64]) -> f64 {
    (0..10).map(|k| h[k] * q[dofs[k]]).sum()
}

/// One unbalance as a load (SPEC §7): at input-shaft speed Ω and angle φ,
/// F = U (ηΩ)² (cos θ, sin θ) with θ = φ_u + ηφ on the x and y DOFs of its
/// node, η the speed ratio of its shaft.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnbalanceLoad {
    pub node: usize,
    pub x: usize,
    pub y: usize,
    pub magnitude_kg_m: f64,
    pub phase_rad: f64,
    pub eta: f64,
}

impl UnbalanceLoad {
    /// |F| at the unbalance's own shaft speed `ws` [N].
    pub fn amplitude_at_shaft_speed(&self, ws: f64) -> f64 {
        self.magnitude_kg_m * ws * ws
    }
    /// |F| at input-shaft speed `omega` [N].
    pub fn amplitude(&self, omega: f64) -> f64 {
        self.amplitude_at_shaft_speed(self.eta * omega)
    }
    /// θ at input-shaft angle `phi` [rad].
    pub fn angle(&self, phi: f64) -> f64 {
        self.phase_rad + self.eta * phi
    }
    /// (F_x, F_y) at input-shaft speed `omega` and angle `phi` [N].
    pub fn force(&self, omega: f64, phi: f64) -> (f64, f64) {
        let (a, th) = (self.amplitude(omega), self.angle(phi));
        (a * th.cos(), a * th.sin())
    }
}

/// The assembled model.
pub struct Assembly {
    pub model: Model,
    pub topology: Topology,
    pub n_dof: usize,
    pub mass: SparseColMat<usize, f64>,
    pub stiffness: SparseColMat<usize, f64>,
    pub damping: SparseColMat<usize, f64>,
    pub gyroscopic: SparseColMat<usize, f64>,
    /// The same M, K, C, G as band matrices (all lie within the band), for
    /// building the time integration's system without dense intermediates.
    pub bands: Bands,
    /// Torsional bar of every shaft element, in node order.
    pub torsion_elements: Vec<TorsionElement>,
    /// The rigid-body rotation r of the whole train (SPEC §11.2): η_s at
    /// every θz of shaft s, 0 elsewhere.
    pub rigid_mode: Vec<f64>,
    /// M r.
    pub mass_rigid: Vec<f64>,
    /// J_eq = rᵀ M r [kg·m²]: the train's polar inertia referred to the input shaft.
    pub train_inertia: f64,
    pub bearings: Vec<BearingSite>,
    pub meshes: Vec<MeshCoupling>,
    /// Planetary stages, in model order.
    pub stages: Vec<StageCoupling>,
    /// The symbolic LU of the last static stiffness pattern: operating-point
    /// changes keep the pattern, so each static solve is numeric only.
    pub(crate) static_symbolic: std::sync::Mutex<Option<StaticSymbolic>>,
    gravity: Vec<f64>,
}

/// A sparsity pattern (column pointers, row indices) and its symbolic LU.
pub(crate) type StaticSymbolic = (Vec<usize>, Vec<usize>, faer::sparse::linalg::solvers::SymbolicLu<usize>);

/// Band forms of the assembled M, K (shafts, bodies, torsional supports),
/// C and G (η-scaled, unit speed).
#[derive(Debug, Clone)]
pub struct Bands {
    pub m: BandMatrix,
    pub k: BandMatrix,
    pub c: BandMatrix,
    pub g: BandMatrix,
}

/// The torsional bar of one shaft element from `node` to `node + 1`.
#[derive(Debug, Clone, Copy)]
pub struct TorsionElement {
    pub node: usize,
    /// GJ/L [N·m/rad].
    pub stiffness_n_m_rad: f64,
    /// β GJ/L from the shaft's Rayleigh β [N·m·s/rad].
    pub damping_n_m_s_rad: f64,
}

/// Dense matrices at one operating point, for the modal analyses.
pub struct DenseSystem {
    pub m: Mat<f64>,
    pub k: Mat<f64>,
    /// `C + Ω G` at the operating point's speed.
    pub d: Mat<f64>,
}

impl Assembly {
    /// Validates and assembles `model`.
    pub fn new(model: &Model) -> Result<Assembly, ModelError> {
        let topology = model.validate()?;
        let node_dofs_end = DOF_PER_NODE * topology.n_nodes;
        let mut stages = Vec::new();
        let mut next = node_dofs_end;
        for (i, spec) in model.planetary_stages.iter().enumerate() {
            let k = &topology.stages[i];
            let three = |n: usize| [dof_index(n, dof::X), dof_index(n, dof::Y), dof_index(n, dof::TZ)];
            let st = StageCoupling::new(
                spec,
                next,
                three(spec.sun_node),
                three(spec.carrier_node),
                topology.speed_ratio[k.carrier_shaft],
                k.carrier_drives,
            );
            next += st.n_own_dof();
            stages.push(st);
        }
        let n_dof = next;
        debug_assert_eq!(n_dof, topology.n_dof, "the topology counts the stages' DOFs as the assembly places them");
        let (mut mb, mut kb, mut cb, mut gb) = (Builder::default(), Builder::default(), Builder::default(), Builder::default());

        let mut torsion_elements = Vec::new();
        for (s, shaft) in model.shafts.iter().enumerate() {
            let eta = topology.speed_ratio[s];
            let mut node = topology.shaft_nodes[s].0;
            let (alpha, beta) = shaft.rayleigh_damping.map_or((0.0, 0.0), |r| (r.alpha_1_s, r.beta_s));
            for group in &shaft.elements {
                let e = ShaftElement::new(group.length_m, group.outer_diameter_m, group.inner_diameter_m, shaft.material);
                let (me, ke, ge): (Mat10, Mat10, Mat10) = (e.mass(), e.stiffness(), e.gyroscopic());
                let kt = ke[(dof::TZ, dof::TZ)];
                for _ in 0..group.count {
                    torsion_elements.push(TorsionElement { node, stiffness_n_m_rad: kt, damping_n_m_s_rad: beta * kt });
                    let mut dofs = [0; 10];
                    for k in 0..5 {
                        dofs[k] = dof_index(node, k);
                        dofs[5 + k] = dof_index(node + 1, k);
                    }
                    mb.add_block(&dofs, &me, 1.0);
                    kb.add_block(&dofs, &ke, 1.0);
                    gb.add_block(&dofs, &ge, eta);
                    if alpha != 0.0 || beta != 0.0 {
                        cb.add_block(&dofs, &(me * alpha + ke * beta), 1.0);
                    }
                    node += 1;
                }
            }
        }
        let node_dofs = |n: usize| -> [usize; 5] { std::array::from_fn(|k| dof_index(n, k)) };
        let mut add_body = |node: usize, body: RigidDisk| {
            let eta = topology.eta_of_node(node);
            let (m5, g5): (Mat5, Mat5) = (body.mass_matrix(), body.gyroscopic());
            mb.add_block(&node_dofs(node), &m5, 1.0);
            gb.add_block(&node_dofs(node), &g5, eta);
        };
        for d in &model.disks {
            add_body(d.node, RigidDisk::annulus(d.outer_diameter_m, d.bore_diameter_m, d.width_m, d.density_kg_m3));
        }
        for g in &model.gears {
            add_body(g.node, RigidDisk::annulus(g.pitch_diameter_m, g.bore_diameter_m, g.face_width_m, g.density_kg_m3));
        }
        for b in &model.inertias {
            add_body(
                b.node,
                RigidDisk { mass: b.mass_kg, polar_inertia: b.polar_inertia_kg_m2, diametral_inertia: b.diametral_inertia_kg_m2 },
            );
        }
        for t in &model.torsional_supports {
            let i = dof_index(t.node, dof::TZ);
            kb.add(i, i, t.stiffness_n_m_rad);
            cb.add(i, i, t.damping_n_m_s_rad);
        }
        for (i, l) in model.lumped_nodes.iter().enumerate() {
            let node = topology.shaft_nodes[topology.n_shafts + i].0;
            for d in [dof::TX, dof::TY] {
                kb.add(dof_index(node, d), dof_index(node, d), l.tilt_stiffness_n_m_rad);
            }
        }
        for st in &stages {
            for (i, m) in st.mass_entries() {
                mb.add(i, i, m);
            }
            for (i, k) in st.support_entries() {
                kb.add(i, i, k);
            }
        }
        let bearings = model
            .bearings
            .iter()
            .map(|b| BearingSite { node: b.node, linear: b.linear.map(|l| l.coefficients()), journal: b.journal })
            .collect();

        let gear_at = |node: usize| model.gears.iter().find(|g| g.node == node).expect("validated: a gear on each mesh node");
        let meshes = model
            .meshes
            .iter()
            .map(|m| {
                let geometry = PairGeometry::new(gear_at(m.driver_node), gear_at(m.driven_node));
                let cai = CaiStiffness::new(&geometry);
                // Validated: both gears of a parallel mesh sit on shafts.
                let (a, b) = (&model.shafts[topology.shaft_of(m.driver_node)], &model.shafts[topology.shaft_of(m.driven_node)]);
                let sigma = (b.axis_y_m - a.axis_y_m).atan2(b.axis_x_m - a.axis_x_m);
                let hand = match m.driver_hand {
                    Hand::Right => 1.0,
                    Hand::Left => -1.0,
                };
                MeshCoupling {
                    driver_sense: topology.eta_of_node(m.driver_node).signum(),
                    driver_node: m.driver_node,
                    driven_node: m.driven_node,
                    h: MeshVector::new(&geometry, sigma, 1.0, hand),
                    h_reverse: MeshVector::new(&geometry, sigma, -1.0, hand),
                    geometry,
                    k_mean: m.constant_stiffness_n_m.unwrap_or_else(|| cai.mean()),
                    constant_stiffness: m.constant_stiffness_n_m,
                    cai,
                    sigma,
                    hand: m.driver_hand,
                    damping: m.damping_n_s_m,
                }
            })
            .collect();

        let (mass, stiffness, damping, gyroscopic) = (mb.build(n_dof), kb.build(n_dof), cb.build(n_dof), gb.build(n_dof));
        let band = |a: &SparseColMat<usize, f64>| {
            BandMatrix::from_sparse(a).map_err(|e| ModelError { field: "shafts".into(), value: "-".into(), reason: e })
        };
        let bands = Bands { m: band(&mass)?, k: band(&stiffness)?, c: band(&damping)?, g: band(&gyroscopic)? };
        let mut rigid_mode = vec![0.0; n_dof];
        for n in 1..=topology.n_nodes {
            rigid_mode[dof_index(n, dof::TZ)] = topology.eta_of_node(n);
        }
        for st in &stages {
            for (i, v) in st.rigid_mode_entries() {
                rigid_mode[i] = v;
            }
        }
        let mut mass_rigid = vec![0.0; n_dof];
        bands.m.mul_add(&rigid_mode, &mut mass_rigid);
        let train_inertia = rigid_mode.iter().zip(&mass_rigid).map(|(a, b)| a * b).sum();
        let mut ey = vec![0.0; n_dof];
        for n in 1..=topology.n_nodes {
            ey[dof_index(n, dof::Y)] = 1.0;
        }
        let mut gravity = vec![0.0; n_dof];
        bands.m.mul_add(&ey, &mut gravity);
        gravity.iter_mut().for_each(|f| *f *= -model.gravity_m_s2);
        // The stage's own DOFs: planets in the carrier's frame (at carrier
        // angle 0 here; the time response turns them), a ring in the fixed one.
        for st in &stages {
            for (i, f) in st.gravity_entries(model.gravity_m_s2, 0.0) {
                gravity[i] = f;
            }
        }
        Ok(Assembly {
            model: model.clone(),
            topology,
            n_dof,
            mass,
            stiffness,
            damping,
            gyroscopic,
            bands,
            torsion_elements,
            rigid_mode,
            mass_rigid,
            train_inertia,
            bearings,
            meshes,
            stages,
            static_symbolic: std::sync::Mutex::new(None),
            gravity,
        })
    }

    /// Dense `M`, `K` and `C + Ω G` at input speed `omega` with the linear
    /// bearing coefficients (a bearing without them contributes nothing) and
    /// each mesh at its mean (or constant) stiffness, positive-torque flank.
    /// [`Assembly::system_at`] is the checked, general form.
    pub fn dense_at(&self, omega: f64) -> DenseSystem {
        let coeffs: Vec<Option<BearingCoefficients>> = self.bearings.iter().map(|b| b.linear).collect();
        self.dense_with(omega, 0.0, &coeffs)
    }

    /// The system linearised at `op`: bearing coefficients of the chosen
    /// kind (journal ones from the static load, SPEC §4), the mesh flank of
    /// the torque's sign.
    pub fn system_at(&self, op: &OperatingPoint) -> Result<DenseSystem, String> {
        let coeffs = self.bearing_coefficients(op)?;
        let coeffs: Vec<Option<BearingCoefficients>> = coeffs.into_iter().map(Some).collect();
        Ok(self.dense_with(op.speed_rad_s, op.torque_n_m, &coeffs))
    }

    /// Each bearing's coefficients at `op`, in model order.
    pub fn bearing_coefficients(&self, op: &OperatingPoint) -> Result<Vec<BearingCoefficients>, String> {
        match op.bearings {
            BearingKind::Roller => self
                .bearings
                .iter()
                .map(|b| {
                    b.linear.ok_or_else(|| {
                        format!("bearing at node {}: the model gives no `linear` (roller) data; use --bearings journal", b.node)
                    })
                })
                .collect(),
            BearingKind::Journal => {
                let st = self.statics(op)?;
                Ok(st.bearings.iter().map(|b| b.journal.expect("journal statics give journal states").coefficients).collect())
            }
        }
    }

    /// [`Assembly::dense_at`] with the planetary stages' carriers turned
    /// as when the input has turned by `phi` [rad] (the modal analyses use 0).
    pub fn dense_at_input_angle(&self, omega: f64, phi: f64) -> DenseSystem {
        let coeffs: Vec<Option<BearingCoefficients>> = self.bearings.iter().map(|b| b.linear).collect();
        self.dense_with_angle(omega, 0.0, &coeffs, phi)
    }

    pub(crate) fn dense_with(&self, omega: f64, torque: f64, bearings: &[Option<BearingCoefficients>]) -> DenseSystem {
        self.dense_with_angle(omega, torque, bearings, 0.0)
    }

    fn dense_with_angle(&self, omega: f64, torque: f64, bearings: &[Option<BearingCoefficients>], phi: f64) -> DenseSystem {
        let m = self.mass.to_dense();
        let mut k = self.stiffness.to_dense();
        let mut d = self.damping.to_dense();
        let g = self.gyroscopic.to_dense();
        for i in 0..self.n_dof {
            for j in 0..self.n_dof {
                d[(i, j)] += omega * g[(i, j)];
            }
        }
        for (b, coeff) in self.bearings.iter().zip(bearings) {
            if let Some(bc) = coeff {
                let ix = [dof_index(b.node, dof::X), dof_index(b.node, dof::Y)];
                for r in 0..2 {
                    for c in 0..2 {
                        k[(ix[r], ix[c])] += bc.k[(r, c)];
                        d[(ix[r], ix[c])] += bc.c[(r, c)];
                    }
                }
            }
        }
        for mesh in &self.meshes {
            let (dofs, h) = (mesh.dofs(), mesh.h10_for_torque(torque));
            for r in 0..10 {
                for c in 0..10 {
                    k[(dofs[r], dofs[c])] += mesh.k_mean * h[r] * h[c];
                    d[(dofs[r], dofs[c])] += mesh.damping * h[r] * h[c];
                }
            }
        }
        for (_, sp, km, cm) in self.stage_terms(torque, phi) {
            for r in 0..10 {
                for c in 0..10 {
                    k[(sp.dofs[r], sp.dofs[c])] += km * sp.h[r] * sp.h[c];
                    d[(sp.dofs[r], sp.dofs[c])] += cm * sp.h[r] * sp.h[c];
                }
            }
        }
        DenseSystem { m, k, d }
    }

    /// Every planetary stage's springs when the input has turned by `phi`
    /// [rad] (the carrier by η_c φ), on the flank `torque` loads: (stage,
    /// spring, mean stiffness [N/m], damping [N·s/m]). The modal analyses
    /// take them at φ = 0 (a carrier angle; for equally spaced planets on
    /// isotropic supports the spectrum does not depend on it).
    pub fn stage_terms(&self, torque: f64, phi: f64) -> Vec<(usize, StageSpring, f64, f64)> {
        let mut out = Vec::new();
        for (i, st) in self.stages.iter().enumerate() {
            for sp in st.springs(st.eta_carrier * phi, st.flank(torque)) {
                out.push((i, sp, st.mean_stiffness(sp.kind), st.damping(sp.kind)));
            }
        }
        out
    }

    /// Total normal backlash [m] of external mesh `i`, if the model gives one.
    pub fn mesh_backlash(&self, i: usize) -> Option<f64> {
        self.model.meshes[i].backlash_m
    }

    /// A name for every mesh term of the time integration, in its order:
    /// `mesh_n<driver>_n<driven>` per external mesh, then per stage spring
    /// `[stage<k>_]planet_n<p>_<sun_mesh|ring_mesh|bearing_radial|bearing_tangential>`
    /// (the stage prefix when the model has several stages).
    pub fn mesh_term_names(&self) -> Vec<String> {
        let mut out: Vec<String> = self.meshes.iter().map(|m| format!("mesh_n{}_n{}", m.driver_node, m.driven_node)).collect();
        let many = self.stages.len() > 1;
        for (k, st) in self.stages.iter().enumerate() {
            let prefix = if many { format!("stage{}_", k + 1) } else { String::new() };
            for sp in st.springs(0.0, 1.0) {
                out.push(format!("{prefix}planet_n{}_{}", sp.planet + 1, sp.kind.name()));
            }
        }
        out
    }

    /// Name of global DOF `i`: `node23_x` or a stage's `sun stage planet2_eta`.
    pub fn dof_name(&self, i: usize) -> String {
        if i < DOF_PER_NODE * self.topology.n_nodes {
            return format!("node{}_{}", i / DOF_PER_NODE + 1, dof::NAMES[i % DOF_PER_NODE]);
        }
        self.stages.iter().find_map(|st| st.dof_name(i).map(|n| format!("{} {n}", st.name))).unwrap_or_else(|| format!("dof{i}"))
    }

    /// Consistent gravity load `-g M e_y` [N, N·m] (computed once: every
    /// static load and operating-point change needs it).
    pub fn gravity_force(&self) -> Vec<f64> {
        self.gravity.clone()
    }

    /// The model's unbalances as loads, in model order.
    pub fn unbalance_loads(&self) -> Vec<UnbalanceLoad> {
        self.model
            .unbalances
            .iter()
            .map(|u| UnbalanceLoad {
                node: u.node,
                x: dof_index(u.node, dof::X),
                y: dof_index(u.node, dof::Y),
                magnitude_kg_m: u.magnitude_kg_m,
                phase_rad: u.phase_rad,
                eta: self.topology.eta_of_node(u.node),
            })
            .collect()
    }

    /// Total mass [kg]: `e_xᵀ M e_x`, the mass a rigid x translation moves.
    pub fn total_mass(&self) -> f64 {
        let m = self.mass.to_dense();
        let xs: Vec<usize> = (1..=self.topology.n_nodes).map(|n| dof_index(n, dof::X)).collect();
        let own: f64 = self.stages.iter().map(|st| st.planet_mass_kg * st.n_planets() as f64 + st.ring.map_or(0.0, |r| r.mass_kg)).sum();
        xs.iter().map(|&i| xs.iter().map(|&j| m[(i, j)]).sum::<f64>()).sum::<f64>() + own
    }
}

impl Assembly {
    /// True when no torsional support has stiffness: the train can turn as
    /// a rigid body (K r = 0) and statics hold [`Assembly::torsion_reference_node`].
    pub fn torsion_is_free(&self) -> bool {
        !self.model.torsional_supports.iter().any(|t| t.stiffness_n_m_rad > 0.0)
    }

    /// The node whose θz is held when a free train is solved statically:
    /// the generator node, else the input node (SPEC §11.2).
    pub fn torsion_reference_node(&self) -> usize {
        self.model.generator_node.unwrap_or(self.model.input_node)
    }

    /// Sense of rotation of `node`'s shaft for positive input speed: sgn(η_s).
    pub fn spin_sense(&self, node: usize) -> f64 {
        self.topology.eta_of_node(node).signum()
    }

    /// The shaft element that carries torque away from `node` into the
    /// train: at a shaft end the one element there; inside a shaft the one
    /// towards the nearest gear of that shaft (else towards the next node).
    /// Returns (element, neighbour node).
    pub fn element_into_train(&self, node: usize) -> Option<(TorsionElement, usize)> {
        let s = self.topology.shaft_of(node);
        let (first, last) = self.topology.shaft_nodes[s];
        if first == last {
            return None;
        }
        let up = if node == first {
            true
        } else if node == last {
            false
        } else {
            let gear = self
                .model
                .gears
                .iter()
                .filter(|g| self.topology.shaft_of(g.node) == s && g.node != node)
                .min_by_key(|g| g.node.abs_diff(node));
            gear.is_none_or(|g| g.node > node)
        };
        let (from, nb) = if up { (node, node + 1) } else { (node - 1, node - 1) };
        self.torsion_elements.iter().find(|e| e.node == from).map(|e| (*e, nb))
    }

    /// Torque [N·m] that the shaft element next to `node` (see
    /// [`Assembly::element_into_train`]) carries away from `node`, elastic
    /// plus damping part, positive in the shaft's sense of rotation:
    /// `sgn(η_s)·(k_t(θ_n − θ_nb) + c_t(θ'_n − θ'_nb))`.
    pub fn torque_leaving(&self, node: usize) -> Option<TorqueProbe> {
        let (e, nb) = self.element_into_train(node)?;
        let (i, j) = (dof_index(node, dof::TZ), dof_index(nb, dof::TZ));
        let s = self.spin_sense(node);
        Some(TorqueProbe {
            name: String::new(),
            q: vec![(i, s * e.stiffness_n_m_rad), (j, -s * e.stiffness_n_m_rad)],
            v: vec![(i, s * e.damping_n_m_s_rad), (j, -s * e.damping_n_m_s_rad)],
        })
    }

    /// The shaft torques of SPEC §11.1 as linear functionals of (q, q'):
    /// `input_shaft_torque` (positive transmitting drive torque from the
    /// input node into the train), `generator_shaft_torque` (positive
    /// driving the generator) and, when the generator node has a torsional
    /// support, `generator_torque` (its reaction `sgn(η_g)(kθ + cθ')`,
    /// positive opposing the spin). The generator node is `generator_node`,
    /// else the node of the single torsional support.
    pub fn torque_probes(&self) -> Vec<TorqueProbe> {
        let mut out = Vec::new();
        if let Some(mut p) = self.torque_leaving(self.model.input_node) {
            p.name = "input_shaft_torque".into();
            out.push(p);
        }
        let supports = &self.model.torsional_supports;
        let gen = self.model.generator_node_or_support();
        if let Some(g) = gen {
            if let Some(p) = self.torque_leaving(g) {
                let neg = |v: Vec<(usize, f64)>| v.into_iter().map(|(i, c)| (i, -c)).collect();
                out.push(TorqueProbe { name: "generator_shaft_torque".into(), q: neg(p.q), v: neg(p.v) });
            }
            let at: Vec<_> = supports.iter().filter(|t| t.node == g).collect();
            if !at.is_empty() {
                let (i, s) = (dof_index(g, dof::TZ), self.spin_sense(g));
                out.push(TorqueProbe {
                    name: "generator_torque".into(),
                    q: vec![(i, s * at.iter().map(|t| t.stiffness_n_m_rad).sum::<f64>())],
                    v: vec![(i, s * at.iter().map(|t| t.damping_n_m_s_rad).sum::<f64>())],
                });
            }
        }
        out
    }
}

/// A torque [N·m] that is linear in the state: `Σ c_i q_i + Σ d_i q'_i`.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueProbe {
    pub name: String,
    pub q: Vec<(usize, f64)>,
    pub v: Vec<(usize, f64)>,
}

impl TorqueProbe {
    pub fn value(&self, q: &[f64], v: &[f64]) -> f64 {
        self.q.iter().map(|&(i, c)| c * q[i]).sum::<f64>() + self.v.iter().map(|&(i, c)| c * v[i]).sum::<f64>()
    }
    /// CSV column name with unit.
    pub fn column(&self) -> String {
        format!("{}_n_m", self.name)
    }
}
