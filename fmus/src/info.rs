//! The `ModelInfo` every FMU of this library shares: author, version, licence, the capability
//! flags the layer and the models prove in the tests, one model log category and a default
//! experiment. Variable communication step size: `fmus/tests/variable_step.rs` (plants, motor
//! and battery stepped by 0.5, 1 and 1.7 ms in turn against the physics core); get/set and
//! serialize FMU state: `fmus/tests/call_sequence.rs` and `fmus/tests/serialization.rs`;
//! no memory-management callbacks (canNotUseMemoryManagementFunctions):
//! `fmus/tests/no_memory_callbacks.rs`.

use fmi_export::{Capabilities, DefaultExperiment, LogCategory, ModelInfo};

/// `ModelInfo` for model `identifier`; `events` describes what the model logs in `logModel`.
pub fn model_info(
    identifier: &str,
    description: impl Into<String>,
    events: &str,
    stop_time_s: f64,
) -> ModelInfo {
    let mut info = ModelInfo::new(identifier, identifier);
    info.description = description.into();
    info.author = "multirotor-fmu developers".into();
    info.version = env!("CARGO_PKG_VERSION").into();
    info.license = Some("MIT OR Apache-2.0".into());
    info.capabilities = Capabilities {
        can_handle_variable_communication_step_size: true,
        can_get_and_set_fmu_state: true,
        can_serialize_fmu_state: true,
        ..Capabilities::default()
    };
    info.log_categories = vec![LogCategory::new("logModel", events)];
    info.default_experiment = Some(DefaultExperiment {
        start_time: Some(0.0),
        stop_time: Some(stop_time_s),
        step_size: Some(1e-3),
        ..Default::default()
    });
    info
}
