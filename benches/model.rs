//! The model's own cost (the floor under every FMU and master number) and how it grows with
//! the number of rotors. `cargo bench --bench model` (or `tools/bench model`).
//!
//! - `evaluate`: one right-hand side `Multirotor::evaluate` of the six-motor plant (preset
//!   `six-motor`) in flight at 5 m, moving (so the aerodynamic table is interpolated), rotors
//!   at the hover trim.
//! - `rk4 step`: one internal RK4 step `Multirotor::advance(inputs, 1 ms, 1 ms)` = four
//!   derivative evaluations plus the state update: exactly what one plant fmi2DoStep of 1 ms
//!   computes with the default `max_integration_step`.
//! - closed loop: `simulation::ClosedLoop::step` (cascaded controller + plant, ideal rotor
//!   speeds; and with DC motors + battery) per 1 ms control period, six-motor and quadrotor.
//! - rotor scaling: the RK4 step of synthetic airframes with 4, 6, 8 and 12 rotors (ring of
//!   vertical rotors, otherwise the six-motor numbers), with a least-squares line.

#[path = "common/bench_util.rs"]
mod bench_util;

use bench_util::*;
use multirotor::control::{CascadedController, CascadedGains, Reference};
use multirotor::dynamics::{Multirotor, PlantInputs, RigidBodyState};
use multirotor::simulation::{Actuation, ClosedLoop, SimulationConfig};
use multirotor::{trim, Preset};
use nalgebra::Vector3;

fn flying_state() -> RigidBodyState {
    let mut s = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 5.0), 0.05, -0.08, 0.3);
    s.velocity_body_m_s = Vector3::new(2.0, 0.3, -0.2);
    s.angular_velocity_body_rad_s = Vector3::new(0.1, -0.05, 0.02);
    s
}

/// A synthetic airframe: `n` vertical rotors on a ring of radius 0.1 m, alternating spin,
/// the six-motor body, propeller, motor and battery.
pub fn ring_preset(n: usize) -> Preset {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/presets/six-motor.toml"
    ))
    .expect("presets/six-motor.toml");
    // Keep everything but the rotor list.
    let mut text = String::new();
    let mut skipping = false;
    for line in base.lines() {
        if line.starts_with("[[rotor]]") {
            skipping = true;
            continue;
        }
        if skipping && line.starts_with('[') {
            skipping = false;
        }
        if !skipping {
            text.push_str(line);
            text.push('\n');
        }
    }
    text = text.replace("name = \"six-motor\"", &format!("name = \"ring-{n}\""));
    for i in 0..n {
        let a = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / n as f64;
        text.push_str(&format!(
            "\n[[rotor]]\nposition_m = [{:.6}, {:.6}, 0.0]\naxis = [0.0, 0.0, 1.0]\nspin = \"{}\"\n",
            0.1 * a.cos(),
            0.1 * a.sin(),
            if i % 2 == 0 { "ccw" } else { "cw" }
        ));
    }
    Preset::from_toml_str(&text, &format!("ring-{n}")).expect("synthetic preset parses")
}

fn plant(preset: &Preset) -> (Multirotor, PlantInputs) {
    let vehicle = preset.build().expect("preset builds");
    let speeds = trim::hover(&vehicle)
        .map(|t| t.rotor_speeds_rad_s)
        .unwrap_or_else(|_| vec![1000.0; vehicle.airframe.rotor_count()]);
    (
        Multirotor::new(vehicle.airframe, flying_state()),
        PlantInputs::hovering(speeds),
    )
}

fn closed_loop(preset: &str, actuation: Actuation) -> ClosedLoop {
    let vehicle = Preset::shipped(preset).unwrap().build().unwrap();
    let controller = CascadedController::new(&vehicle.airframe, CascadedGains::default()).unwrap();
    let config = SimulationConfig {
        actuation,
        log_every: 0,
        ..Default::default()
    };
    let initial = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0, 0.0, 0.0);
    ClosedLoop::new(&vehicle, Box::new(controller), initial, config).unwrap()
}

fn main() {
    // `cargo bench` passes `--bench`; a name filter may follow.
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with("--"));
    let want = |name: &str| filter.as_deref().is_none_or(|f| name.contains(f));
    let samples: usize = std::env::var("BENCH_SAMPLES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(21);
    println!("machine: {}", machine());

    if want("floor") {
        println!("\n== the floor: six-motor plant (preset six-motor) ==");
        let (vehicle, inputs) = plant(&Preset::shipped("six-motor").unwrap());
        let state = vehicle.state;
        let eval_vehicle = vehicle.clone();
        let mut stepping = vehicle.clone();
        let mut n = 0u32;
        let mut evaluate = || {
            keep(eval_vehicle.evaluate(keep(&state), keep(&inputs)));
        };
        let mut step = || {
            stepping.advance(keep(&inputs), 1e-3, 1e-3);
            n += 1;
            if n == 1000 {
                // Stay in the same flight condition (1 s of free flight at most).
                stepping.state = state;
                n = 0;
            }
        };
        let r = interleaved(samples, 20.0, &mut [&mut evaluate, &mut step]);
        report("evaluate (one right-hand side)", &stats(&r[0]));
        report("rk4 step (advance 1 ms, max step 1 ms)", &stats(&r[1]));
        report_ratio("rk4 step / evaluate", &ratios(&r[1], &r[0]));
    }

    if want("closed_loop") {
        println!("\n== in-process closed loop (cascaded controller), per 1 ms period ==");
        let mut six = closed_loop("six-motor", Actuation::IdealRotorSpeeds);
        let mut six_dc = closed_loop("six-motor", Actuation::DcMotors);
        let mut quad = closed_loop("crazyflie21-brushed", Actuation::IdealRotorSpeeds);
        let (vehicle, inputs) = plant(&Preset::shipped("six-motor").unwrap());
        let mut floor = vehicle.clone();
        let state = vehicle.state;
        let reference = Reference::position(1.0, -0.5, 2.5, 0.2);
        let mut k = 0u32;
        let reset = move |cl: &mut ClosedLoop, k: &mut u32| {
            *k += 1;
            if *k == 5000 {
                *k = 0;
                cl.plant.state =
                    RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0, 0.0, 0.0);
            }
        };
        let (mut k2, mut k3, mut n) = (0u32, 0u32, 0u32);
        let mut f_six = || {
            six.step(&reference);
            reset(&mut six, &mut k);
        };
        let mut f_six_dc = || {
            six_dc.step(&reference);
            reset(&mut six_dc, &mut k2);
        };
        let mut f_quad = || {
            quad.step(&reference);
            reset(&mut quad, &mut k3);
        };
        let mut f_floor = || {
            floor.advance(keep(&inputs), 1e-3, 1e-3);
            n += 1;
            if n == 1000 {
                floor.state = state;
                n = 0;
            }
        };
        let r = interleaved(
            samples,
            20.0,
            &mut [&mut f_six, &mut f_six_dc, &mut f_quad, &mut f_floor],
        );
        report("ClosedLoop six-motor, ideal rotor speeds", &stats(&r[0]));
        report("ClosedLoop six-motor, DC motors + battery", &stats(&r[1]));
        report(
            "ClosedLoop quadrotor (crazyflie21-brushed), ideal",
            &stats(&r[2]),
        );
        report("rk4 step six-motor (peer)", &stats(&r[3]));
        report_ratio(
            "ClosedLoop six-motor ideal / rk4 step",
            &ratios(&r[0], &r[3]),
        );
        report_ratio("ClosedLoop six-motor DC / rk4 step", &ratios(&r[1], &r[3]));
    }

    if want("rotors") {
        println!("\n== rk4 step against the number of rotors (synthetic ring airframes) ==");
        let counts = [4usize, 6, 8, 12];
        let mut plants: Vec<(Multirotor, PlantInputs, RigidBodyState, u32)> = counts
            .iter()
            .map(|&n| {
                let (v, i) = plant(&ring_preset(n));
                let s = v.state;
                (v, i, s, 0)
            })
            .collect();
        let mut closures: Vec<Box<dyn FnMut() + '_>> = plants
            .iter_mut()
            .map(|(v, i, s, k)| {
                Box::new(move || {
                    v.advance(keep(&*i), 1e-3, 1e-3);
                    *k += 1;
                    if *k == 1000 {
                        v.state = *s;
                        *k = 0;
                    }
                }) as Box<dyn FnMut()>
            })
            .collect();
        let mut refs: Vec<&mut dyn FnMut()> =
            closures.iter_mut().map(|c| c as &mut dyn FnMut()).collect();
        let r = interleaved(samples, 20.0, &mut refs);
        let medians: Vec<f64> = r.iter().map(|s| stats(s).median).collect();
        for (n, s) in counts.iter().zip(&r) {
            report(&format!("rk4 step, {n} rotors"), &stats(s));
        }
        for (k, n) in counts.iter().enumerate().skip(1) {
            report_ratio(
                &format!("rk4 step {n} rotors / 4 rotors"),
                &ratios(&r[k], &r[0]),
            );
        }
        let x: Vec<f64> = counts.iter().map(|&n| n as f64).collect();
        let (a, b, r2) = linear_fit(&x, &medians);
        println!("linear fit: {} + {} per rotor, R^2 = {r2:.4}", ns(a), ns(b));
        println!("FIT rk4_step_vs_rotors intercept_ns={a:.3} slope_ns={b:.3} r2={r2:.5}");
    }
}
