//! DC motor with gearbox and propeller, thesis equations (2-47)-(2-66).
//!
//! Electrical side: `v = R i + L di/dt + K_E w_M` with `w_M = N w_P` (gear ratio N).
//! Mechanical side, seen at the propeller shaft:
//! `(J_P + eta N^2 J_M) w_P' = eta N K_M i - Q(w_P)` with the propeller torque `Q = d w_P^2`
//! ([`crate::airframe::propeller_torque_n_m`], the plant's reaction torque too).
//! With `L = 0` the current is algebraic, `i = (v - K_E N w_P)/R`, and the speed equation is
//! exactly (2-64): `(J_P + eta N^2 J_M) w_P' = -(K_M K_E / R) eta N^2 w_P + (K_M / R) eta N v - d w_P^2`.
//! With `L > 0` the current is a second state.
//!
//! The terminal voltage is the commanded voltage clamped to `[0, supply]` (a motor driver
//! cannot give more than the battery has, nor reverse the motor).
//!
//! **Driver** ([`MotorDriver`], preset key `motor.driver`). Both drivers apply the same
//! voltage `v >= 0`; they differ in whether the current may reverse:
//! - `"diode"`: a low-side switch with a freewheeling diode (toy quadrotors, the Crazyflie
//!   2.1 brushed). The current never flows back into the battery: when the back-EMF exceeds
//!   the applied voltage the current is 0 and the propeller coasts down under its own drag.
//! - `"synchronous"`: a half bridge with complementary PWM (synchronous rectification; brushless
//!   ESCs with "damped light"/active braking, or a brushed motor on a half bridge). The
//!   current follows `(v - K_E N w)/R` in both directions, so a propeller faster than the
//!   commanded voltage holds is braked and the braking power goes back into the battery
//!   (negative current: the battery charges). This is exactly the thesis's (2-64), which has
//!   no diode.
//!
//! In steady state the current is positive (it balances the propeller's drag torque), so both
//! drivers give the same steady speed, current and power; they differ only while the
//! propeller decelerates.
//!
//! **What the battery pays.** The driver switches the supply onto the motor with the duty
//! `D = v / V_supply` (PWM), so the mean supply current is `D i` for a lossless driver, not the
//! armature current `i`. With the driver's efficiency `eta_d` (conduction and switching
//! losses, taken in the direction the power flows) and its quiescent current `I_q` (gate
//! drive, logic), the supply delivers
//! `P_supply = v i / eta_d + V_supply I_q` while the motor draws power (`v i >= 0`) and
//! `P_supply = eta_d v i + V_supply I_q` while a synchronous driver brakes (`v i < 0`: the
//! supply current is negative once the returned power exceeds the quiescent draw), and the
//! supply current is `P_supply / V_supply` ([`DcMotor::supply_current`]).
//!
//! **Gearbox losses in both directions.** Driving (`i w > 0`) the shaft gets `eta N K_M i`;
//! braking (`i w < 0`) the power flows from the propeller to the motor and the gearbox loses
//! on that side too: the shaft torque is `N K_M i / eta`. Either way the gearbox dissipates
//! `|N K_M i w| (1 - eta)` or `|N K_M i w| (1/eta - 1)` and never creates energy.
//!
//! **No-load losses** (preset keys `motor.no_load_current_a`, `motor.viscous_friction_n_m_s_rad`).
//! Bearing and brush friction, eddy currents and hysteresis load the motor's own shaft with
//! `T_f(w_M) = K_M I_0 sat(w_M / w_s) + c_v w_M` ([`DcMotor::friction_torque`]): the Coulomb
//! part is the classical DC-motor no-load current `I_0` (the current an unloaded motor draws
//! at any speed when `c_v = 0`; makers quote it at the no-load speed), the viscous part `c_v`
//! (N m s/rad, on the motor shaft) lets the no-load current grow with speed,
//! `I_nl = I_0 + c_v w_M / K_M`. The Coulomb torque changes sign with the speed; it is a
//! straight line through zero below `w_s` = [`FRICTION_REGULARISATION_SPEED_RAD_S`] on the
//! motor shaft (a stopped motor stays stopped instead of chattering, and the equation stays
//! smooth enough for RK4). Friction acts before the gearbox: the gearbox carries
//! `N (K_M i - T_f)`, with its losses in the direction that torque's power flows. With both
//! zero (the default) the model is exactly (2-64).

use crate::error::{require_non_negative, require_positive, ModelError};
use serde::{Deserialize, Serialize};

/// How the motor driver (ESC) lets the current flow; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotorDriver {
    /// Low-side switch and freewheeling diode: current `>= 0`, no braking.
    #[default]
    Diode,
    /// Half bridge with complementary PWM: the current may reverse (regenerative braking).
    Synchronous,
}

impl MotorDriver {
    /// The preset / FMU spelling.
    pub fn name(self) -> &'static str {
        match self {
            MotorDriver::Diode => "diode",
            MotorDriver::Synchronous => "synchronous",
        }
    }

    /// Parses the preset / FMU spelling; the error names the allowed values.
    pub fn from_name(name: &str) -> Result<MotorDriver, ModelError> {
        match name {
            "diode" => Ok(MotorDriver::Diode),
            "synchronous" => Ok(MotorDriver::Synchronous),
            other => Err(ModelError::invalid(
                "motor.driver",
                format!("{other:?} is not a driver: allowed \"diode\" or \"synchronous\""),
            )),
        }
    }
}

/// Parameters of one motor + gearbox + propeller drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorParameters {
    /// R: armature resistance (Ohm).
    pub resistance_ohm: f64,
    /// L: armature inductance (H); 0 makes the current algebraic (the thesis's model).
    #[serde(default)]
    pub inductance_h: f64,
    /// K_E: back-EMF constant (V s/rad).
    pub back_emf_constant_v_s_rad: f64,
    /// K_M: torque constant (N m/A); equals K_E in SI for an ideal machine.
    pub torque_constant_n_m_a: f64,
    /// J_M: rotor inertia of the motor itself (kg m^2).
    pub motor_inertia_kg_m2: f64,
    /// N = w_M / w_P (1 for a direct drive).
    pub gear_ratio: f64,
    /// eta: gearbox efficiency (0, 1].
    pub gearbox_efficiency: f64,
    /// Largest terminal voltage the driver can apply (V), normally the full battery voltage.
    pub max_voltage_v: f64,
    /// Whether the driver can brake (current < 0); `"diode"` when a preset does not say.
    #[serde(default)]
    pub driver: MotorDriver,
    /// eta_d: efficiency of the driver's power stage (0, 1]; 1 (lossless) when a preset does
    /// not say.
    #[serde(default = "lossless")]
    pub driver_efficiency: f64,
    /// I_q: current the driver draws from the supply whatever the motor does (A); 0 when a
    /// preset does not say.
    #[serde(default)]
    pub driver_quiescent_current_a: f64,
    /// I_0: no-load current (A), the Coulomb friction torque `K_M I_0` on the motor shaft;
    /// 0 (no friction) when a preset does not say.
    #[serde(default)]
    pub no_load_current_a: f64,
    /// c_v: viscous friction on the motor shaft (N m s/rad), torque `c_v w_M`; 0 when a preset
    /// does not say.
    #[serde(default)]
    pub viscous_friction_n_m_s_rad: f64,
}

/// Motor-shaft speed (rad/s) below which the Coulomb friction torque is a straight line
/// through zero instead of a step (about 95 rpm, far below any flight speed).
pub const FRICTION_REGULARISATION_SPEED_RAD_S: f64 = 10.0;

fn lossless() -> f64 {
    1.0
}

impl MotorParameters {
    pub fn validate(&self) -> Result<(), ModelError> {
        require_positive("motor.resistance_ohm", self.resistance_ohm)?;
        require_non_negative("motor.inductance_h", self.inductance_h)?;
        require_positive(
            "motor.back_emf_constant_v_s_rad",
            self.back_emf_constant_v_s_rad,
        )?;
        require_positive("motor.torque_constant_n_m_a", self.torque_constant_n_m_a)?;
        require_non_negative("motor.motor_inertia_kg_m2", self.motor_inertia_kg_m2)?;
        require_positive("motor.gear_ratio", self.gear_ratio)?;
        crate::error::require_in_range(
            "motor.gearbox_efficiency",
            self.gearbox_efficiency,
            1e-6,
            1.0,
        )?;
        require_positive("motor.max_voltage_v", self.max_voltage_v)?;
        crate::error::require_in_range(
            "motor.driver_efficiency",
            self.driver_efficiency,
            1e-6,
            1.0,
        )?;
        require_non_negative(
            "motor.driver_quiescent_current_a",
            self.driver_quiescent_current_a,
        )?;
        // The Coulomb friction must leave the motor able to start at its largest voltage:
        // the stall current `max_voltage / R` has to exceed the no-load current.
        let stall_current = self.max_voltage_v / self.resistance_ohm;
        if !(self.no_load_current_a.is_finite()
            && self.no_load_current_a >= 0.0
            && self.no_load_current_a < stall_current)
        {
            return Err(ModelError::out_of_range(
                "motor.no_load_current_a",
                self.no_load_current_a,
                format!(
                    ">= 0 and below the stall current max_voltage_v / resistance_ohm = {stall_current} A (the motor could not start)"
                ),
            ));
        }
        require_non_negative(
            "motor.viscous_friction_n_m_s_rad",
            self.viscous_friction_n_m_s_rad,
        )?;
        Ok(())
    }
}

/// The propeller the motor drives (from the airframe's rotor data).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PropellerLoad {
    /// b (N s^2).
    pub thrust_coefficient_n_s2: f64,
    /// d (N m s^2).
    pub drag_torque_coefficient_n_m_s2: f64,
    /// J_P: propeller (and hub) inertia (kg m^2).
    pub propeller_inertia_kg_m2: f64,
    pub diameter_m: f64,
    /// CT(J)/CT(0) when enabled ([`crate::effects::AdvanceRatio::thrust_ratio`], the
    /// plant's curve; its `enabled` is not read here).
    pub advance_ratio: Option<crate::effects::AdvanceRatio>,
}

/// State of one drive: propeller speed and (with inductance) current.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorState {
    pub rotor_speed_rad_s: f64,
    /// Only a state when `L > 0`; otherwise the last algebraic value.
    pub current_a: f64,
}

/// Everything a drive reports at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorOutputs {
    pub rotor_speed_rad_s: f64,
    /// Armature current (A).
    pub current_a: f64,
    /// Current drawn from the supply through the driver (A), [`DcMotor::supply_current`].
    pub supply_current_a: f64,
    /// Torque the gearbox delivers to the propeller shaft (N m), [`DcMotor::shaft_torque`].
    pub shaft_torque_n_m: f64,
    pub thrust_n: f64,
    /// `v i` at the motor terminals (W).
    pub electrical_power_w: f64,
    /// The voltage actually applied after clamping (V).
    pub terminal_voltage_v: f64,
}

/// Where the terminal power of a motor goes (W). With `K_M = K_E` (an ideal machine, the
/// shipped presets) `electrical = copper + friction + gearbox + shaft` holds exactly; the
/// shaft power is what the propeller receives (negative while it drives the motor).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PowerBalance {
    /// `v i` at the terminals.
    pub electrical_w: f64,
    /// `R i^2` in the winding.
    pub copper_w: f64,
    /// `T_f w_M`: the no-load losses.
    pub friction_w: f64,
    /// Lost in the gearbox (never negative).
    pub gearbox_w: f64,
    /// Delivered to the propeller shaft.
    pub shaft_w: f64,
}

/// The parameter products [`DcMotor::derivative`] needs, formed once per step instead of
/// once per evaluation. Each is the leading product of the expression it appears in
/// (`N K_M i` is `(N K_M) i`, `K_E N w` is `(K_E N) w`), so the derivative rounds exactly as
/// the formulas of [`DcMotor::algebraic_current`], [`DcMotor::friction_torque`],
/// [`DcMotor::shaft_torque`] and [`DcMotor::load_torque`] written out.
#[derive(Debug, Clone, Copy)]
struct DerivativeTerms {
    inductance_h: f64,
    resistance_ohm: f64,
    gear_ratio: f64,
    gearbox_efficiency: f64,
    viscous_friction_n_m_s_rad: f64,
    drag_torque_coefficient_n_m_s2: f64,
    diode: bool,
    /// `K_E N`.
    back_emf_at_rotor_v_s_rad: f64,
    /// `N K_M`.
    torque_at_rotor_n_m_a: f64,
    /// `K_M I_0`.
    coulomb_friction_n_m: f64,
    /// `1 / J`, [`DcMotor::equivalent_inertia_kg_m2`]: a product per stage where a division
    /// would be the stage's longest dependency (the quotient differs by at most an ulp).
    per_inertia_kg_m2: f64,
    /// `1 / L` (0 without inductance, where it is not used).
    per_inductance_h: f64,
    /// `1 / R`.
    per_resistance_ohm: f64,
}

impl DerivativeTerms {
    #[inline]
    fn new(motor: &DcMotor) -> Self {
        let p = &motor.parameters;
        DerivativeTerms {
            inductance_h: p.inductance_h,
            resistance_ohm: p.resistance_ohm,
            gear_ratio: p.gear_ratio,
            gearbox_efficiency: p.gearbox_efficiency,
            viscous_friction_n_m_s_rad: p.viscous_friction_n_m_s_rad,
            drag_torque_coefficient_n_m_s2: motor.load.drag_torque_coefficient_n_m_s2,
            diode: p.driver == MotorDriver::Diode,
            back_emf_at_rotor_v_s_rad: p.back_emf_constant_v_s_rad * p.gear_ratio,
            torque_at_rotor_n_m_a: p.gear_ratio * p.torque_constant_n_m_a,
            coulomb_friction_n_m: p.torque_constant_n_m_a * p.no_load_current_a,
            per_inertia_kg_m2: 1.0 / motor.equivalent_inertia_kg_m2(),
            per_inductance_h: if p.inductance_h > 0.0 {
                1.0 / p.inductance_h
            } else {
                0.0
            },
            per_resistance_ohm: 1.0 / p.resistance_ohm,
        }
    }

    #[inline]
    fn driver_limited(&self, current_a: f64) -> f64 {
        if self.diode {
            current_a.max(0.0)
        } else {
            current_a
        }
    }

    /// `sat(w_M / w_s)`. Beyond `w_s` the quotient is at least 1 in magnitude (division
    /// rounds monotonically and `w_s / w_s = 1`), so the clamp gives the sign without it.
    #[inline]
    fn friction_fraction(motor_speed_rad_s: f64) -> f64 {
        if motor_speed_rad_s >= FRICTION_REGULARISATION_SPEED_RAD_S {
            1.0
        } else if motor_speed_rad_s <= -FRICTION_REGULARISATION_SPEED_RAD_S {
            -1.0
        } else {
            (motor_speed_rad_s / FRICTION_REGULARISATION_SPEED_RAD_S).clamp(-1.0, 1.0)
        }
    }

    #[inline]
    fn derivative(&self, state: &MotorState, terminal_voltage_v: f64) -> MotorState {
        let speed = state.rotor_speed_rad_s;
        let inductive = self.inductance_h > 0.0;
        let back_emf_v = self.back_emf_at_rotor_v_s_rad * speed;
        let current = if inductive {
            state.current_a
        } else {
            self.driver_limited((terminal_voltage_v - back_emf_v) * self.per_resistance_ohm)
        };
        let load_torque = self.drag_torque_coefficient_n_m_s2 * speed * speed.abs();
        let motor_speed = self.gear_ratio * speed;
        let friction = self.coulomb_friction_n_m * Self::friction_fraction(motor_speed)
            + self.viscous_friction_n_m_s_rad * motor_speed;
        let motor_side = self.torque_at_rotor_n_m_a * current - self.gear_ratio * friction;
        let drive_torque = if motor_side * speed < 0.0 {
            motor_side / self.gearbox_efficiency
        } else {
            motor_side * self.gearbox_efficiency
        };
        let speed_rate = (drive_torque - load_torque) * self.per_inertia_kg_m2;
        let current_rate = if inductive {
            let rate = (terminal_voltage_v - self.resistance_ohm * current - back_emf_v)
                * self.per_inductance_h;
            // The freewheeling diode: the current decays to zero and stays there.
            if self.diode && current <= 0.0 && rate < 0.0 {
                0.0
            } else {
                rate
            }
        } else {
            0.0
        };
        MotorState {
            rotor_speed_rad_s: speed_rate,
            current_a: current_rate,
        }
    }
}

/// A DC motor driving a propeller through a gearbox.
#[derive(Debug, Clone, PartialEq)]
pub struct DcMotor {
    pub parameters: MotorParameters,
    pub load: PropellerLoad,
}

/// RK4 sub-steps per millisecond of the Motor FMU (and of the in-process loop that mirrors it).
pub const RK4_SUBSTEPS_PER_MS: usize = 4;

impl DcMotor {
    pub fn new(parameters: MotorParameters, load: PropellerLoad) -> Result<Self, ModelError> {
        parameters.validate()?;
        require_non_negative(
            "propeller.thrust_coefficient_n_s2",
            load.thrust_coefficient_n_s2,
        )?;
        require_non_negative(
            "propeller.drag_torque_coefficient_n_m_s2",
            load.drag_torque_coefficient_n_m_s2,
        )?;
        require_non_negative(
            "propeller.rotor_inertia_kg_m2",
            load.propeller_inertia_kg_m2,
        )?;
        let motor = DcMotor { parameters, load };
        require_positive(
            "motor.equivalent_inertia_kg_m2",
            motor.equivalent_inertia_kg_m2(),
        )?;
        Ok(motor)
    }

    /// `J_P + eta N^2 J_M` (kg m^2): the inertia the speed equation sees.
    pub fn equivalent_inertia_kg_m2(&self) -> f64 {
        let p = &self.parameters;
        self.load.propeller_inertia_kg_m2
            + p.gearbox_efficiency * p.gear_ratio * p.gear_ratio * p.motor_inertia_kg_m2
    }

    /// The commanded voltage clamped to what the driver and the battery can give.
    pub fn terminal_voltage(&self, commanded_v: f64, supply_v: f64) -> f64 {
        let limit = supply_v.min(self.parameters.max_voltage_v).max(0.0);
        commanded_v.clamp(0.0, limit)
    }

    /// Current with `L = 0` at a terminal voltage and rotor speed (A): `(v - K_E N w) / R`,
    /// never negative with the diode driver.
    pub fn algebraic_current(&self, voltage_v: f64, rotor_speed_rad_s: f64) -> f64 {
        let p = &self.parameters;
        let current = (voltage_v - p.back_emf_constant_v_s_rad * p.gear_ratio * rotor_speed_rad_s)
            / p.resistance_ohm;
        self.driver_limited(current)
    }

    /// The current the driver lets flow: the diode blocks reverse current.
    fn driver_limited(&self, current_a: f64) -> f64 {
        match self.parameters.driver {
            MotorDriver::Diode => current_a.max(0.0),
            MotorDriver::Synchronous => current_a,
        }
    }

    /// Friction torque on the motor shaft at a motor-shaft speed (N m), opposing the motion:
    /// `K_M I_0 sat(w_M / w_s) + c_v w_M` (module documentation).
    pub fn friction_torque(&self, motor_speed_rad_s: f64) -> f64 {
        let p = &self.parameters;
        let coulomb = p.torque_constant_n_m_a * p.no_load_current_a;
        let fraction = (motor_speed_rad_s / FRICTION_REGULARISATION_SPEED_RAD_S).clamp(-1.0, 1.0);
        coulomb * fraction + p.viscous_friction_n_m_s_rad * motor_speed_rad_s
    }

    /// Torque on the propeller shaft for an armature current at a rotor speed (N m): the
    /// motor's torque less its friction, `N (K_M i - T_f)`, times `eta` while that torque drives
    /// the propeller and over `eta` while the propeller drives the motor (the gearbox loses in
    /// the direction the power flows).
    pub fn shaft_torque(&self, current_a: f64, rotor_speed_rad_s: f64) -> f64 {
        let p = &self.parameters;
        let friction = self.friction_torque(p.gear_ratio * rotor_speed_rad_s);
        let motor_side =
            p.gear_ratio * p.torque_constant_n_m_a * current_a - p.gear_ratio * friction;
        if motor_side * rotor_speed_rad_s < 0.0 {
            motor_side / p.gearbox_efficiency
        } else {
            motor_side * p.gearbox_efficiency
        }
    }

    /// PWM duty `v / V_supply` of a terminal voltage already clamped (0 without a supply).
    pub fn duty(terminal_voltage_v: f64, supply_v: f64) -> f64 {
        if supply_v > 0.0 {
            terminal_voltage_v / supply_v
        } else {
            0.0
        }
    }

    /// Current the driver draws from the supply (A) for an armature current at a terminal
    /// voltage already clamped: `(P / eta_d + V_supply I_q) / V_supply` while the motor draws
    /// the terminal power `P = v i >= 0`, `(eta_d P + V_supply I_q) / V_supply` while it
    /// returns power (`P < 0`, synchronous braking); 0 without a supply.
    pub fn supply_current(&self, terminal_voltage_v: f64, current_a: f64, supply_v: f64) -> f64 {
        if supply_v <= 0.0 {
            return 0.0;
        }
        let p = &self.parameters;
        let duty = Self::duty(terminal_voltage_v, supply_v);
        let armature_share = duty * current_a;
        let through_driver = if armature_share >= 0.0 {
            armature_share / p.driver_efficiency
        } else {
            armature_share * p.driver_efficiency
        };
        through_driver + p.driver_quiescent_current_a
    }

    /// Thrust at a rotor speed and axial airspeed (m/s along the thrust axis, positive when
    /// the air comes from ahead of the propeller, i.e. the rotor advances).
    pub fn thrust(&self, rotor_speed_rad_s: f64, axial_airspeed_m_s: f64) -> f64 {
        let static_thrust =
            self.load.thrust_coefficient_n_s2 * rotor_speed_rad_s * rotor_speed_rad_s;
        match &self.load.advance_ratio {
            Some(curve) => {
                let ratio = crate::airframe::advance_ratio(
                    axial_airspeed_m_s,
                    rotor_speed_rad_s,
                    self.load.diameter_m,
                );
                static_thrust * curve.thrust_ratio(ratio)
            }
            None => static_thrust,
        }
    }

    /// The propeller's torque on the shaft at a rotor speed (N m): the plant's reaction torque
    /// ([`crate::airframe::propeller_torque_n_m`], one function for both).
    pub fn load_torque(&self, rotor_speed_rad_s: f64) -> f64 {
        crate::airframe::propeller_torque_n_m(
            self.load.drag_torque_coefficient_n_m_s2,
            rotor_speed_rad_s,
        )
    }

    /// Time derivative of the state for a terminal voltage already clamped.
    pub fn derivative(&self, state: &MotorState, terminal_voltage_v: f64) -> MotorState {
        DerivativeTerms::new(self).derivative(state, terminal_voltage_v)
    }

    /// The longest RK4 sub-step the Motor FMU takes (s): [`RK4_SUBSTEPS_PER_MS`] per
    /// millisecond, and no longer than the electrical time constant `L/R` (RK4 is stable for
    /// steps below 2.78 time constants, and `L/R` can be far shorter than the mechanical one).
    pub fn max_rk4_step_s(&self) -> f64 {
        let p = &self.parameters;
        let mut max_step = 1e-3 / RK4_SUBSTEPS_PER_MS as f64;
        if p.inductance_h > 0.0 {
            max_step = max_step.min(p.inductance_h / p.resistance_ohm);
        }
        max_step
    }

    /// Advances the state by `dt` with `substeps` classical Runge-Kutta steps at a constant
    /// terminal voltage (the voltage is held over a communication step).
    pub fn step(
        &self,
        state: &mut MotorState,
        commanded_v: f64,
        supply_v: f64,
        dt: f64,
        substeps: usize,
    ) {
        let voltage = self.terminal_voltage(commanded_v, supply_v);
        let h = dt / substeps as f64;
        let terms = DerivativeTerms::new(self);
        for _ in 0..substeps {
            let f = |s: &MotorState| terms.derivative(s, voltage);
            let add = |s: &MotorState, k: &MotorState, scale: f64| MotorState {
                rotor_speed_rad_s: s.rotor_speed_rad_s + scale * k.rotor_speed_rad_s,
                current_a: s.current_a + scale * k.current_a,
            };
            let k1 = f(state);
            let k2 = f(&add(state, &k1, h / 2.0));
            let k3 = f(&add(state, &k2, h / 2.0));
            let k4 = f(&add(state, &k3, h));
            state.rotor_speed_rad_s += h / 6.0
                * (k1.rotor_speed_rad_s
                    + 2.0 * k2.rotor_speed_rad_s
                    + 2.0 * k3.rotor_speed_rad_s
                    + k4.rotor_speed_rad_s);
            state.current_a +=
                h / 6.0 * (k1.current_a + 2.0 * k2.current_a + 2.0 * k3.current_a + k4.current_a);
            // The diode blocks reverse current (a sub-step may overshoot the zero crossing).
            state.current_a = terms.driver_limited(state.current_a);
        }
        if self.parameters.inductance_h == 0.0 {
            state.current_a = self.algebraic_current(voltage, state.rotor_speed_rad_s);
        }
    }

    /// Outputs at the present state.
    pub fn outputs(
        &self,
        state: &MotorState,
        commanded_v: f64,
        supply_v: f64,
        axial_airspeed_m_s: f64,
    ) -> MotorOutputs {
        let p = &self.parameters;
        let voltage = self.terminal_voltage(commanded_v, supply_v);
        let current = if p.inductance_h > 0.0 {
            state.current_a
        } else {
            self.algebraic_current(voltage, state.rotor_speed_rad_s)
        };
        MotorOutputs {
            rotor_speed_rad_s: state.rotor_speed_rad_s,
            current_a: current,
            supply_current_a: self.supply_current(voltage, current, supply_v),
            shaft_torque_n_m: self.shaft_torque(current, state.rotor_speed_rad_s),
            thrust_n: self.thrust(state.rotor_speed_rad_s, axial_airspeed_m_s),
            electrical_power_w: voltage * current,
            terminal_voltage_v: voltage,
        }
    }

    /// Steady rotor speed at a constant terminal voltage: the positive root of (2-64) with
    /// `w_P' = 0` and the friction: `d w^2 + a w - c v + eta N T_f(N w) = 0`,
    /// `a = K_M K_E eta N^2 / R`, `c = K_M eta N / R`. The friction is linear in `w` on each
    /// side of `w_s`, and the net torque falls strictly with the speed, so exactly one of the
    /// two quadratics has its root on its own side.
    pub fn steady_speed(&self, terminal_voltage_v: f64) -> f64 {
        let p = &self.parameters;
        let a = p.torque_constant_n_m_a
            * p.back_emf_constant_v_s_rad
            * p.gearbox_efficiency
            * p.gear_ratio
            * p.gear_ratio
            / p.resistance_ohm;
        let c = p.torque_constant_n_m_a * p.gearbox_efficiency * p.gear_ratio / p.resistance_ohm;
        let d = self.load.drag_torque_coefficient_n_m_s2;
        // Friction `T_f = f0 + f1 w_M` on each side of w_s, seen at the propeller:
        // eta N T_f(N w) = eta N f0 + eta N^2 f1 w.
        let gear = p.gearbox_efficiency * p.gear_ratio;
        let coulomb = p.torque_constant_n_m_a * p.no_load_current_a;
        let root = |linear: f64, constant: f64| -> f64 {
            // d w^2 + linear w - constant = 0, written to avoid cancellation when d is small:
            // w = 2 constant / (linear + sqrt(linear^2 + 4 d constant)).
            if d == 0.0 {
                constant / linear
            } else {
                2.0 * constant / (linear + (linear * linear + 4.0 * d * constant).sqrt())
            }
        };
        let saturated = root(
            a + gear * p.gear_ratio * p.viscous_friction_n_m_s_rad,
            c * terminal_voltage_v - gear * coulomb,
        );
        if coulomb == 0.0 || p.gear_ratio * saturated >= FRICTION_REGULARISATION_SPEED_RAD_S {
            return saturated;
        }
        root(
            a + gear
                * p.gear_ratio
                * (p.viscous_friction_n_m_s_rad + coulomb / FRICTION_REGULARISATION_SPEED_RAD_S),
            c * terminal_voltage_v,
        )
    }

    /// Terminal voltage that holds a rotor speed in steady state (the inverse of
    /// [`DcMotor::steady_speed`]).
    pub fn steady_voltage(&self, rotor_speed_rad_s: f64) -> f64 {
        let p = &self.parameters;
        let current = self.steady_current(rotor_speed_rad_s);
        p.resistance_ohm * current + p.back_emf_constant_v_s_rad * p.gear_ratio * rotor_speed_rad_s
    }

    /// Steady current at a rotor speed (A): the propeller's torque through the gearbox plus
    /// the friction, `d w^2 / (eta N K_M) + T_f(N w) / K_M`.
    pub fn steady_current(&self, rotor_speed_rad_s: f64) -> f64 {
        let p = &self.parameters;
        self.load_torque(rotor_speed_rad_s)
            / (p.gearbox_efficiency * p.gear_ratio * p.torque_constant_n_m_a)
            + self.friction_torque(p.gear_ratio * rotor_speed_rad_s) / p.torque_constant_n_m_a
    }

    /// Where the terminal power `v i` goes at an armature current, rotor speed and terminal
    /// voltage (see [`PowerBalance`]).
    pub fn power_balance(
        &self,
        terminal_voltage_v: f64,
        current_a: f64,
        rotor_speed_rad_s: f64,
    ) -> PowerBalance {
        let p = &self.parameters;
        let motor_speed = p.gear_ratio * rotor_speed_rad_s;
        let friction = self.friction_torque(motor_speed);
        let motor_side_w = (p.torque_constant_n_m_a * current_a - friction) * motor_speed;
        let shaft_w = self.shaft_torque(current_a, rotor_speed_rad_s) * rotor_speed_rad_s;
        PowerBalance {
            electrical_w: terminal_voltage_v * current_a,
            copper_w: p.resistance_ohm * current_a * current_a,
            friction_w: friction * motor_speed,
            gearbox_w: motor_side_w - shaft_w,
            shaft_w,
        }
    }

    /// Steady-state motor efficiency at a rotor speed: shaft power over terminal power (0 at
    /// rest).
    pub fn steady_efficiency(&self, rotor_speed_rad_s: f64) -> f64 {
        let current = self.steady_current(rotor_speed_rad_s);
        let voltage = self.steady_voltage(rotor_speed_rad_s);
        let balance = self.power_balance(voltage, current, rotor_speed_rad_s);
        if balance.electrical_w > 0.0 {
            balance.shaft_w / balance.electrical_w
        } else {
            0.0
        }
    }

    /// Mechanical time constant of the linearised speed loop with d = 0 and no friction:
    /// `tau = R (J_P + eta N^2 J_M) / (K_M K_E eta N^2)` (s).
    pub fn time_constant_without_load_s(&self) -> f64 {
        let p = &self.parameters;
        p.resistance_ohm * self.equivalent_inertia_kg_m2()
            / (p.torque_constant_n_m_a
                * p.back_emf_constant_v_s_rad
                * p.gearbox_efficiency
                * p.gear_ratio
                * p.gear_ratio)
    }
}
