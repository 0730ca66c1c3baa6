//! How the train's rotation is driven (SPEC §11.1): the paper's rig with
//! the input speed imposed and the torque reacted by the generator support
//! (speed drive), or a free train between a rotor torque and a generator
//! torque (torque drive, for wind-turbine co-simulation).

use super::format::Model;
use super::validate::ModelError;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Drive {
    /// Input speed imposed, input torque reacted by the torsional supports.
    #[default]
    Speed,
    /// Rotor torque on the input node, generator torque on the generator
    /// node, the rigid-body rotation free.
    Torque,
}

impl Drive {
    pub fn name(&self) -> &'static str {
        match self {
            Drive::Speed => "speed",
            Drive::Torque => "torque",
        }
    }
}

impl Model {
    /// The node the generator acts on: `generator_node`, else the node of
    /// the single torsional support (the rig's generator).
    pub fn generator_node_or_support(&self) -> Option<usize> {
        self.generator_node.or(if self.torsional_supports.len() == 1 { Some(self.torsional_supports[0].node) } else { None })
    }

    /// The model as the torque drive integrates it: the torsional support at
    /// the generator node (the rig's electromagnetic spring) removed.
    /// Refused, naming the field: no `generator_node`; a torsional support
    /// elsewhere (the train would have no free rotation); shaft Rayleigh α
    /// (mass-proportional damping would brake the free rotation — refused
    /// rather than silently applied to the elastic part only).
    pub fn for_torque_drive(&self) -> Result<Model, ModelError> {
        let gen = self.generator_node.ok_or_else(|| ModelError {
            field: "generator_node".into(),
            value: "(absent)".into(),
            reason: "the torque drive needs the node where the generator torque acts".into(),
        })?;
        for (i, t) in self.torsional_supports.iter().enumerate() {
            if t.node != gen && (t.stiffness_n_m_rad != 0.0 || t.damping_n_m_s_rad != 0.0) {
                return Err(ModelError {
                    field: format!("torsional_supports[{i}].node"),
                    value: t.node.to_string(),
                    reason: format!(
                        "a torsional support away from the generator node {gen} holds the train, so the torque drive has no free rotation"
                    ),
                });
            }
        }
        for (s, sh) in self.shafts.iter().enumerate() {
            if let Some(r) = sh.rayleigh_damping {
                if r.alpha_1_s != 0.0 {
                    return Err(ModelError {
                        field: format!("shafts[{s}].rayleigh_damping.alpha_1_s"),
                        value: r.alpha_1_s.to_string(),
                        reason: "mass-proportional damping would brake the free rotation in the torque drive; use β (stiffness-proportional) only".into(),
                    });
                }
            }
        }
        let mut m = self.clone();
        m.torsional_supports.retain(|t| t.node != gen);
        Ok(m)
    }

    /// The model prepared for `drive` (unchanged for the speed drive).
    pub fn for_drive(&self, drive: Drive) -> Result<Model, ModelError> {
        match drive {
            Drive::Speed => Ok(self.clone()),
            Drive::Torque => self.for_torque_drive(),
        }
    }
}
