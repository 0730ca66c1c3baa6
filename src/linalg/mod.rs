//! Small numerical kernels the crates do not offer in the form the inner
//! loops need.

pub mod banded;
pub mod nodal;
