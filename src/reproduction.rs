//! The thesis's printed claims beside what the model computes.
//!
//! Each line of the report is `claim | thesis value | model value | note`. The step tests come
//! from [`crate::simulation`]; the static claims are computed here.

use crate::error::ModelError;
use crate::preset::{Preset, Vehicle};
use crate::trim;
use nalgebra::{UnitQuaternion, Vector3};

/// One reproduced claim.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    pub name: String,
    pub thesis: String,
    pub model: String,
    pub note: String,
}

impl Claim {
    fn new(
        name: &str,
        thesis: impl Into<String>,
        model: impl Into<String>,
        note: impl Into<String>,
    ) -> Claim {
        Claim {
            name: name.to_string(),
            thesis: thesis.into(),
            model: model.into(),
            note: note.into(),
        }
    }
}

/// Forward (world x) force of all rotors at one common speed with the body pitched nose-down
/// by `pitch_rad` (N). This is the static estimate of thesis (3-1).
pub fn forward_force_at_pitch(vehicle: &Vehicle, rotor_speed_rad_s: f64, pitch_rad: f64) -> f64 {
    // Positive pitch about body y (left) turns the nose down in this frame.
    let attitude = UnitQuaternion::from_euler_angles(0.0, pitch_rad, 0.0);
    vehicle
        .airframe
        .rotors
        .iter()
        .map(|rotor| {
            let thrust = rotor.thrust_coefficient_n_s2 * rotor_speed_rad_s * rotor_speed_rad_s;
            (attitude * (thrust * rotor.axis)).dot(&Vector3::x())
        })
        .sum()
}

/// (3-1): forward thrust of the six-motor design over the quadrotor's at 15 deg nose-down,
/// every motor giving the same thrust.
pub fn forward_thrust_ratio(quad: &Vehicle, six_motor: &Vehicle, pitch_rad: f64) -> f64 {
    let speed = 1000.0;
    forward_force_at_pitch(six_motor, speed, pitch_rad)
        / forward_force_at_pitch(quad, speed, pitch_rad)
}

/// Steady electrical power of one motor at a terminal voltage (W).
pub fn full_throttle_power_w(vehicle: &Vehicle, voltage_v: f64) -> Result<f64, ModelError> {
    let motor = trim::motor_for_rotor(vehicle, 0)?;
    let speed = motor.steady_speed(voltage_v);
    Ok(voltage_v * motor.steady_current(speed))
}

/// Full-speed vertical thrust over weight with every motor at a terminal voltage.
pub fn thrust_to_weight_at(vehicle: &Vehicle, voltage_v: f64) -> Result<f64, ModelError> {
    let mut thrust = 0.0;
    for (index, rotor) in vehicle.airframe.rotors.iter().enumerate() {
        let motor = trim::motor_for_rotor(vehicle, index)?;
        let speed = motor.steady_speed(voltage_v).min(rotor.max_speed_rad_s);
        thrust += rotor.thrust_coefficient_n_s2 * speed * speed * rotor.axis.z.max(0.0);
    }
    Ok(thrust / (vehicle.airframe.mass_kg * vehicle.airframe.gravity_m_s2))
}

/// Terminal voltage of a full battery when every motor runs at full command: the fixed
/// point of `v = OCV(1) - R_int * sum_i i_i(v)` (a contraction: the current grows slowly
/// with the voltage).
pub fn full_throttle_terminal_voltage(vehicle: &Vehicle) -> Result<f64, ModelError> {
    let motors = (0..vehicle.airframe.rotor_count())
        .map(|i| trim::motor_for_rotor(vehicle, i))
        .collect::<Result<Vec<_>, _>>()?;
    let open_circuit = vehicle.battery.open_circuit_voltage(1.0);
    let mut voltage = open_circuit;
    for _ in 0..200 {
        let current: f64 = motors
            .iter()
            .map(|m| m.steady_current(m.steady_speed(voltage)))
            .sum();
        voltage = 0.5 * voltage + 0.5 * vehicle.battery.terminal_voltage(1.0, current);
    }
    Ok(voltage)
}

/// The static claims: (3-1) and Table 4-1.
pub fn static_claims() -> Result<Vec<Claim>, ModelError> {
    let quad = Preset::shipped("syma-x5c")?.build()?;
    let six = Preset::shipped("six-motor")?.build()?;
    let thesis_quad = Preset::shipped("thesis-quad")?.build()?;
    let thesis_six = Preset::shipped("thesis-six-motor")?.build()?;
    let pitch = 15f64.to_radians();
    let mut claims = vec![
        Claim::new(
            "(3-1) forward thrust ratio six-motor/quad at 15 deg",
            "2.92",
            format!("{:.3}", forward_thrust_ratio(&quad, &six, pitch)),
            format!(
                "consistent presets; thesis presets give {:.3}. Exact value (4 sin 15 + 2 cos 15)/(4 sin 15) = {:.3}: the thesis rounds 4 cos 75 = 1.035 to 1",
                forward_thrust_ratio(&thesis_quad, &thesis_six, pitch),
                (4.0 * pitch.sin() + 2.0 * pitch.cos()) / (4.0 * pitch.sin())
            ),
        ),
    ];
    let hover = trim::hover(&quad)?;
    claims.push(Claim::new(
        "Table 4-1 SYMA X5C mass",
        "98 g",
        format!("{:.1} g", quad.airframe.mass_kg * 1e3),
        "syma-x5c preset",
    ));
    claims.push(Claim::new(
        "Table 4-1 flight time on 500 mAh",
        "6-8 min",
        format!("{:.2} min", hover.endurance_s / 60.0),
        format!(
            "hover at {:.0} rad/s, {:.2} A total, {:.0} % of the charge used",
            hover.rotor_speeds_rad_s[0],
            hover.total_current_a,
            trim::USABLE_CHARGE_FRACTION * 100.0
        ),
    ));
    for voltage in [3.7, 4.2] {
        claims.push(Claim::new(
            &format!("Table 4-1 motor power at full throttle, {voltage} V at the terminals"),
            "<= 7.4 W",
            format!("{:.2} W", full_throttle_power_w(&quad, voltage)?),
            "steady state of (2-64) at that terminal voltage",
        ));
    }
    let sagged = full_throttle_terminal_voltage(&quad)?;
    claims.push(Claim::new(
        "Table 4-1 motor power at full throttle, full 1S cell",
        "<= 7.4 W",
        format!("{:.2} W", full_throttle_power_w(&quad, sagged)?),
        format!(
            "all motors at full command from a full cell: the terminal voltage sags to {sagged:.2} V through the internal resistance"
        ),
    ));
    claims.push(Claim::new(
        "hover margin: full-throttle thrust / weight at 3.7 V",
        "hovers on 3.7 V",
        format!("{:.2}", thrust_to_weight_at(&quad, 3.7)?),
        format!("hover needs {:.2} V per motor", hover.voltages_v[0]),
    ));
    Ok(claims)
}

/// Formats claims as an aligned text table.
pub fn format_table(claims: &[Claim]) -> String {
    let widths = [
        claims
            .iter()
            .map(|c| c.name.len())
            .max()
            .unwrap_or(0)
            .max(5),
        claims
            .iter()
            .map(|c| c.thesis.len())
            .max()
            .unwrap_or(0)
            .max(6),
        claims
            .iter()
            .map(|c| c.model.len())
            .max()
            .unwrap_or(0)
            .max(5),
    ];
    let mut out = format!(
        "{:<w0$} | {:<w1$} | {:<w2$} | note\n",
        "claim",
        "thesis",
        "model",
        w0 = widths[0],
        w1 = widths[1],
        w2 = widths[2]
    );
    out.push_str(&format!(
        "{}\n",
        "-".repeat(widths.iter().sum::<usize>() + 12)
    ));
    for claim in claims {
        out.push_str(&format!(
            "{:<w0$} | {:<w1$} | {:<w2$} | {}\n",
            claim.name,
            claim.thesis,
            claim.model,
            claim.note,
            w0 = widths[0],
            w1 = widths[1],
            w2 = widths[2]
        ));
    }
    out
}
