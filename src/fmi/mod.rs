//! The FMI 2.0 Co-Simulation layer: thin and generic. `abi` is the C ABI,
//! `instance` the state machine and the value-reference adapter, `variables`
//! the one variable table, `xml` the modelDescription.xml generated from it,
//! `package` the .fmu archive. The physics stays in the library.

pub mod abi;
pub mod instance;
pub mod package;
pub mod variables;
pub mod xml;
