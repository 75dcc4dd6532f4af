//! The candidate library: each named effect as a set of coefficients of the model's own
//! equations, the corrected model they define, and the predictions the analysis compares
//! with the log.
//!
//! A candidate's regressor columns are the derivatives of the model's predictions (body
//! specific force, angular acceleration) with respect to the effect's coefficients, taken
//! through the physics core itself (`Multirotor::evaluate` with the coefficient moved): for
//! the effects linear in their coefficient (rotor drag, induced inflow, parasitic drag, IMU
//! bias, thrust/mass/inertia/cg corrections to first order) that *is* the regressor of the
//! equation with the coefficient factored out; the non-linear ones (ground effect, advance
//! ratio, wind, motor lag) are re-linearised at the fitted value by Gauss-Newton steps.
//!
//! The predicted angular acceleration carries the rotors' spin-up reaction,
//! `-I^-1 sum s_i J_i dW_i/dt n_i` with the preset's rotor inertia `J_i`, as declared physics
//! rather than a candidate: the plant hands the body that angular impulse whenever the rotor
//! speeds change (`Airframe::rotor_momentum_exchange`, on unless turned off), `J_i` is a
//! number the preset declares like the thrust coefficient, and as a fitted coefficient its
//! yaw column (the speeds' derivative) would be nearly collinear with motor lag's.

use crate::flight_log::FlightLog;
use multirotor::aero::BodyAerodynamics;
use multirotor::airframe::{Airframe, RotorEnvironment, Wrench};
use multirotor::dynamics::{Multirotor, RigidBodyState};
use nalgebra::{UnitQuaternion, Vector3};
use std::borrow::Cow;

/// The six compared channels and their units.
pub const CHANNELS: [&str; 6] = ["ax", "ay", "az", "p_dot", "q_dot", "r_dot"];
pub const CHANNEL_UNITS: [&str; 6] = ["m/s^2", "m/s^2", "m/s^2", "rad/s^2", "rad/s^2", "rad/s^2"];

/// The named candidate effects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Effect {
    RotorDrag,
    InducedInflow,
    AdvanceRatio,
    ParasiticDrag,
    GroundEffect,
    ThrustCoefficientError,
    MassError,
    InertiaError,
    CgOffset,
    Wind,
    ImuBias,
    MotorLag,
    BatterySag,
    ThrustImbalance,
    BladeFlapping,
}

/// What sign the physics allows for an effect's coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExpectedSign {
    /// Every coefficient that differs from zero must be positive.
    Positive,
    /// The thrust ratio change `c1 J + c2 J^2` at the observed advance ratios must be a loss.
    ThrustLoss,
    /// Either sign (corrections of declared numbers, offsets, wind).
    Any,
}

/// Number of coefficients of the whole library.
pub const PARAMETER_COUNT: usize = 24 + MAX_IMBALANCE_ROTORS + 1;

/// Rotors a `thrust_imbalance` candidate covers (one relative thrust error each); the
/// coefficients of rotors an airframe does not have are never excited and drop out.
pub const MAX_IMBALANCE_ROTORS: usize = 8;

impl Effect {
    pub const ALL: [Effect; 15] = [
        Effect::RotorDrag,
        Effect::InducedInflow,
        Effect::AdvanceRatio,
        Effect::ParasiticDrag,
        Effect::GroundEffect,
        Effect::ThrustCoefficientError,
        Effect::MassError,
        Effect::InertiaError,
        Effect::CgOffset,
        Effect::Wind,
        Effect::ImuBias,
        Effect::MotorLag,
        Effect::BatterySag,
        Effect::ThrustImbalance,
        Effect::BladeFlapping,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Effect::RotorDrag => "rotor_drag",
            Effect::InducedInflow => "induced_inflow",
            Effect::AdvanceRatio => "advance_ratio",
            Effect::ParasiticDrag => "parasitic_drag",
            Effect::GroundEffect => "ground_effect",
            Effect::ThrustCoefficientError => "thrust_coefficient_error",
            Effect::MassError => "mass_error",
            Effect::InertiaError => "inertia_error",
            Effect::CgOffset => "cg_offset",
            Effect::Wind => "wind",
            Effect::ImuBias => "imu_bias",
            Effect::MotorLag => "motor_lag",
            Effect::BatterySag => "battery_sag",
            Effect::ThrustImbalance => "thrust_imbalance",
            Effect::BladeFlapping => "blade_flapping",
        }
    }

    pub fn from_name(name: &str) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.name() == name)
    }

    /// The effect a coefficient of the library's parameter vector belongs to.
    pub fn of_index(index: usize) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.range().contains(&index))
    }

    /// Whether this effect's regressor columns (the derivatives of the predictions with
    /// respect to its coefficients) change when a coefficient of `other` changes. Read off
    /// the model's equations (`Airframe::rotor_wrench`, `body_wrench`, `Multirotor::evaluate`):
    /// the accelerometer offset is added last and its column is a constant; the in-plane rotor
    /// drag and the body's parasitic drag are added to the force (and the drag's moment) and
    /// are linear in their coefficients, so neither the thrust-path effects nor each other
    /// move their columns; the thrust-path effects (inflow, advance ratio, ground effect,
    /// thrust coefficient) act on one another; mass, inertia, centre of mass, wind, motor lag
    /// and battery sag reach every term. Conservative: `true` whenever unsure. The analysis
    /// re-computes a column only when an effect it depends on has moved.
    pub fn column_depends_on(self, other: Effect) -> bool {
        use Effect::*;
        if self == ImuBias || other == ImuBias {
            return false;
        }
        match self {
            ParasiticDrag => matches!(other, Wind | MassError),
            RotorDrag | BladeFlapping => matches!(
                other,
                MassError | InertiaError | CgOffset | Wind | MotorLag | BatterySag
            ),
            InducedInflow
            | AdvanceRatio
            | GroundEffect
            | ThrustCoefficientError
            | ThrustImbalance => !matches!(other, RotorDrag | ParasiticDrag | BladeFlapping),
            _ => true,
        }
    }

    /// Coefficient names with units, in the order of [`Effect::range`].
    pub fn coefficient_names(self) -> &'static [&'static str] {
        match self {
            Effect::RotorDrag => &["coefficient_kg"],
            Effect::InducedInflow => &["coefficient_kg"],
            Effect::AdvanceRatio => &["ct_ratio_linear", "ct_ratio_quadratic"],
            Effect::ParasiticDrag => &["area_x_m2", "area_y_m2", "area_z_m2"],
            Effect::GroundEffect => &["coefficient"],
            Effect::ThrustCoefficientError => &["relative_error"],
            Effect::MassError => &["relative_error"],
            Effect::InertiaError => &[
                "relative_error_xx",
                "relative_error_yy",
                "relative_error_zz",
            ],
            Effect::CgOffset => &["x_m", "y_m", "z_m"],
            Effect::Wind => &["x_m_s", "y_m_s", "z_m_s"],
            Effect::ImuBias => &["accel_x_m_s2", "accel_y_m_s2", "accel_z_m_s2"],
            Effect::MotorLag => &["time_constant_s"],
            Effect::BatterySag => &["speed_per_relative_voltage"],
            Effect::ThrustImbalance => &[
                "rotor_1_relative_error",
                "rotor_2_relative_error",
                "rotor_3_relative_error",
                "rotor_4_relative_error",
                "rotor_5_relative_error",
                "rotor_6_relative_error",
                "rotor_7_relative_error",
                "rotor_8_relative_error",
            ],
            Effect::BladeFlapping => &["coefficient_kg_m"],
        }
    }

    /// Indices of the effect's coefficients in the library's parameter vector.
    pub fn range(self) -> std::ops::Range<usize> {
        let start = match self {
            Effect::RotorDrag => 0,
            Effect::InducedInflow => 1,
            Effect::AdvanceRatio => 2,
            Effect::ParasiticDrag => 4,
            Effect::GroundEffect => 7,
            Effect::ThrustCoefficientError => 8,
            Effect::MassError => 9,
            Effect::InertiaError => 10,
            Effect::CgOffset => 13,
            Effect::Wind => 16,
            Effect::ImuBias => 19,
            Effect::MotorLag => 22,
            Effect::BatterySag => 23,
            Effect::ThrustImbalance => 24,
            Effect::BladeFlapping => 24 + MAX_IMBALANCE_ROTORS,
        };
        start..start + self.coefficient_names().len()
    }

    /// The coefficients of [`Effect::range`] an airframe with `rotors` rotors has: all but the
    /// imbalance of rotors it does not have (their columns are exactly zero, so they are not
    /// computed).
    pub fn coefficients_for(self, rotors: usize) -> std::ops::Range<usize> {
        let range = self.range();
        if self == Effect::ThrustImbalance {
            range.start..range.start + rotors.min(MAX_IMBALANCE_ROTORS)
        } else {
            range
        }
    }

    /// Step for the derivative of the predictions (a typical size of the coefficient).
    pub fn step(self) -> f64 {
        match self {
            Effect::RotorDrag | Effect::InducedInflow => 1e-6,
            Effect::AdvanceRatio => 0.05,
            Effect::ParasiticDrag => 1e-3,
            Effect::GroundEffect => 0.05,
            Effect::ThrustCoefficientError | Effect::MassError | Effect::InertiaError => 0.01,
            Effect::CgOffset => 1e-3,
            Effect::Wind => 0.1,
            Effect::ImuBias => 0.1,
            Effect::MotorLag => 2e-3,
            Effect::BatterySag => 0.1,
            Effect::ThrustImbalance => 0.01,
            Effect::BladeFlapping => 5e-8,
        }
    }

    /// Whether moving this effect's coefficients changes the rotors' wrench
    /// (`Airframe::rotor_wrench`): mass, inertia, the body's parasitic drag and the
    /// accelerometer offset act after it (division by the mass, the rigid body's rotation, the
    /// body force, the sensor), so their columns can reuse the wrenches of the point they are
    /// taken at ([`Wrenches::Reuse`]).
    pub fn moves_rotor_wrench(self) -> bool {
        !matches!(
            self,
            Effect::MassError | Effect::InertiaError | Effect::ParasiticDrag | Effect::ImuBias
        )
    }

    pub fn expected_sign(self) -> ExpectedSign {
        match self {
            Effect::RotorDrag
            | Effect::InducedInflow
            | Effect::ParasiticDrag
            | Effect::GroundEffect
            | Effect::MotorLag
            | Effect::BatterySag
            | Effect::BladeFlapping => ExpectedSign::Positive,
            Effect::AdvanceRatio => ExpectedSign::ThrustLoss,
            _ => ExpectedSign::Any,
        }
    }

    /// What the effect is, for the report.
    pub fn description(self) -> &'static str {
        match self {
            Effect::RotorDrag => "H-force -k W v_inplane per rotor (effects.rotor_drag)",
            Effect::InducedInflow => "thrust loss -k W v_axial per rotor (effects.induced_inflow)",
            Effect::AdvanceRatio => "thrust ratio 1 + c1 J + c2 J^2 (effects.advance_ratio)",
            Effect::ParasiticDrag => "-1/2 rho f_k |v| v_k (effects.parasitic_drag)",
            Effect::GroundEffect => "T / (1 - k (R/4h)^2) (effects.ground_effect)",
            Effect::ThrustCoefficientError => "every b scaled by (1 + e) (propeller.thrust_coefficient_n_s2)",
            Effect::MassError => "mass scaled by (1 + e) (body.mass_kg)",
            Effect::InertiaError => "I_xx, I_yy, I_zz scaled by (1 + e_k) (body.inertia_*)",
            Effect::CgOffset => "centre of mass moved by c from the rotor origin (body.cg_offset_m)",
            Effect::Wind => "constant wind, world frame (the FMU's wind input)",
            Effect::ImuBias => "constant accelerometer offset (effects.imu_bias.accel_bias_m_s2)",
            Effect::MotorLag => "logged rotor speed leads the true one by a first-order lag tau (motor.motor_inertia_kg_m2)",
            Effect::BatterySag => "rotor speed scales with (1 + k (vbat - vref)/vref): speeds derived at a nominal voltage",
            Effect::ThrustImbalance => "rotor i's b scaled by (1 + e_i): propellers and motors that differ (rotor.thrust_coefficient_n_s2 per rotor)",
            Effect::BladeFlapping => "hub moment -k W (n x v_inplane) per rotor, tilting away from the velocity (effects.blade_flapping)",
        }
    }
}

/// The declared model with the library's corrections applied.
#[derive(Debug, Clone)]
pub struct CorrectedModel {
    pub vehicle: Multirotor,
    pub wind_world_m_s: Vector3<f64>,
    pub accel_bias_m_s2: Vector3<f64>,
    pub motor_lag_s: f64,
    pub battery_sag: f64,
}

/// Builds the corrected model: `theta` holds every coefficient of the library, as a correction
/// added to the declared value (0 = the declared model).
pub fn corrected_model(base: &Airframe, theta: &[f64; PARAMETER_COUNT]) -> CorrectedModel {
    let mut airframe = base.clone();
    // The effects of the core's table: each coefficient through its table entry, in the
    // order of the effect's coefficients here.
    for effect in [
        Effect::RotorDrag,
        Effect::BladeFlapping,
        Effect::InducedInflow,
        Effect::AdvanceRatio,
        Effect::ParasiticDrag,
        Effect::GroundEffect,
    ] {
        for (parameter, delta) in
            multirotor::effects::parameters_of(effect.name()).zip(&theta[effect.range()])
        {
            airframe.effects.add_correction(parameter, *delta);
        }
    }
    for (i, rotor) in airframe.rotors.iter_mut().enumerate() {
        rotor.thrust_coefficient_n_s2 *= 1.0 + theta[8];
        if let Some(e) = theta[Effect::ThrustImbalance.range()].get(i) {
            rotor.thrust_coefficient_n_s2 *= 1.0 + e;
        }
        rotor.position_m -= Vector3::new(theta[13], theta[14], theta[15]);
    }
    airframe.mass_kg *= 1.0 + theta[9];
    for k in 0..3 {
        airframe.inertia_kg_m2[(k, k)] *= 1.0 + theta[10 + k];
    }
    if let Some(inverse) = airframe.inertia_kg_m2.try_inverse() {
        airframe.inertia_inverse = inverse;
    }
    let state = RigidBodyState {
        position_m: Vector3::new(0.0, 0.0, 1.0),
        ..Default::default()
    };
    CorrectedModel {
        vehicle: Multirotor::new(airframe, state),
        wind_world_m_s: Vector3::new(theta[16], theta[17], theta[18]),
        accel_bias_m_s2: Vector3::new(theta[19], theta[20], theta[21]),
        motor_lag_s: theta[22],
        battery_sag: theta[23],
    }
}

/// What [`Segment::predict_parallel`] does with the rotors' wrench at each sample.
pub enum Wrenches<'a> {
    /// Compute it.
    Compute,
    /// Compute it and keep it (one per sample).
    Store(&'a mut Vec<Wrench>),
    /// Take it from a model whose rotors, effects on the rotors, rotor speeds and wind are
    /// those of this one (see [`Effect::moves_rotor_wrench`]): the same numbers, not computed
    /// again.
    Reuse(&'a [Wrench]),
}

/// A contiguous piece of one log, prepared for prediction.
#[derive(Debug, Clone)]
pub struct Segment {
    /// Which log (file name) and which samples of it.
    pub source: String,
    pub first_sample: usize,
    pub time_s: Vec<f64>,
    pub dt_s: f64,
    pub states: Vec<RigidBodyState>,
    pub speeds: Vec<Vec<f64>>,
    pub vbat_v: Option<Vec<f64>>,
    /// Reference voltage of the battery-sag candidate (3.7 V per cell).
    pub vbat_reference_v: f64,
    /// Raw measured channels: accelerometer and the centred derivative of the gyro.
    pub measured_raw: [Vec<f64>; 6],
    pub gyro_raw: [Vec<f64>; 3],
    /// Samples usable for the equation error (in flight).
    pub in_flight: Vec<bool>,
    pub has_position: bool,
    /// Rotor speeds, sample-major (`speeds[k][r]` at `k * rotors + r`), for the hot loops.
    speeds_flat: Vec<f64>,
    rotors: usize,
    /// World up axis in the body frame at every sample.
    world_up_in_body: Vec<Vector3<f64>>,
    /// Body aerodynamic force in still air at every sample, for the aerodynamics it was
    /// computed with (see [`Segment::cache_still_air`]).
    still_air: Option<(BodyAerodynamics, f64, Vec<Vector3<f64>>)>,
    /// The rate of change of the rotors' angular momentum at every sample
    /// ([`Segment::rotor_momentum_rate`]) from the logged speeds, for the rotors (spin sign
    /// times inertia, axis) it was computed with: every model that sees the logged speeds
    /// unchanged and has those rotors reuses it.
    momentum_rates: Option<(MomentumKey, Vec<Vector3<f64>>)>,
}

/// Per rotor the spin sign times the rotor inertia, and the axis (see [`momentum_key`]).
type MomentumKey = Vec<(f64, Vector3<f64>)>;

/// What a prediction takes from the segment's caches, per sample: the still-air body force
/// and the rotors' momentum rate, when they hold for the model.
#[derive(Clone, Copy)]
struct Cached<'a> {
    still_air: Option<&'a [Vector3<f64>]>,
    momentum: Option<&'a [Vector3<f64>]>,
}

/// What the rotors' momentum rate depends on besides the speeds: per rotor the spin sign
/// times the rotor inertia, and the axis.
fn momentum_key(airframe: &Airframe, rotors: usize) -> MomentumKey {
    airframe
        .rotors
        .iter()
        .take(rotors)
        .map(|r| (r.spin.sign() * r.rotor_inertia_kg_m2, r.axis))
        .collect()
}

impl Segment {
    pub fn from_log(log: &FlightLog, range: std::ops::Range<usize>) -> Segment {
        let part = log.slice(range.clone());
        let n = part.len();
        let dt = part.sample_interval_s();
        let mut states = Vec::with_capacity(n);
        for k in 0..n {
            let q = part.attitude[k];
            let attitude =
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
            let v_world = Vector3::from(part.velocity_world_m_s[k]);
            let position = part
                .position_m
                .as_ref()
                .map_or(Vector3::new(0.0, 0.0, 100.0), |p| Vector3::from(p[k]));
            states.push(RigidBodyState {
                position_m: position,
                attitude,
                velocity_body_m_s: attitude.inverse() * v_world,
                angular_velocity_body_rad_s: Vector3::from(part.gyro_rad_s[k]),
            });
        }
        let gyro_raw: [Vec<f64>; 3] =
            std::array::from_fn(|a| part.gyro_rad_s.iter().map(|g| g[a]).collect());
        let measured_raw: [Vec<f64>; 6] = std::array::from_fn(|c| {
            if c < 3 {
                part.accel_m_s2.iter().map(|a| a[c]).collect()
            } else {
                super::signal::central_difference(&gyro_raw[c - 3], dt)
            }
        });
        let in_flight = (0..n)
            .map(|k| states[k].position_m.z > 0.01 && part.accel_m_s2[k][2] > 0.3 * 9.81)
            .collect();
        // 3.7 V per cell, the cells counted from the whole log's mean voltage.
        let vbat_reference_v = log.vbat_v.as_ref().map_or(0.0, |v| {
            super::synthetic::vbat_reference(v.iter().sum::<f64>() / v.len().max(1) as f64)
        });
        let rotors = part.rotor_speeds_rad_s.first().map_or(0, |w| w.len());
        let speeds_flat = part.rotor_speeds_rad_s.concat();
        let world_up_in_body = states
            .iter()
            .map(|s| s.attitude.inverse() * Vector3::z())
            .collect();
        Segment {
            source: log.source.clone(),
            first_sample: range.start,
            time_s: part.time_s.clone(),
            dt_s: dt,
            states,
            speeds: part.rotor_speeds_rad_s.clone(),
            vbat_v: part.vbat_v.clone(),
            vbat_reference_v,
            measured_raw,
            gyro_raw,
            in_flight,
            has_position: log.position_m.is_some(),
            speeds_flat,
            rotors,
            world_up_in_body,
            still_air: None,
            momentum_rates: None,
        }
    }

    /// Every other sample of the segment, from sample `parity` (0 or 1) on: half the rate,
    /// `len() / 2` samples. The two halves of a segment carry independent measurement noise
    /// (the rotor speeds above all): the instruments of the errors-in-variables fit (see
    /// [`super::select`]). The measured angular acceleration keeps the full-rate centred
    /// difference at the kept samples.
    pub fn half(&self, parity: usize) -> Segment {
        let n = self.len() / 2;
        let pick = |k: usize| 2 * k + parity % 2;
        let take = |v: &[f64]| -> Vec<f64> { (0..n).map(|k| v[pick(k)]).collect() };
        let speeds: Vec<Vec<f64>> = (0..n).map(|k| self.speeds[pick(k)].clone()).collect();
        Segment {
            source: self.source.clone(),
            first_sample: self.first_sample + parity % 2,
            time_s: take(&self.time_s),
            dt_s: 2.0 * self.dt_s,
            states: (0..n).map(|k| self.states[pick(k)]).collect(),
            speeds_flat: speeds.concat(),
            speeds,
            vbat_v: self.vbat_v.as_ref().map(|v| take(v)),
            vbat_reference_v: self.vbat_reference_v,
            measured_raw: std::array::from_fn(|c| take(&self.measured_raw[c])),
            gyro_raw: std::array::from_fn(|c| take(&self.gyro_raw[c])),
            in_flight: (0..n).map(|k| self.in_flight[pick(k)]).collect(),
            has_position: self.has_position,
            rotors: self.rotors,
            world_up_in_body: (0..n).map(|k| self.world_up_in_body[pick(k)]).collect(),
            still_air: None,
            momentum_rates: None,
        }
    }

    /// Computes the body's aerodynamic force in still air and the rotors' momentum rate from
    /// the logged speeds at every sample once: the predictions of every corrected model
    /// without wind (and with the same aerodynamics), and of every one that leaves the speeds
    /// and the rotors' inertia as they are, reuse them.
    pub fn cache_still_air(&mut self, airframe: &Airframe) {
        if airframe.rotor_momentum_exchange && self.len() >= 2 && self.rotors > 0 {
            let rates = (0..self.len())
                .map(|k| self.rotor_momentum_rate(airframe, &self.speeds_flat, k))
                .collect();
            self.momentum_rates = Some((momentum_key(airframe, self.rotors), rates));
        }
        let forces = self
            .states
            .iter()
            .map(|s| {
                airframe
                    .aerodynamics
                    .force(&s.velocity_body_m_s, airframe.air_density_kg_m3)
            })
            .collect();
        self.still_air = Some((
            airframe.aerodynamics.clone(),
            airframe.air_density_kg_m3,
            forces,
        ));
    }

    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Rotor speeds the corrected model sees: battery-sag scaling, then the first-order lag.
    pub fn effective_speeds(&self, model: &CorrectedModel) -> Vec<Vec<f64>> {
        let m = self.rotors.max(1);
        self.effective_speeds_flat(model)
            .chunks(m)
            .map(|w| w.to_vec())
            .collect()
    }

    /// [`Segment::effective_speeds`], sample-major in one buffer (borrowed when the model
    /// changes nothing).
    pub fn effective_speeds_flat(&self, model: &CorrectedModel) -> Cow<'_, [f64]> {
        let sag = model.battery_sag != 0.0 && self.vbat_v.is_some();
        let tau = model.motor_lag_s;
        let lag = tau > 0.0 && !self.speeds_flat.is_empty();
        if !sag && !lag {
            return Cow::Borrowed(&self.speeds_flat);
        }
        let m = self.rotors;
        let mut speeds = self.speeds_flat.clone();
        if sag {
            let vbat = self.vbat_v.as_ref().unwrap();
            let reference = self.vbat_reference_v.max(1e-6);
            for (w, v) in speeds.chunks_mut(m).zip(vbat) {
                let scale = 1.0 + model.battery_sag * (v - reference) / reference;
                w.iter_mut().for_each(|x| *x *= scale);
            }
        }
        if lag {
            // Exact discretisation of tau y' = u - y for an input linear between samples
            // (the logged speeds are instantaneous values, not held ones).
            let a = (-self.dt_s / tau).exp();
            let ramp = 1.0 - tau / self.dt_s * (1.0 - a);
            let mut state = speeds[..m].to_vec();
            let mut previous = speeds[..m].to_vec();
            for w in speeds.chunks_mut(m) {
                for ((s, x), u0) in state.iter_mut().zip(w.iter_mut()).zip(previous.iter_mut()) {
                    let u1 = *x;
                    *s = a * *s + (1.0 - a) * *u0 + ramp * (u1 - *u0);
                    *u0 = u1;
                    *x = *s;
                }
            }
        }
        Cow::Owned(speeds)
    }

    /// The rate of change of the rotors' angular momentum about their axes at sample `k`,
    /// `sum s_i J_i dW_i/dt n_i` (body frame, N m), from the centred difference of the rotor
    /// speeds the model sees: the same stencil as the measured angular acceleration (the
    /// centred difference of the gyro, one-sided at the ends), so the angular impulse the
    /// plant hands the body when the rotor speeds change
    /// (`Airframe::rotor_momentum_exchange`) is predicted over the same interval the
    /// measurement spans. A half ([`Segment::half`]) takes the difference over its own
    /// samples, so that its prediction carries only its own rotor-speed noise.
    fn rotor_momentum_rate(&self, airframe: &Airframe, speeds: &[f64], k: usize) -> Vector3<f64> {
        let m = self.rotors;
        let n = self.len();
        let (before, after, span) = if k == 0 {
            (0, 1, self.dt_s)
        } else if k + 1 == n {
            (n - 2, n - 1, self.dt_s)
        } else {
            (k - 1, k + 1, 2.0 * self.dt_s)
        };
        airframe
            .rotors
            .iter()
            .take(m)
            .enumerate()
            .map(|(r, rotor)| {
                let change = speeds[after * m + r] - speeds[before * m + r];
                rotor.spin.sign() * rotor.rotor_inertia_kg_m2 * change / span * rotor.axis
            })
            .sum()
    }

    /// Unfiltered predictions of the six channels at every sample.
    pub fn predict_raw(&self, model: &CorrectedModel) -> [Vec<f64>; 6] {
        let n = self.len();
        let mut out: [Vec<f64>; 6] = std::array::from_fn(|_| vec![0.0; n]);
        self.predict_into(model, &mut out);
        out
    }

    /// [`Segment::predict_raw`] into buffers of the segment's length. The same arithmetic as
    /// `Multirotor::evaluate` (the test `fast_prediction_equals_evaluate` holds them equal),
    /// without the per-sample allocations and with the still-air body aerodynamics and the
    /// world up axis computed once per segment.
    pub fn predict_into(&self, model: &CorrectedModel, out: &mut [Vec<f64>; 6]) {
        self.predict_parallel(model, out, Wrenches::Compute, 1)
    }

    /// [`Segment::predict_into`] with the rotors' wrenches computed, kept or reused, on
    /// `threads` threads, each taking a contiguous range of the
    /// samples (every sample's prediction is independent of the others, so the numbers are
    /// the same for any count).
    pub fn predict_parallel(
        &self,
        model: &CorrectedModel,
        out: &mut [Vec<f64>; 6],
        wrenches: Wrenches<'_>,
        threads: usize,
    ) {
        let n = self.len();
        assert!(
            out.iter().all(|c| c.len() == n),
            "prediction buffers of another length"
        );
        if n == 0 {
            return;
        }
        let speeds = self.effective_speeds_flat(model);
        let airframe = &model.vehicle.airframe;
        let wind = model.wind_world_m_s;
        let still_air = match &self.still_air {
            Some((aerodynamics, density, forces))
                if wind == Vector3::zeros()
                    && *density == airframe.air_density_kg_m3
                    && *aerodynamics == airframe.aerodynamics =>
            {
                Some(forces.as_slice())
            }
            _ => None,
        };
        let momentum = match (&speeds, &self.momentum_rates) {
            (Cow::Borrowed(_), Some((key, rates)))
                if *key == momentum_key(airframe, self.rotors) =>
            {
                Some(rates.as_slice())
            }
            _ => None,
        };
        let chunk = n.div_ceil(threads.clamp(1, 16));
        let mut channels = out.each_mut().map(|c| c.chunks_mut(chunk));
        let mut kept_store;
        let mut store_chunks = match wrenches {
            Wrenches::Store(kept) => {
                kept.clear();
                kept.resize(n, Wrench::default());
                kept_store = Some(kept.chunks_mut(chunk));
                None
            }
            Wrenches::Reuse(kept) => {
                assert_eq!(kept.len(), n, "reused wrenches of another segment");
                kept_store = None;
                Some(kept.chunks(chunk))
            }
            Wrenches::Compute => {
                kept_store = None;
                None
            }
        };
        let mut jobs = Vec::new();
        for start in (0..n).step_by(chunk) {
            let outs: [&mut [f64]; 6] = std::array::from_fn(|c| channels[c].next().unwrap());
            let source = match (&mut kept_store, &mut store_chunks) {
                (Some(store), _) => RangeWrenches::Store(store.next().unwrap()),
                (None, Some(reuse)) => RangeWrenches::Reuse(reuse.next().unwrap()),
                (None, None) => RangeWrenches::Compute,
            };
            jobs.push((start, outs, source));
        }
        let run = |(start, outs, source): (usize, [&mut [f64]; 6], RangeWrenches<'_>)| {
            let cached = Cached {
                still_air,
                momentum,
            };
            self.predict_range(model, &speeds, cached, start, outs, source)
        };
        if jobs.len() == 1 {
            jobs.into_iter().for_each(run);
        } else {
            std::thread::scope(|scope| {
                let mut jobs = jobs.into_iter();
                let first = jobs.next().unwrap();
                let handles: Vec<_> = jobs.map(|job| scope.spawn(|| run(job))).collect();
                run(first);
                for h in handles {
                    h.join().expect("a prediction worker panicked");
                }
            });
        }
    }

    /// The predictions of the samples `start..start + out[0].len()` (see
    /// [`Segment::predict_parallel`]).
    fn predict_range(
        &self,
        model: &CorrectedModel,
        speeds: &[f64],
        cached: Cached<'_>,
        start: usize,
        out: [&mut [f64]; 6],
        mut wrenches: RangeWrenches<'_>,
    ) {
        let airframe = &model.vehicle.airframe;
        let wind = model.wind_world_m_s;
        let m = self.rotors;
        let n = self.len();
        let inertia = &airframe.inertia_kg_m2;
        let parasitic = &airframe.effects.parasitic_drag;
        let spin_up = airframe.rotor_momentum_exchange && n >= 2 && m > 0;
        for i in 0..out[0].len() {
            let k = start + i;
            let state = &self.states[k];
            let omega = state.angular_velocity_body_rad_s;
            let (airspeed_body, mut body_force) = match cached.still_air {
                Some(forces) => (state.velocity_body_m_s, forces[k]),
                None => {
                    let airspeed = state.velocity_body_m_s - state.attitude.inverse() * wind;
                    (
                        airspeed,
                        airframe
                            .aerodynamics
                            .force(&airspeed, airframe.air_density_kg_m3),
                    )
                }
            };
            if parasitic.enabled {
                let speed = airspeed_body.norm();
                for a in 0..3 {
                    body_force[a] -= 0.5
                        * airframe.air_density_kg_m3
                        * parasitic.area_m2[a]
                        * speed
                        * airspeed_body[a];
                }
            }
            let wrench = match &mut wrenches {
                RangeWrenches::Reuse(kept) => kept[i],
                _ => {
                    let environment = RotorEnvironment {
                        airspeed_body_m_s: airspeed_body,
                        angular_velocity_body_rad_s: omega,
                        height_m: state.position_m.z + airframe.centre_of_mass_height_m,
                        world_up_in_body: self.world_up_in_body[k],
                    };
                    airframe.rotor_wrench(&speeds[k * m..(k + 1) * m], &environment)
                }
            };
            if let RangeWrenches::Store(kept) = &mut wrenches {
                kept[i] = wrench;
            }
            let force = wrench.force_n + body_force;
            let f = force / airframe.mass_kg + model.accel_bias_m_s2;
            let mut torque = wrench.torque_n_m - omega.cross(&(inertia * omega));
            if spin_up {
                torque -= match cached.momentum {
                    Some(rates) => rates[k],
                    None => self.rotor_momentum_rate(airframe, speeds, k),
                };
            }
            let a = airframe.inertia_inverse * torque;
            for c in 0..3 {
                out[c][i] = f[c];
                out[c + 3][i] = a[c];
            }
        }
    }
}

/// [`Wrenches`] for one range of samples.
enum RangeWrenches<'a> {
    Compute,
    Store(&'a mut [Wrench]),
    Reuse(&'a [Wrench]),
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor::dynamics::PlantInputs;

    /// The analysis's own prediction loop is `Multirotor::evaluate`, sample by sample, with
    /// and without wind, parasitic drag, lag and battery sag.
    #[test]
    fn fast_prediction_equals_evaluate() {
        let preset = multirotor::Preset::shipped("crazyflie21-brushed").unwrap();
        let mut scenario = super::super::synthetic::Scenario::new(
            preset.clone(),
            super::super::synthetic::Trajectory::Excitation {
                amplitude_m: 1.6,
                height_m: 1.0,
            },
            3,
        );
        scenario.duration_s = 4.0;
        let log = scenario.generate().unwrap();
        let base = preset.build().unwrap().airframe;
        let mut segment = Segment::from_log(&log, 0..log.len());
        segment.cache_still_air(&base);
        let mut thetas = vec![[0.0; PARAMETER_COUNT]];
        let mut t = [0.0; PARAMETER_COUNT];
        for (i, v) in [
            (0, 1e-6),
            (1, 1e-6),
            (2, -0.1),
            (4, 1e-3),
            (8, 0.05),
            (9, 0.02),
        ] {
            t[i] = v;
        }
        t[13] = 0.002;
        thetas.push(t);
        t[16] = 1.0;
        t[22] = 0.03;
        t[23] = 0.5;
        thetas.push(t);
        for theta in &thetas {
            let model = corrected_model(&base, theta);
            let fast = segment.predict_raw(&model);
            let speeds = segment.effective_speeds(&model);
            for k in (0..segment.len()).step_by(7) {
                let inputs = PlantInputs {
                    rotor_speeds_rad_s: speeds[k].clone(),
                    wind_world_m_s: model.wind_world_m_s,
                };
                let e = model.vehicle.evaluate(&segment.states[k], &inputs);
                let f = e.specific_force_body_m_s2 + model.accel_bias_m_s2;
                // The spin-up reaction, which `evaluate` leaves to the step
                // (`Multirotor::advance` hands it to the body as an impulse):
                // -I^-1 sum s_i J_i dW_i/dt n_i with the centred difference of the speeds.
                let airframe = &model.vehicle.airframe;
                let (a0, a1) = (k.saturating_sub(1), (k + 1).min(segment.len() - 1));
                let span = (a1 - a0) as f64 * segment.dt_s;
                let rate: Vector3<f64> = airframe
                    .rotors
                    .iter()
                    .enumerate()
                    .map(|(r, rotor)| {
                        rotor.spin.sign()
                            * rotor.rotor_inertia_kg_m2
                            * rotor.axis
                            * (speeds[a1][r] - speeds[a0][r])
                            / span
                    })
                    .sum();
                let spin_up = -(airframe.inertia_inverse * rate);
                for c in 0..3 {
                    assert!((fast[c][k] - f[c]).abs() <= 1e-12 * (1.0 + f[c].abs()));
                    let a = e.angular_acceleration_rad_s2[c] + spin_up[c];
                    assert!((fast[c + 3][k] - a).abs() <= 1e-12 * (1.0 + a.abs()));
                }
            }
        }
    }
}
