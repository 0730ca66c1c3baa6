//! Finite-element model of a multi-shaft helical-geared drivetrain
//! (Timoshenko shafts, rigid disks, bearings, Kubur helical meshes with
//! Cai's time-varying stiffness) and its analyses.
//!
//! The physics is plain Rust: [`model`] (file format, validation, the
//! embedded default), [`elements`] (each element's M, K, C, G),
//! [`assembly`] (global system) and [`analysis`]; [`rotor`] the
//! turbine rotor's aerodynamic loads for the rotor FMU. The FMI layer
//! ([`fmi`]) only calls into these.
//!
//! ```
//! use drivetrain::{assembly::Assembly, model::Model, analysis::modal::ModalOptions};
//! let asm = Assembly::new(&Model::paper_default()).unwrap();
//! let modes = asm.modal(100.0, &ModalOptions::default()).unwrap();
//! assert!(modes.modes[0].damped_frequency_hz > 30.0);
//! ```

pub mod analysis;
pub mod assembly;
pub mod elements;
pub mod fmi;
pub mod linalg;
pub mod model;
pub mod rotor;
