//! Analyses on an assembled model: statics, modal analysis and Campbell
//! diagrams, unbalance response, Newmark time integration (and its
//! time-step self-check and the default step rule) and spectra.

pub mod api684;
pub mod campbell;
pub mod contact;
pub mod dt_check;
pub mod eigen;
pub mod frf;
pub mod modal;
pub mod mode_shape;
pub mod newmark;
pub mod reduced;
pub mod reduction_check;
pub mod signal;
pub mod spectrum;
pub mod statics;
pub mod step_rule;
pub mod time_response;
pub mod unbalance;
