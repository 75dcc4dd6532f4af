//! DC motor and battery against their closed forms.

mod common;

use multirotor::battery::{Battery, BatteryParameters};
use multirotor::motor::{DcMotor, MotorDriver, MotorParameters, MotorState, PropellerLoad};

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
        driver: MotorDriver::Diode,
        driver_efficiency: 1.0,
        driver_quiescent_current_a: 0.0,
        no_load_current_a: 0.0,
        viscous_friction_n_m_s_rad: 0.0,
    }
}

fn with_driver(driver: MotorDriver) -> MotorParameters {
    MotorParameters {
        driver,
        ..parameters()
    }
}

/// (2-64) with d = 0, braking: a synchronous driver lets the current reverse, and the
/// gearbox then passes `N K_M i / eta` to the shaft, so the speed falls to the new steady
/// speed `v / (K_E N)` as `exp(-t / tau_b)`, `tau_b = R J eta / (K_M K_E N^2)` (eta = 0.9 makes
/// it differ from the driving time constant, which has `1 / eta`). The diode driver
/// cannot brake: with no drag the speed stays exactly where it was.
#[test]
fn synchronous_driver_brakes_as_the_closed_form_and_the_diode_coasts() {
    let motor = DcMotor::new(with_driver(MotorDriver::Synchronous), load(0.0)).unwrap();
    let p = motor.parameters.clone();
    let j = motor.equivalent_inertia_kg_m2();
    let tau_brake = p.resistance_ohm * j * p.gearbox_efficiency
        / (p.torque_constant_n_m_a * p.back_emf_constant_v_s_rad * p.gear_ratio.powi(2));
    let (start, voltage) = (1500.0, 2.0);
    let final_speed = voltage / (p.back_emf_constant_v_s_rad * p.gear_ratio);
    let mut state = MotorState {
        rotor_speed_rad_s: start,
        current_a: 0.0,
    };
    let dt = tau_brake / 200.0;
    let mut worst: f64 = 0.0;
    for k in 1..=2000 {
        motor.step(&mut state, voltage, 4.2, dt, 1);
        let t = k as f64 * dt;
        let expected = final_speed + (start - final_speed) * (-t / tau_brake).exp();
        worst = worst.max((state.rotor_speed_rad_s - expected).abs() / start);
        assert!(
            state.current_a < 0.0,
            "braking current must be negative, got {}",
            state.current_a
        );
    }
    assert!(worst < 1e-10, "largest relative error {worst:e}");
    // The driving time constant is a different number (the test can tell them apart).
    let tau_drive = motor.time_constant_without_load_s();
    assert!((tau_drive / tau_brake - 1.0 / 0.81).abs() < 1e-12);

    let diode = DcMotor::new(with_driver(MotorDriver::Diode), load(0.0)).unwrap();
    let mut coasting = MotorState {
        rotor_speed_rad_s: start,
        current_a: 0.0,
    };
    diode.step(&mut coasting, voltage, 4.2, 0.1, 100);
    assert_eq!(coasting.rotor_speed_rad_s, start);
    assert_eq!(coasting.current_a, 0.0);
}

/// The diode driver with drag: `J w' = -d w^2`, so `w(t) = w0 / (1 + d w0 t / J)`.
#[test]
fn diode_driver_coasts_down_under_drag_as_the_closed_form() {
    let d = 1.44e-9;
    let motor = DcMotor::new(with_driver(MotorDriver::Diode), load(d)).unwrap();
    let j = motor.equivalent_inertia_kg_m2();
    let start = 1500.0;
    let mut state = MotorState {
        rotor_speed_rad_s: start,
        current_a: 0.0,
    };
    let dt = 1e-4;
    for k in 1..=1000 {
        motor.step(&mut state, 0.5, 4.2, dt, 1);
        let t = k as f64 * dt;
        let expected = start / (1.0 + d * start * t / j);
        assert!(
            (state.rotor_speed_rad_s - expected).abs() / start < 1e-9,
            "t = {t}: {} vs {expected}",
            state.rotor_speed_rad_s
        );
        assert_eq!(state.current_a, 0.0);
    }
}

/// Energy balance while a synchronous driver brakes (drag and motor inertia off, so that
/// the only stores are the propeller's kinetic energy and the only sinks the winding and the
/// gearbox): `int v i dt = int R i^2 dt + int (N K_M i w)(1 - 1/eta) dt + dE_kin`, the
/// gearbox term being the braking loss. The electrical input is negative (energy returns to
/// the battery) and smaller in size than the kinetic energy given up.
#[test]
fn braking_energy_balance_closes() {
    let mut parameters = with_driver(MotorDriver::Synchronous);
    parameters.motor_inertia_kg_m2 = 0.0;
    let motor = DcMotor::new(parameters, load(0.0)).unwrap();
    let p = motor.parameters.clone();
    let j = motor.equivalent_inertia_kg_m2();
    let voltage = 2.0;
    let mut state = MotorState {
        rotor_speed_rad_s: 1500.0,
        current_a: 0.0,
    };
    let kinetic = |w: f64| 0.5 * j * w * w;
    let e0 = kinetic(state.rotor_speed_rad_s);
    let power = |w: f64| {
        let i = motor.algebraic_current(voltage, w);
        let electrical = voltage * i;
        let winding = p.resistance_ohm * i * i;
        let gearbox =
            p.gear_ratio * p.torque_constant_n_m_a * i * w * (1.0 / p.gearbox_efficiency - 1.0);
        (electrical, winding, -gearbox)
    };
    let (mut electrical, mut winding, mut gearbox) = (0.0, 0.0, 0.0);
    let dt = 1e-6;
    for _ in 0..20_000 {
        let before = power(state.rotor_speed_rad_s);
        motor.step(&mut state, voltage, 4.2, dt, 1);
        let after = power(state.rotor_speed_rad_s);
        electrical += 0.5 * (before.0 + after.0) * dt;
        winding += 0.5 * (before.1 + after.1) * dt;
        gearbox += 0.5 * (before.2 + after.2) * dt;
    }
    let released = e0 - kinetic(state.rotor_speed_rad_s);
    assert!(
        electrical < 0.0 && -electrical < released,
        "electrical {electrical}, released {released}"
    );
    assert!(winding > 0.0 && gearbox > 0.0);
    let imbalance = released + electrical - winding - gearbox;
    assert!(
        imbalance.abs() < 1e-6 * released,
        "released {released} J = returned {} J + winding {winding} J + gearbox {gearbox} J, off by {imbalance:e}",
        -electrical
    );
}

/// The driver draws from the supply the terminal power through its efficiency plus its
/// quiescent draw: at every duty `V_s I_s = v i / eta_d + V_s I_q` while the motor draws power,
/// and for a lossless driver `I_s = D i` exactly (the PWM mean of a current that flows from the
/// supply only during the on-time `D`). The steady hover point of the motor, at several
/// supply voltages (so several duties) and propeller loads.
#[test]
fn supply_power_is_terminal_power_over_driver_efficiency_at_several_duties() {
    let mut lossy = with_driver(MotorDriver::Synchronous);
    lossy.driver_efficiency = 0.92;
    lossy.driver_quiescent_current_a = 0.015;
    let lossy = DcMotor::new(lossy, load(1.44e-9)).unwrap();
    let ideal = DcMotor::new(with_driver(MotorDriver::Synchronous), load(1.44e-9)).unwrap();
    let mut duties = Vec::new();
    for speed in [300.0, 800.0, 1200.0] {
        let v = ideal.steady_voltage(speed);
        let i = ideal.steady_current(speed);
        for supply in [v, 3.0, 3.7, 4.2] {
            if supply < v {
                continue;
            }
            let duty = v / supply;
            duties.push(duty);
            let s_ideal = ideal.supply_current(v, i, supply);
            assert!(
                (s_ideal - duty * i).abs() <= 1e-15 * i,
                "duty {duty}: {s_ideal} A vs D i = {} A",
                duty * i
            );
            let s = lossy.supply_current(v, i, supply);
            let expected_w = v * i / 0.92 + supply * 0.015;
            assert!(
                (supply * s - expected_w).abs() <= 1e-14 * expected_w,
                "duty {duty}: supply power {} W vs {expected_w} W",
                supply * s
            );
            // The battery never pays less than the motor takes.
            assert!(supply * s > v * i);
            // The motor's outputs report the same supply current.
            let state = MotorState {
                rotor_speed_rad_s: speed,
                current_a: i,
            };
            let out = lossy.outputs(&state, v, supply, 0.0);
            assert!((out.supply_current_a - s).abs() <= 1e-12 * s);
        }
    }
    assert!(duties.iter().any(|&d| d < 0.3) && duties.contains(&1.0));
    // At full duty the supply current is the armature current (lossless, no quiescent).
    let v = ideal.steady_voltage(1200.0);
    assert_eq!(
        ideal.supply_current(v, ideal.steady_current(1200.0), v),
        ideal.steady_current(1200.0)
    );
    // No supply, no current.
    assert_eq!(lossy.supply_current(0.0, 0.0, 0.0), 0.0);
}

/// Energy conservation through braking, seen from the battery: a synchronous driver at a fixed
/// supply voltage brakes a propeller (drag and motor inertia off). The kinetic energy given up
/// goes into the winding, the gearbox, the driver's losses (`(1 - eta_d) |v i|` while the power
/// flows back) and its quiescent draw, and the rest into the supply:
/// `dE_kin = E_returned + E_winding + E_gearbox + E_driver + E_quiescent`, with the net
/// `E_returned = -int V_s I_s dt`.
#[test]
fn energy_is_conserved_from_the_propeller_to_the_battery_while_braking() {
    let mut parameters = with_driver(MotorDriver::Synchronous);
    parameters.motor_inertia_kg_m2 = 0.0;
    parameters.driver_efficiency = 0.9;
    parameters.driver_quiescent_current_a = 0.02;
    let motor = DcMotor::new(parameters, load(0.0)).unwrap();
    let p = motor.parameters.clone();
    let j = motor.equivalent_inertia_kg_m2();
    let (voltage, supply) = (2.0, 3.7);
    let mut state = MotorState {
        rotor_speed_rad_s: 1500.0,
        current_a: 0.0,
    };
    let kinetic = |w: f64| 0.5 * j * w * w;
    let e0 = kinetic(state.rotor_speed_rad_s);
    let power = |w: f64| {
        let i = motor.algebraic_current(voltage, w);
        let from_supply = supply * motor.supply_current(voltage, i, supply);
        let winding = p.resistance_ohm * i * i;
        let gearbox =
            -p.gear_ratio * p.torque_constant_n_m_a * i * w * (1.0 / p.gearbox_efficiency - 1.0);
        let driver = (1.0 - p.driver_efficiency) * (voltage * i).abs();
        let quiescent = supply * p.driver_quiescent_current_a;
        [from_supply, winding, gearbox, driver, quiescent]
    };
    let mut energy = [0.0; 5];
    let dt = 1e-6;
    for _ in 0..20_000 {
        let before = power(state.rotor_speed_rad_s);
        motor.step(&mut state, voltage, supply, dt, 1);
        let after = power(state.rotor_speed_rad_s);
        for k in 0..5 {
            energy[k] += 0.5 * (before[k] + after[k]) * dt;
        }
    }
    let [from_supply, winding, gearbox, driver, quiescent] = energy;
    let released = e0 - kinetic(state.rotor_speed_rad_s);
    assert!(
        from_supply < 0.0 && -from_supply < released,
        "supply {from_supply} J, released {released} J"
    );
    assert!(winding > 0.0 && gearbox > 0.0 && driver > 0.0 && quiescent > 0.0);
    let imbalance = released + from_supply - winding - gearbox - driver - quiescent;
    assert!(
        imbalance.abs() < 1e-6 * released,
        "released {released} J = returned {} J + winding {winding} J + gearbox {gearbox} J + driver {driver} J + quiescent {quiescent} J, off by {imbalance:e}",
        -from_supply
    );
}

/// A battery charged by a braking motor: the terminal voltage rises above the open-circuit
/// voltage by `R_int |i|` and the charge comes back exactly (Coulomb counting).
#[test]
fn battery_accepts_charging_current() {
    let battery = battery();
    let soc = 0.5;
    let ocv = battery.open_circuit_voltage(soc);
    let r = battery.parameters.internal_resistance_ohm;
    assert!((battery.terminal_voltage(soc, -2.0) - (ocv + 2.0 * r)).abs() < 1e-15);
    let charged = battery.step(soc, -2.0, 10.0);
    let expected = soc + 2.0 * 10.0 / (3600.0 * battery.parameters.capacity_ah);
    assert!(
        (charged - expected).abs() < 1e-15,
        "{charged} vs {expected}"
    );
    assert!((battery.step(soc, 2.0, 10.0) - soc + (charged - soc)).abs() < 1e-15);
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

/// Hover trim against the closed form of the battery side: with a flat open-circuit curve
/// `E` and internal resistance `R`, the drivers holding the motors' terminal power `P` (over
/// `eta_d`, plus `I_q` each) draw `I = (E - R I_q - V)/R` at the terminal voltage
/// `V = (E - R I_q + sqrt((E - R I_q)^2 - 4 R P / eta_d)) / 2` — the same at every state of
/// charge, so the endurance is the usable charge over that current. The battery current is
/// near `sum(D_i i_i)`, well below the sum of the armature currents.
#[test]
fn hover_trim_pays_the_supply_current_through_the_drivers() {
    let mut preset = multirotor::Preset::shipped("syma-x5c").unwrap();
    preset.motor.driver_efficiency = 0.93;
    preset.motor.driver_quiescent_current_a = 0.01;
    preset.battery.ocv_per_cell_v = vec![3.8, 3.8];
    preset.battery.ocv_soc = vec![0.0, 1.0];
    let vehicle = preset.build().unwrap();
    let trim = multirotor::trim::hover(&vehicle).unwrap();
    let r = vehicle.battery.parameters.internal_resistance_ohm;
    let quiescent = 4.0 * 0.01;
    let e = 3.8 - r * quiescent;
    let power = trim.total_power_w / 0.93;
    let v = 0.5 * (e + (e * e - 4.0 * r * power).sqrt());
    let current = power / v + quiescent;
    assert!(
        (trim.supply_voltage_v - v).abs() < 1e-12,
        "{} vs {v}",
        trim.supply_voltage_v
    );
    assert!((trim.total_supply_current_a - current).abs() < 1e-12 * current);
    let endurance = multirotor::trim::USABLE_CHARGE_FRACTION * 0.5 * 3600.0 / current;
    assert!(
        (trim.endurance_s - endurance).abs() < 1e-9 * endurance,
        "{} s vs {endurance} s",
        trim.endurance_s
    );
    let duty_share: f64 = trim
        .voltages_v
        .iter()
        .zip(&trim.currents_a)
        .map(|(u, i)| u / v * i)
        .sum();
    // Exactly the duty share through the drivers' efficiency plus their quiescent draw, and
    // below the sum of the armature currents.
    assert!((current - (duty_share / 0.93 + quiescent)).abs() < 1e-12 * current);
    assert!(current < trim.total_current_a);
    println!(
        "syma-x5c hover: armature {:.3} A, battery {current:.3} A at {v:.3} V",
        trim.total_current_a
    );
}

/// The in-process closed loop charges the battery with the drivers' supply current: hovering
/// on DC motors, the battery current settles at the trim's supply current (not at the sum of
/// the armature currents), and the logged state of charge falls by its integral.
#[test]
fn closed_loop_battery_current_is_the_sum_of_the_supply_currents() {
    use multirotor::control::{CascadedController, CascadedGains, Reference};
    use multirotor::simulation::{Actuation, ClosedLoop, SimulationConfig};
    let vehicle = multirotor::Preset::shipped("syma-x5c")
        .unwrap()
        .build()
        .unwrap();
    let trim = multirotor::trim::hover(&vehicle).unwrap();
    let controller = CascadedController::new(&vehicle.airframe, CascadedGains::default()).unwrap();
    let initial = multirotor::dynamics::RigidBodyState::at_rest(
        nalgebra::Vector3::new(0.0, 0.0, 2.0),
        0.0,
        0.0,
        0.0,
    );
    let config = SimulationConfig {
        actuation: Actuation::DcMotors,
        log_every: 10,
        ..Default::default()
    };
    let mut sim = ClosedLoop::new(&vehicle, Box::new(controller), initial, config).unwrap();
    sim.run(2.0, |_| Reference::position(0.0, 0.0, 2.0, 0.0));
    let last = sim.log.last().unwrap();
    let supply: f64 = last.supply_currents_a.iter().sum();
    let armature: f64 = last.currents_a.iter().sum();
    assert!(
        (supply / trim.total_supply_current_a - 1.0).abs() < 0.02,
        "battery {supply} A vs trim {} A",
        trim.total_supply_current_a
    );
    assert!((sim.battery_current_a - supply).abs() < 0.02 * supply);
    assert!(
        supply < 0.8 * armature,
        "supply {supply} A, armature {armature} A"
    );
}

/// A pack that cannot hold the hover voltage: the trim still gives the rotor speeds, with no
/// endurance, and the drivers at full duty (supply current = armature current).
#[test]
fn hover_trim_beyond_the_pack_has_no_endurance() {
    let mut preset = multirotor::Preset::shipped("syma-x5c").unwrap();
    preset.body.mass_kg *= 2.2;
    preset.propeller.max_speed_rad_s = 3000.0;
    let trim = multirotor::trim::hover(&preset.build().unwrap()).unwrap();
    assert_eq!(trim.endurance_s, 0.0);
    assert!((trim.total_supply_current_a - trim.total_current_a).abs() < 1e-12);
}

/// The pack's voltage sags with the mean of the currents held over the last two steps. Fed
/// by saturated drivers (terminal voltage = supply, current `n (V - E) / R_m` for a fixed
/// back-EMF `E`), the loop gain per step is `g = R_int n / R_m`; at `g = 1.5` the voltage
/// settles at the closed-form fixed point `V* = (OCV + g E) / (1 + g)`, while the sag on
/// the last current alone (the loop `V_k+1 = OCV - g (V_k - E)`) grows without bound.
#[test]
fn battery_pack_settles_with_the_two_step_mean_where_the_last_current_diverges() {
    use multirotor::battery::BatteryPack;
    let (motors, motor_resistance_ohm, back_emf_v) = (4.0, 0.4, 2.0);
    let internal_resistance_ohm = 1.5 * motor_resistance_ohm / motors;
    let battery = Battery::new(BatteryParameters {
        capacity_ah: 1e9,
        internal_resistance_ohm,
        cells: 1,
        initial_state_of_charge: 1.0,
        ocv_per_cell_v: vec![4.2, 4.2],
        ocv_soc: vec![0.0, 1.0],
    })
    .unwrap();
    let g = internal_resistance_ohm * motors / motor_resistance_ohm;
    let fixed_point = (4.2 + g * back_emf_v) / (1.0 + g);
    let current = |v: f64| motors * (v - back_emf_v) / motor_resistance_ohm;
    let mut pack = BatteryPack::new(battery);
    assert_eq!(pack.voltage_v(), 4.2, "no current before the start");
    let mut last_current_only = 4.2;
    for _ in 0..400 {
        let v = pack.voltage_v();
        pack.step(current(v), 1e-3).unwrap();
        last_current_only = 4.2 - internal_resistance_ohm * current(last_current_only);
    }
    assert!(
        (pack.voltage_v() - fixed_point).abs() < 1e-9,
        "two-step mean: {} V, fixed point {fixed_point} V",
        pack.voltage_v()
    );
    assert!(
        (last_current_only - fixed_point).abs() > 1e6,
        "last current only: {last_current_only} V"
    );
    // The sag is the mean of the two held currents, exactly.
    let (held, previous) = (pack.held_current_a, pack.previous_current_a);
    assert_eq!(
        pack.voltage_v(),
        4.2 - internal_resistance_ohm * (0.5 * (held + previous))
    );
}

/// A step whose energy overflows is refused and leaves the pack as it was.
#[test]
fn battery_pack_refuses_an_overflowing_step_and_keeps_its_state() {
    use multirotor::battery::BatteryPack;
    let battery = Battery::new(BatteryParameters {
        capacity_ah: 1.0,
        internal_resistance_ohm: 0.1,
        cells: 1,
        initial_state_of_charge: 0.9,
        ocv_per_cell_v: vec![3.3, 4.2],
        ocv_soc: vec![0.0, 1.0],
    })
    .unwrap();
    let mut pack = BatteryPack::new(battery);
    pack.step(2.0, 1.0).unwrap();
    let before = pack.clone();
    let overflow = pack.step(-1e200, f64::MAX).unwrap_err();
    assert!(!overflow.is_finite(), "{overflow}");
    assert_eq!(pack, before);
    // Energy drawn over the first step: terminal voltage under the held current, times it.
    let terminal = 0.9 * 4.2 + 0.1 * 3.3 - 0.1 * 2.0;
    assert!((pack.energy_j - terminal * 2.0).abs() < 1e-12);
}

// ---------------------------------------------------------------------------------------------
// No-load losses: Coulomb friction K_M I_0 and viscous friction c_v w_M on the motor shaft
// ---------------------------------------------------------------------------------------------

fn with_friction(no_load_current_a: f64, viscous: f64) -> MotorParameters {
    MotorParameters {
        no_load_current_a,
        viscous_friction_n_m_s_rad: viscous,
        ..parameters()
    }
}

/// With no propeller drag the motor settles where its own friction balances its torque:
/// `K i = K I_0 + c_v w_M` and `v = R i + K w_M` (K = K_M = K_E), so
/// `w_M = (v - R I_0) / (K + R c_v / K)` and `i = I_0 + c_v w_M / K`, whatever the gearbox.
#[test]
fn no_load_speed_and_current_are_the_closed_form_with_friction() {
    for (no_load, viscous) in [(0.08, 0.0), (0.08, 3.0e-9), (0.0, 3.0e-9)] {
        for inductance in [0.0, 2e-5] {
            let mut parameters = with_friction(no_load, viscous);
            parameters.inductance_h = inductance;
            let motor = DcMotor::new(parameters, load(0.0)).unwrap();
            let p = &motor.parameters;
            let k = p.torque_constant_n_m_a;
            let voltage = 3.0;
            let motor_speed =
                (voltage - p.resistance_ohm * no_load) / (k + p.resistance_ohm * viscous / k);
            let speed = motor_speed / p.gear_ratio;
            let current = no_load + viscous * motor_speed / k;
            assert!(
                common::relative_error(motor.steady_speed(voltage), speed) < 1e-12,
                "I0 {no_load}, c_v {viscous}: steady_speed {} vs {speed}",
                motor.steady_speed(voltage)
            );
            assert!(common::relative_error(motor.steady_current(speed), current) < 1e-12);
            assert!(common::relative_error(motor.steady_voltage(speed), voltage) < 1e-12);
            let mut state = MotorState::default();
            let substeps = (0.01 / motor.max_rk4_step_s()).ceil() as usize;
            for _ in 0..100 {
                motor.step(&mut state, voltage, 4.2, 0.01, substeps);
            }
            let out = motor.outputs(&state, voltage, 4.2, 0.0);
            assert!(
                common::relative_error(state.rotor_speed_rad_s, speed) < 1e-9,
                "I0 {no_load}, c_v {viscous}, L {inductance}: simulated {} vs {speed}",
                state.rotor_speed_rad_s
            );
            assert!(
                common::relative_error(out.current_a, current) < 1e-6,
                "simulated no-load current {} vs {current}",
                out.current_a
            );
            assert!(out.shaft_torque_n_m.abs() < 1e-9 * k * current);
        }
    }
    // Friction lowers the no-load speed: the model without it would be v / K.
    let free = DcMotor::new(parameters(), load(0.0)).unwrap();
    let loaded = DcMotor::new(with_friction(0.08, 0.0), load(0.0)).unwrap();
    assert!(loaded.steady_speed(3.0) < 0.97 * free.steady_speed(3.0));
}

/// With a propeller the steady speed solves `d w^2 + a w - c v + eta N T_f(N w) = 0`, and a
/// voltage too small to overcome the Coulomb friction leaves a slow creep in the regularised
/// band only.
#[test]
fn steady_speed_with_friction_and_load_solves_the_torque_balance() {
    let motor = DcMotor::new(with_friction(0.1, 2.0e-9), load(1.44e-9)).unwrap();
    let p = motor.parameters.clone();
    for voltage in [0.5, 2.0, 3.7] {
        let w = motor.steady_speed(voltage);
        let current = (voltage - p.back_emf_constant_v_s_rad * p.gear_ratio * w) / p.resistance_ohm;
        let friction = p.torque_constant_n_m_a * 0.1 + 2.0e-9 * p.gear_ratio * w;
        let residual =
            p.gearbox_efficiency * p.gear_ratio * (p.torque_constant_n_m_a * current - friction)
                - 1.44e-9 * w * w;
        assert!(
            residual.abs() < 1e-12 * p.torque_constant_n_m_a,
            "{voltage} V: torque residual {residual:e} N m at {w} rad/s"
        );
        let mut state = MotorState::default();
        for _ in 0..200 {
            motor.step(&mut state, voltage, 4.2, 0.01, 40);
        }
        assert!(common::relative_error(state.rotor_speed_rad_s, w) < 1e-9);
    }
    // Below R I_0 = 0.12 V the motor cannot turn past the regularisation band.
    let creep = motor.steady_speed(0.1) * p.gear_ratio;
    assert!(creep > 0.0 && creep < multirotor::motor::FRICTION_REGULARISATION_SPEED_RAD_S);
}

/// The classical motor (direct drive, Coulomb friction only) has the efficiency
/// `eta(i) = (1 - I_0 / i)(1 - i / I_s)` with the stall current `I_s = v / R`: its maximum is at
/// `i = sqrt(I_0 I_s)` and is `(1 - sqrt(I_0 / I_s))^2`. The model's steady states, loaded by
/// propellers of growing drag, peak there.
#[test]
fn efficiency_peaks_at_the_geometric_mean_of_no_load_and_stall_current() {
    let no_load = 0.05;
    let parameters = MotorParameters {
        gear_ratio: 1.0,
        gearbox_efficiency: 1.0,
        ..with_friction(no_load, 0.0)
    };
    let voltage = 3.7;
    let efficiency_at = |log_d: f64| {
        let motor = DcMotor::new(parameters.clone(), load(log_d.exp())).unwrap();
        let w = motor.steady_speed(voltage);
        let balance = motor.power_balance(voltage, motor.steady_current(w), w);
        (
            balance.shaft_w / balance.electrical_w,
            motor.steady_current(w),
        )
    };
    // Golden-section search for the maximum over log d.
    let (mut lo, mut hi) = ((1e-13f64).ln(), (1e-8f64).ln());
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let x1 = hi - g * (hi - lo);
        let x2 = lo + g * (hi - lo);
        if efficiency_at(x1).0 > efficiency_at(x2).0 {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    let (peak, current) = efficiency_at(0.5 * (lo + hi));
    let stall = voltage / parameters.resistance_ohm;
    let expected_current = (no_load * stall).sqrt();
    let expected_peak = (1.0 - (no_load / stall).sqrt()).powi(2);
    assert!(
        common::relative_error(current, expected_current) < 1e-4,
        "peak at {current} A, closed form {expected_current} A"
    );
    assert!(
        (peak - expected_peak).abs() < 1e-10,
        "peak efficiency {peak}, closed form {expected_peak}"
    );
    // And the curve itself at other loads is the closed form.
    for log_d in [-30.0, -25.0, -21.0] {
        let (eta, i) = efficiency_at(log_d);
        let closed = (1.0 - no_load / i) * (1.0 - i / stall);
        assert!((eta - closed).abs() < 1e-12, "at {i} A: {eta} vs {closed}");
    }
}

/// Terminal power = copper + friction + gearbox + shaft power at every instant (K_M = K_E),
/// driving and braking; and over a spin-up and a braked spin-down the terminal energy equals
/// the kinetic energy gained plus the energy the losses and the propeller took.
#[test]
fn energy_is_conserved_with_the_no_load_losses() {
    let d = 1.44e-9;
    let motor = DcMotor::new(
        MotorParameters {
            driver: MotorDriver::Synchronous,
            ..with_friction(0.08, 2.0e-9)
        },
        load(d),
    )
    .unwrap();
    for (voltage, speed) in [(3.0, 500.0), (3.0, 1200.0), (1.0, 1200.0), (0.5, 0.5)] {
        let current = motor.algebraic_current(voltage, speed);
        let b = motor.power_balance(voltage, current, speed);
        let sum = b.copper_w + b.friction_w + b.gearbox_w + b.shaft_w;
        assert!(
            (b.electrical_w - sum).abs() < 1e-12 * b.electrical_w.abs().max(1e-3),
            "{voltage} V at {speed} rad/s: {b:?}"
        );
        assert!(b.copper_w >= 0.0 && b.friction_w >= 0.0 && b.gearbox_w >= 0.0);
    }
    let j = motor.equivalent_inertia_kg_m2();
    let mut state = MotorState::default();
    let (mut terminal, mut lost) = (0.0, 0.0);
    let dt = 1e-5;
    let power = |s: &MotorState, v: f64| {
        let i = motor.algebraic_current(v, s.rotor_speed_rad_s);
        let b = motor.power_balance(v, i, s.rotor_speed_rad_s);
        let propeller = d * s.rotor_speed_rad_s.powi(3);
        (
            b.electrical_w,
            b.copper_w + b.friction_w + b.gearbox_w + propeller,
        )
    };
    let mut braked = false;
    for k in 0..40_000 {
        let voltage = if k < 20_000 { 3.5 } else { 1.0 };
        let before = power(&state, voltage);
        motor.step(&mut state, voltage, 4.2, dt, 1);
        let after = power(&state, voltage);
        terminal += 0.5 * dt * (before.0 + after.0);
        lost += 0.5 * dt * (before.1 + after.1);
        braked |= motor.algebraic_current(voltage, state.rotor_speed_rad_s) < 0.0;
    }
    assert!(braked, "the spin-down must brake (negative current)");
    let kinetic = 0.5 * j * state.rotor_speed_rad_s.powi(2);
    let balance = terminal - kinetic - lost;
    assert!(
        balance.abs() < 1e-6 * terminal,
        "terminal {terminal} J, kinetic {kinetic} J, lost {lost} J: imbalance {balance:e} J"
    );
}

#[test]
fn no_load_losses_are_validated_with_key_value_and_range() {
    let error = DcMotor::new(with_friction(-0.1, 0.0), load(1e-9)).unwrap_err();
    let message = error.to_string();
    assert!(message.contains("motor.no_load_current_a") && message.contains("-0.1"));
    // Stall current 4.2 V / 1.2 Ohm = 3.5 A: a no-load current of 3.6 A cannot start.
    let message = DcMotor::new(with_friction(3.6, 0.0), load(1e-9))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("motor.no_load_current_a")
            && message.contains("max_voltage_v / resistance_ohm"),
        "{message}"
    );
    let message = DcMotor::new(with_friction(0.0, f64::NAN), load(1e-9))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("motor.viscous_friction_n_m_s_rad"),
        "{message}"
    );
    // Through a preset file: the key as the file spells it.
    let text = common::X_QUAD.replace(
        "max_voltage_v = 4.2",
        "max_voltage_v = 4.2\nno_load_current_a = 9.0",
    );
    let message = multirotor::Preset::from_toml_str(&text, "edited.toml")
        .and_then(|p| p.build())
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("motor.no_load_current_a") && message.contains("= 9 "),
        "{message}"
    );
}

/// The hover trim pays the friction: with Coulomb friction only, each hover current is higher
/// by exactly I_0 and the trim's friction power is K_M I_0 N W per motor.
#[test]
fn hover_trim_pays_the_no_load_current() {
    let base = common::x_quad().build().unwrap();
    let mut preset = common::x_quad();
    preset.motor.no_load_current_a = 0.1;
    let with = preset.build().unwrap();
    let (a, b) = (
        multirotor::trim::hover(&base).unwrap(),
        multirotor::trim::hover(&with).unwrap(),
    );
    let p = &with.motor;
    for k in 0..4 {
        assert_eq!(a.rotor_speeds_rad_s[k], b.rotor_speeds_rad_s[k]);
        assert!((b.currents_a[k] - a.currents_a[k] - 0.1).abs() < 1e-12);
        let friction = p.torque_constant_n_m_a * 0.1 * p.gear_ratio * b.rotor_speeds_rad_s[k];
        assert!(common::relative_error(b.friction_power_w[k], friction) < 1e-12);
        assert_eq!(a.friction_power_w[k], 0.0);
        assert!(b.drive_efficiency[k] < a.drive_efficiency[k]);
    }
    assert!(b.endurance_s < a.endurance_s);
}

/// RK4 of (2-64) written out from the motor's public formulas (the shaft and load torques,
/// the algebraic current, the equivalent inertia) one evaluation at a time.
fn reference_step(motor: &DcMotor, state: &mut MotorState, voltage: f64, dt: f64, substeps: usize) {
    let p = &motor.parameters;
    let f = |s: &MotorState| {
        let w = s.rotor_speed_rad_s;
        let current = if p.inductance_h > 0.0 {
            s.current_a
        } else {
            motor.algebraic_current(voltage, w)
        };
        let speed_rate = (motor.shaft_torque(current, w) - motor.load_torque(w))
            / motor.equivalent_inertia_kg_m2();
        let current_rate = if p.inductance_h > 0.0 {
            let rate = (voltage
                - p.resistance_ohm * current
                - p.back_emf_constant_v_s_rad * p.gear_ratio * w)
                / p.inductance_h;
            if p.driver == MotorDriver::Diode && current <= 0.0 && rate < 0.0 {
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
    };
    let add = |s: &MotorState, k: &MotorState, scale: f64| MotorState {
        rotor_speed_rad_s: s.rotor_speed_rad_s + scale * k.rotor_speed_rad_s,
        current_a: s.current_a + scale * k.current_a,
    };
    let h = dt / substeps as f64;
    for _ in 0..substeps {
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
        if p.driver == MotorDriver::Diode {
            state.current_a = state.current_a.max(0.0);
        }
    }
    if p.inductance_h == 0.0 {
        state.current_a = motor.algebraic_current(voltage, state.rotor_speed_rad_s);
    }
}

/// The step's derivative forms its parameter products and reciprocals once per step; every
/// state it reaches is the formulas' own to round-off (a product by `1/J` for a division by
/// `J` differs by an ulp per stage), through the friction's linear band and its saturation
/// (at, just inside and beyond `w_s` on the motor shaft, both directions), braking, both
/// drivers, with and without inductance.
#[test]
fn motor_step_follows_its_formulas_evaluated_one_by_one() {
    use multirotor::motor::FRICTION_REGULARISATION_SPEED_RAD_S as W_S;
    let mut checked = 0;
    for driver in [MotorDriver::Diode, MotorDriver::Synchronous] {
        for inductance_h in [0.0, 4.0e-5] {
            let parameters = MotorParameters {
                driver,
                inductance_h,
                no_load_current_a: 0.08,
                viscous_friction_n_m_s_rad: 3.0e-8,
                ..parameters()
            };
            let motor = DcMotor::new(parameters, load(1.44e-9)).unwrap();
            let n = motor.parameters.gear_ratio;
            let speeds = [
                0.0,
                W_S / n,
                -W_S / n,
                0.999_999 * W_S / n,
                0.999_999_9 * W_S / n,
                -0.999_999_9 * W_S / n,
                1.000_001 * W_S / n,
                0.3 * W_S / n,
                -0.7 * W_S / n,
                250.0,
                -120.0,
                2500.0,
            ];
            for &speed in &speeds {
                for &current in &[0.0, 0.5, -0.3] {
                    for &voltage in &[0.0, 0.4, 2.1, 4.2] {
                        let start = MotorState {
                            rotor_speed_rad_s: speed,
                            current_a: current,
                        };
                        let (mut fast, mut slow) = (start, start);
                        motor.step(&mut fast, voltage, 4.2, 1e-3, 4);
                        reference_step(&motor, &mut slow, voltage, 1e-3, 4);
                        // Round-off relative to the state's scale (1 rad/s, 1 A floors):
                        // a wrong term or branch is off by far more.
                        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
                        assert!(
                            close(fast.rotor_speed_rad_s, slow.rotor_speed_rad_s)
                                && close(fast.current_a, slow.current_a),
                            "{driver:?}, L = {inductance_h} H, from {start:?} at {voltage} V: {fast:?} against {slow:?}"
                        );
                        checked += 1;
                    }
                }
            }
        }
    }
    assert_eq!(checked, 2 * 2 * 12 * 3 * 4);
}

/// The Motor's sub-step bound keeps RK4 converged: for every shipped vehicle's motors, a
/// spin-up from rest at full voltage (through the friction's band, the fastest mode), a
/// step down to a third of it and a cut to zero (coasting and braking), at 1 ms
/// communication steps, stay within 1e-4 of the top speed of the same flight at 64 RK4
/// steps per millisecond. The largest error is made in the first milliseconds from rest,
/// where the friction's band is fastest and its kink at `w_s` lowers RK4's order.
#[test]
fn motor_sub_step_bound_keeps_rk4_converged_on_every_shipped_motor() {
    use multirotor::dynamics::substep_count;
    let fly = |motor: &DcMotor, max_step: f64| -> Vec<f64> {
        let mut state = MotorState {
            rotor_speed_rad_s: 0.0,
            current_a: 0.0,
        };
        let supply = motor.parameters.max_voltage_v;
        (0..600)
            .map(|n| {
                let voltage = match n {
                    0..=249 => supply,
                    250..=449 => supply / 3.0,
                    _ => 0.0,
                };
                motor.step(
                    &mut state,
                    voltage,
                    supply,
                    1e-3,
                    substep_count(1e-3, max_step),
                );
                state.rotor_speed_rad_s
            })
            .collect()
    };
    let mut checked = 0;
    for (name, _) in multirotor::preset::SHIPPED_PRESETS {
        let vehicle = multirotor::Preset::shipped(name).unwrap().build().unwrap();
        for rotor in 0..vehicle.airframe.rotor_count() {
            let motor = multirotor::trim::motor_for_rotor(&vehicle, rotor).unwrap();
            let top = motor.steady_speed(motor.parameters.max_voltage_v);
            let reference = fly(&motor, 1e-3 / 64.0);
            let error = |max_step: f64| {
                fly(&motor, max_step)
                    .iter()
                    .zip(&reference)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
                    / top
            };
            let bound = motor.max_rk4_step_s();
            let shipped = error(bound);
            assert!(
                shipped < 1e-4,
                "{name} rotor {rotor}: {shipped:e} of the top speed at sub-steps of {bound} s"
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "{checked} motors checked");
}
