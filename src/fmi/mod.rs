//! The FMI 2.0 Co-Simulation layer: thin and generic. `abi` is the C ABI,
//! `instance` the generic instance (state machine, communication time,
//! FMU-state frame), `logging` its logger, `slave` the contract with the
//! model behind it, `drivetrain` the drivetrain's model: the adapter from value
//! references to the library's simulator; `rotor` the rotor FMU's, over
//! [`crate::rotor`]; `controller` the controller FMU's, a DISCON library
//! (ROSCO) called through avrSWAP. `variables` is the one variable
//! table, `xml` the modelDescription.xml generated from it, `package` the
//! .fmu archive. The physics stays in the library.

pub mod abi;
pub mod controller;
pub mod drivetrain;
pub mod instance;
pub mod logging;
pub mod package;
pub mod rotor;
pub mod slave;
pub mod variables;
pub mod xml;
