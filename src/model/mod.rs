//! The model: its file format, its validation, and the embedded default
//! (the paper's two-shaft case, SPEC §8).

pub mod drive;
pub mod format;
pub mod involute;
pub mod planetary;
pub mod validate;

pub use drive::Drive;
pub use format::*;
pub use validate::{normal_module, ModelError, Topology};

/// The paper's two-shaft model as shipped (SPEC §8).
pub const DEFAULT_MODEL_JSON: &str = include_str!("default_model.json");

impl Model {
    /// Parses a JSON model; syntax errors and unknown fields name the line,
    /// column and field. The result is not yet validated: see [`Model::validate`].
    pub fn from_json(text: &str) -> Result<Model, ModelError> {
        serde_json::from_str(text).map_err(|e| ModelError {
            field: "(file)".into(),
            value: format!("line {}, column {}", e.line(), e.column()),
            reason: e.to_string(),
        })
    }

    /// The embedded default model.
    pub fn paper_default() -> Model {
        Model::from_json(DEFAULT_MODEL_JSON).expect("embedded default model parses")
    }

    /// The default output nodes: the disk, gear and bearing nodes, in node
    /// order (a fixed list would not exist on a custom model).
    pub fn output_nodes(&self) -> Vec<usize> {
        let mut n: Vec<usize> = self
            .disks
            .iter()
            .map(|d| d.node)
            .chain(self.gears.iter().map(|g| g.node))
            .chain(self.bearings.iter().map(|b| b.node))
            .collect();
        n.sort_unstable();
        n.dedup();
        n
    }

    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).expect("a model always serialises")
    }
}
