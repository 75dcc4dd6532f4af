//! `canHandleVariableCommunicationStepSize="true"` (every FMU, `fmus/src/info.rs`): the plants,
//! the motor and the battery are stepped with communication steps that change every step
//! (0.5, 1 and 1.7 ms in turn, none a multiple of the others' sub-steps) and compared with the
//! physics core (`multirotor`) advanced by the same steps. A model that assumed a fixed step
//! (a step size cached at the first doStep, sub-steps counted for 1 ms, an integrator that
//! ignores h) differs from the in-process model by far more than rounding.

mod common;

use common::{inputs_at, plant_inputs, plant_outputs_in_process, relative_difference, Host};
use multirotor::dynamics::DEFAULT_MAX_STEP_S;
use multirotor::dynamics::{substep_count, Multirotor, RigidBodyState};
use multirotor::motor::MotorState;
use multirotor::{trim, Preset};
use nalgebra::Vector3;

/// The communication steps, in turn.
const STEPS_S: [f64; 3] = [0.5e-3, 1e-3, 1.7e-3];
const STEP_COUNT: usize = 300;
const TOLERANCE: f64 = 1e-12;
const Z_START_M: f64 = 1.0;

fn step_size(n: usize) -> f64 {
    STEPS_S[n % STEPS_S.len()]
}

/// Worst relative difference so far, with where it was.
#[derive(Default)]
struct Worst(f64, String);

impl Worst {
    fn compare(&mut self, what: &str, n: usize, fmu: f64, core: f64) {
        let d = relative_difference(fmu, core);
        if !(d <= self.0) {
            self.0 = if d.is_nan() { f64::INFINITY } else { d };
            self.1 = format!("{what} after step {n}: FMU {fmu}, multirotor {core}");
        }
    }

    fn check(&self, id: &str) {
        eprintln!(
            "{id}: {STEP_COUNT} steps of {STEPS_S:?} s in turn: max relative difference to multirotor {:.3e} {}",
            self.0, self.1
        );
        assert!(self.0 <= TOLERANCE, "{id}: {}", self.1);
    }
}

fn set_inputs(host: &mut Host, id: &str, n: usize) {
    for (name, x) in inputs_at(id, n) {
        let status = host.set(name, x);
        assert!(
            matches!(status, fmi_export::Status::Ok | fmi_export::Status::Warning),
            "{id}: set {name} = {x}: {status:?}"
        );
    }
}

fn plant<M: fmi_export::FmuModel>(id: &str, preset: &str, rotors: usize) {
    let mut host = Host::new::<M>(id);
    assert_eq!(host.id(), id);
    assert_eq!(host.set("z_start", Z_START_M), fmi_export::Status::Ok);
    host.initialize();
    let vehicle = Preset::shipped(preset).unwrap().build().unwrap();
    let mut model = Multirotor::new(
        vehicle.airframe,
        RigidBodyState::at_rest(Vector3::new(0.0, 0.0, Z_START_M), 0.0, 0.0, 0.0),
    );
    let mut worst = Worst::default();
    let mut time = 0.0;
    for n in 0..STEP_COUNT {
        let h = step_size(n);
        set_inputs(&mut host, id, n);
        host.step(h);
        let inputs = plant_inputs(id, n, rotors);
        model.advance(&inputs, h, DEFAULT_MAX_STEP_S);
        time += h;
        worst.compare("time", n, host.inst.time(), time);
        const COMPARED: [&str; 12] = [
            "x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r",
        ];
        for (name, core) in plant_outputs_in_process(&model, &inputs, n as u64)
            .into_iter()
            .filter(|(name, _)| COMPARED.contains(name))
        {
            worst.compare(name, n, host.get(name), core);
        }
    }
    let moved = (model.state.position_m - Vector3::new(0.0, 0.0, Z_START_M)).norm();
    assert!(
        moved > 0.01,
        "{id}: the inputs must move the vehicle ({moved} m)"
    );
    worst.check(id);
}

#[test]
fn quadrotor_with_changing_steps_follows_the_physics_core() {
    plant::<multirotor_fmus::Quadrotor>("Quadrotor", "syma-x5c", 4);
}

#[test]
fn six_motor_with_changing_steps_follows_the_physics_core() {
    plant::<multirotor_fmus::SixMotor>("SixMotor", "six-motor", 6);
}

#[test]
fn motor_with_changing_steps_follows_the_physics_core() {
    let id = "Motor";
    let mut host = Host::new::<multirotor_fmus::Motor>(id);
    host.initialize();
    let preset = Preset::shipped("syma-x5c").unwrap();
    let vehicle = preset.build().unwrap();
    let motor = trim::motor_for_rotor(&vehicle, 0).unwrap();
    // The FMU's sub-step bound: the in-process motor takes the same number of RK4 sub-steps
    // of each communication step.
    let max_step = motor.max_rk4_step_s();
    let mut state = MotorState {
        rotor_speed_rad_s: 0.0,
        current_a: if motor.parameters.inductance_h > 0.0 {
            0.0
        } else {
            motor.algebraic_current(0.0, 0.0)
        },
    };
    let mut supply = preset.motor.max_voltage_v;
    let mut voltage = 0.0;
    let mut worst = Worst::default();
    for n in 0..STEP_COUNT {
        let h = step_size(n);
        set_inputs(&mut host, id, n);
        for (name, x) in inputs_at(id, n) {
            match name {
                "voltage" => voltage = x,
                "supply_voltage" => supply = x,
                _ => {}
            }
        }
        host.step(h);
        motor.step(&mut state, voltage, supply, h, substep_count(h, max_step));
        worst.compare(
            "rotor_speed",
            n,
            host.get("rotor_speed"),
            state.rotor_speed_rad_s,
        );
        worst.compare("current", n, host.get("current"), state.current_a);
    }
    assert!(
        state.rotor_speed_rad_s > 100.0,
        "the motor must spin up ({} rad/s)",
        state.rotor_speed_rad_s
    );
    worst.check(id);
}

#[test]
fn battery_with_changing_steps_follows_the_physics_core() {
    let id = "Battery";
    let mut host = Host::new::<multirotor_fmus::Battery>(id);
    host.initialize();
    let preset = Preset::shipped("syma-x5c").unwrap();
    let battery = multirotor::battery::Battery::new(preset.battery.clone()).unwrap();
    let mut soc = preset.battery.initial_state_of_charge;
    let mut energy = 0.0;
    let mut worst = Worst::default();
    for n in 0..STEP_COUNT {
        let h = step_size(n);
        set_inputs(&mut host, id, n);
        let current: f64 = inputs_at(id, n).iter().map(|(_, x)| x).sum();
        host.step(h);
        // Energy at the terminals over the step, then Coulomb counting over h.
        energy += battery.terminal_voltage(soc, current) * current * h;
        soc = battery.step(soc, current, h);
        worst.compare("state_of_charge", n, host.get("state_of_charge"), soc);
        worst.compare("energy_drawn", n, host.get("energy_drawn"), energy);
    }
    assert!(energy > 0.0 && soc < preset.battery.initial_state_of_charge);
    worst.check(id);
}
