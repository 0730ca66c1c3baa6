//! The mesh vector h of a helical pair (Kubur et al. 2004 without the axial
//! DOF), SPEC §5: the mesh deflection along the tooth normal is δ = hᵀq over
//! the ten DOFs `[q_i; q_j]` of the two gear nodes, the stiffness is
//! `k h hᵀ` and the mesh force on the DOFs is `-k δ h`.

use super::PairGeometry;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshVector {
    /// Entries on the driver node's `[x, y, θx, θy, θz]`.
    pub driver: [f64; 5],
    /// Entries on the driven node's `[x, y, θx, θy, θz]`.
    pub driven: [f64; 5],
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

impl MeshVector {
    /// General form. `sigma`: angle of the line from driver to driven centre
    /// in the XY plane; `flank`: +1 when the driver pushes counter-clockwise
    /// (positive torque), -1 for the other flank; `hand`: +1 for a right-hand
    /// driver, -1 left.
    pub fn new(g: &PairGeometry, sigma: f64, flank: f64, hand: f64) -> MeshVector {
        let (at, bb) = (g.operating_pressure_angle, g.base_helix_angle);
        let ec = [sigma.cos(), sigma.sin(), 0.0];
        let ep = [-sigma.sin(), sigma.cos(), 0.0];
        let s = flank;
        let mut n = [0.0; 3];
        for k in 0..3 {
            n[k] = bb.cos() * (at.sin() * ec[k] + s * at.cos() * ep[k]);
        }
        n[2] -= s * hand * bb.sin();
        let mut pi = [0.0; 3];
        for k in 0..3 {
            pi[k] = g.base_radius1 * (at.cos() * ec[k] - s * at.sin() * ep[k]);
        }
        let ratio = g.base_radius2 / g.base_radius1;
        let pj = [-ratio * pi[0], -ratio * pi[1], -ratio * pi[2]];
        let mi = cross(pi, n);
        let mj = cross(pj, n);
        MeshVector { driver: [n[0], n[1], mi[0], mi[1], mi[2]], driven: [-n[0], -n[1], -mj[0], -mj[1], -mj[2]] }
    }

    /// The closed form of SPEC §5 (driver counter-clockwise, right hand).
    pub fn closed_form(g: &PairGeometry, sigma: f64) -> MeshVector {
        let psi = g.operating_pressure_angle - sigma;
        let (cb, sb) = (g.base_helix_angle.cos(), g.base_helix_angle.sin());
        let (ri, rj) = (g.base_radius1, g.base_radius2);
        MeshVector {
            driver: [cb * psi.sin(), cb * psi.cos(), ri * sb * psi.sin(), ri * sb * psi.cos(), ri * cb],
            driven: [-cb * psi.sin(), -cb * psi.cos(), rj * sb * psi.sin(), rj * sb * psi.cos(), rj * cb],
        }
    }

    /// δ = hᵀq for the two nodes' displacements.
    pub fn deflection(&self, qi: &[f64; 5], qj: &[f64; 5]) -> f64 {
        (0..5).map(|k| self.driver[k] * qi[k] + self.driven[k] * qj[k]).sum()
    }
}
