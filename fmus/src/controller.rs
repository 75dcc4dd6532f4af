//! Controller FMUs (`QuadController`, `SixMotorController`): the thesis's PD laws and the
//! cascaded position controller of the physics core, selected by the `law` parameter.
//!
//! Inputs are the plant outputs the laws use (position, attitude quaternion, world velocity,
//! body rates: connect them by name from the plant) and the references; outputs are the motor
//! voltages (the steady-state inverse of the DC motor model for the commanded rotor speeds)
//! and the rotor speed references, for hosts that drive the plant directly.
//!
//! The controller is sampled once per communication step. Its outputs at a communication
//! point are a direct function of the inputs there (the master evaluates them before the
//! motors and the plant: Gauss-Seidel), computed from the internal state (integrators) at that
//! point; fmi2DoStep then advances the internal state with those same inputs over the step.
//! This is exactly the in-process closed loop of the physics core, sample for sample.

use crate::parameters::{config_from_toml, config_to_toml, Binding, BoundParameters};
use crate::plant::{AirframeChoice, QuadrotorAirframe, SixMotorAirframe};
use crate::resources;
use fmi_export::{
    FmuModel, InstantiateContext, Logger, ModelInfo, RealRef, StateReader, StateWriter,
    StepOutcome, StrRef, Values, Variable,
};
use multirotor::aero::CoefficientTable;
use multirotor::control::{
    CascadedController, CascadedGains, Controller, FlightComputer, Reference, ThesisQuadController,
    ThesisQuadGains, ThesisSixMotorController, ThesisSixMotorGains,
};
use multirotor::dynamics::RigidBodyState;
use multirotor::{trim, Preset};
use nalgebra::{Quaternion, Vector3};
use std::marker::PhantomData;

/// Which thesis law the airframe uses.
pub trait ControllerChoice: AirframeChoice {
    const CONTROLLER_IDENTIFIER: &'static str;
    /// The thesis's law for this vehicle: quadrotor (roll, pitch, yaw, altitude) or
    /// six-motor (x, z, roll, yaw with the pushers).
    const SIX_MOTOR_LAW: bool;
    /// The start value of `law`: the law flown when the host sets none.
    const DEFAULT_LAW: &'static str = "cascaded";
}

impl ControllerChoice for QuadrotorAirframe {
    const CONTROLLER_IDENTIFIER: &'static str = "QuadController";
    const SIX_MOTOR_LAW: bool = false;
}

impl ControllerChoice for SixMotorAirframe {
    const CONTROLLER_IDENTIFIER: &'static str = "SixMotorController";
    const SIX_MOTOR_LAW: bool = true;
}

/// A controller FMU whose `law` starts at "thesis": the generic controller of `$base`'s
/// airframe with its own modelIdentifier, so that a system flying the thesis's PD law binds
/// no String parameter (hosts such as fmpy's `simulate_ssp` set none).
macro_rules! thesis_law_controller {
    ($name:ident: $base:ty, $identifier:literal) => {
        #[doc = concat!("The airframe of `", $identifier, "`: `law` starts at \"thesis\".")]
        pub struct $name;
        impl AirframeChoice for $name {
            const MODEL_IDENTIFIER: &'static str = <$base as AirframeChoice>::MODEL_IDENTIFIER;
            const DEFAULT_PRESET: &'static str = <$base as AirframeChoice>::DEFAULT_PRESET;
            const ROTOR_COUNT: usize = <$base as AirframeChoice>::ROTOR_COUNT;
            const DESCRIPTION: &'static str = <$base as AirframeChoice>::DESCRIPTION;
        }
        impl ControllerChoice for $name {
            const CONTROLLER_IDENTIFIER: &'static str = $identifier;
            const SIX_MOTOR_LAW: bool = <$base as ControllerChoice>::SIX_MOTOR_LAW;
            const DEFAULT_LAW: &'static str = "thesis";
        }
    };
}

thesis_law_controller!(QuadrotorThesisLaw: QuadrotorAirframe, "QuadController_thesis_law");
thesis_law_controller!(SixMotorThesisLaw: SixMotorAirframe, "SixMotorController_thesis_law");

/// The plant outputs the laws read, in this order; connected by name, so their units and
/// descriptions are the plant's own ([`crate::plant::STATE_OUTPUTS`]).
const STATE_INPUT_NAMES: [&str; 13] = [
    "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "p", "q", "r",
];

/// `(name, unit, description)` of the measured-state inputs.
fn state_inputs() -> impl Iterator<Item = (&'static str, &'static str, &'static str)> {
    STATE_INPUT_NAMES.iter().map(|name| {
        *crate::plant::STATE_OUTPUTS
            .iter()
            .find(|(output, _, _)| output == name)
            .expect("every controller input is a plant output")
    })
}

const REFERENCE_INPUTS: [(&str, &str, &str); 6] = [
    (
        "x_ref",
        "m",
        "Position reference x, world (thesis six-motor law and cascaded)",
    ),
    ("y_ref", "m", "Position reference y, world (cascaded)"),
    ("z_ref", "m", "Height reference (all laws)"),
    ("phi_ref", "rad", "Roll reference (thesis laws)"),
    ("theta_ref", "rad", "Pitch reference (thesis quadrotor law)"),
    ("psi_ref", "rad", "Yaw reference (all laws)"),
];

/// The largest magnitude the laws accept in a measured-state or reference input of `unit`:
/// far beyond any flight, so no real signal is refused, and small enough that no product or
/// square in the laws overflows. Without it a finite but absurd input (the long fuzz run's
/// vy = -f64::MAX) overflowed a rotation into inf - inf = NaN, which made a clamp bound NaN
/// (a panic inside the FMU) or the integrators NaN.
fn input_limit(unit: &str) -> f64 {
    match unit {
        // Positions: 10^5 km covers projected map coordinates (UTM northings ~ 10^7 m).
        "m" => 1e8,
        "m/s" | "rad/s" => 1e4,
        // Angles may be unwrapped (yaw references that count turns).
        "rad" => 1e6,
        // Quaternion components: the laws normalise the quaternion.
        "1" => 10.0,
        other => unreachable!("controller input of unit {other:?} has no limit"),
    }
}

/// `(name, unit, limit)` of every sampled input, in [`SAMPLE_INPUTS`] order.
fn sample_input_limits() -> impl Iterator<Item = (&'static str, &'static str, f64)> {
    state_inputs()
        .chain(REFERENCE_INPUTS)
        .map(|(name, unit, _)| (name, unit, input_limit(unit)))
}

/// The controller's settings that its parameters other than `preset` set.
#[derive(Debug, Clone, PartialEq)]
struct ControllerSettings {
    law: String,
    cascaded: CascadedGains,
    supply_filter_time_constant_s: f64,
}

impl ControllerSettings {
    /// The settings of controller `A` before the host sets any parameter (its start values).
    fn start<A: ControllerChoice>() -> Self {
        ControllerSettings {
            law: A::DEFAULT_LAW.into(),
            cascaded: CascadedGains::default(),
            supply_filter_time_constant_s: multirotor::control::SUPPLY_FILTER_TIME_CONSTANT_S,
        }
    }
}

macro_rules! gain {
    ($name:literal, $unit:literal, $description:literal, $field:ident) => {
        Binding::real(
            $name,
            $unit,
            $description,
            |c: &ControllerSettings| c.cascaded.$field,
            |c: &mut ControllerSettings, v| c.cascaded.$field = v,
        )
        .non_negative()
    };
}

/// Number of the [`controller_bindings`] declared before the inputs: the law and the limits
/// of the cascaded controller; the supply filter's time constant follows the inputs.
const BINDINGS_BEFORE_INPUTS: usize = 6;

/// The controller's parameters other than `preset`, in declaration order.
fn controller_bindings() -> Vec<Binding<ControllerSettings>> {
    vec![
        Binding::text(
            "law",
            "\"cascaded\": position -> velocity -> attitude -> rate with saturation-aware allocation; \"thesis\": the thesis's PD law (quadrotor: roll, pitch, yaw, altitude; six-motor: x, z, roll, yaw with the pushers)",
            |c: &ControllerSettings| c.law.clone(),
            |c: &mut ControllerSettings, v| {
                c.law = v;
                Ok(())
            },
        ),
        gain!(
            "max_horizontal_speed",
            "m/s",
            "Cascaded law: speed limit of the horizontal velocity command",
            max_horizontal_speed_m_s
        ),
        gain!(
            "max_climb_speed",
            "m/s",
            "Cascaded law: climb speed limit",
            max_climb_speed_m_s
        ),
        gain!(
            "max_descent_speed",
            "m/s",
            "Cascaded law: descent speed limit",
            max_descent_speed_m_s
        ),
        gain!(
            "max_tilt",
            "rad",
            "Cascaded law: largest tilt of the lifting thrust from the vertical",
            max_tilt_rad
        ),
        gain!(
            "braking_acceleration",
            "m/s2",
            "Cascaded law: deceleration planned when approaching a target",
            braking_acceleration_m_s2
        ),
        Binding::real(
            "supply_filter_time_constant",
            "s",
            "Time constant of the first-order filter on the measured battery voltage",
            |c: &ControllerSettings| c.supply_filter_time_constant_s,
            |c: &mut ControllerSettings, v| c.supply_filter_time_constant_s = v,
        )
        .at_least(1e-6),
    ]
}

/// Everything a controller instance is built from.
#[derive(Debug, Clone, PartialEq)]
struct Configuration {
    preset_toml: String,
    /// The aerodynamic table the preset names, read at initialisation: a saved state carries
    /// it, so that restoring reads no file.
    aero_table: CoefficientTable,
    settings: ControllerSettings,
}

type Computer = FlightComputer<dyn Controller + Send>;

impl Configuration {
    /// The flight computer of this configuration, its supply filter at `supply_v`.
    fn build<A: ControllerChoice>(&self, supply_v: f64) -> Result<Computer, String> {
        let preset = Preset::from_toml_str(&self.preset_toml, "controller preset")
            .map_err(|e| e.to_string())?;
        let vehicle = preset
            .build_with_aerodynamics_table(self.aero_table.clone())
            .map_err(|e| format!("parameter `preset` = {:?}: {e}", preset.name))?;
        if vehicle.airframe.rotor_count() != A::ROTOR_COUNT {
            return Err(format!(
                "parameter `preset` = {:?} has {} rotors; the {} FMU drives {}",
                preset.name,
                vehicle.airframe.rotor_count(),
                A::CONTROLLER_IDENTIFIER,
                A::ROTOR_COUNT
            ));
        }
        let motors = trim::motors_for_rotors(&vehicle).map_err(|e| e.to_string())?;
        let controller: Box<dyn Controller + Send> = match self.settings.law.as_str() {
            "cascaded" => Box::new(
                CascadedController::new(&vehicle.airframe, self.settings.cascaded.clone())
                    .map_err(|e| e.to_string())?,
            ),
            "thesis" if A::SIX_MOTOR_LAW => Box::new(
                ThesisSixMotorController::new(&vehicle.airframe, ThesisSixMotorGains::thesis())
                    .map_err(|e| e.to_string())?,
            ),
            "thesis" => Box::new(
                ThesisQuadController::new(&vehicle.airframe, ThesisQuadGains::thesis())
                    .map_err(|e| e.to_string())?,
            ),
            other => {
                return Err(format!(
                    "parameter `law` = {other:?} is not a law: allowed \"cascaded\" or \"thesis\""
                ))
            }
        };
        Ok(FlightComputer::new(controller, motors, supply_v))
    }
}

pub struct ControllerModel<A: ControllerChoice> {
    preset: StrRef,
    parameters: BoundParameters<ControllerSettings>,
    /// The bindings again, for the settings a saved state carries.
    bindings: Vec<Binding<ControllerSettings>>,
    state_inputs: Vec<RealRef>,
    reference_inputs: Vec<RealRef>,
    supply_voltage: RealRef,
    voltages: Vec<RealRef>,
    speed_references: Vec<RealRef>,
    resource_dir: Option<std::path::PathBuf>,
    /// Supply filter, limits, law and voltages; `None` before initialisation.
    computer: Option<Computer>,
    /// What the controller was built from (the preset as TOML, the law, the cascaded limits,
    /// the supply filter's time constant):
    /// part of the serialised state, so that a state restores into a fresh instance.
    configuration: Option<Configuration>,
    /// Sample period used for the outputs at a communication point: the last step size
    /// (the default experiment's step before the first step).
    sample_period_s: f64,
    /// The filtered supply voltage before initialisation (then the computer's); part of the
    /// serialised state.
    idle_filtered_supply_v: f64,
    /// [`input_limit`] of each sampled input, in [`SAMPLE_INPUTS`] order.
    input_limits: [f64; SAMPLE_INPUTS],
    /// The last sample of [`ControllerModel::evaluate`], for `fmi2DoStep` to reuse.
    evaluated: Option<Evaluated>,
    /// Whether the present run of steps without an attitude (see [`unconnected_attitude`])
    /// has been reported: one warning per run, not one per step.
    attitude_hold_reported: bool,
    _airframe: PhantomData<A>,
}

/// The warning for inputs whose attitude quaternion is zero (norm below 1e-6), `None` for
/// any other inputs. Hosts that start every connection at 0.0 before values propagate (fmpy's
/// `simulate_ssp` steps every FMU once with all-zero inputs) send this before the plant's
/// first outputs arrive; the controller then holds (no sample: zero voltages and rotor speed
/// references, integrators and supply filter unchanged) instead of failing the run.
fn unconnected_attitude(inputs: &[f64; SAMPLE_INPUTS]) -> Option<String> {
    let q = &inputs[3..7];
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    (norm < 1e-6).then(|| {
        format!(
            "inputs qw, qx, qy, qz = ({}, {}, {}, {}) are not an attitude quaternion (norm ~ 0: not yet connected to the plant?): holding, outputs 0 V and 0 rad/s until an attitude arrives",
            q[0], q[1], q[2], q[3]
        )
    })
}

/// Number of inputs a sample reads: the measured state, then the references.
const SAMPLE_INPUTS: usize = STATE_INPUT_NAMES.len() + REFERENCE_INPUTS.len();

/// A sample taken by [`ControllerModel::evaluate`] (outputs at a communication point, state
/// then restored). The master evaluates the outputs after setting the inputs and then calls
/// `fmi2DoStep` with the same inputs; the step's sample is the same update from the same
/// state, so it is taken from here instead of computed twice (it was half the controller's
/// cost). Valid only while nothing it depends on has changed: the inputs, the sample period
/// and the filtered supply voltage are compared bit for bit, and everything that changes the
/// controller's state (a step, a restored FMU state, initialisation) drops it.
struct Evaluated {
    inputs: [u64; SAMPLE_INPUTS],
    period_bits: u64,
    filtered_supply_bits: u64,
    /// The controller's state after the sample ([`Controller::state`]; `set_state` restores it
    /// bit for bit).
    state_after: Vec<f64>,
    speeds: Vec<f64>,
    voltages: Vec<f64>,
}

impl Evaluated {
    fn matches(
        &self,
        inputs: &[f64; SAMPLE_INPUTS],
        period_s: f64,
        filtered_supply_v: f64,
    ) -> bool {
        self.period_bits == period_s.to_bits()
            && self.filtered_supply_bits == filtered_supply_v.to_bits()
            && self
                .inputs
                .iter()
                .zip(inputs)
                .all(|(bits, value)| *bits == value.to_bits())
    }
}

impl<A: ControllerChoice> ControllerModel<A> {
    /// The inputs a sample reads, in [`SAMPLE_INPUTS`] order.
    fn sample_inputs(&self, values: &Values) -> [f64; SAMPLE_INPUTS] {
        let mut inputs = [0.0; SAMPLE_INPUTS];
        for (input, handle) in inputs
            .iter_mut()
            .zip(self.state_inputs.iter().chain(&self.reference_inputs))
        {
            *input = values.real(*handle);
        }
        inputs
    }

    fn measured_state(inputs: &[f64; SAMPLE_INPUTS]) -> Result<RigidBodyState, String> {
        let v = &inputs[..STATE_INPUT_NAMES.len()];
        let quaternion = Quaternion::new(v[3], v[4], v[5], v[6]);
        if quaternion.norm() < 1e-6 {
            return Err(format!(
                "inputs qw, qx, qy, qz = ({}, {}, {}, {}) are not an attitude quaternion (norm ~ 0): connect them to the plant",
                v[3], v[4], v[5], v[6]
            ));
        }
        Ok(RigidBodyState::from_measured(
            Vector3::new(v[0], v[1], v[2]),
            quaternion,
            Vector3::new(v[7], v[8], v[9]),
            Vector3::new(v[10], v[11], v[12]),
        ))
    }

    fn reference(inputs: &[f64; SAMPLE_INPUTS]) -> Reference {
        let r = &inputs[STATE_INPUT_NAMES.len()..];
        Reference {
            x_m: r[0],
            y_m: r[1],
            z_m: r[2],
            roll_rad: r[3],
            pitch_rad: r[4],
            yaw_rad: r[5],
        }
    }

    /// One controller sample: rotor speed references and voltages for the given inputs.
    fn sample(
        &mut self,
        dt_s: f64,
        inputs: &[f64; SAMPLE_INPUTS],
    ) -> Result<(Vec<f64>, Vec<f64>), String> {
        if let Some(k) = inputs
            .iter()
            .zip(&self.input_limits)
            .position(|(value, limit)| value.abs() > *limit)
        {
            let (name, unit, limit) = sample_input_limits().nth(k).expect("one per input");
            return Err(format!(
                "input {name} = {:e} {unit} is outside [-{limit:e}, {limit:e}], the range the control law is defined on (connect the plant's measured state and a reference)",
                inputs[k]
            ));
        }
        let state = Self::measured_state(inputs)?;
        let reference = Self::reference(inputs);
        let computer = self
            .computer
            .as_mut()
            .ok_or("the controller is not initialised")?;
        Ok(computer.sample(dt_s, &state, &reference))
    }

    /// The outputs while holding: every motor off.
    fn write_hold(&self, values: &mut Values) {
        for handle in self.speed_references.iter().chain(&self.voltages) {
            values.set_real(*handle, 0.0);
        }
    }

    fn write(&self, values: &mut Values, speeds: &[f64], voltages: &[f64]) {
        for (handle, value) in self.speed_references.iter().zip(speeds) {
            values.set_real(*handle, *value);
        }
        for (handle, value) in self.voltages.iter().zip(voltages) {
            values.set_real(*handle, *value);
        }
    }

    /// Outputs at the present communication point, leaving the internal state untouched;
    /// the sample is kept for `fmi2DoStep` ([`Evaluated`]).
    fn evaluate(&mut self, values: &mut Values) -> Result<(), String> {
        self.evaluated = None;
        let inputs = self.sample_inputs(values);
        if unconnected_attitude(&inputs).is_some() {
            self.write_hold(values);
            return Ok(());
        }
        let period_s = self.sample_period_s;
        let saved = self
            .computer
            .as_ref()
            .ok_or("the controller is not initialised")?
            .controller
            .state();
        let result = self.sample(period_s, &inputs);
        let computer = self.computer.as_mut().expect("checked above");
        let state_after = computer.controller.state();
        computer.controller.set_state(&saved)?;
        let filtered_supply_bits = computer.filtered_supply_v.to_bits();
        let (speeds, voltages) = result?;
        self.write(values, &speeds, &voltages);
        self.evaluated = Some(Evaluated {
            inputs: inputs.map(f64::to_bits),
            period_bits: period_s.to_bits(),
            filtered_supply_bits,
            state_after,
            speeds,
            voltages,
        });
        Ok(())
    }

    /// The step's sample: the evaluated one when it was taken for the same inputs, period
    /// and supply voltage from the present state (then the controller moves to the state
    /// that sample left), otherwise a new one.
    fn step_sample(&mut self, h: f64, values: &Values) -> Result<(Vec<f64>, Vec<f64>), String> {
        let inputs = self.sample_inputs(values);
        // Either way the kept sample is used up: the step moves the controller on.
        let kept = self.evaluated.take();
        let computer = self
            .computer
            .as_mut()
            .ok_or("the controller is not initialised")?;
        if let Some(kept) = kept.filter(|e| e.matches(&inputs, h, computer.filtered_supply_v)) {
            computer.controller.set_state(&kept.state_after)?;
            return Ok((kept.speeds, kept.voltages));
        }
        self.sample(h, &inputs)
    }
}

impl<A: ControllerChoice> FmuModel for ControllerModel<A> {
    fn info() -> ModelInfo {
        crate::info::model_info(A::CONTROLLER_IDENTIFIER, format!(
            "Flight controller for the {} plant: the thesis's PD law (law = \"thesis\") or the cascaded position controller (law = \"cascaded\"), allocation through the airframe's E_B pseudo-inverse; outputs motor voltages and rotor speed references",
            A::MODEL_IDENTIFIER
        ), "Model events", 10.0)
    }

    fn variables() -> Result<Vec<Variable>, String> {
        let default = Preset::shipped(A::DEFAULT_PRESET).map_err(|e| e.to_string())?;
        let settings = ControllerSettings::start::<A>();
        let bindings = controller_bindings();
        let mut variables = vec![
            Variable::parameter("preset", 0.0)
                .start_str(A::DEFAULT_PRESET)
                .description("The controller's model of the vehicle (mass, inertia, rotors, motors): a preset name from resources/presets/ or a path"),
        ];
        variables.extend(
            bindings[..BINDINGS_BEFORE_INPUTS]
                .iter()
                .map(|b| b.variable(&settings)),
        );
        for (name, unit, description) in state_inputs().chain(REFERENCE_INPUTS) {
            let start = if name == "qw" { 1.0 } else { 0.0 };
            let limit = input_limit(unit);
            variables.push(
                Variable::input(name, start)
                    .unit(unit)
                    .range(-limit, limit)
                    .description(description),
            );
        }
        let max_voltage = default.motor.max_voltage_v;
        variables.push(
            Variable::input("supply_voltage", max_voltage)
                .unit("V")
                .min(0.0)
                .description("Battery voltage: its low-pass filtered value limits the rotor speeds the allocation may ask for"),
        );
        variables.extend(
            bindings[BINDINGS_BEFORE_INPUTS..]
                .iter()
                .map(|b| b.variable(&settings)),
        );
        let mut all_inputs: Vec<&str> = STATE_INPUT_NAMES.to_vec();
        all_inputs.extend(REFERENCE_INPUTS.iter().map(|i| i.0));
        all_inputs.push("supply_voltage");
        for i in 1..=A::ROTOR_COUNT {
            variables.push(
                Variable::output(format!("voltage_{i}"))
                    .unit("V")
                    .description(format!("Terminal voltage command for motor {i}"))
                    .depends_on(&all_inputs),
            );
        }
        for i in 1..=A::ROTOR_COUNT {
            variables.push(
                Variable::output(format!("rotor_speed_ref_{i}"))
                    .unit("rad/s")
                    .description(format!("Rotor speed reference for rotor {i}"))
                    .depends_on(&all_inputs),
            );
        }
        Ok(variables)
    }

    fn new(ctx: &InstantiateContext) -> Result<Self, String> {
        let reals = |names: Vec<String>| {
            names
                .iter()
                .map(|n| ctx.real(n))
                .collect::<Result<Vec<_>, _>>()
        };
        Ok(ControllerModel {
            preset: ctx.str("preset")?,
            parameters: BoundParameters::new(ctx, controller_bindings())?,
            bindings: controller_bindings(),
            state_inputs: reals(STATE_INPUT_NAMES.iter().map(|n| n.to_string()).collect())?,
            reference_inputs: reals(REFERENCE_INPUTS.iter().map(|f| f.0.to_string()).collect())?,
            supply_voltage: ctx.real("supply_voltage")?,
            voltages: reals(
                (1..=A::ROTOR_COUNT)
                    .map(|i| format!("voltage_{i}"))
                    .collect(),
            )?,
            speed_references: reals(
                (1..=A::ROTOR_COUNT)
                    .map(|i| format!("rotor_speed_ref_{i}"))
                    .collect(),
            )?,
            resource_dir: ctx.resource_dir.map(|p| p.to_path_buf()),
            computer: None,
            configuration: None,
            sample_period_s: 1e-3,
            idle_filtered_supply_v: 0.0,
            input_limits: {
                let mut limits = [0.0; SAMPLE_INPUTS];
                for (slot, (_, _, limit)) in limits.iter_mut().zip(sample_input_limits()) {
                    *slot = limit;
                }
                limits
            },
            evaluated: None,
            attitude_hold_reported: false,
            _airframe: PhantomData,
        })
    }

    /// The voltages are InitialUnknowns: in Initialization Mode they follow from the present
    /// parameters and inputs (so that the motor currents, and the battery's initial sag, are
    /// those of the commanded speeds, not of 0 V). Building the controller is idempotent
    /// before the first step, so this is the same as leaving Initialization Mode now.
    fn evaluate_initial(&mut self, values: &mut Values, log: &Logger) -> Result<(), String> {
        self.exit_initialization(values, log)
    }

    fn exit_initialization(&mut self, values: &mut Values, _log: &Logger) -> Result<(), String> {
        let name = values.str(self.preset).to_string();
        let mut preset = resources::load_preset(&name, self.resource_dir.as_deref())?;
        preset.body.aerodynamics_table = resources::resolve_aero_table(
            &preset.body.aerodynamics_table,
            self.resource_dir.as_deref(),
        );
        let configuration = Configuration {
            preset_toml: preset.to_toml_string(),
            aero_table: preset
                .aerodynamics_table()
                .map_err(|e| format!("parameter `preset` = {:?}: {e}", preset.name))?,
            settings: {
                let mut settings = ControllerSettings::start::<A>();
                self.parameters.apply(values, &mut settings)?;
                settings
            },
        };
        self.evaluated = None;
        self.computer = Some(configuration.build::<A>(values.real(self.supply_voltage))?);
        self.configuration = Some(configuration);
        self.evaluate(values)
    }

    fn evaluate_outputs(&mut self, values: &mut Values, _log: &Logger) -> Result<(), String> {
        self.evaluate(values)
    }

    fn do_step(&mut self, t: f64, h: f64, values: &mut Values, log: &Logger) -> StepOutcome {
        if let Some(warning) = unconnected_attitude(&self.sample_inputs(values)) {
            self.evaluated = None;
            self.write_hold(values);
            if !self.attitude_hold_reported {
                self.attitude_hold_reported = true;
                log.warning(format!("step from t = {t} s: {warning}"));
            }
            return StepOutcome::Ok;
        }
        self.attitude_hold_reported = false;
        match self.step_sample(h, values) {
            Ok((speeds, voltages)) => {
                self.sample_period_s = h;
                if let (Some(computer), Some(configuration)) =
                    (&mut self.computer, &self.configuration)
                {
                    computer.filter_supply(
                        values.real(self.supply_voltage),
                        h,
                        configuration.settings.supply_filter_time_constant_s,
                    );
                }
                self.write(values, &speeds, &voltages);
                StepOutcome::Ok
            }
            Err(message) => StepOutcome::Error(message),
        }
    }

    fn serialize_state(&self, out: &mut Vec<u8>) {
        let mut writer = StateWriter::new(out);
        writer.f64(self.sample_period_s);
        writer.f64(
            self.computer
                .as_ref()
                .map_or(self.idle_filtered_supply_v, |c| c.filtered_supply_v),
        );
        match (&self.computer, &self.configuration) {
            (Some(computer), Some(configuration)) => {
                writer.bool(true);
                writer.str(&configuration.preset_toml);
                resources::write_aero_table(&mut writer, &configuration.aero_table);
                writer.str(&config_to_toml(&self.bindings, &configuration.settings));
                writer.f64s(&computer.controller.state());
            }
            _ => writer.bool(false),
        }
    }

    fn deserialize_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut reader = StateReader::new(bytes);
        let period = reader.f64()?;
        let filtered_supply_v = reader.f64()?;
        let saved = if reader.bool()? {
            let configuration = Configuration {
                preset_toml: reader.string()?,
                aero_table: resources::read_aero_table(&mut reader)?,
                settings: {
                    let mut settings = ControllerSettings::start::<A>();
                    config_from_toml(
                        &self.bindings,
                        &reader.string()?,
                        "the saved controller configuration",
                        &mut settings,
                    )?;
                    settings
                },
            };
            Some((configuration, reader.f64s_vec()?))
        } else {
            None
        };
        reader.finish()?;
        // The controller's state is replaced (or rebuilt): an earlier evaluation is stale.
        self.evaluated = None;
        if !(period.is_finite() && period > 0.0) {
            return Err(format!(
                "the saved sample period {period} is not a positive number"
            ));
        }
        if !filtered_supply_v.is_finite() {
            return Err(format!(
                "the saved supply voltage {filtered_supply_v} is not finite"
            ));
        }
        self.idle_filtered_supply_v = filtered_supply_v;
        match saved {
            Some((configuration, state)) => {
                if self.configuration.as_ref() != Some(&configuration) || self.computer.is_none() {
                    self.computer = Some(configuration.build::<A>(filtered_supply_v)?);
                    self.configuration = Some(configuration);
                }
                let computer = self.computer.as_mut().expect("built above");
                computer.filtered_supply_v = filtered_supply_v;
                computer.controller.set_state(&state)?;
            }
            None => {
                self.computer = None;
                self.configuration = None;
            }
        }
        self.sample_period_s = period;
        Ok(())
    }

    /// The parameters read back the settings the restored controller was built from.
    fn check_restored(&self, values: &Values) -> Result<(), String> {
        match &self.configuration {
            Some(configuration) => self
                .parameters
                .check_restored(&configuration.settings, values),
            None => Ok(()),
        }
    }
}
