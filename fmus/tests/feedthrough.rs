//! Direct feedthrough in Step Mode: setting inputs and reading an output that depends on them
//! (the layer's evaluate_outputs hook) gives the value for the new inputs without a doStep,
//! while outputs without feedthrough (positions, velocities, the motor's speed) stay put.

mod common;

use common::Host;
use fmi_export::Status;
use multirotor::{trim, Preset};

const DT: f64 = 1e-3;
const STATE: [&str; 19] = [
    "x", "y", "z", "phi", "theta", "psi", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "u", "v", "w",
    "p", "q", "r",
];

#[test]
fn plant_specific_force_follows_new_rotor_speeds_without_a_step() {
    let preset = Preset::shipped("syma-x5c").unwrap();
    let hover = trim::hover(&preset.build().unwrap())
        .unwrap()
        .rotor_speeds_rad_s;
    let mut host = Host::new::<multirotor_fmus::Quadrotor>("feedthrough");
    assert_eq!(host.set("z_start", 1.0), Status::Ok);
    for (i, w) in hover.iter().enumerate() {
        host.set(&format!("rotor_speed_{}", i + 1), *w);
    }
    host.initialize();
    for _ in 0..20 {
        host.step(DT);
    }
    let g = preset.body.gravity_m_s2;
    let az_before = host.get("az");
    assert!(
        (az_before - g).abs() < 1e-9,
        "hovering: az = g ({az_before})"
    );
    let state_before: Vec<f64> = STATE.iter().map(|n| host.get(n)).collect();
    let time = host.inst.time();

    // 10 % faster rotors: thrust and specific force grow by 1.21.
    for (i, w) in hover.iter().enumerate() {
        assert_eq!(
            host.set(&format!("rotor_speed_{}", i + 1), 1.1 * w),
            Status::Ok
        );
    }
    let az = host.get("az");
    let expected = 1.21 * az_before;
    assert!(
        (az - expected).abs() < 1e-9 * expected,
        "az {az} must reflect the new rotor speeds ({expected}) before any doStep"
    );
    let state_after: Vec<f64> = STATE.iter().map(|n| host.get(n)).collect();
    for (k, name) in STATE.iter().enumerate() {
        assert!(
            state_before[k].to_bits() == state_after[k].to_bits(),
            "{name} changed without a step: {} -> {}",
            state_before[k],
            state_after[k]
        );
    }
    assert_eq!(host.inst.time(), time, "no time passed");

    // Wind reaches the airspeed at once as well.
    assert_eq!(host.set("wind_x", 3.0), Status::Ok);
    let airspeed = host.get("airspeed");
    assert!(
        (airspeed - 3.0).abs() < 1e-9,
        "airspeed {airspeed} with 3 m/s wind while hovering"
    );

    // The step then uses the new inputs: the vehicle climbs.
    host.step(DT);
    assert!(
        host.get("vz") > 0.0,
        "climbs after the step with faster rotors"
    );
}

#[test]
fn motor_current_follows_a_new_voltage_without_a_step() {
    let mut host = Host::new::<multirotor_fmus::Motor>("motor");
    assert_eq!(host.set("voltage", 2.0), Status::Ok);
    host.initialize();
    for _ in 0..300 {
        host.step(DT);
    }
    let speed = host.get("rotor_speed");
    let current = host.get("current");
    assert_eq!(host.set("voltage", 3.0), Status::Ok);
    let new_current = host.get("current");
    // Inductance 0: i = (v - K_E N w) / R, at the unchanged speed.
    let r = host.get("resistance");
    let back_emf = host.get("back_emf_constant") * host.get("gear_ratio") * speed;
    let expected = (3.0 - back_emf) / r;
    assert!(
        (new_current - expected).abs() < 1e-9 * expected.abs(),
        "current {new_current} for 3 V at {speed} rad/s, expected {expected} (was {current})"
    );
    assert_eq!(
        host.get("rotor_speed").to_bits(),
        speed.to_bits(),
        "speed is a state"
    );
}
