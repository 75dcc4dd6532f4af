//! The project's FMI 2.0 co-simulation models on the generic `fmi-export` layer. Each model
//! is a small file that states its variables once; this crate builds one shared library that
//! holds all of them (fmi2Instantiate picks the model by GUID).

pub mod battery;
pub mod controller;
pub mod motor;
pub mod parameters;
pub mod plant;
pub mod reference;
pub mod resources;

pub use battery::Battery;
pub use controller::ControllerModel;
pub use motor::Motor;
pub use plant::{Plant, QuadrotorAirframe, SixMotorAirframe};
pub use reference::{MissionPlanner, StepReference};

/// The quadrotor plant FMU.
pub type Quadrotor = Plant<QuadrotorAirframe>;
/// The six-motor plant FMU.
pub type SixMotor = Plant<SixMotorAirframe>;

/// The quadrotor controller FMU.
pub type QuadController = ControllerModel<QuadrotorAirframe>;
/// The six-motor controller FMU.
pub type SixMotorController = ControllerModel<SixMotorAirframe>;

fmi_export::export_fmus!(
    Quadrotor,
    SixMotor,
    Motor,
    Battery,
    QuadController,
    SixMotorController,
    StepReference,
    MissionPlanner,
);
