//! Analyses on an assembled model: modal analysis and Campbell diagrams.

pub mod campbell;
pub mod eigen;
pub mod modal;
