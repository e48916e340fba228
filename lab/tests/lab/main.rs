//! The lab's integration tests, one binary: references, their truth, the specular
//! measurements and the glint stability test.

#[path = "../../../tests/common/mod.rs"]
mod common;

mod glint_stability;
mod reference;
mod reference_truth;
mod specular_measure;
