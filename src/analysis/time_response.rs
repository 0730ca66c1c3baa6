//! Time response of the full model (paper §3.2): Newmark average
//! acceleration with the Cai time-varying mesh stiffness, the unbalance
//! forces, gravity and the input torque reacted by the generator support.
//!
//! [`Simulator`] is the stepping engine (the CLI's `simulate` and the FMU
//! both drive it): it owns the operating point's factorised system, the
//! state and the input shaft's rotation angle, which it integrates exactly
//! under piecewise-constant speed.

use super::newmark::{Backlash, Contacts, LinearSystem, MeshTerm, Scheme, Scratch, State, StepFactors};
use super::reduced::{ReducedCore, ReducedModel, Truncation};

/// The integrator a [`Simulator`] steps with; the simulator holds the
/// physics both share (operating point, loads, mesh stiffnesses, carrier
/// angle, contact states).
#[derive(Clone)]
enum Integrator {
    /// The banded full-order system.
    Full(FullOrder),
    /// The modal-reduced one ([`Simulator::reduce`]).
    Reduced(Box<ReducedCore>),
}

/// The full order's factors (the nominal step's, and those of one other
/// size: the FMU's remainder step), its scratch, and the step's load with
/// generalized-α's lagged part.
#[derive(Clone)]
struct FullOrder {
    factors: StepFactors,
    other: Option<StepFactors>,
    scratch: Scratch,
    lag: Vec<f64>,
}

/// Which integrator a run ([`SimOptions`]) uses.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Order {
    /// The banded full-order system.
    #[default]
    Full,
    /// The modal-reduced system with this basis ([`crate::analysis::reduced`]).
    Reduced(Truncation),
}
use super::signal::TorqueInputs;
use crate::assembly::{dof_index, mesh_dot, Assembly, OperatingPoint, UnbalanceLoad};
use crate::elements::bearing::{BearingCoefficients, BearingKind};
use crate::elements::dof;
use crate::model::Drive;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// No Newmark step shorter than this fraction of Δt is taken (see
/// [`Simulator::advance`]).
pub const MIN_STEP_FRACTION: f64 = 1e-3;

/// A planetary stage's spring directions follow the carrier in turns of
/// this size [rad] (0.057°): within every step they sit at the multiple of
/// it nearest the carrier angle, so they err by at most 5e-4 rad, and a
/// state restored at the same angle gets the same directions, bit for bit.
pub const STAGE_TURN_RAD: f64 = 1e-3;

/// How the run starts (SPEC §7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum InitialCondition {
    /// q = 0, q' = 0.
    Rest,
    /// Static equilibrium under gravity and torque, zero velocity.
    Static,
    /// Static plus the steady harmonic unbalance response at t₀.
    #[default]
    Steady,
}

/// Mesh stiffness in the time response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MeshModel {
    /// Cai's time-varying stiffness.
    #[default]
    Cai,
    /// The constant mean over one tooth pass.
    Mean,
}

/// One recorded DOF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Probe {
    pub node: usize,
    /// Local DOF index, 0..5 = x, y, θx, θy, θz.
    pub dof: usize,
}

impl Probe {
    /// Column name with unit, e.g. `node23_x_m`.
    pub fn column(&self) -> String {
        format!("node{}_{}_{}", self.node, dof::NAMES[self.dof], dof::UNITS[self.dof])
    }
}

/// The stepping engine at one operating point (rebuilt on a change).
///
/// In the speed drive the input speed Ω is imposed: q's θz are deflections
/// relative to a frame turning at Ω. In the torque drive (SPEC §11.2) the
/// same frame turns at a reference speed Ω_ref held over a communication
/// step; [`Simulator::rebase`] then moves the rigid-body part of q into the
/// reference, so Ω_ref follows the train and q stays small.
#[derive(Clone)]
pub struct Simulator {
    asm: Arc<Assembly>,
    op: OperatingPoint,
    drive: Drive,
    mesh_model: MeshModel,
    dt: f64,
    sys: LinearSystem,
    integrator: Integrator,
    /// Gravity, torques and (journal) the films' static terms f₀ + K e₀.
    f_const: Vec<f64>,
    /// (x DOF, y DOF, U [kg·m], phase [rad], η of its shaft).
    unbalances: Vec<UnbalanceLoad>,
    pub state: State,
    /// Input-shaft rotation angle φ = ∫Ω dt [rad] (torque drive: the
    /// accumulated rigid angle ∫Ω_ref dt + Σφ_rb).
    pub phase: f64,
    /// Each bearing's coefficients, static film force and journal centre.
    bearing_terms: Vec<BearingTerm>,
    /// Journal reactions of the last static solve (warm start).
    reactions: Option<Vec<nalgebra::Vector2<f64>>>,
    /// Time accepted by [`Simulator::advance`] but not yet integrated [s]:
    /// a communication step shorter than [`MIN_STEP_FRACTION`]·Δt waits for the next.
    pub carry: f64,
    f: Vec<f64>,
    k: Vec<f64>,
    /// Turn index (input angle × rate / [`STAGE_TURN_RAD`], rounded) the
    /// stages' springs were last set at; `None`: not yet.
    stage_bin: Option<i64>,
    /// Largest |η| of a stage's carrier (0 without stages).
    stage_rate: f64,
    stage_buf: Vec<crate::elements::planetary::StageSpring>,
    /// The stages' back-flank springs (stages with backlash), as `stage_buf`.
    stage_back_buf: Vec<crate::elements::planetary::StageSpring>,
    /// The meshes' contact states, when some mesh has backlash.
    contacts: Option<Contacts>,
    /// Input and generator torques on top of the operating point's [N·m]
    /// (a time-varying torque without an operating-point change per step).
    torque_offset: (f64, f64),
    /// The integration scheme (every factorisation is of it).
    scheme: Scheme,
}

impl Assembly {
    /// Stiffness [N/m] of mesh `i` under `model` when the input shaft has
    /// turned by `phi` [rad]: the contact advances with the driver's
    /// rotation in its own sense, |η_driver|·φ (a driver turning in −Z
    /// drives on its other flank, where the contact runs the same way).
    pub fn mesh_stiffness(&self, i: usize, model: MeshModel, phi: f64) -> f64 {
        let m = &self.meshes[i];
        match model {
            MeshModel::Mean => m.k_mean,
            MeshModel::Cai => m.stiffness_at_angle(self.topology.eta_of_node(m.driver_node).abs() * phi),
        }
    }

    /// The banded system of the time integration at `op`: M, D = C + Ω[η]G
    /// plus bearing damping, K₀ with the bearings but without the meshes,
    /// the mesh terms on the torque's flank, and the constant load.
    pub fn linear_system(&self, op: &OperatingPoint) -> Result<(LinearSystem, Vec<f64>), String> {
        let bs = self.bearing_state(op, None)?;
        Ok(self.linear_system_with(op, &bs.terms))
    }

    /// Each bearing's terms at `op` (for journal bearings from the static
    /// equilibrium, its iteration started from `warm` reactions).
    pub fn bearing_state(&self, op: &OperatingPoint, warm: Option<&[nalgebra::Vector2<f64>]>) -> Result<BearingState, String> {
        let zero = nalgebra::Vector2::zeros();
        match op.bearings {
            BearingKind::Roller => {
                Ok(BearingState { terms: self.bearing_coefficients(op)?.into_iter().map(|c| (c, zero, zero)).collect(), reactions: None })
            }
            BearingKind::Journal => {
                let st = self.statics_from(op, warm)?;
                let terms = st
                    .bearings
                    .iter()
                    .map(|b| {
                        let js = b.journal.expect("journal statics give journal states");
                        (js.coefficients, js.film_force_n, js.journal_centre_m)
                    })
                    .collect();
                let reactions = st.bearings.iter().map(|b| nalgebra::Vector2::new(b.reaction_x_n, b.reaction_y_n)).collect();
                Ok(BearingState { terms, reactions: Some(reactions) })
            }
        }
    }

    /// The banded system at `op` from the bearing terms, built from the
    /// assembly's band matrices without dense intermediates.
    pub fn linear_system_with(&self, op: &OperatingPoint, terms: &[BearingTerm]) -> (LinearSystem, Vec<f64>) {
        let (mut k0, mut d) = (self.bands.k.clone(), self.bands.c.add_scaled(op.speed_rad_s, &self.bands.g));
        for (site, (c, _, _)) in self.bearings.iter().zip(terms) {
            let ix = [dof_index(site.node, dof::X), dof_index(site.node, dof::Y)];
            for r in 0..2 {
                for cc in 0..2 {
                    k0.add(ix[r], ix[cc], c.k[(r, cc)]);
                    d.add(ix[r], ix[cc], c.c[(r, cc)]);
                }
            }
        }
        // A mesh with backlash has both flanks: h on the drive flank (the one
        // positive input torque loads), the back flank's own h beside it;
        // a linear mesh sits on the flank the torque loads.
        let mut meshes: Vec<MeshTerm> = self
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| match self.mesh_backlash(i) {
                None => MeshTerm { dofs: m.dofs(), h: m.h10_for_torque(op.torque_n_m), damping: m.damping, backlash: None },
                Some(b) => MeshTerm {
                    dofs: m.dofs(),
                    h: m.h10_for_torque(1.0),
                    damping: m.damping,
                    backlash: Some(Backlash { backlash_m: b, h_back: m.h10_for_torque(-1.0) }),
                },
            })
            .collect();
        // The stages' springs after the meshes, at carrier angle 0 (a
        // simulator turns them to its own, see `Simulator::refresh_stages`).
        for st in &self.stages {
            let bl = st.backlash_m;
            let s_drive = if bl.is_some() { st.flank(1.0) } else { st.flank(op.torque_n_m) };
            let back = bl.map(|_| st.springs(0.0, -s_drive));
            for (j, sp) in st.springs(0.0, s_drive).into_iter().enumerate() {
                let backlash = match (bl, &back) {
                    (Some(b), Some(bk)) if sp.kind.is_mesh() => Some(Backlash { backlash_m: b, h_back: bk[j].h }),
                    _ => None,
                };
                meshes.push(MeshTerm { dofs: sp.dofs, h: sp.h, damping: st.damping(sp.kind), backlash });
            }
        }
        let sys = LinearSystem { m: self.bands.m.clone(), d, k0, meshes };
        (sys, self.constant_load(op, terms))
    }

    /// Gravity, the torques and the journal films' static terms `f₀ + K e₀`
    /// (the film about its equilibrium: f₀ − K(q − e₀)).
    pub fn constant_load(&self, op: &OperatingPoint, terms: &[BearingTerm]) -> Vec<f64> {
        let mut f = self.static_load_at(op);
        for (site, (c, f0, e0)) in self.bearings.iter().zip(terms) {
            let extra = f0 + c.k * e0;
            f[dof_index(site.node, dof::X)] += extra.x;
            f[dof_index(site.node, dof::Y)] += extra.y;
        }
        f
    }
}

/// A bearing's coefficients, and for a journal film its static force f₀ and
/// journal centre e₀ (the force on the shaft is f₀ − K(q − e₀) − Cq'; for a
/// linear bearing f₀ = e₀ = 0).
pub type BearingTerm = (BearingCoefficients, nalgebra::Vector2<f64>, nalgebra::Vector2<f64>);

/// The bearings at an operating point.
#[derive(Debug, Clone)]
pub struct BearingState {
    pub terms: Vec<BearingTerm>,
    /// Journal reactions of the static solve (warm start of the next one).
    pub reactions: Option<Vec<nalgebra::Vector2<f64>>>,
}

impl Simulator {
    /// A simulator at `op` with step `dt`, started as `start` at t = 0 with
    /// the input shaft at angle 0, in the speed drive.
    pub fn new(
        asm: Arc<Assembly>,
        op: OperatingPoint,
        dt: f64,
        mesh_model: MeshModel,
        start: InitialCondition,
    ) -> Result<Simulator, String> {
        Simulator::with_drive(asm, op, dt, mesh_model, start, Drive::Speed)
    }

    /// A simulator in `drive`; for the torque drive `asm` must be assembled
    /// from [`crate::model::Model::for_torque_drive`] (a free train) and
    /// `op.speed_rad_s` is the initial rotor speed.
    pub fn with_drive(
        asm: Arc<Assembly>,
        op: OperatingPoint,
        dt: f64,
        mesh_model: MeshModel,
        start: InitialCondition,
        drive: Drive,
    ) -> Result<Simulator, String> {
        if drive == Drive::Torque && !asm.torsion_is_free() {
            return Err("torque drive: the train has a torsional support with stiffness, so it cannot turn freely".into());
        }
        check_inputs(&op)?;
        let bs = asm.bearing_state(&op, None)?;
        let (sys, f_const) = asm.linear_system_with(&op, &bs.terms);
        let factors = sys.factorise(dt)?;
        let n = asm.n_dof;
        let unbalances = asm.unbalance_loads();
        let r = sys.meshes.len();
        let contacts = sys.has_contact().then(|| Contacts::new(&sys));
        let sim_asm = asm.clone();
        let mut sim = Simulator {
            bearing_terms: bs.terms,
            reactions: bs.reactions,
            asm,
            op,
            drive,
            mesh_model,
            dt,
            sys,
            integrator: Integrator::Full(FullOrder { factors, other: None, scratch: Scratch::new(n, r), lag: vec![0.0; n] }),
            f_const,
            unbalances,
            state: State { t: 0.0, q: vec![0.0; n], v: vec![0.0; n], a: vec![0.0; n] },
            phase: 0.0,
            carry: 0.0,
            f: vec![0.0; n],
            k: vec![0.0; r],
            stage_bin: None,
            stage_rate: asm_stage_rate(&sim_asm),
            stage_buf: sim_asm.stages.iter().flat_map(|st| st.springs(0.0, 1.0)).collect(),
            stage_back_buf: sim_asm.stages.iter().flat_map(|st| st.springs(0.0, 1.0)).collect(),
            contacts,
            torque_offset: (0.0, 0.0),
            scheme: Scheme::Newmark,
        };
        sim.follow_carrier(0.0);
        sim.start(start)?;
        Ok(sim)
    }

    pub fn assembly(&self) -> &Arc<Assembly> {
        &self.asm
    }
    pub fn operating_point(&self) -> OperatingPoint {
        self.op
    }
    pub fn drive(&self) -> Drive {
        self.drive
    }
    pub fn dt(&self) -> f64 {
        self.dt
    }
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }

    /// Integrates with step `dt` [s] from the next step on (refactorises;
    /// the state is kept). Full order only.
    pub fn set_step(&mut self, dt: f64) -> Result<(), String> {
        let Integrator::Full(full) = &mut self.integrator else {
            return Err(format!("time step {dt} s: the reduced integrator's step is fixed by its basis; use the full order"));
        };
        full.factors = self.sys.factorise_with(dt, self.scheme)?;
        full.other = None;
        self.dt = dt;
        Ok(())
    }

    /// Integrates with `scheme` from the next step on: refactorises, and
    /// makes q'' the equation of motion's (generalized-α starts from the
    /// physical acceleration). Full order only.
    pub fn set_scheme(&mut self, scheme: Scheme) -> Result<(), String> {
        if scheme == self.scheme {
            return Ok(());
        }
        let Integrator::Full(full) = &mut self.integrator else {
            return Err(format!("integrator {scheme}: the reduced integrator is Newmark's; use the full order"));
        };
        full.factors = self.sys.factorise_with(self.dt, scheme)?;
        full.other = None;
        self.scheme = scheme;
        self.refresh_acceleration()
    }
    pub fn system(&self) -> &LinearSystem {
        &self.sys
    }
    /// The constant part of the load: gravity, torques and the journal
    /// films' static terms [N, N·m].
    pub fn constant_load(&self) -> &[f64] {
        &self.f_const
    }

    /// Sets the initial state at the current time and phase.
    pub fn start(&mut self, start: InitialCondition) -> Result<(), String> {
        let n = self.asm.n_dof;
        let (mut q, mut v) = (vec![0.0; n], vec![0.0; n]);
        if start != InitialCondition::Rest {
            q = self.asm.statics_from(&self.op, self.reactions.as_deref())?.q;
        }
        if start == InitialCondition::Steady {
            for h in self.asm.unbalance_response(&self.op)? {
                // The harmonic's phase is that of its shaft: η_s φ.
                let eta = self.asm.topology.speed_ratio[h.shaft];
                let t_equiv = if h.omega != 0.0 { eta * self.phase / h.omega } else { 0.0 };
                let (dq, dv) = h.at(t_equiv);
                for i in 0..n {
                    q[i] += dq[i];
                    v[i] += dv[i];
                }
            }
        }
        self.state.q = q;
        self.state.v = v;
        self.settle_contacts();
        self.refresh_acceleration()
    }

    /// Every contact mesh's flank from the current state (q, q') itself.
    fn settle_contacts(&mut self) {
        if self.contacts.is_some() {
            self.load_at(self.phase);
            let ct = self.contacts.as_mut().expect("checked");
            self.sys.settle_contacts(&self.state.q, &self.state.v, &self.k, ct);
        }
    }

    /// Recomputes q'' from the equation of motion at the current state
    /// (reduced order: re-projects the system when it changed, the state
    /// on the basis, and expands it back).
    pub fn refresh_acceleration(&mut self) -> Result<(), String> {
        self.load_at(self.phase);
        if let Integrator::Reduced(core) = &mut self.integrator {
            core.project_load(&self.f_const);
            return core.take_state(&mut self.state, &self.sys.m, self.phase, self.op.speed_rad_s, &self.k, self.contacts.as_ref(), true);
        }
        self.state.a = match &self.contacts {
            None => self.sys.initial_acceleration(&self.state.q, &self.state.v, &self.k, &self.f)?,
            Some(ct) => self.sys.initial_acceleration_contact(&self.state.q, &self.state.v, &self.k, &self.f, ct)?,
        };
        Ok(())
    }

    /// Switches to the reduced-order integrator with a basis of `trunc`
    /// built at the current operating point and carrier angle (either
    /// drive, any number of meshes and planetary stages, teeth that
    /// separate; see [`crate::analysis::reduced`]). The state is projected
    /// on the basis. `watched`: full DOFs whose displacement and velocity
    /// `state` carries after every internal step (for per-step outputs);
    /// the whole state is expanded at the end of each
    /// [`Simulator::advance`]. Nothing changes if it fails.
    pub fn reduce(&mut self, trunc: Truncation, watched: &[usize]) -> Result<ReducedModel, String> {
        if self.scheme != Scheme::Newmark {
            return Err(format!("integrator {}: the reduced integrator is Newmark's; use the full order", self.scheme));
        }
        if let Some(&i) = watched.iter().find(|&&i| i >= self.asm.n_dof) {
            return Err(format!("watched DOF {i}: the model has {} DOFs", self.asm.n_dof));
        }
        let basis = self.asm.reduced_basis(&self.op, trunc, &self.sys.meshes)?;
        let mut core = ReducedCore::new(basis, &self.sys, &self.f_const, &self.asm, self.op.speed_rad_s, self.dt, watched)?;
        self.load_at(self.phase);
        let mut state = self.state.clone();
        core.take_state(&mut state, &self.sys.m, self.phase, self.op.speed_rad_s, &self.k, self.contacts.as_ref(), true)?;
        self.state = state;
        let info = core.info.clone();
        self.integrator = Integrator::Reduced(Box::new(core));
        Ok(info)
    }

    /// The reduced-order core, if the simulator runs reduced.
    pub fn reduced_core(&self) -> Option<&ReducedCore> {
        match &self.integrator {
            Integrator::Reduced(c) => Some(c),
            Integrator::Full(_) => None,
        }
    }

    /// Replaces the state (a saved one); reduced order: projected on the
    /// basis (q_r = ΦᵀMq; exact to rounding for a state the core expanded).
    pub fn set_state(&mut self, state: State) -> Result<(), String> {
        // The phase may have been set with it (a restored FMU state): the
        // springs, and the stiffnesses the outputs read, at that phase.
        self.follow_carrier(self.phase);
        self.load_at(self.phase);
        self.state = state;
        self.settle_contacts();
        if let Integrator::Reduced(core) = &mut self.integrator {
            core.take_state(&mut self.state, &self.sys.m, self.phase, self.op.speed_rad_s, &self.k, self.contacts.as_ref(), false)?;
        }
        Ok(())
    }

    /// Turns every planetary stage's springs (and its planets' weight) to
    /// the carrier angle at input angle `phi`, and the Woodbury terms with
    /// them: r banded solves, no allocation.
    fn refresh_stages(&mut self, phi: f64) {
        if self.asm.stages.is_empty() {
            return;
        }
        let asm = self.asm.clone();
        let first = asm.meshes.len();
        let (mut j, mut b) = (first, 0);
        for st in &asm.stages {
            let count = crate::elements::planetary::SPRINGS_PER_PLANET * st.n_planets();
            let phi_c = st.eta_carrier * phi;
            // A stage with backlash has its drive flank fixed (positive
            // torque's) and its back flank beside it.
            let s = if st.backlash_m.is_some() { st.flank(1.0) } else { st.flank(self.op.torque_n_m) };
            st.springs_into(phi_c, s, &mut self.stage_buf[b..b + count]);
            if st.backlash_m.is_some() {
                st.springs_into(phi_c, -s, &mut self.stage_back_buf[b..b + count]);
            }
            for (sp, back) in self.stage_buf[b..b + count].iter().zip(&self.stage_back_buf[b..b + count]) {
                let term = &mut self.sys.meshes[j];
                term.dofs = sp.dofs;
                term.h = sp.h;
                if let Some(bl) = term.backlash.as_mut() {
                    bl.h_back = back.h;
                }
                j += 1;
            }
            b += count;
        }
        self.set_stage_gravity(phi);
        match &mut self.integrator {
            Integrator::Full(full) => {
                self.sys.refresh_woodbury(&mut full.factors, first);
                if let Some(o) = full.other.as_mut() {
                    self.sys.refresh_woodbury(o, first);
                }
            }
            Integrator::Reduced(core) => {
                core.refresh_terms(&self.sys.meshes, first);
                core.project_load(&self.f_const);
            }
        }
    }

    /// The planets' weight in the carrier's frame at input angle `phi`.
    fn set_stage_gravity(&mut self, phi: f64) {
        let g = self.asm.model.gravity_m_s2;
        for st in &self.asm.stages {
            for n in 0..st.n_planets() {
                let (fz, fe) = st.planet_weight(n, g, st.eta_carrier * phi);
                self.f_const[st.planet_dof(n, 0)] = fz;
                self.f_const[st.planet_dof(n, 1)] = fe;
            }
        }
    }

    /// Sets the stages at the turn nearest input angle `phi` when that is
    /// another turn than the last ([`STAGE_TURN_RAD`]).
    #[inline]
    fn follow_carrier(&mut self, phi: f64) {
        if self.stage_rate == 0.0 {
            return;
        }
        let k = (phi * self.stage_rate / STAGE_TURN_RAD).round() as i64;
        if self.stage_bin != Some(k) {
            self.refresh_stages(k as f64 * STAGE_TURN_RAD / self.stage_rate);
            self.stage_bin = Some(k);
        }
    }

    /// Mesh stiffnesses and load at input-shaft angle `phi` into `self.k`, `self.f`.
    fn load_at(&mut self, phi: f64) {
        self.stiffness_at(phi);
        self.f.copy_from_slice(&self.f_const);
        if self.torque_offset != (0.0, 0.0) {
            let (d_in, d_gen) = self.torque_offset;
            self.f[dof_index(self.asm.model.input_node, dof::TZ)] += d_in;
            if let Some(g) = self.asm.model.generator_node {
                self.f[dof_index(g, dof::TZ)] -= self.asm.spin_sense(g) * d_gen;
            }
        }
        let w = self.op.speed_rad_s;
        for u in &self.unbalances {
            let (fx, fy) = u.force(w, phi);
            self.f[u.x] += fx;
            self.f[u.y] += fy;
        }
    }

    /// Every mesh term's stiffness at input-shaft angle `phi` into `self.k`.
    fn stiffness_at(&mut self, phi: f64) {
        for i in 0..self.asm.meshes.len() {
            self.k[i] = self.asm.mesh_stiffness(i, self.mesh_model, phi);
        }
        let mut j = self.asm.meshes.len();
        for st in &self.asm.stages {
            for n in 0..st.n_planets() {
                for kind in crate::elements::planetary::SpringKind::ALL {
                    self.k[j] = match self.mesh_model {
                        MeshModel::Cai => st.stiffness_at(kind, n, phi),
                        MeshModel::Mean => st.mean_stiffness(kind),
                    };
                    j += 1;
                }
            }
        }
    }

    /// Adds `d_input` to the input torque and `d_generator` to the
    /// generator torque (positive braking) of the operating point from the
    /// next step on [N·m]: the same loads as an operating point with those
    /// torques, but the flanks, statics and journal films stay the
    /// operating point's (a ripple about a mean). A model without a
    /// generator node takes no generator torque.
    pub fn set_torque_offset(&mut self, d_input: f64, d_generator: f64) -> Result<(), String> {
        if !(d_input.is_finite() && d_generator.is_finite()) {
            return Err(format!("torque offsets {d_input} and {d_generator} N.m must be finite"));
        }
        if d_generator != 0.0 && self.asm.model.generator_node.is_none() {
            return Err("a generator torque needs the model's generator_node".into());
        }
        self.torque_offset = (d_input, d_generator);
        if let Integrator::Reduced(core) = &mut self.integrator {
            let mut extra = vec![(dof_index(self.asm.model.input_node, dof::TZ), d_input)];
            if let Some(g) = self.asm.model.generator_node {
                extra.push((dof_index(g, dof::TZ), -self.asm.spin_sense(g) * d_generator));
            }
            core.set_extra_load(&extra);
        }
        Ok(())
    }

    /// Mesh stiffnesses the last step used (at the current time) [N/m],
    /// without recomputing them: for per-step statistics.
    pub fn last_mesh_stiffness(&self) -> &[f64] {
        &self.k
    }

    /// Mesh stiffness of each mesh at the current phase [N/m].
    pub fn mesh_stiffness(&self) -> Vec<f64> {
        (0..self.asm.meshes.len()).map(|i| self.mesh_stiffness_of(i)).collect()
    }

    /// Mesh stiffness of mesh `i` at the current phase [N/m], without allocating.
    pub fn mesh_stiffness_of(&self, i: usize) -> f64 {
        self.asm.mesh_stiffness(i, self.mesh_model, self.phase)
    }

    /// One step of the simulator's own size.
    #[inline]
    pub fn step(&mut self) {
        let phi = self.phase + self.op.speed_rad_s * self.dt;
        match &mut self.integrator {
            Integrator::Reduced(_) => {
                self.follow_carrier(phi);
                self.stiffness_at(phi);
                let Integrator::Reduced(core) = &mut self.integrator else { unreachable!("matched above") };
                core.step(phi, self.op.speed_rad_s, &self.k, &mut self.state, self.contacts.as_mut());
            }
            Integrator::Full(_) => self.full_step(phi, false),
        }
        self.phase = phi;
    }

    /// A full-order step to input-shaft angle `phi` with the nominal step's
    /// factors, or (`other`) with those [`Simulator::step_by`] keeps for
    /// its other size.
    #[inline]
    fn full_step(&mut self, phi: f64, other: bool) {
        let Integrator::Full(full) = &mut self.integrator else { unreachable!("a full-order step of a reduced simulator") };
        let fac = if other { full.other.as_ref().expect("step_by sets the other factors") } else { &full.factors };
        let lagged = self.sys.lagged_load(fac, &self.state, &self.f, &self.k, self.contacts.as_ref(), &mut full.scratch, &mut full.lag);
        self.follow_carrier(phi);
        self.load_at(phi);
        let Integrator::Full(full) = &mut self.integrator else { unreachable!("matched above") };
        let f = step_load(lagged, &mut full.lag, &self.f);
        let fac = if other { full.other.as_mut().expect("step_by sets the other factors") } else { &mut full.factors };
        match self.contacts.as_mut() {
            None => self.sys.step(fac, &mut self.state, f, &self.k, &mut full.scratch),
            Some(ct) => self.sys.step_contact(fac, &mut self.state, f, &self.k, ct, &mut full.scratch),
        }
    }

    /// One step of size `h` (its factorisation cached for repeated use).
    pub fn step_by(&mut self, h: f64) -> Result<(), String> {
        if (h - self.dt).abs() <= 1e-12 * self.dt {
            self.step();
            return Ok(());
        }
        let phi = self.phase + self.op.speed_rad_s * h;
        match &mut self.integrator {
            Integrator::Reduced(_) => {
                self.follow_carrier(phi);
                self.stiffness_at(phi);
                let Integrator::Reduced(core) = &mut self.integrator else { unreachable!("matched above") };
                core.step_by(h, phi, self.op.speed_rad_s, &self.k, &mut self.state, self.contacts.as_mut())?;
            }
            Integrator::Full(full) => {
                if full.other.as_ref().is_none_or(|f| f.dt != h) {
                    full.other = Some(self.sys.factorise_with(h, self.scheme)?);
                }
                self.full_step(phi, true);
            }
        }
        self.phase = phi;
        Ok(())
    }

    /// Advances by a communication step `h` [s] plus any carried time:
    /// `round(h/Δt)` steps when h is a multiple of Δt to 1e-9·Δt, else
    /// `⌊h/Δt⌋` steps plus one exact remainder step. A Newmark step far
    /// shorter than Δt amplifies rounding by 4/h² in the acceleration update
    /// (a 1e-12 s step corrupts the state by 840 %), so no step shorter than
    /// [`MIN_STEP_FRACTION`]·Δt is ever taken: such a remainder is folded
    /// into the last step (one step of Δt + rest), and a whole communication
    /// step that short is carried into the next one ([`Simulator::carry`]:
    /// the state then lags the communication point by less than
    /// 1e-3·Δt; the phase and time stay exact). `each` sees the state after
    /// every internal step. In the torque drive the rigid-body part then
    /// moves into the reference ([`Simulator::rebase`]).
    pub fn advance(&mut self, h: f64, mut each: impl FnMut(&Simulator)) -> Result<(), String> {
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("step {h} s must be finite and > 0"));
        }
        let dt = self.dt;
        let h = h + self.carry;
        if h < MIN_STEP_FRACTION * dt {
            self.carry = h;
            return Ok(());
        }
        self.carry = 0.0;
        let n = (h / dt).round();
        let (mut whole, mut rest) =
            if (h - n * dt).abs() <= 1e-9 * dt { (n as usize, 0.0) } else { ((h / dt).floor() as usize, h - (h / dt).floor() * dt) };
        if rest > 0.0 && rest < MIN_STEP_FRACTION * dt && whole > 0 {
            whole -= 1;
            rest += dt;
        }
        for _ in 0..whole {
            self.step();
            each(self);
        }
        if rest > 0.0 {
            self.step_by(rest).map_err(|e| format!("remainder step {rest} s: {e}"))?;
            each(self);
        }
        if let Integrator::Reduced(core) = &self.integrator {
            core.expand(&mut self.state);
        }
        if self.state.q.iter().chain(&self.state.v).any(|x| !x.is_finite()) {
            return Err("the integration produced a non-finite state".into());
        }
        if self.drive == Drive::Torque {
            self.rebase()?;
        }
        Ok(())
    }

    /// Torque drive: moves the rigid-body part of the state into the
    /// reference (SPEC §11.2): `ω_rb = rᵀMq'/J_eq`, `φ_rb = rᵀMq/J_eq`,
    /// `q' −= ω_rb r`, `q −= φ_rb r`, `Ω_ref += ω_rb`, `φ += φ_rb`, and
    /// updates the operating point to the new Ω_ref. Returns ω_rb [rad/s].
    pub fn rebase(&mut self) -> Result<f64, String> {
        if let Integrator::Reduced(core) = &self.integrator {
            // Between communication points only the watched DOFs are current.
            core.expand(&mut self.state);
        }
        let (w_rb, phi_rb) = (self.rigid_speed(), self.rigid_angle());
        let r = &self.asm.rigid_mode;
        for i in 0..r.len() {
            if r[i] != 0.0 {
                self.state.v[i] -= w_rb * r[i];
                self.state.q[i] -= phi_rb * r[i];
            }
        }
        self.phase += phi_rb;
        if matches!(self.integrator, Integrator::Reduced(_)) {
            self.stiffness_at(self.phase);
        }
        if let Integrator::Reduced(core) = &mut self.integrator {
            // The rigid rotation lies in the basis: the state stays in it.
            core.take_state(&mut self.state, &self.sys.m, self.phase, self.op.speed_rad_s, &self.k, self.contacts.as_ref(), false)?;
        }
        let speed = self.op.speed_rad_s + w_rb;
        let limit = 10.0 * self.asm.model.rated_input_speed_rad_s.unwrap_or(100.0);
        if !(speed.abs() <= limit) {
            return Err(format!("the train runs away: rotor speed {speed} rad/s is beyond 10 x the rated {} rad/s", limit / 10.0));
        }
        if w_rb != 0.0 {
            self.set_operating_point(OperatingPoint { speed_rad_s: speed, ..self.op })?;
        }
        Ok(w_rb)
    }

    /// Rigid-body speed of the relative state, `rᵀMq'/J_eq` [rad/s].
    pub fn rigid_speed(&self) -> f64 {
        dot(&self.asm.mass_rigid, &self.state.v) / self.asm.train_inertia
    }
    /// Rigid-body angle of the relative state, `rᵀMq/J_eq` [rad].
    pub fn rigid_angle(&self) -> f64 {
        dot(&self.asm.mass_rigid, &self.state.q) / self.asm.train_inertia
    }

    /// The train's rigid-body speed referred to the input shaft: its angular
    /// momentum over J_eq, `Ω_ref + rᵀMq'/J_eq` [rad/s].
    pub fn train_speed(&self) -> f64 {
        self.op.speed_rad_s + self.rigid_speed()
    }

    /// Absolute speed of `node` in its shaft's sense of rotation [rad/s]:
    /// `sgn(η)(η Ω + θz')`.
    pub fn node_speed(&self, node: usize) -> f64 {
        let eta = self.asm.topology.eta_of_node(node);
        eta.signum() * (eta * self.op.speed_rad_s + self.state.v[dof_index(node, dof::TZ)])
    }

    /// Absolute angle of the input node [rad]: the rigid angle plus its
    /// torsional deflection (continuous, not wrapped).
    pub fn input_angle(&self) -> f64 {
        self.phase + self.state.q[dof_index(self.asm.model.input_node, dof::TZ)]
    }

    /// Moves to a new operating point, keeping the state (q, q') and phase:
    /// updates only what changed, and makes q'' consistent. A torque change
    /// on roller bearings that keeps the loaded flank only changes the load;
    /// anything else rebuilds the system from the assembly's bands and
    /// refactorises once (journal loads from a warm-started static solve).
    pub fn set_operating_point(&mut self, op: OperatingPoint) -> Result<(), String> {
        check_inputs(&op)?;
        let same_flank = (op.torque_n_m < 0.0) == (self.op.torque_n_m < 0.0);
        let only_loads = op.speed_rad_s == self.op.speed_rad_s
            && op.bearings == self.op.bearings
            && op.journal_min_speed_rad_s == self.op.journal_min_speed_rad_s
            && same_flank;
        if only_loads && op.bearings == BearingKind::Roller {
            self.f_const = self.asm.constant_load(&op, &self.bearing_terms);
            if let Some(k) = self.stage_bin {
                self.set_stage_gravity(k as f64 * STAGE_TURN_RAD / self.stage_rate);
            }
        } else {
            let bs = self.asm.bearing_state(&op, self.reactions.as_deref())?;
            return self.install(op, bs.terms, bs.reactions);
        }
        self.op = op;
        self.refresh_acceleration()
    }

    /// Rebuilds the system at `op` from these bearing terms and refactorises;
    /// nothing changes if the factorisation fails. Makes q'' consistent.
    fn install(
        &mut self,
        op: OperatingPoint,
        terms: Vec<BearingTerm>,
        reactions: Option<Vec<nalgebra::Vector2<f64>>>,
    ) -> Result<(), String> {
        let (sys, f_const) = self.asm.linear_system_with(&op, &terms);
        // A new speed alone on roller bearings with the flanks kept changes
        // only D = C + Ω[η]G: the reduced core updates its projection.
        let speed_only = op.bearings == BearingKind::Roller
            && self.op.bearings == BearingKind::Roller
            && (op.torque_n_m < 0.0) == (self.op.torque_n_m < 0.0);
        match &mut self.integrator {
            Integrator::Full(full) => {
                full.factors = sys.factorise_with(self.dt, self.scheme)?;
                full.other = None;
            }
            Integrator::Reduced(core) if speed_only => core.set_speed(op.speed_rad_s)?,
            Integrator::Reduced(core) => core.project_system(&sys, &f_const, op.speed_rad_s, self.dt)?,
        }
        self.sys = sys;
        self.f_const = f_const;
        self.bearing_terms = terms;
        self.reactions = reactions;
        self.op = op;
        self.stage_bin = None;
        self.follow_carrier(self.phase);
        self.refresh_acceleration()
    }

    /// Each bearing's coefficients, static film force f₀ and journal centre e₀.
    pub fn bearing_terms(&self) -> &[BearingTerm] {
        &self.bearing_terms
    }
}

/// An operating point's bearing terms and journal reactions as plain
/// numbers, so a saved state restores them exactly (a journal solve
/// converges to 1e-10, and a warm start from elsewhere would differ in the
/// last digits): per bearing `[K (row-major), C (row-major), f₀, e₀]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BearingRecord {
    pub terms: Vec<[f64; 12]>,
    pub reactions: Option<Vec<[f64; 2]>>,
}

impl Simulator {
    pub fn bearing_record(&self) -> BearingRecord {
        let terms = self
            .bearing_terms
            .iter()
            .map(|(c, f0, e0)| {
                [
                    c.k[(0, 0)],
                    c.k[(0, 1)],
                    c.k[(1, 0)],
                    c.k[(1, 1)],
                    c.c[(0, 0)],
                    c.c[(0, 1)],
                    c.c[(1, 0)],
                    c.c[(1, 1)],
                    f0.x,
                    f0.y,
                    e0.x,
                    e0.y,
                ]
            })
            .collect();
        BearingRecord { terms, reactions: self.reactions.as_ref().map(|r| r.iter().map(|v| [v.x, v.y]).collect()) }
    }

    /// Moves to `op` with the bearing terms of `rec` (from
    /// [`Simulator::bearing_record`] at that operating point) instead of
    /// recomputing them.
    pub fn restore_operating_point(&mut self, op: OperatingPoint, rec: &BearingRecord) -> Result<(), String> {
        check_inputs(&op)?;
        if rec.terms.len() != self.asm.bearings.len() {
            return Err(format!("saved state has {} bearings, the model {}", rec.terms.len(), self.asm.bearings.len()));
        }
        let terms: Vec<BearingTerm> = rec
            .terms
            .iter()
            .map(|t| {
                let c = BearingCoefficients {
                    k: nalgebra::Matrix2::new(t[0], t[1], t[2], t[3]),
                    c: nalgebra::Matrix2::new(t[4], t[5], t[6], t[7]),
                };
                (c, nalgebra::Vector2::new(t[8], t[9]), nalgebra::Vector2::new(t[10], t[11]))
            })
            .collect();
        let reactions = rec.reactions.as_ref().map(|r| r.iter().map(|v| nalgebra::Vector2::new(v[0], v[1])).collect());
        self.install(op, terms, reactions)
    }
}

/// A step's load: `f` at t_{n+1}, plus generalized-α's lagged part `lag`
/// when `lagged` (the sum kept in `lag`).
#[inline]
fn step_load<'a>(lagged: bool, lag: &'a mut [f64], f: &'a [f64]) -> &'a [f64] {
    if !lagged {
        return f;
    }
    for (l, f) in lag.iter_mut().zip(f) {
        *l += f;
    }
    lag
}

/// Largest |η| of a stage's carrier, 0 without stages.
fn asm_stage_rate(asm: &Assembly) -> f64 {
    asm.stages.iter().map(|st| st.eta_carrier.abs()).fold(0.0, f64::max)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Inputs of an operating point that no analysis can use.
fn check_inputs(op: &OperatingPoint) -> Result<(), String> {
    for (name, v) in [("speed", op.speed_rad_s), ("torque", op.torque_n_m), ("generator torque", op.generator_torque_n_m)] {
        if !v.is_finite() {
            return Err(format!("{name} must be finite, got {v}"));
        }
    }
    Ok(())
}

impl Simulator {
    /// Force of bearing `i` (model order) on the shaft at the current state [N].
    pub fn bearing_force(&self, i: usize) -> (f64, f64) {
        let node = self.asm.bearings[i].node;
        let (ix, iy) = (dof_index(node, dof::X), dof_index(node, dof::Y));
        let (c, f0, e0) = &self.bearing_terms[i];
        let q = nalgebra::Vector2::new(self.state.q[ix], self.state.q[iy]);
        let v = nalgebra::Vector2::new(self.state.v[ix], self.state.v[iy]);
        let f = f0 - c.k * (q - e0) - c.c * v;
        (f.x, f.y)
    }

    /// Force [N] of planetary spring `j` (over every stage's springs in
    /// [`Assembly::stage_terms`] order): a mesh's k(t)·bᵀq, positive in
    /// compression; a planet bearing's k·bᵀq + c·bᵀq', the pin's force on
    /// the planet along +ζ or +η.
    pub fn stage_spring_force(&self, j: usize) -> f64 {
        let i = self.asm.meshes.len() + j;
        let Some(m) = self.sys.meshes.get(i) else { return f64::NAN };
        if let (Some(ct), Some(_)) = (&self.contacts, &m.backlash) {
            return ct.force[i];
        }
        let (d, v) = match &self.integrator {
            Integrator::Reduced(core) => (core.term_deflection(i), core.term_velocity(i)),
            Integrator::Full(_) => (mesh_dot(&m.h, &m.dofs, &self.state.q), mesh_dot(&m.h, &m.dofs, &self.state.v)),
        };
        let bearing = j % crate::elements::planetary::SPRINGS_PER_PLANET >= 2;
        self.k[i] * d + if bearing { m.damping * v } else { 0.0 }
    }

    /// Force [N] of external mesh `i` along its line of action: with
    /// backlash its contact law's (damping included, never pulling,
    /// negative on the back flank), else k(t)·hᵀq at the current phase.
    pub fn mesh_force(&self, i: usize) -> f64 {
        // The last step's (so it agrees with the step's statistics; a
        // torque-drive rebase then moves the phase by the rigid angle).
        match (&self.contacts, &self.sys.meshes[i].backlash) {
            (Some(ct), Some(_)) => ct.force[i],
            _ => self.mesh_stiffness_of(i) * self.mesh_deflection(i),
        }
    }

    /// Contact state of mesh term `i` (external meshes first, then every
    /// stage spring): +1 drive flank, 0 separated, −1 back flank; `None`
    /// for a linear term.
    pub fn contact(&self, i: usize) -> Option<i8> {
        match (&self.contacts, self.sys.meshes.get(i).and_then(|m| m.backlash.as_ref())) {
            (Some(ct), Some(_)) => Some(ct.flank[i]),
            _ => None,
        }
    }

    /// The contact states and counters, when some mesh has backlash.
    pub fn contacts(&self) -> Option<&Contacts> {
        self.contacts.as_ref()
    }

    /// Restores saved contact flanks (one per mesh term) and the last
    /// step's forces (`forces` empty: recomputed at the current state);
    /// refused if a count differs.
    pub fn set_contact_flanks(&mut self, flanks: &[i8], forces: &[f64]) -> Result<(), String> {
        let Some(ct) = self.contacts.as_mut() else {
            return if flanks.is_empty() {
                Ok(())
            } else {
                Err("the model has no mesh with backlash, the state has contact flanks".into())
            };
        };
        if flanks.len() != ct.flank.len() || flanks.iter().any(|f| !(-1..=1).contains(f)) {
            return Err(format!("contact flanks: {} values in -1..=1 needed, got {:?}", ct.flank.len(), flanks));
        }
        if !forces.is_empty() && (forces.len() != flanks.len() || forces.iter().any(|f| !f.is_finite())) {
            return Err(format!("contact forces: {} finite values needed", flanks.len()));
        }
        ct.flank.copy_from_slice(flanks);
        if forces.is_empty() {
            for i in 0..flanks.len() {
                if self.sys.meshes[i].backlash.is_some() {
                    ct.force[i] = self.sys.term_force(i, ct.flank[i], self.k[i], &self.state.q, &self.state.v);
                }
            }
        } else {
            ct.force.copy_from_slice(forces);
        }
        Ok(())
    }

    /// Deflection bᵀq [m] of planetary spring `j` (as [`Simulator::stage_spring_force`]).
    pub fn stage_spring_deflection(&self, j: usize) -> f64 {
        let i = self.asm.meshes.len() + j;
        match (&self.integrator, self.sys.meshes.get(i)) {
            (_, None) => f64::NAN,
            (Integrator::Reduced(core), Some(_)) => core.term_deflection(i),
            (Integrator::Full(_), Some(m)) => mesh_dot(&m.h, &m.dofs, &self.state.q),
        }
    }

    /// Mesh deflection hᵀq of mesh `i` [m].
    pub fn mesh_deflection(&self, i: usize) -> f64 {
        if let Integrator::Reduced(core) = &self.integrator {
            // (Φᵀh)ᵀq_r, current after every step.
            return core.term_deflection(i);
        }
        let m = &self.sys.meshes[i];
        mesh_dot(&m.h, &m.dofs, &self.state.q)
    }
}

/// Options of a time-response run.
#[derive(Debug, Clone)]
pub struct SimOptions {
    pub op: OperatingPoint,
    pub t_end: f64,
    pub dt: f64,
    /// Store only the last `keep_last` seconds.
    pub keep_last: f64,
    pub start: InitialCondition,
    pub mesh: MeshModel,
    pub probes: Vec<Probe>,
    /// Time-varying input and generator torques (default: constant).
    pub torques: TorqueInputs,
    /// The integration scheme.
    pub scheme: Scheme,
    /// Full or reduced order.
    pub order: Order,
}

/// Stored outputs: uniformly sampled at `dt` from `t0`.
#[derive(Debug, Clone)]
pub struct TimeResponse {
    pub dt: f64,
    pub t0: f64,
    pub probes: Vec<Probe>,
    /// One series per probe.
    pub values: Vec<Vec<f64>>,
    /// Mesh force k(t)·hᵀq of the first mesh [N], if the model has a mesh.
    pub mesh_force: Vec<f64>,
    /// Shaft torques ([`Assembly::torque_probes`]) by CSV column name [N·m].
    pub torques: Vec<(String, Vec<f64>)>,
    /// Every mesh with backlash: its force [N] and contact state.
    pub contacts: Vec<ContactSeries>,
    /// Input and generator torque applied [N·m], when they vary in time.
    pub applied_torques: Vec<(String, Vec<f64>)>,
    pub steps: usize,
    /// The reduced run's basis, if the run was reduced.
    pub reduced: Option<ReducedModel>,
    /// Steps whose contact active set did not settle within the cap, and
    /// the active-set solves of the whole run (0 without backlash).
    pub contact_unsettled_steps: u64,
    pub contact_iterations: u64,
}

/// One mesh's contact history in a [`TimeResponse`].
#[derive(Debug, Clone)]
pub struct ContactSeries {
    /// `mesh_n11_n15`, `planet_n2_sun_mesh`, `stage2_planet_n1_ring_mesh`.
    pub name: String,
    /// Force along the line of action [N]: ≥ 0 on the drive flank, ≤ 0 on the back flank.
    pub force_n: Vec<f64>,
    /// +1 drive flank, 0 separated, −1 back flank.
    pub contact: Vec<i8>,
}

impl TimeResponse {
    pub fn len(&self) -> usize {
        self.values.first().map_or(self.mesh_force.len(), |v| v.len())
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn time(&self, i: usize) -> f64 {
        self.t0 + i as f64 * self.dt
    }
}

impl Assembly {
    /// Runs the time integration of the options' order (full or reduced:
    /// one loop, one set of checks); `progress` is called with the fraction
    /// done about a hundred times.
    pub fn simulate(self: &Arc<Self>, opts: &SimOptions, mut progress: impl FnMut(f64)) -> Result<TimeResponse, String> {
        if !(opts.t_end.is_finite() && opts.t_end > 0.0) {
            return Err(format!("end time {} s must be > 0", opts.t_end));
        }
        if !(opts.keep_last > 0.0) {
            return Err(format!("stored window {} s must be > 0", opts.keep_last));
        }
        for p in &opts.probes {
            if p.node == 0 || p.node > self.topology.n_nodes || p.dof > 4 {
                return Err(format!("output node {} DOF {}: no such node or DOF (nodes 1..={})", p.node, p.dof, self.topology.n_nodes));
            }
        }
        // A free train (no torsional support) runs in the torque drive: its
        // reference speed follows the train, rebased every millisecond.
        let drive = if self.torsion_is_free() { Drive::Torque } else { Drive::Speed };
        let rebase_every = ((1e-3 / opts.dt).round() as usize).max(1);
        let mut sim = Simulator::with_drive(self.clone(), opts.op, opts.dt, opts.mesh, opts.start, drive)?;
        sim.set_scheme(opts.scheme)?;
        let steps = (opts.t_end / opts.dt).round() as usize;
        let keep = ((opts.keep_last.min(opts.t_end) / opts.dt).round() as usize).min(steps);
        let first = steps - keep + 1; // step index of the first stored sample
        let idx: Vec<usize> = opts.probes.iter().map(|p| dof_index(p.node, p.dof)).collect();
        let probes = self.torque_probes();
        let reduced = match opts.order {
            Order::Full => None,
            Order::Reduced(trunc) => {
                // The stored outputs read these DOFs of q and q' every step.
                let mut watched: Vec<usize> = idx.clone();
                for p in &probes {
                    watched.extend(p.q.iter().chain(&p.v).map(|&(i, _)| i));
                }
                watched.sort_unstable();
                watched.dedup();
                Some(sim.reduce(trunc, &watched)?)
            }
        };
        let mut values: Vec<Vec<f64>> = idx.iter().map(|_| Vec::with_capacity(keep)).collect();
        let mut mesh_force = Vec::with_capacity(if self.meshes.is_empty() { 0 } else { keep });
        let mut torques: Vec<(String, Vec<f64>)> = probes.iter().map(|p| (p.column(), Vec::with_capacity(keep))).collect();
        let tick = (steps / 100).max(1);
        let names = self.mesh_term_names();
        let contact_terms: Vec<usize> = (0..names.len()).filter(|&i| sim.contact(i).is_some()).collect();
        let mut contacts: Vec<ContactSeries> = contact_terms
            .iter()
            .map(|&i| ContactSeries { name: names[i].clone(), force_n: Vec::with_capacity(keep), contact: Vec::with_capacity(keep) })
            .collect();
        let varying = !opts.torques.is_constant();
        let mut applied: Vec<(String, Vec<f64>)> = Vec::new();
        if varying {
            applied.push(("input_torque_n_m".into(), Vec::with_capacity(keep)));
            if opts.torques.generator.is_some() {
                applied.push(("generator_torque_n_m".into(), Vec::with_capacity(keep)));
            }
        }
        let (t_in0, t_gen0) = (opts.op.torque_n_m, opts.op.generator_torque_n_m);
        for n in 1..=steps {
            let (mut t_in, mut t_gen) = (t_in0, t_gen0);
            if varying {
                // The load at the step's end time (Newmark's f_{n+1}).
                let t = n as f64 * opts.dt;
                t_in = opts.torques.input.as_ref().map_or(t_in0, |s| s.at(t, t_in0));
                t_gen = opts.torques.generator.as_ref().map_or(t_gen0, |s| s.at(t, t_gen0));
                sim.set_torque_offset(t_in - t_in0, t_gen - t_gen0)?;
            }
            sim.step();
            if n >= first {
                for (k, &i) in contact_terms.iter().enumerate() {
                    let c = &mut contacts[k];
                    c.contact.push(sim.contact(i).expect("a contact term"));
                    c.force_n.push(if i < self.meshes.len() { sim.mesh_force(i) } else { sim.stage_spring_force(i - self.meshes.len()) });
                }
                if varying {
                    applied[0].1.push(t_in);
                    if let Some(col) = applied.get_mut(1) {
                        col.1.push(t_gen);
                    }
                }
                for (col, &i) in values.iter_mut().zip(&idx) {
                    col.push(sim.state.q[i]);
                }
                if !self.meshes.is_empty() {
                    if sim.contact(0).is_some() {
                        mesh_force.push(sim.mesh_force(0));
                    } else {
                        mesh_force.push(sim.k[0] * sim.mesh_deflection(0));
                    }
                }
                for ((_, col), p) in torques.iter_mut().zip(&probes) {
                    col.push(p.value(&sim.state.q, &sim.state.v));
                }
            }
            if n % tick == 0 {
                progress(n as f64 / steps as f64);
            }
            if drive == Drive::Torque && n % rebase_every == 0 {
                sim.rebase().map_err(|e| format!("at t = {} s: {e}", n as f64 * opts.dt))?;
            }
        }
        if let Integrator::Reduced(core) = &sim.integrator {
            core.expand(&mut sim.state);
        }
        if sim.state.q.iter().any(|v| !v.is_finite()) {
            return Err("the time integration produced a non-finite state".into());
        }
        let (contact_unsettled_steps, contact_iterations) =
            sim.contacts().map_or((0, 0), |c| (c.unsettled.iter().sum(), c.total_iterations));
        Ok(TimeResponse {
            dt: opts.dt,
            t0: first as f64 * opts.dt,
            probes: opts.probes.clone(),
            values,
            mesh_force,
            torques,
            contacts,
            applied_torques: applied,
            steps,
            reduced,
            contact_unsettled_steps,
            contact_iterations,
        })
    }
}
