//! Analyses on an assembled model: statics, modal analysis and Campbell diagrams.

pub mod campbell;
pub mod eigen;
pub mod modal;
pub mod statics;
