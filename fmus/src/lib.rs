//! The project's FMI 2.0 co-simulation models on the generic `fmi-export` layer. Each model
//! is a small file that states its variables once; this crate builds one shared library that
//! holds all of them (fmi2Instantiate picks the model by GUID).

pub mod battery;
pub mod controller;
pub mod info;
pub mod motor;
pub mod parameters;
pub mod plant;
pub mod reference;
pub mod resources;
pub mod wind;

pub use battery::Battery;
pub use controller::ControllerModel;
pub use motor::{Motor, MotorModel};
pub use plant::{Plant, QuadrotorAirframe, SixMotorAirframe};
pub use reference::{MissionPlanner, StepReference};
pub use wind::Wind;

/// The most internal integration steps one fmi2DoStep may take (plant and motor). A longer
/// communication step would keep the host waiting for minutes or forever (a step of 1e9 s
/// at 1 ms is 10^12 RK4 steps): it is refused with fmi2Discard and a message, and the
/// state stays at the start of the step, so the master can retry with a shorter step.
pub const MAX_SUBSTEPS_PER_DO_STEP: f64 = 1e6;

/// `Some(message)` when a step of `h` s at internal steps of at most `max_step` s needs more
/// than [`MAX_SUBSTEPS_PER_DO_STEP`] internal steps.
pub fn too_many_substeps(h: f64, max_step: f64) -> Option<String> {
    let n = h / max_step;
    (n > MAX_SUBSTEPS_PER_DO_STEP).then(|| {
        format!(
            "a communication step of {h} s needs {n:.3e} internal steps of at most {max_step} s, more than the limit of {MAX_SUBSTEPS_PER_DO_STEP:e}; the state is kept at the start of the step: use a shorter communication step"
        )
    })
}

/// The quadrotor plant FMU.
pub type Quadrotor = Plant<QuadrotorAirframe>;
/// The six-motor plant FMU.
pub type SixMotor = Plant<SixMotorAirframe>;

/// The quadrotor controller FMU.
pub type QuadController = ControllerModel<QuadrotorAirframe>;
/// The six-motor controller FMU.
pub type SixMotorController = ControllerModel<SixMotorAirframe>;

/// The quadrotor plant FMU made for the Crazyflie 2.1 with brushed motors.
pub type QuadrotorCrazyflie21Brushed = Plant<plant::Crazyflie21BrushedAirframe>;
/// The quadrotor plant FMU made for the Syma X5C.
pub type QuadrotorSymaX5c = Plant<plant::SymaX5cAirframe>;
/// The Motor FMU made for the Crazyflie 2.1 with brushed motors.
pub type MotorCrazyflie21Brushed = MotorModel<motor::Crazyflie21BrushedMotor>;
/// The Motor FMU made for the Syma X5C.
pub type MotorSymaX5c = MotorModel<motor::SymaX5cMotor>;
/// The Motor FMU made for the six-motor vehicle.
pub type MotorSixMotor = MotorModel<motor::SixMotorMotor>;
/// The Battery FMU made for the six-motor vehicle.
pub type BatterySixMotor = battery::BatteryModel<battery::SixMotorBattery>;

/// The quadrotor controller FMU whose `law` starts at "thesis" (the thesis's PD law).
pub type QuadControllerThesisLaw = ControllerModel<controller::QuadrotorThesisLaw>;
/// The six-motor controller FMU whose `law` starts at "thesis" (the thesis's PD law).
pub type SixMotorControllerThesisLaw = ControllerModel<controller::SixMotorThesisLaw>;

/// A vehicle with its own FMUs: the preset and the modelIdentifiers of the FMUs whose start
/// values are its numbers (the generic FMU's identifier, `_`, the preset name with `_` for
/// `-`). Every one of them is also in [`export_fmus!`] below.
#[derive(Debug)]
pub struct PerVehicle {
    pub preset: &'static str,
    pub model_identifiers: &'static [&'static str],
}

/// The vehicles with their own FMUs, whose start values are the preset's numbers: the plant
/// and the motor, and the battery where the generic Battery's (syma-x5c's) is not the
/// vehicle's. The six-motor vehicle has no plant of its own: the generic SixMotor plant and
/// SixMotorController start at its preset already. The controllers' parameters (gains, law)
/// and those of the reference and the wind do not depend on the preset.
pub const PER_VEHICLE: &[PerVehicle] = &[
    PerVehicle {
        preset: "crazyflie21-brushed",
        model_identifiers: &["Quadrotor_crazyflie21_brushed", "Motor_crazyflie21_brushed"],
    },
    PerVehicle {
        preset: "syma-x5c",
        model_identifiers: &["Quadrotor_syma_x5c", "Motor_syma_x5c"],
    },
    PerVehicle {
        preset: "six-motor",
        model_identifiers: &["Motor_six_motor", "Battery_six_motor"],
    },
];

/// Every model of this library, once. `with_models!({ path::to::callback } args...)` expands
/// to `path::to::callback!(args... ; Quadrotor, SixMotor, ...)`: the library exports the
/// models through it and [`for_each_model!`] runs code for each, so a new FMU is added here
/// only (its modelDescription then joins `modelDescription/` at the next fmu-build).
#[macro_export]
macro_rules! with_models {
    ({ $($callback:tt)+ } $($args:tt)*) => {
        $($callback)+! {
            $($args)* ;
            $crate::Quadrotor,
            $crate::SixMotor,
            $crate::Motor,
            $crate::Battery,
            $crate::QuadController,
            $crate::SixMotorController,
            $crate::StepReference,
            $crate::MissionPlanner,
            $crate::Wind,
            $crate::QuadrotorCrazyflie21Brushed,
            $crate::MotorCrazyflie21Brushed,
            $crate::QuadrotorSymaX5c,
            $crate::MotorSymaX5c,
            $crate::MotorSixMotor,
            $crate::BatterySixMotor,
            $crate::QuadControllerThesisLaw,
            $crate::SixMotorControllerThesisLaw
        }
    };
}

/// Runs `$body` once per model of the library, with `$m` bound to its type:
/// `for_each_model!(M => { check::<M>(); })`.
#[macro_export]
macro_rules! for_each_model {
    ($m:ident => $body:block) => {
        $crate::with_models!({ $crate::__for_each_model } $m => $body)
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __for_each_model {
    ($m:ident => $body:block ; $($model:ty),+) => {{
        $({
            type $m = $model;
            $body
        })+
    }};
}

macro_rules! export_models {
    (; $($model:ty),+) => {
        fmi_export::export_fmus!($($model),+);
    };
}

with_models!({ export_models });
