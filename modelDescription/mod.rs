//! The build script's reading and writing of the descriptions (a module of `build.rs`, not of the
//! library): `description` parses a template and writes it back, `n_modes` derives the 1-to-8-mode
//! variants, `fmi3` the FMI 3.0 description.

pub mod description;
pub mod fmi3;
pub mod n_modes;
