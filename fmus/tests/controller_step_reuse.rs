//! The controller FMU's fmi2DoStep reuses the sample that reading its outputs took for the
//! same inputs (fmus/src/controller.rs, `Evaluated`). Whether or not it reuses must not show:
//! an instance whose outputs are read before every step (the master's order: set, get,
//! doStep, so the step reuses the evaluation) and one that reads them for other inputs
//! before setting the real ones (the step must sample anew) give the same outputs, bit for
//! bit, for 2 s of a far target with the attitude rocking and the supply voltage sagging (the
//! integrators, the speed limits and the supply filter all take part).

mod common;

use common::Host;
use fmi_export::Status;

const DT: f64 = 1e-3;
const ROTORS: usize = 6;

/// Controller inputs at step `k`: a vehicle drifting and rocking near the origin, a far
/// target (speed-limited, pushers and tilt saturate), a battery sagging to 75 %.
fn inputs(k: usize, max_voltage: f64) -> Vec<(&'static str, f64)> {
    let t = k as f64 * DT;
    let roll = 0.05 * (7.0 * t).sin();
    let yaw = 0.3 * t;
    let (half_roll, half_yaw) = (0.5 * roll, 0.5 * yaw);
    vec![
        ("x", 0.2 * t),
        ("y", 0.01 * (3.0 * t).sin()),
        ("z", 1.0 + 0.05 * t),
        ("qw", half_roll.cos() * half_yaw.cos()),
        ("qx", half_roll.sin() * half_yaw.cos()),
        ("qy", -half_roll.sin() * half_yaw.sin()),
        ("qz", half_roll.cos() * half_yaw.sin()),
        ("vx", 0.2 + 0.1 * (2.0 * t).sin()),
        ("vy", 0.0),
        ("vz", 0.05),
        ("p", 0.35 * (7.0 * t).cos()),
        ("q", 0.02),
        ("r", 0.3),
        ("x_ref", 40.0),
        ("y_ref", 5.0),
        ("z_ref", 6.0),
        ("psi_ref", 1.0),
        (
            "supply_voltage",
            max_voltage * (1.0 - 0.25 * (t / 1.5).min(1.0)),
        ),
    ]
}

fn outputs(host: &mut Host) -> Vec<u64> {
    (1..=ROTORS)
        .flat_map(|i| [format!("voltage_{i}"), format!("rotor_speed_ref_{i}")])
        .map(|name| host.get(&name).to_bits())
        .collect()
}

#[test]
fn do_step_after_reading_outputs_equals_a_fresh_sample() {
    let mut reused = Host::new::<multirotor_fmus::SixMotorController>("reused");
    let mut fresh = Host::new::<multirotor_fmus::SixMotorController>("fresh");
    reused.initialize();
    fresh.initialize();
    let max_voltage = reused.get("supply_voltage");
    let mut differing_steps = 0;
    for k in 0..2000 {
        let now = inputs(k, max_voltage);
        // The master's order: inputs, outputs (evaluated and kept), doStep (reuses them).
        for (name, x) in &now {
            assert_eq!(reused.set(name, *x), Status::Ok);
        }
        let before_reused = outputs(&mut reused);
        // Outputs read for other inputs (z and the yaw reference moved), then the real
        // inputs set: the kept evaluation does not match, the step samples anew.
        for (name, x) in &now {
            let x = match *name {
                "z" => x + 0.5,
                "psi_ref" => x - 0.2,
                _ => *x,
            };
            assert_eq!(fresh.set(name, x), Status::Ok);
        }
        let before_fresh = outputs(&mut fresh);
        if before_fresh != before_reused {
            differing_steps += 1;
        }
        for (name, x) in &now {
            assert_eq!(fresh.set(name, *x), Status::Ok);
        }
        reused.step(DT);
        fresh.step(DT);
        assert_eq!(
            outputs(&mut reused),
            outputs(&mut fresh),
            "outputs after step {k} differ between the reused and the fresh sample"
        );
    }
    // The perturbed evaluation really was different (else the test could not fail).
    assert!(
        differing_steps > 1900,
        "the perturbed inputs changed the evaluated outputs in only {differing_steps} steps"
    );
}
