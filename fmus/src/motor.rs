//! `Motor` FMU: one DC motor with gearbox and propeller (thesis (2-47)-(2-66)).
//!
//! Inputs: commanded terminal voltage, the battery's supply voltage (the terminal voltage is
//! clamped to it) and the axial airspeed of the propeller. Outputs: rotor speed, current,
//! shaft torque, thrust, electrical power and the current drawn from the supply through the
//! driver (PWM duty times armature current, with the driver's losses). The rotor speed (and with `inductance > 0` the
//! current) is a state; with `inductance = 0` the current follows the voltage at once, so
//! `current` and `electrical_power` depend directly on the voltage inputs.

use crate::parameters::{effect_binding, effect_switch_binding, Binding, BoundParameters};
use crate::resources;
use fmi_export::{
    FmuModel, InstantiateContext, Logger, ModelInfo, RealRef, StateReader, StateWriter,
    StepOutcome, StrRef, Values, Variable,
};
use multirotor::aero::CoefficientTable;
use multirotor::motor::{DcMotor, MotorDriver, MotorState, PropellerLoad};
use multirotor::{trim, Preset, Vehicle};

/// Which preset a Motor FMU takes its start values from.
pub trait MotorChoice: Send + 'static {
    const MODEL_IDENTIFIER: &'static str;
    const DEFAULT_PRESET: &'static str;
}

/// The generic Motor FMU: syma-x5c's numbers as start values, any preset by `preset`.
pub struct GenericMotor;
impl MotorChoice for GenericMotor {
    const MODEL_IDENTIFIER: &'static str = "Motor";
    const DEFAULT_PRESET: &'static str = "syma-x5c";
}

/// A Motor FMU made for one vehicle: its start values are that preset's motor and rotor 1's
/// propeller, so that a host that writes every start value drives that vehicle's motor.
macro_rules! vehicle_motor {
    ($name:ident, $identifier:literal, $preset:literal) => {
        #[doc = concat!("The motor of preset `", $preset, "` (`", $identifier, "`).")]
        pub struct $name;
        impl MotorChoice for $name {
            const MODEL_IDENTIFIER: &'static str = $identifier;
            const DEFAULT_PRESET: &'static str = $preset;
        }
    };
}

vehicle_motor!(
    Crazyflie21BrushedMotor,
    "Motor_crazyflie21_brushed",
    "crazyflie21-brushed"
);
vehicle_motor!(SymaX5cMotor, "Motor_syma_x5c", "syma-x5c");
vehicle_motor!(SixMotorMotor, "Motor_six_motor", "six-motor");

/// What a Motor FMU is configured from: a preset and the rotor (0-based) whose motor it is.
/// The host's motor parameters are written into the preset's `[motor]`, its propeller
/// parameters into that rotor's `[[rotor]]` overrides and the advance-ratio curve into
/// `[effects.advance_ratio]`, so the configuration is saved as preset TOML, as the plant's.
#[derive(Clone)]
pub struct RotorPreset {
    pub preset: Preset,
    pub index: usize,
}

macro_rules! motor_field {
    ($name:expr, $unit:expr, $description:expr, $field:ident) => {
        Binding::real(
            $name,
            $unit,
            $description,
            |c: &RotorPreset| c.preset.motor.$field,
            |c: &mut RotorPreset, v| c.preset.motor.$field = v,
        )
        .non_negative()
        .at(concat!("motor.", stringify!($field)))
    };
}

macro_rules! propeller_field {
    ($name:expr, $unit:expr, $description:expr, $field:ident) => {
        Binding::real(
            $name,
            $unit,
            $description,
            |c: &RotorPreset| {
                c.preset.rotors[c.index]
                    .$field
                    .unwrap_or(c.preset.propeller.$field)
            },
            |c: &mut RotorPreset, v| c.preset.rotors[c.index].$field = Some(v),
        )
        .non_negative()
    };
}

fn rotor_effects(c: &RotorPreset) -> &multirotor::effects::Effects {
    &c.preset.effects
}

fn rotor_effects_mut(c: &mut RotorPreset) -> &mut multirotor::effects::Effects {
    &mut c.preset.effects
}

/// The motor's parameters before `rotor` in the modelDescription.
const MOTOR_FIELD_COUNT: usize = 12;

/// The Motor FMU's bound parameters, in declaration order: [`MOTOR_FIELD_COUNT`] of the motor,
/// then (after `rotor`) the propeller of the selected rotor and the advance-ratio curve.
fn motor_bindings() -> Vec<Binding<RotorPreset>> {
    vec![
        motor_field!("resistance", "Ohm", "R: armature resistance", resistance_ohm),
        motor_field!(
            "inductance",
            "H",
            "L: armature inductance (0: current algebraic, the thesis's model)",
            inductance_h
        ),
        motor_field!(
            "back_emf_constant",
            "V.s/rad",
            "K_E: back-EMF constant",
            back_emf_constant_v_s_rad
        ),
        motor_field!(
            "torque_constant",
            "N.m/A",
            "K_M: torque constant",
            torque_constant_n_m_a
        ),
        motor_field!(
            "motor_inertia",
            "kg.m2",
            "J_M: motor rotor inertia",
            motor_inertia_kg_m2
        ),
        motor_field!(
            "gear_ratio",
            "1",
            "N = motor speed / propeller speed",
            gear_ratio
        ),
        motor_field!(
            "gearbox_efficiency",
            "1",
            "eta: gearbox efficiency (0, 1]",
            gearbox_efficiency
        ),
        motor_field!(
            "max_voltage",
            "V",
            "Largest terminal voltage the driver applies",
            max_voltage_v
        ),
        motor_field!(
            "driver_efficiency",
            "1",
            "eta_d: efficiency of the driver's power stage (0, 1]: the supply delivers v i / eta_d driving, eta_d v i braking",
            driver_efficiency
        ),
        motor_field!(
            "driver_quiescent_current",
            "A",
            "I_q: current the driver draws from the supply whatever the motor does",
            driver_quiescent_current_a
        ),
        motor_field!(
            "no_load_current",
            "A",
            "I_0: no-load current, the Coulomb friction torque K_M I_0 on the motor shaft (below the stall current max_voltage / resistance)",
            no_load_current_a
        ),
        motor_field!(
            "viscous_friction",
            "N.m.s/rad",
            "c_v: viscous friction torque c_v w_M on the motor shaft",
            viscous_friction_n_m_s_rad
        ),
        propeller_field!(
            "thrust_coefficient",
            "N.s2/rad2",
            "b: thrust = b W^2 (static)",
            thrust_coefficient_n_s2
        ),
        propeller_field!(
            "drag_torque_coefficient",
            "N.m.s2/rad2",
            "d: propeller torque = d W^2",
            drag_torque_coefficient_n_m_s2
        ),
        propeller_field!(
            "propeller_inertia",
            "kg.m2",
            "J_P: propeller inertia",
            rotor_inertia_kg_m2
        ),
        propeller_field!(
            "propeller_diameter",
            "m",
            "Propeller diameter (advance ratio)",
            diameter_m
        ),
        effect_switch_binding("advance_ratio", rotor_effects, rotor_effects_mut),
        effect_binding("advance_ratio_ct_linear", rotor_effects, rotor_effects_mut),
        effect_binding("advance_ratio_ct_quadratic", rotor_effects, rotor_effects_mut),
    ]
}

/// The motor of rotor `config.index` of `config.preset`: the preset's motor with that rotor's
/// propeller (its `[[rotor]]` overrides applied), as `trim::motor_for_rotor` builds it.
fn motor_of(config: &RotorPreset) -> Result<DcMotor, multirotor::ModelError> {
    let preset = &config.preset;
    let rotor = &preset.rotors[config.index];
    let defaults = &preset.propeller;
    let curve = preset.effects.advance_ratio;
    DcMotor::new(
        preset.motor.clone(),
        PropellerLoad {
            thrust_coefficient_n_s2: rotor
                .thrust_coefficient_n_s2
                .unwrap_or(defaults.thrust_coefficient_n_s2),
            drag_torque_coefficient_n_m_s2: rotor
                .drag_torque_coefficient_n_m_s2
                .unwrap_or(defaults.drag_torque_coefficient_n_m_s2),
            propeller_inertia_kg_m2: rotor
                .rotor_inertia_kg_m2
                .unwrap_or(defaults.rotor_inertia_kg_m2),
            diameter_m: rotor.diameter_m.unwrap_or(defaults.diameter_m),
            advance_ratio: curve.enabled.then_some(curve),
        },
    )
}

/// The vehicle a preset describes, for its rotors and its hover trim. The body's aerodynamic
/// table acts on neither (the trim is at rest in still air), so the shipped default stands
/// in for it and a preset naming a table file needs no file here.
fn vehicle_of(preset: &Preset) -> Result<Vehicle, String> {
    let table = CoefficientTable::from_name("default-box").map_err(|e| e.to_string())?;
    preset
        .build_with_aerodynamics_table(table)
        .map_err(|e| format!("parameter `preset` = {:?}: {e}", preset.name))
}

/// The steady terminal voltage of `motor` at the hover speed of rotor `index` in the
/// vehicle's hover trim (V); 0 for a rotor that does not turn at hover (a pusher) and for a
/// vehicle that cannot hover.
pub fn hover_voltage_v(vehicle: &Vehicle, index: usize, motor: &DcMotor) -> f64 {
    match trim::hover(vehicle) {
        Ok(trim) if trim.rotor_speeds_rad_s[index] > 0.0 => {
            motor.steady_voltage(trim.rotor_speeds_rad_s[index])
        }
        _ => 0.0,
    }
}

/// The generic Motor FMU.
pub type Motor = MotorModel<GenericMotor>;

pub struct MotorModel<V: MotorChoice> {
    preset: StrRef,
    driver: StrRef,
    rotor: fmi_export::IntRef,
    parameters: BoundParameters<RotorPreset>,
    rotor_speed_start: RealRef,
    hover_voltage: RealRef,
    voltage: RealRef,
    supply_voltage: RealRef,
    axial_airspeed: RealRef,
    outputs: [RealRef; 6],
    resource_dir: Option<std::path::PathBuf>,
    /// The configuration the motor was built from (present after initialisation).
    config: Option<RotorPreset>,
    motor: Option<DcMotor>,
    state: MotorState,
    /// The commanded voltage of the last step was clamped (a warning is logged once per
    /// episode, as the plant does for rotor speeds). Not part of the FMU state: it only
    /// decides whether a warning is repeated.
    clamping: bool,
    _choice: std::marker::PhantomData<V>,
}

impl<V: MotorChoice> MotorModel<V> {
    fn configure(
        &self,
        values: &mut Values,
        log: &Logger,
    ) -> Result<(RotorPreset, DcMotor), String> {
        let name = values.str(self.preset).to_string();
        let preset = resources::load_preset(&name, self.resource_dir.as_deref())?;
        let vehicle = vehicle_of(&preset)?;
        let rotors = vehicle.airframe.rotor_count();
        let rotor = values.int(self.rotor);
        if !(1..=rotors as i64).contains(&i64::from(rotor)) {
            return Err(format!(
                "parameter `rotor` = {rotor} is out of range: allowed 1..={rotors} (the rotors of preset {name:?})"
            ));
        }
        let index = rotor as usize - 1;
        trim::motor_for_rotor(&vehicle, index)
            .map_err(|e| format!("parameter `preset` = {name:?}, rotor {rotor}: {e}"))?;
        let mut config = RotorPreset { preset, index };
        if config.preset.name != V::DEFAULT_PRESET {
            self.parameters.default_echoes(values, &config).warn(
                log,
                V::DEFAULT_PRESET,
                &config.preset.name,
                Some("Motor"),
            );
        }
        if values.was_set_str(self.driver) {
            config.preset.motor.driver = MotorDriver::from_name(values.str(self.driver))
                .map_err(|e| format!("parameter `driver`: {e}"))?;
        } else {
            values.set_str(self.driver, config.preset.motor.driver.name());
        }
        self.parameters.apply(values, &mut config)?;
        self.parameters.report(&config, values);
        let motor = motor_of(&config)
            .map_err(|e| format!("{e} (preset {name:?} with the parameters set by the host)"))?;
        // The trim is the preset's vehicle's: the hover speed the plant flies at.
        values.set_real(self.hover_voltage, hover_voltage_v(&vehicle, index, &motor));
        Ok((config, motor))
    }

    fn write_outputs(&self, values: &mut Values) {
        let Some(motor) = &self.motor else { return };
        let out = motor.outputs(
            &self.state,
            values.real(self.voltage),
            values.real(self.supply_voltage),
            values.real(self.axial_airspeed),
        );
        for (handle, value) in self.outputs.iter().zip([
            out.rotor_speed_rad_s,
            out.current_a,
            out.shaft_torque_n_m,
            out.thrust_n,
            out.electrical_power_w,
            out.supply_current_a,
        ]) {
            values.set_real(*handle, value);
        }
    }
}

impl<V: MotorChoice> FmuModel for MotorModel<V> {
    fn info() -> ModelInfo {
        crate::info::model_info(V::MODEL_IDENTIFIER, "DC motor with gearbox and propeller (thesis 2-47..2-66): voltage in; rotor speed, current, shaft torque, thrust and electrical power out; optional inductance; terminal voltage clamped to the supply", "Model events: clamped voltage", 1.0)
    }

    fn variables() -> Result<Vec<Variable>, String> {
        let default = Preset::shipped(V::DEFAULT_PRESET).map_err(|e| e.to_string())?;
        vehicle_of(&default)?;
        let mut variables = vec![Variable::parameter("preset", 0.0)
            .start_str(V::DEFAULT_PRESET)
            .description("Preset whose motor and propeller give the defaults (a name from resources/presets/ or a path)"),
            Variable::parameter("driver", 0.0)
                .start_str(default.motor.driver.name())
                .description("Motor driver: \"diode\" (low-side switch and freewheeling diode: the current never reverses, a faster propeller coasts down) or \"synchronous\" (half bridge, complementary PWM: the current may reverse, braking the propeller and charging the battery); the preset's value unless set"),
        ];
        let default_config = RotorPreset {
            preset: default.clone(),
            index: 0,
        };
        let bindings = motor_bindings();
        let (motor, propeller) = bindings.split_at(MOTOR_FIELD_COUNT);
        variables.extend(motor.iter().map(|b| b.variable(&default_config)));
        variables.push(
            Variable::parameter("rotor", 0.0)
                .start_int(1)
                .min(1.0)
                .description("Which rotor of the preset this motor drives (1 = the first [[rotor]]): the propeller parameters default to that rotor's, with its own overrides"),
        );
        variables.extend(propeller.iter().map(|b| b.variable(&default_config)));
        variables.push(
            Variable::parameter("rotor_speed_start", 0.0)
                .unit("rad/s")
                .min(0.0)
                .description("Initial propeller speed"),
        );
        let max_voltage = default.motor.max_voltage_v;
        variables.push(
            Variable::input("voltage", 0.0)
                .unit("V")
                .range(0.0, max_voltage)
                .description(
                    "Commanded terminal voltage (clamped to [0, min(supply_voltage, max_voltage)])",
                ),
        );
        variables.push(
            Variable::input("supply_voltage", max_voltage)
                .unit("V")
                .min(0.0)
                .description("Battery terminal voltage available to the driver"),
        );
        variables.push(
            Variable::input("axial_airspeed", 0.0)
                .unit("m/s")
                .description("Airspeed along the thrust axis into the propeller (advance ratio)"),
        );
        let electrical = ["voltage", "supply_voltage"];
        let none: [&str; 0] = [];
        variables.push(
            Variable::output("rotor_speed")
                .unit("rad/s")
                .description("Propeller speed")
                .depends_on(&none),
        );
        variables.push(
            Variable::output("current")
                .unit("A")
                .description("Armature current (negative while a synchronous driver brakes)")
                .depends_on(&electrical),
        );
        variables.push(
            Variable::output("shaft_torque")
                .unit("N.m")
                .description("Torque the gearbox delivers to the propeller shaft: eta N (K_M i - T_f) driving, N (K_M i - T_f) / eta braking, T_f the no-load friction on the motor shaft")
                .depends_on(&electrical),
        );
        variables.push(Variable::output("thrust").unit("N").description("Propeller thrust b W^2 (times CT(J)/CT(0) when the advance-ratio effect is on)").depends_on(&["axial_airspeed"]));
        variables.push(
            Variable::output("electrical_power")
                .unit("W")
                .description("Terminal voltage times current")
                .depends_on(&electrical),
        );
        variables.push(
            Variable::output("supply_current")
                .unit("A")
                .description("Current the driver draws from supply_voltage: (v i / eta_d + supply_voltage I_q) / supply_voltage with the PWM duty v / supply_voltage (eta_d v i while braking returns power: negative when it exceeds the quiescent draw)")
                .depends_on(&electrical),
        );
        variables.push(
            Variable::calculated_parameter("hover_voltage")
                .unit("V")
                .description("Steady terminal voltage of this motor at its rotor's hover speed (the preset's hover trim: level, at rest, in still air); 0 for a rotor that does not turn at hover or a preset that cannot hover"),
        );
        Ok(variables)
    }

    fn new(ctx: &InstantiateContext) -> Result<Self, String> {
        Ok(MotorModel {
            preset: ctx.str("preset")?,
            driver: ctx.str("driver")?,
            rotor: ctx.int("rotor")?,
            parameters: BoundParameters::new(ctx, motor_bindings())?,
            rotor_speed_start: ctx.real("rotor_speed_start")?,
            hover_voltage: ctx.real("hover_voltage")?,
            voltage: ctx.real("voltage")?,
            supply_voltage: ctx.real("supply_voltage")?,
            axial_airspeed: ctx.real("axial_airspeed")?,
            outputs: [
                ctx.real("rotor_speed")?,
                ctx.real("current")?,
                ctx.real("shaft_torque")?,
                ctx.real("thrust")?,
                ctx.real("electrical_power")?,
                ctx.real("supply_current")?,
            ],
            resource_dir: ctx.resource_dir.map(|p| p.to_path_buf()),
            config: None,
            motor: None,
            state: MotorState::default(),
            clamping: false,
            _choice: std::marker::PhantomData,
        })
    }

    /// Outputs are InitialUnknowns: in Initialization Mode they are the initial values that
    /// the present parameters give (a master reads them before fmi2ExitInitializationMode and
    /// passes them on, e.g. the attitude quaternion to a controller). Setting up is
    /// idempotent, so this is the same as leaving Initialization Mode now.
    fn evaluate_initial(&mut self, values: &mut Values, log: &Logger) -> Result<(), String> {
        self.exit_initialization(values, log)
    }

    fn exit_initialization(&mut self, values: &mut Values, log: &Logger) -> Result<(), String> {
        let (config, motor) = self.configure(values, log)?;
        let start = values.real(self.rotor_speed_start);
        if !(start.is_finite() && start >= 0.0) {
            return Err(format!(
                "parameter `rotor_speed_start` = {start} is out of range: allowed >= 0"
            ));
        }
        let voltage =
            motor.terminal_voltage(values.real(self.voltage), values.real(self.supply_voltage));
        self.state = MotorState {
            rotor_speed_rad_s: start,
            current_a: if motor.parameters.inductance_h > 0.0 {
                0.0
            } else {
                motor.algebraic_current(voltage, start)
            },
        };
        self.motor = Some(motor);
        self.config = Some(config);
        self.write_outputs(values);
        Ok(())
    }

    fn evaluate_outputs(&mut self, values: &mut Values, _log: &Logger) -> Result<(), String> {
        self.write_outputs(values);
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, values: &mut Values, log: &Logger) -> StepOutcome {
        let Some(motor) = &self.motor else {
            return StepOutcome::Error("doStep before initialisation".into());
        };
        let commanded = values.real(self.voltage);
        let supply = values.real(self.supply_voltage);
        let applied = motor.terminal_voltage(commanded, supply);
        match (applied != commanded, self.clamping) {
            (true, false) => {
                log.warning(format_args!(
                    "voltage input = {commanded} V is outside [0, min(supply_voltage = {supply} V, max_voltage = {} V)]: clamped to {applied} V (further clamping in this episode is not reported)",
                    motor.parameters.max_voltage_v
                ));
                self.clamping = true;
            }
            (false, true) => self.clamping = false,
            _ => {}
        }
        let before = self.state;
        let max_step = motor.max_rk4_step_s();
        if let Some(why) = crate::too_many_substeps(h, max_step) {
            return StepOutcome::Discard(why);
        }
        let substeps = multirotor::dynamics::substep_count(h, max_step);
        motor.step(
            &mut self.state,
            values.real(self.voltage),
            values.real(self.supply_voltage),
            h,
            substeps,
        );
        if !(self.state.rotor_speed_rad_s.is_finite() && self.state.current_a.is_finite()) {
            self.state = before;
            return StepOutcome::Discard(format!("the motor state became non-finite in a step of {h} s; the state before the step is kept"));
        }
        self.write_outputs(values);
        StepOutcome::Ok
    }

    fn serialize_state(&self, out: &mut Vec<u8>) {
        let mut writer = StateWriter::new(out);
        // The configuration travels with the state, so that it restores into a fresh
        // instance of another process.
        writer.bool(self.config.is_some());
        if let Some(config) = &self.config {
            writer.str(&config.preset.to_toml_string());
            writer.u64(config.index as u64);
        }
        writer.f64s(&[self.state.rotor_speed_rad_s, self.state.current_a]);
    }

    fn deserialize_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut reader = StateReader::new(bytes);
        let restored = if reader.bool()? {
            let preset = Preset::from_toml_str(&reader.string()?, "serialized FMU state")
                .map_err(|e| e.to_string())?;
            let index = reader.u64()?;
            if index >= preset.rotors.len() as u64 {
                return Err(format!(
                    "the saved rotor index {index} is not one of the saved preset's {} rotors",
                    preset.rotors.len()
                ));
            }
            let config = RotorPreset {
                preset,
                index: index as usize,
            };
            let motor = motor_of(&config)
                .map_err(|e| format!("the saved motor configuration is invalid: {e}"))?;
            Some((config, motor))
        } else {
            None
        };
        let mut a = [0.0; 2];
        reader.f64s_into(&mut a)?;
        reader.finish()?;
        if !a.iter().all(|x| x.is_finite()) {
            return Err("the saved motor state is not finite".into());
        }
        (self.config, self.motor) = match restored {
            Some((config, motor)) => (Some(config), Some(motor)),
            None => (None, None),
        };
        self.state = MotorState {
            rotor_speed_rad_s: a[0],
            current_a: a[1],
        };
        Ok(())
    }
}
