//! Tooth contact that can separate: the contact law of a mesh term with
//! [`Backlash`] and the active-set solve of one implicit step, shared by the
//! full-order ([`LinearSystem::step_contact`]) and the reduced-order
//! ([`crate::analysis::reduced`]) integrators.
//!
//! Both integrators solve their step as `y₀ − W z`: `y₀` the step without
//! the mesh terms, `W` the Woodbury columns (one per term, then one per back
//! flank) and `HᵀW` their r × r coupling. Which columns enter depends only on
//! each term's flank, so the whole iteration runs in that r-space whatever
//! the integrator's size: the full order's n DOFs or the reduced basis's.
//! The integrator fills [`Contacts`]' `hy`, `hu2` and applies
//! [`Contacts::corrections`]; nothing here knows which one it is.

#[allow(unused_imports)]
use super::newmark::{Backlash, LinearSystem};
use super::newmark::{MeshTerm, SmallLu};

/// Contact states: +1 drive flank, 0 separated, −1 back flank.
pub const DRIVE: i8 = 1;
pub const SEPARATED: i8 = 0;
pub const BACK: i8 = -1;

/// Active-set iterations per step before the last state is accepted.
pub const CONTACT_ITERATION_CAP: usize = 20;

/// Active-set iterations that switch every disagreeing term at once;
/// later ones switch one term at a time.
const ALL_AT_ONCE_ITERATIONS: usize = 3;

/// The contact state of every mesh term (linear terms stay [`DRIVE`]) and
/// the work space of the active-set solve ([`Contacts::solve`]). Counters are cumulative.
#[derive(Debug, Clone)]
pub struct Contacts {
    /// Per term: [`DRIVE`], [`SEPARATED`] or [`BACK`].
    pub flank: Vec<i8>,
    /// Per term: the signed force of the last step along the drive flank's
    /// line of action [N] (contact terms only; linear terms 0).
    pub force: Vec<f64>,
    /// Per term: steps whose active set did not settle within the cap.
    pub unsettled: Vec<u64>,
    /// Every active-set solve since the start.
    pub total_iterations: u64,
    /// Steps where a term alone toggled between a flank and free play (the
    /// contact instant inside the step): the flank was kept.
    pub grazing: u64,
    // Work space, sized once (R = terms + back columns).
    /// Per column: hᵀy₀ (the step's solve without the contact terms), and
    /// a contact column's hᵀu₂ (its damping's predictor); set by the caller.
    pub(super) hy: Vec<f64>,
    pub(super) hu2: Vec<f64>,
    g: Vec<f64>,
    hty: Vec<f64>,
    /// The Woodbury unknowns of the active columns, in active order.
    z: Vec<f64>,
    active: Vec<usize>,
    /// The active contact columns with a load g ≠ 0.
    loaded: Vec<usize>,
    trial: Vec<i8>,
    want: Vec<i8>,
    /// Per term: its flank before its last switch in this step, and whether
    /// it is held on a flank for the rest of the step (grazing).
    prev: Vec<i8>,
    pinned: Vec<bool>,
}

impl Contacts {
    /// All terms on the drive flank (a start state: see
    /// [`LinearSystem::settle_contacts`]).
    pub fn new(sys: &LinearSystem) -> Contacts {
        let r = sys.meshes.len();
        let cols = r + sys.meshes.iter().filter(|m| m.backlash.is_some()).count();
        Contacts {
            flank: vec![DRIVE; r],
            force: vec![0.0; r],
            unsettled: vec![0; r],
            total_iterations: 0,
            hy: vec![0.0; cols],
            hu2: vec![0.0; cols],
            g: vec![0.0; cols],
            hty: vec![0.0; cols],
            z: vec![0.0; r],
            active: Vec::with_capacity(r),
            loaded: Vec::with_capacity(r),
            trial: vec![DRIVE; r],
            want: vec![DRIVE; r],
            prev: vec![DRIVE; r],
            pinned: vec![false; r],
            grazing: 0,
        }
    }
}

/// The flank a contact term is on at compressions `d` (drive), `db`
/// (back) and trial forces `fd`, `fb` (a flank needs its compression and a
/// compressive force; the drive flank wins a tie of both).
#[inline]
pub(super) fn flank_of(d: f64, fd: f64, db: f64, fb: f64, b: f64) -> i8 {
    if d > 0.0 && fd > 0.0 {
        DRIVE
    } else if db > b && fb > 0.0 {
        BACK
    } else {
        SEPARATED
    }
}

/// The signed force [N] of a contact term on flank `fl` (the law of
/// [`Backlash`]): `k δ + c δ'` on the drive flank, `−(k(δ_b − b) + c δ_b')`
/// on the back flank, neither ever pulling; 0 when separated. `d`, `dv`:
/// the drive flank's compression and rate, `db`, `dbv` the back flank's.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn law_force(fl: i8, k: f64, c: f64, b: f64, d: f64, dv: f64, db: f64, dbv: f64) -> f64 {
    match fl {
        DRIVE => (k * d + c * dv).max(0.0),
        BACK => -(k * (db - b) + c * dbv).max(0.0),
        _ => 0.0,
    }
}

/// One step's Woodbury columns as the active-set solve sees them.
pub(super) trait Columns {
    /// The mesh terms (their damping and backlash).
    fn terms(&self) -> &[MeshTerm];
    /// Per term: its back flank's column, if it has backlash.
    fn back_col(&self, i: usize) -> Option<usize>;
    /// Column `c`: (term, back flank?).
    fn col(&self, c: usize) -> (usize, bool);
    fn n_cols(&self) -> usize;
    /// HᵀW entry (c, d).
    fn hw(&self, c: usize, d: usize) -> f64;
    /// Brings column `c` up to date before it first enters the system (a
    /// full-order back flank solved only when needed).
    fn ensure(&mut self, _c: usize) {}
}

impl Contacts {
    /// The active set of one step: from the flanks in `flank`, any term
    /// whose compression and trial force at the step's end disagree with
    /// its flank switches and the r-space system is solved again (docs/
    /// contact.md), up to [`CONTACT_ITERATION_CAP`] solves; then the last
    /// solve is kept and each term that still wanted to switch counts in
    /// `unsettled`. A separated term drops out of the system; a back flank
    /// takes its own column and the constant `k b` along it. `hy` and `hu2`
    /// are the caller's; `k` the terms' stiffnesses at the step's end, `a1`
    /// the step's velocity coefficient (2/Δt for Newmark), `lu` the small
    /// system's work space (at least as many rows as terms, when more than
    /// one). Leaves the active columns and their unknowns for
    /// [`Contacts::corrections`]; the caller then sets `flank` from
    /// [`Contacts::accept`] and the forces.
    pub(super) fn solve<C: Columns>(&mut self, cs: &mut C, k: &[f64], a1: f64, mut lu: Option<&mut SmallLu>) {
        let r = cs.terms().len();
        let rr = cs.n_cols();
        self.trial.copy_from_slice(&self.flank);
        let mut iterations = 0;
        let mut last_switched: Option<usize> = None;
        loop {
            iterations += 1;
            self.active.clear();
            for i in 0..r {
                match (cs.terms()[i].backlash.is_some(), self.trial[i]) {
                    (false, _) | (true, DRIVE) => self.active.push(i),
                    (true, BACK) => {
                        let c = cs.back_col(i).expect("a contact term has a back column");
                        cs.ensure(c);
                        self.active.push(c)
                    }
                    _ => {}
                }
            }
            let terms = cs.terms();
            // Loads of the contact columns in contact: c·h_cᵀu₂ (+ k·b on a
            // back flank), moved to the right-hand side.
            self.loaded.clear();
            for &c in &self.active {
                let (i, back) = cs.col(c);
                if let Some(bl) = &terms[i].backlash {
                    self.g[c] = terms[i].damping * self.hu2[c] + if back { k[i] * bl.backlash_m } else { 0.0 };
                    if self.g[c] != 0.0 {
                        self.loaded.push(c);
                    }
                }
            }
            // Hᵀy for y = y₀ + Σ g_d w_d, in r-space.
            for c in 0..rr {
                let mut v = self.hy[c];
                for &d in &self.loaded {
                    v += cs.hw(c, d) * self.g[d];
                }
                self.hty[c] = v;
            }
            // (I + S HᵀW) z = S Hᵀy over the active columns.
            let m = self.active.len();
            let sc = |c: usize| {
                let i = cs.col(c).0;
                k[i] + a1 * terms[i].damping
            };
            if m == 1 {
                let c = self.active[0];
                self.z[0] = sc(c) * self.hty[c] / (1.0 + sc(c) * cs.hw(c, c));
            } else if m > 1 {
                let lu = lu.as_deref_mut().expect("a work space when two columns are active");
                for (p, &cp) in self.active.iter().enumerate() {
                    let sp = sc(cp);
                    lu.x[(p, 0)] = sp * self.hty[cp];
                    for (q, &cq) in self.active.iter().enumerate() {
                        lu.a[(p, q)] = (if p == q { 1.0 } else { 0.0 }) + sp * cs.hw(cp, cq);
                    }
                }
                lu.solve_leading(m);
                for p in 0..m {
                    self.z[p] = lu.x[(p, 0)];
                }
            }
            // Each contact term's compressions and trial forces.
            let mut changed = false;
            for (i, mt) in terms.iter().enumerate() {
                let Some(bl) = &mt.backlash else { continue };
                let cb = cs.back_col(i).expect("a contact term has a back column");
                let defl = |c: usize| {
                    let mut d = self.hty[c];
                    for (p, &cp) in self.active.iter().enumerate() {
                        d -= cs.hw(c, cp) * self.z[p];
                    }
                    d
                };
                let d = defl(i);
                let fd = k[i] * d + mt.damping * (a1 * d - self.hu2[i]);
                self.want[i] = if d > 0.0 && fd > 0.0 {
                    DRIVE // the drive flank wins: the back flank need not be looked at
                } else {
                    let db = defl(cb);
                    let fb = k[i] * (db - bl.backlash_m) + mt.damping * (a1 * db - self.hu2[cb]);
                    flank_of(d, fd, db, fb, bl.backlash_m)
                };
                changed |= self.want[i] != self.trial[i] && !self.pinned[i];
            }
            if !changed {
                break;
            }
            if iterations >= CONTACT_ITERATION_CAP {
                for i in 0..r {
                    if terms[i].backlash.is_some() && self.want[i] != self.trial[i] && !self.pinned[i] {
                        self.unsettled[i] += 1;
                    }
                }
                break;
            }
            if iterations < ALL_AT_ONCE_ITERATIONS {
                for i in 0..r {
                    if self.want[i] != self.trial[i] && !self.pinned[i] {
                        self.prev[i] = self.trial[i];
                        self.trial[i] = self.want[i];
                    }
                }
                last_switched = None;
            } else {
                // Coupled meshes can toggle each other: from here on switch
                // only the lowest-numbered term that disagrees (Murty's
                // least-index rule, which ends for a complementarity problem
                // whose matrix is positive definite, as a stiffness's is).
                let i = (0..r).find(|&i| self.want[i] != self.trial[i] && !self.pinned[i]).expect("some term disagrees");
                if last_switched == Some(i) && self.want[i] == self.prev[i] {
                    // The term alone toggles between a flank and free play:
                    // the contact instant lies inside the step (free, the
                    // teeth overlap; in contact, the compressive force holds
                    // them a hair short). Keep the flank, the state that
                    // bears the force, and count a grazing contact.
                    if self.trial[i] == SEPARATED {
                        self.trial[i] = self.want[i];
                    }
                    self.pinned[i] = true;
                    self.grazing += 1;
                } else {
                    self.prev[i] = self.trial[i];
                    self.trial[i] = self.want[i];
                    last_switched = Some(i);
                }
            }
        }
        self.pinned.iter_mut().for_each(|p| *p = false);
        self.total_iterations += iterations as u64;
    }

    /// The solved step is `y₀ − Σ coef_c w_c` over these (column, coef).
    pub(super) fn corrections(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.active.iter().enumerate().map(|(p, &c)| (c, self.z[p] - self.g[c])).filter(|&(_, x)| x != 0.0)
    }

    /// Takes the solved flanks as the current ones.
    pub(super) fn accept(&mut self) {
        self.flank.copy_from_slice(&self.trial);
    }
}
