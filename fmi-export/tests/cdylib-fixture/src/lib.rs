//! Two models in one shared library; fmi2Instantiate dispatches on the GUID.
#[path = "../../common/mod.rs"]
mod common;

pub use common::{Gain, Oscillator};

fmi_export::export_fmus!(Oscillator, Gain);
