//! DC motor and battery against their closed forms.

mod common;

use multirotor::battery::{Battery, BatteryParameters};
use multirotor::motor::{DcMotor, MotorParameters, MotorState, PropellerLoad};

fn parameters() -> MotorParameters {
    MotorParameters {
        resistance_ohm: 1.2,
        inductance_h: 0.0,
        back_emf_constant_v_s_rad: 6.0e-4,
        torque_constant_n_m_a: 6.0e-4,
        motor_inertia_kg_m2: 5.0e-9,
        gear_ratio: 4.0,
        gearbox_efficiency: 0.9,
        max_voltage_v: 4.2,
    }
}

fn load(d: f64) -> PropellerLoad {
    PropellerLoad {
        thrust_coefficient_n_s2: 2.4e-7,
        drag_torque_coefficient_n_m_s2: d,
        propeller_inertia_kg_m2: 2.4e-8,
        diameter_m: 0.085,
        advance_ratio: None,
    }
}

#[test]
fn step_response_without_load_is_the_analytic_first_order_solution() {
    let motor = DcMotor::new(parameters(), load(0.0)).unwrap();
    let p = &motor.parameters;
    let voltage = 3.0;
    // (2-64) with d = 0: w' = (-a w + c v) / J, so w(t) = (c v / a)(1 - exp(-t / tau)).
    let a = p.torque_constant_n_m_a
        * p.back_emf_constant_v_s_rad
        * p.gearbox_efficiency
        * p.gear_ratio.powi(2)
        / p.resistance_ohm;
    let c = p.torque_constant_n_m_a * p.gearbox_efficiency * p.gear_ratio / p.resistance_ohm;
    let final_speed = c * voltage / a;
    let tau = motor.equivalent_inertia_kg_m2() / a;
    assert!((tau - motor.time_constant_without_load_s()).abs() < 1e-15);
    let mut state = MotorState::default();
    let dt = tau / 200.0;
    for k in 1..=2000 {
        motor.step(&mut state, voltage, 4.2, dt, 1);
        let t = k as f64 * dt;
        let expected = final_speed * (1.0 - (-t / tau).exp());
        let error = (state.rotor_speed_rad_s - expected).abs() / final_speed;
        assert!(
            error < 1e-10,
            "t = {t:e}: speed {} expected {expected}",
            state.rotor_speed_rad_s
        );
    }
}

#[test]
fn steady_state_equals_the_closed_form_of_2_64() {
    for inductance in [0.0, 2e-5] {
        let mut parameters = parameters();
        parameters.inductance_h = inductance;
        let motor = DcMotor::new(parameters, load(1.44e-9)).unwrap();
        let voltage = 3.7;
        let mut state = MotorState::default();
        for _ in 0..4000 {
            motor.step(&mut state, voltage, 4.2, 1e-4, 4);
        }
        let closed_form = motor.steady_speed(voltage);
        // (2-64) at w' = 0: d w^2 + a w - c v = 0.
        let p = &motor.parameters;
        let residual = 1.44e-9 * closed_form.powi(2)
            + p.torque_constant_n_m_a
                * p.back_emf_constant_v_s_rad
                * p.gearbox_efficiency
                * p.gear_ratio.powi(2)
                / p.resistance_ohm
                * closed_form
            - p.torque_constant_n_m_a * p.gearbox_efficiency * p.gear_ratio / p.resistance_ohm
                * voltage;
        assert!(residual.abs() < 1e-15, "closed form residual {residual:e}");
        assert!(
            common::relative_error(state.rotor_speed_rad_s, closed_form) < 1e-9,
            "L = {inductance}: simulated {} closed form {closed_form}",
            state.rotor_speed_rad_s
        );
        assert!(common::relative_error(motor.steady_voltage(closed_form), voltage) < 1e-12);
        let outputs = motor.outputs(&state, voltage, 4.2, 0.0);
        assert!(
            common::relative_error(outputs.current_a, motor.steady_current(closed_form)) < 1e-6
        );
        assert!((outputs.electrical_power_w - voltage * outputs.current_a).abs() < 1e-12);
    }
}

#[test]
fn terminal_voltage_cannot_exceed_the_supply() {
    let motor = DcMotor::new(parameters(), load(1.44e-9)).unwrap();
    assert_eq!(motor.terminal_voltage(5.0, 3.6), 3.6);
    assert_eq!(motor.terminal_voltage(5.0, 9.0), 4.2);
    assert_eq!(motor.terminal_voltage(-1.0, 3.6), 0.0);
    let mut sagging = MotorState::default();
    let mut full = MotorState::default();
    for _ in 0..1000 {
        motor.step(&mut sagging, 4.2, 3.3, 1e-3, 1);
        motor.step(&mut full, 4.2, 4.2, 1e-3, 1);
    }
    assert!(common::relative_error(sagging.rotor_speed_rad_s, motor.steady_speed(3.3)) < 1e-9);
    assert!(sagging.rotor_speed_rad_s < full.rotor_speed_rad_s);
}

fn battery() -> Battery {
    Battery::new(BatteryParameters {
        capacity_ah: 0.5,
        internal_resistance_ohm: 0.15,
        cells: 1,
        initial_state_of_charge: 1.0,
        ocv_per_cell_v: vec![3.3, 3.7, 4.2],
        ocv_soc: vec![0.0, 0.5, 1.0],
    })
    .unwrap()
}

#[test]
fn battery_sags_with_current_and_discharges_by_coulomb_counting() {
    let battery = battery();
    assert_eq!(battery.open_circuit_voltage(1.0), 4.2);
    assert!((battery.open_circuit_voltage(0.75) - 3.95).abs() < 1e-12);
    assert!((battery.terminal_voltage(0.75, 2.0) - (3.95 - 0.3)).abs() < 1e-12);
    // 2 A for 15 min is 0.5 Ah: exactly the whole capacity.
    let mut soc = 1.0;
    for _ in 0..900 {
        soc = battery.step(soc, 2.0, 1.0);
    }
    assert!(
        soc.abs() < 1e-12,
        "state of charge after the rated charge: {soc}"
    );
    // Energy between two states of charge is the integral of the (piecewise linear) OCV.
    let expected = 0.5 * 3600.0 * (0.5 * (3.3 + 3.7) / 2.0 + 0.5 * (3.7 + 4.2) / 2.0);
    assert!(common::relative_error(battery.energy_between_j(0.0, 1.0), expected) < 1e-6);
}
