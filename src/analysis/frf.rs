//! Frequency response functions between chosen points of the system
//! linearised at an operating point (mean mesh stiffness, bearing
//! coefficients and gyroscopic terms at that speed):
//! H(ω) = c (K − ω²M + iωD)⁻¹ b, with b a unit force, torque or mesh
//! transmission error, and c a displacement, rotation or bearing force.

use super::unbalance::harmonic_solve;
use crate::assembly::{dof_index, Assembly, OperatingPoint};
use crate::elements::dof;
use faer::c64;
use serde::Serialize;

/// Where the excitation acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrfInput {
    /// A unit force [N] (x, y) or torque [N·m] (θx, θy, θz) on a node's DOF.
    Dof { node: usize, dof: usize },
    /// A unit transmission error [m] of mesh `index` (model order): the mesh
    /// force k_m h e it sets up, the gear-noise excitation.
    Mesh { index: usize },
}

/// What is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrfOutput {
    /// A node's displacement [m] or rotation [rad].
    Dof { node: usize, dof: usize },
    /// The force of bearing `index` (model order) on its housing along x
    /// (axis 0) or y (axis 1) [N]: −(K + iωC) of the journal displacement.
    BearingForce { index: usize, axis: usize },
}

#[derive(Debug, Clone, Serialize)]
pub struct FrfPoint {
    pub frequency_hz: f64,
    pub re: f64,
    pub im: f64,
    pub amplitude: f64,
    pub phase_rad: f64,
}

impl Assembly {
    /// H at each of `freqs_hz` for the system at `op`.
    pub fn frf(&self, op: &OperatingPoint, input: FrfInput, output: FrfOutput, freqs_hz: &[f64]) -> Result<Vec<FrfPoint>, String> {
        let n_nodes = self.topology.n_nodes;
        let node_ok =
            |n: usize| if (1..=n_nodes).contains(&n) { Ok(()) } else { Err(format!("node {n}: the model has nodes 1..={n_nodes}")) };
        let mut b = vec![c64::new(0.0, 0.0); self.n_dof];
        match input {
            FrfInput::Dof { node, dof } => {
                node_ok(node)?;
                b[dof_index(node, dof)] = c64::new(1.0, 0.0);
            }
            FrfInput::Mesh { index } => {
                let m = self.meshes.get(index).ok_or_else(|| format!("mesh {}: the model has {} meshes", index + 1, self.meshes.len()))?;
                for (d, h) in m.dofs().iter().zip(m.h10_for_torque(op.torque_n_m)) {
                    b[*d] += c64::new(m.k_mean * h, 0.0);
                }
            }
        }
        let coeffs = self.bearing_coefficients(op)?;
        match output {
            FrfOutput::Dof { node, .. } => node_ok(node)?,
            FrfOutput::BearingForce { index, .. } if index >= self.bearings.len() => {
                return Err(format!("bearing {}: the model has {} bearings", index + 1, self.bearings.len()))
            }
            _ => {}
        }
        let sys = self.system_at(op)?;
        freqs_hz
            .iter()
            .map(|&f| {
                if !f.is_finite() {
                    return Err(format!("frequency {f} Hz: must be finite"));
                }
                let w = 2.0 * std::f64::consts::PI * f;
                let x = harmonic_solve(&sys, w, &b).map_err(|e| format!("FRF at {f} Hz: {e}"))?;
                let h = match output {
                    FrfOutput::Dof { node, dof } => x[dof_index(node, dof)],
                    FrfOutput::BearingForce { index, axis } => {
                        let node = self.bearings[index].node;
                        let q = [x[dof_index(node, dof::X)], x[dof_index(node, dof::Y)]];
                        let c = &coeffs[index];
                        // The film or rolling elements push the housing with
                        // the opposite of their force on the shaft.
                        (0..2).map(|j| (c.k[(axis, j)] + c64::new(0.0, w) * c.c[(axis, j)]) * q[j]).sum::<c64>()
                    }
                };
                Ok(FrfPoint { frequency_hz: f, re: h.re, im: h.im, amplitude: h.norm(), phase_rad: h.arg() })
            })
            .collect()
    }
}

/// SI unit of an FRF: output per input.
pub fn frf_unit(input: FrfInput, output: FrfOutput) -> String {
    let out = match output {
        FrfOutput::Dof { dof, .. } if dof < 2 => "m",
        FrfOutput::Dof { .. } => "rad",
        FrfOutput::BearingForce { .. } => "N",
    };
    let inp = match input {
        FrfInput::Dof { dof, .. } if dof < 2 => "N",
        FrfInput::Dof { .. } => "N.m",
        FrfInput::Mesh { .. } => "m",
    };
    format!("{out}/{inp}")
}
