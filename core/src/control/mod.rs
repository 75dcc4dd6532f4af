//! Controllers: the thesis's PD laws (chapter 4) and a cascaded position controller.
//!
//! Every controller maps the measured rigid-body state and a [`Reference`] to rotor speed
//! references (rad/s, in the airframe's rotor order, clamped to `[0, max_speed]`). The
//! wrench it wants is turned into rotor speeds through the airframe's own motion matrix
//! `E_B` ([`allocation::Allocator`]): nothing is typed in per vehicle, so the same code flies
//! the thesis's '+' quadrotor, the X quadrotors and the six-motor design.
//!
//! Conventions (see the crate documentation): world z up, body x forward, y left, z up; Euler
//! angles are Z-Y-X `(roll, pitch, yaw)` from the quaternion. Positive pitch (about body +y)
//! is nose-down in this frame, so positive pitch tilts the thrust towards +x.
//!
//! Internal state (integrators, filters) is kept as plain numbers: [`Controller::state`] and
//! [`Controller::set_state`] serialise it so that an FMU can roll back a step.

pub mod allocation;
pub mod cascaded;
pub mod flight_computer;
pub mod thesis;

pub use allocation::{Allocation, Allocator, WrenchAxis};
use allocation::{OneAxisSweep, Scratch};
pub use cascaded::{CascadedController, CascadedGains};
pub use flight_computer::{FlightComputer, SUPPLY_FILTER_TIME_CONSTANT_S};
pub use thesis::{
    PdGains, ThesisQuadController, ThesisQuadGains, ThesisSixMotorController, ThesisSixMotorGains,
};

use crate::dynamics::RigidBodyState;
use crate::error::ModelError;
use crate::motor::DcMotor;

/// What the vehicle is asked to do: a position (world frame, m) and Z-Y-X Euler angles (rad).
///
/// Each controller uses the components it controls and ignores the others: the thesis's
/// quadrotor law uses `z`, roll, pitch and yaw; the thesis's six-motor law uses `x`, `z`,
/// roll and yaw; the cascaded controller uses the position and the yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    pub x_m: f64,
    pub y_m: f64,
    pub z_m: f64,
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub yaw_rad: f64,
}

impl Reference {
    /// Hold a position with a heading, level.
    pub fn position(x_m: f64, y_m: f64, z_m: f64, yaw_rad: f64) -> Self {
        Reference {
            x_m,
            y_m,
            z_m,
            yaw_rad,
            ..Default::default()
        }
    }
}

/// A feedback controller that commands rotor speeds.
pub trait Controller {
    /// One control update `dt_s` after the previous one: rotor speed references (rad/s,
    /// airframe rotor order, each in `[0, max_speed]`).
    fn update(&mut self, dt_s: f64, state: &RigidBodyState, reference: &Reference) -> Vec<f64>;

    /// Forgets the internal state (integrators back to zero).
    fn reset(&mut self);

    /// The internal state as plain numbers (empty for a memoryless law).
    fn state(&self) -> Vec<f64>;

    /// Restores a state from [`Controller::state`]; the next outputs are then bit-for-bit
    /// those the controller gave after the state was taken.
    fn set_state(&mut self, state: &[f64]) -> Result<(), String>;

    /// A short name for logs and reports.
    fn name(&self) -> &str;

    /// Tells the controller the rotor speeds the drives can reach now (rad/s, rotor order),
    /// e.g. the steady speed at the present battery voltage; the allocation then saturates
    /// where the rotors really do. Values above a rotor's `max_speed_rad_s` are ignored.
    fn set_rotor_speed_limits(&mut self, _limits_rad_s: &[f64]) {}

    /// Tells the controller how fast the rotors follow its commands: the time constant of
    /// the drives (s, [`rotor_speed_time_constant_s`]); 0 (the default) when the rotor speeds
    /// are the commands. The controllers' account of the rotors' angular momentum uses it.
    fn set_rotor_speed_time_constant(&mut self, _time_constant_s: f64) {}
}

/// Motor voltage commands for rotor speed references, through the DC motor's steady-state
/// inverse ([`DcMotor::steady_voltage`]), each clamped to `[0, max_voltage]` of its motor.
/// `motors[i]` drives rotor `i`.
pub fn speeds_to_voltages(motors: &[DcMotor], rotor_speeds_rad_s: &[f64]) -> Vec<f64> {
    let mut voltages = vec![0.0; motors.len().min(rotor_speeds_rad_s.len())];
    speeds_to_voltages_into(motors, rotor_speeds_rad_s, &mut voltages);
    voltages
}

/// `x` limited to `[low, high]`: `f64::clamp` for ordered bounds, bit for bit, but without
/// its panic when a bound is NaN (or `low > high`). Bounds computed from measured inputs
/// could be NaN if those overflowed the arithmetic; the controller FMU refuses inputs beyond
/// a declared range so that they do not, and this keeps a panic out of the FMU should one
/// slip through (a NaN bound then limits nothing on that side; the FMI layer refuses a
/// non-finite output).
#[inline]
pub fn bounded(x: f64, low: f64, high: f64) -> f64 {
    let mut y = x;
    if y < low {
        y = low;
    }
    if y > high {
        y = high;
    }
    y
}

/// [`speeds_to_voltages`] into a buffer the caller keeps (no allocation per step).
pub fn speeds_to_voltages_into(
    motors: &[DcMotor],
    rotor_speeds_rad_s: &[f64],
    voltages: &mut [f64],
) {
    for ((voltage, motor), &speed) in voltages.iter_mut().zip(motors).zip(rotor_speeds_rad_s) {
        *voltage = motor
            .steady_voltage(speed.max(0.0))
            .clamp(0.0, motor.parameters.max_voltage_v);
    }
}

/// The rotor speed limits (rad/s) the motors reach at full command from a (filtered)
/// supply voltage: what a controller is given through
/// [`Controller::set_rotor_speed_limits`]. `limits[i]` is rotor `i`'s.
pub fn rotor_speed_limits_into(motors: &[DcMotor], supply_v: f64, limits_rad_s: &mut [f64]) {
    for (limit, motor) in limits_rad_s.iter_mut().zip(motors) {
        *limit = motor.steady_speed(motor.terminal_voltage(supply_v, supply_v));
    }
}

/// The airframe as the controllers' allocation sees it: the pushers' drag torque (about
/// body x) left out. With it, the pseudo-inverse asks the two counter-rotating pushers for a
/// roll moment as `+W^2` on one and `-W^2` on the other at zero net force, which
/// unidirectional rotors cannot give: every roll demand then counts as saturation, and the
/// prioritised allocation gives up yaw (the six-motor's heading turn does not stop) or thrust
/// and roll (the six-motor roll step overshoots through the master; without, it does not). The
/// lifting rotors have about 12 times the pushers' roll authority on the shipped six-motor
/// presets; the pushers' roll torque stays in the plant, where the feedback corrects it.
/// Airframes without pushers are returned unchanged.
pub fn allocation_model(airframe: &crate::airframe::Airframe) -> crate::airframe::Airframe {
    let mut model = airframe.clone();
    for rotor in model.rotors.iter_mut().filter(|r| allocation::is_pusher(r)) {
        rotor.drag_torque_coefficient_n_m_s2 = 0.0;
    }
    model
}

/// An angle wrapped into `(-pi, pi]`.
pub fn wrap_angle(angle_rad: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let wrapped = (angle_rad + std::f64::consts::PI).rem_euclid(two_pi) - std::f64::consts::PI;
    if wrapped <= -std::f64::consts::PI {
        wrapped + two_pi
    } else {
        wrapped
    }
}

/// Checks a controller gain: finite and strictly positive; the error names the gain.
pub fn require_gain(name: &str, value: f64) -> Result<(), ModelError> {
    crate::error::require_positive(name, value)
}

/// Checks a controller gain that may be zero (an integral gain switched off).
pub fn require_gain_or_zero(name: &str, value: f64) -> Result<(), ModelError> {
    crate::error::require_non_negative(name, value)
}

/// Checks that a serialised state has the expected length and only finite numbers.
pub(crate) fn check_state(name: &str, state: &[f64], expected: usize) -> Result<(), String> {
    if state.len() != expected {
        return Err(format!(
            "{name}: state has {} numbers, expected {expected}",
            state.len()
        ));
    }
    if let Some(k) = state.iter().position(|x| !x.is_finite()) {
        return Err(format!("{name}: state[{k}] = {} is not finite", state[k]));
    }
    Ok(())
}

/// The controllers' account of the rotors' angular momentum `h = sum s_i J_i W_i n_i` and of
/// the spin-up reaction. A change of rotor speed hands angular momentum to the body at once
/// (`I dw = -dh`, [`crate::dynamics`]): over a step the body takes the torque
/// `-dh/dt` on top of the rotors' drag torques and thrust moments. The controllers feed back
/// the measured body rate and ask the allocation for the torque `T` that, with the reaction
/// of the speeds it gives, makes the torque they want (`tau`, from the rate loop):
/// `T + r(T) = tau`, `r(T) = -(h_next(W(T)) - h) / dt`. Without it the kick of each command
/// on the body rate closes a loop from one command to the next through the vehicle (a gain of
/// about 3 on the yaw of the 100 g presets, a limit cycle at the sample rate with ideal
/// rotors), and the rate the exchange lends is taken for the rate the torques have built
/// (a turn is then several times slower).
///
/// The reaction is a feed-forward counted in the allocation's yaw torque
/// ([`RotorMomentum::allocate`]): `T` is solved from `tau` for the step at hand and nothing of
/// it is fed back as a rate, so the command does not recirculate through the estimate with a
/// gain of 1 or more. With the body held (a controller run alone on fixed inputs) the
/// estimate moves towards the commands by part of the way each step and settles. Only the
/// yaw axis counts the reaction: the lifting rotors spin about body z, and the pushers of
/// the six-motor design turn in opposite senses at one speed.
///
/// Ideal rotor speeds follow a command at once: the estimate is the command. DC motors lag
/// the command by their time constant ([`Controller::set_rotor_speed_time_constant`]); the
/// estimate then follows the commands through a first-order lag of that time constant, and
/// the reaction of a step is that of the lagged speed change.
#[derive(Debug, Clone)]
pub(crate) struct RotorMomentum {
    /// `s_i J_i n_i` per rotor (N m s per rad/s of rotor speed).
    momentum_per_speed: Vec<nalgebra::Vector3<f64>>,
    /// The estimated rotor speeds (rad/s); all 0 before the first command, which then
    /// becomes the estimate.
    last_speeds_rad_s: Vec<f64>,
    /// Time constant of the rotors' response to a command (s); 0: they follow at once.
    time_constant_s: f64,
}

/// How close the yaw torque that counts the spin-up reaction in comes to its root, as a
/// share of the reaction: 2^-31, far below what the rotor speeds resolve.
const REACTION_TOLERANCE: f64 = 1.0 / (1u64 << 31) as f64;

/// The most root-finding steps of that yaw torque: a bound on the loop only. Regula falsi
/// with the Illinois modification converges superlinearly on a bracketed root, and a guess
/// that falls outside the bracket is replaced by its midpoint.
const REACTION_MAX_STEPS: usize = 64;

/// The time constant a controller's estimate of the rotor speeds lags its commands by when
/// these DC motors drive the rotors (s): the slowest motor's mechanical time constant without
/// propeller load, `R J / (K_M K_E eta N^2)` (the load shortens it by a quarter at hover on
/// the shipped presets; what matters for the compensation is the order of magnitude against
/// the sample period).
pub fn rotor_speed_time_constant_s(motors: &[DcMotor]) -> f64 {
    motors
        .iter()
        .map(|m| m.time_constant_without_load_s())
        .fold(0.0, f64::max)
}

impl RotorMomentum {
    pub(crate) fn of(airframe: &crate::airframe::Airframe) -> Self {
        RotorMomentum {
            momentum_per_speed: airframe
                .rotors
                .iter()
                .map(|rotor| rotor.spin.sign() * rotor.rotor_inertia_kg_m2 * rotor.axis)
                .collect(),
            last_speeds_rad_s: vec![0.0; airframe.rotor_count()],
            time_constant_s: 0.0,
        }
    }

    pub(crate) fn set_time_constant(&mut self, time_constant_s: f64) {
        self.time_constant_s = if time_constant_s.is_finite() {
            time_constant_s.max(0.0)
        } else {
            0.0
        };
    }

    /// The part of a command's speed change the rotors make within a step of `dt_s`.
    fn lag_gain(&self, dt_s: f64) -> f64 {
        if self.time_constant_s > 0.0 {
            1.0 - (-dt_s.max(0.0) / self.time_constant_s).exp()
        } else {
            1.0
        }
    }

    /// The yaw torque the step's spin-up reaction adds when `speeds_rad_s` are commanded
    /// for a step of `dt_s`: `r = -(h_next - h) / dt` about z, `h_next - h = g (h(W) - h)`.
    /// `per_momentum` is `g / dt` ([`RotorMomentum::lag_gain`] over `dt_s`), the same for
    /// every allocation of a step.
    fn yaw_reaction(&self, speeds_rad_s: impl Iterator<Item = f64>, per_momentum: f64) -> f64 {
        -per_momentum
            * self
                .momentum_per_speed
                .iter()
                .zip(speeds_rad_s)
                .zip(&self.last_speeds_rad_s)
                .map(|((per_speed, speed), &last)| per_speed.z * (speed.max(0.0) - last.max(0.0)))
                .sum::<f64>()
    }

    /// The allocation of `demand` (in `allocator`'s axes) whose yaw torque, with the spin-up
    /// reaction of the step of `dt_s` the speeds start, is the yaw torque demanded: the yaw
    /// entry `T` solves `g(T) = T + r(W(T)) - tau = 0`. `r` does not decrease as `T` grows
    /// (a rotor sped up for more yaw torque spins the other way to the body's turn), so `g`
    /// rises at least as fast as `T`: its root lies between `tau` and `tau - r(W(tau))`, and
    /// any `T` with `|g(T)| <= e` is within `e` of it. The root is found by regula falsi with
    /// the Illinois modification (a bracket kept, the stale end's value halved), to within
    /// [`REACTION_TOLERANCE`] of the reaction; the arithmetic is fixed, so every host gets
    /// the same bits.
    ///
    /// The search's allocations go to buffers on the stack and their speeds are taken as
    /// [`Allocation::speeds`] takes them (`sqrt` of `max(W^2, 0)`), so that a control period
    /// allocates two `W^2` vectors (the first solution's and the one returned).
    pub(crate) fn allocate(&self, allocator: &Allocator, demand: &[f64], dt_s: f64) -> Allocation {
        let first = allocator.allocate_prioritised(demand);
        match self.yaw_torque_with_reaction(allocator, demand, dt_s, &first) {
            Some((yaw, root)) => {
                let mut adjusted = [0.0; 6];
                adjusted[..demand.len()].copy_from_slice(demand);
                adjusted[yaw] = root;
                allocator.allocate_prioritised(&adjusted[..demand.len()])
            }
            None => first,
        }
    }

    /// The yaw axis and the root `T` of [`RotorMomentum::allocate`]; `None` when the step
    /// has no reaction (no yaw axis, no step, no speed estimate yet, or a zero reaction at
    /// `first`, the allocation of `demand` itself).
    fn yaw_torque_with_reaction(
        &self,
        allocator: &Allocator,
        demand: &[f64],
        dt_s: f64,
        first: &Allocation,
    ) -> Option<(usize, f64)> {
        let yaw = allocator.index_of(WrenchAxis::Mz)?;
        // Before the first command (or after a reset) the speeds are not known: the rotors
        // are taken to be where the command puts them, and the step has no reaction.
        if !(dt_s > 0.0) || self.last_speeds_rad_s.iter().all(|&w| w == 0.0) {
            return None;
        }
        let per_momentum = self.lag_gain(dt_s) / dt_s;
        let tau = demand[yaw];
        let reaction = self.yaw_reaction(
            first.speeds_squared.iter().map(|w2| w2.max(0.0).sqrt()),
            per_momentum,
        );
        if reaction == 0.0 || !reaction.is_finite() {
            return None;
        }
        let mut squared: Scratch<f64> = Scratch::new(allocator.rotor_count(), 0.0);
        let mut speeds: Scratch<f64> = Scratch::new(allocator.rotor_count(), 0.0);
        let mut sweep = OneAxisSweep::new(allocator, demand, yaw);
        let mut excess = |yaw_torque: f64| -> f64 {
            sweep.allocate_into(yaw_torque, &mut squared);
            // The square roots in a loop of their own, which the compiler vectorises (each
            // is correctly rounded either way); the sum keeps its order.
            for (speed, w2) in speeds.iter_mut().zip(squared.iter()) {
                *speed = w2.max(0.0).sqrt();
            }
            yaw_torque + self.yaw_reaction(speeds.iter().copied(), per_momentum) - tau
        };
        let tolerance = reaction.abs() * REACTION_TOLERANCE;
        // g(tau) = r(W(tau)) = reaction; the other end of the bracket is tau - reaction.
        let ((mut low, mut low_excess), (mut high, mut high_excess)) = if reaction > 0.0 {
            ((tau - reaction, excess(tau - reaction)), (tau, reaction))
        } else {
            ((tau, reaction), (tau - reaction, excess(tau - reaction)))
        };
        let mut root = if low_excess >= 0.0 { low } else { high };
        // Which end moved last: -1 the low one, 1 the high one, 0 neither yet.
        let mut last_moved = 0;
        if low_excess < 0.0 && high_excess > 0.0 {
            for _ in 0..REACTION_MAX_STEPS {
                let mut guess = high - high_excess * (high - low) / (high_excess - low_excess);
                if !(guess > low && guess < high) {
                    guess = 0.5 * (low + high);
                }
                let guess_excess = excess(guess);
                root = guess;
                if guess_excess.abs() <= tolerance || high - low <= tolerance {
                    break;
                }
                if guess_excess < 0.0 {
                    (low, low_excess) = (guess, guess_excess);
                    if last_moved == -1 {
                        high_excess *= 0.5;
                    }
                    last_moved = -1;
                } else {
                    (high, high_excess) = (guess, guess_excess);
                    if last_moved == 1 {
                        low_excess *= 0.5;
                    }
                    last_moved = 1;
                }
            }
        }
        Some((yaw, root))
    }

    /// The estimate after a command held for `dt_s`.
    pub(crate) fn record(&mut self, speeds_rad_s: &[f64], dt_s: f64) {
        let gain = self.lag_gain(dt_s);
        if self.last_speeds_rad_s.iter().all(|&w| w == 0.0) {
            self.last_speeds_rad_s.copy_from_slice(speeds_rad_s);
            return;
        }
        for (last, &speed) in self.last_speeds_rad_s.iter_mut().zip(speeds_rad_s) {
            *last += gain * (speed - *last);
        }
    }

    /// Restores the estimate from a saved state.
    pub(crate) fn restore(&mut self, speeds_rad_s: &[f64]) {
        self.last_speeds_rad_s.copy_from_slice(speeds_rad_s);
    }

    pub(crate) fn reset(&mut self) {
        self.last_speeds_rad_s.iter_mut().for_each(|w| *w = 0.0);
    }

    /// The estimated rotor speeds: part of a controller's state.
    pub(crate) fn speeds(&self) -> &[f64] {
        &self.last_speeds_rad_s
    }

    pub(crate) fn len(&self) -> usize {
        self.last_speeds_rad_s.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The root the allocation takes for the yaw torque is bracketed, to within the
    /// tolerance, by two points where `g(T) = T + r(W(T)) - tau` has opposite signs, `g`
    /// evaluated through the full prioritised allocation (not the search's own sweep): for
    /// every vehicle, demands from hover to far beyond the rotors' bounds, and speed
    /// estimates that make the reaction large against the yaw demand and small.
    #[test]
    fn the_yaw_torque_counting_the_spin_up_reaction_is_its_equations_root() {
        let mut solved = 0;
        for name in ["thesis-quad", "six-motor", "crazyflie21-brushed"] {
            let vehicle = crate::Preset::shipped(name).unwrap().build().unwrap();
            let allocator = Allocator::new(
                &vehicle.airframe,
                &Allocator::vehicle_axes(&vehicle.airframe),
            )
            .unwrap();
            let yaw = allocator.index_of(WrenchAxis::Mz).unwrap();
            let weight_n = vehicle.airframe.mass_kg * 9.81;
            let hover_rad_s = (weight_n
                / vehicle
                    .airframe
                    .rotors
                    .iter()
                    .map(|r| r.thrust_coefficient_n_s2)
                    .sum::<f64>())
            .sqrt();
            let mut momentum = RotorMomentum::of(&vehicle.airframe);
            momentum.set_time_constant(0.03);
            let dt_s = 1e-3;
            let torque_scale = 0.02 * weight_n;
            for trial in 0..300u64 {
                let draw = |i: u64| crate::random::standard_normal(7, trial, i);
                let spread = 0.2 * 25f64.powf(crate::random::uniform(8, trial, 0));
                let demand =
                    allocation::drawn_demand(&allocator, weight_n, torque_scale, spread, draw);
                let estimate: Vec<f64> = (0..allocator.rotor_count())
                    .map(|i| hover_rad_s * (1.0 + 0.4 * draw(20 + i as u64)).max(0.05))
                    .collect();
                momentum.restore(&estimate);
                let first = allocator.allocate_prioritised(&demand);
                let Some((axis, root)) =
                    momentum.yaw_torque_with_reaction(&allocator, &demand, dt_s, &first)
                else {
                    continue;
                };
                assert_eq!(axis, yaw);
                let per_momentum = momentum.lag_gain(dt_s) / dt_s;
                let tau = demand[yaw];
                let excess = |yaw_torque: f64| {
                    let mut changed = demand.clone();
                    changed[yaw] = yaw_torque;
                    let allocation = allocator.allocate_prioritised(&changed);
                    yaw_torque
                        + momentum.yaw_reaction(allocation.speeds().into_iter(), per_momentum)
                        - tau
                };
                let reaction = momentum.yaw_reaction(first.speeds().into_iter(), per_momentum);
                // `g` is monotone only to the allocation's round-off (about 1e-13 N m here,
                // against torques of order `torque_scale`): where `r` is flat (saturated
                // rotors) the root can lie just outside the bracket, by a few parts in 1e9
                // of the reaction.
                let margin = 2.0 * reaction.abs() * 2f64.powi(-31)
                    + 1e-8 * reaction.abs()
                    + 1e-10 * (tau.abs() + torque_scale);
                assert!(
                    excess(root - margin) <= 0.0 && excess(root + margin) >= 0.0,
                    "{name} trial {trial}: g({root} -/+ {margin}) = {} / {}, reaction {reaction}",
                    excess(root - margin),
                    excess(root + margin)
                );
                solved += 1;
            }
        }
        assert!(solved > 800, "{solved} roots checked");
    }
}
