//! Per-vehicle FMUs and the precedence of host-set parameters over `preset`:
//! - every vehicle of `PER_VEHICLE` has its FMUs (plant, motor, battery where the generic
//!   ones start at another vehicle) registered, named after the generic FMU and the preset,
//!   with the preset's numbers (read from its TOML here) as start values;
//! - the thesis-law controllers start at `law` = "thesis" and fly it with nothing set;
//! - loaded with no parameter set, the per-vehicle plant hovers at that vehicle's trim and
//!   the motor's hover voltage is that vehicle's;
//! - a generic FMU (plant, motor, battery) warns when the host sets a parameter to the default preset's start value
//!   while `preset` names another vehicle (what a host that writes every start value does),
//!   and does not warn otherwise.

mod common;

use common::Host;
use fmi_export::{Causality, Status, Value, VarType};
use multirotor::{trim, Preset};
use multirotor_fmus::{
    Battery, BatterySixMotor, Motor, MotorCrazyflie21Brushed, MotorSixMotor, QuadController,
    QuadControllerThesisLaw, Quadrotor, QuadrotorCrazyflie21Brushed, SixMotor, SixMotorController,
    SixMotorControllerThesisLaw, PER_VEHICLE,
};

fn start(host: &Host, name: &str) -> Option<Value> {
    host.inst
        .definition()
        .variable(name)
        .unwrap_or_else(|| panic!("{}: no variable {name}", host.id()))
        .var
        .start
        .clone()
}

fn real(x: f64) -> Option<Value> {
    Some(Value::Real(x))
}

/// Sets every parameter to its start value, as PyFMI and several Modelica tools do.
fn set_every_start_value(host: &mut Host) {
    let parameters: Vec<_> = host
        .inst
        .definition()
        .variables
        .iter()
        .filter(|v| v.var.causality == Causality::Parameter)
        .map(|v| (v.vr, v.var.start.clone()))
        .collect();
    for (vr, start) in parameters {
        let status = match start {
            Some(Value::Real(x)) => host.inst.set_real(&[vr], &[x]),
            Some(Value::Integer(x)) => host.inst.set_integer(&[vr], &[x]),
            Some(Value::Boolean(x)) => host.inst.set_boolean(&[vr], &[x]),
            Some(Value::String(x)) => host.inst.set_string(&[vr], &[&x]),
            None => continue,
        };
        assert_eq!(status, Status::Ok, "{}: set vr {vr}", host.id());
    }
}

fn warnings(host: &Host) -> Vec<String> {
    host.log()
        .into_iter()
        .filter(|(status, _, _)| *status == Status::Warning)
        .map(|(_, _, message)| message)
        .collect()
}

#[test]
fn every_per_vehicle_fmu_is_named_after_its_generic_fmu_and_preset() {
    let registry = multirotor_fmus::registered_models();
    for vehicle in PER_VEHICLE {
        let preset = Preset::shipped(vehicle.preset).unwrap();
        let plant = if preset.rotors.len() == 4 {
            "Quadrotor"
        } else {
            "SixMotor"
        };
        let suffix = vehicle.preset.replace('-', "_");
        assert!(
            vehicle
                .model_identifiers
                .contains(&format!("Motor_{suffix}").as_str()),
            "{}: every vehicle has its motor",
            vehicle.preset
        );
        for id in vehicle.model_identifiers {
            let generic_id = id
                .strip_suffix(&format!("_{suffix}"))
                .unwrap_or_else(|| panic!("{id}: not named after {}", vehicle.preset));
            assert!(
                [plant, "Motor", "Battery"].contains(&generic_id),
                "{id}: a plant of {} rotors, a motor or a battery",
                preset.rotors.len()
            );
            let definition = registry
                .by_identifier(id)
                .unwrap_or_else(|| panic!("{id} is not registered"));
            let generic = registry.by_identifier(generic_id).unwrap();
            assert_ne!(definition.guid, generic.guid, "{id}: its own GUID");
            let names = |d: &fmi_export::ModelDefinition| -> Vec<(String, VarType)> {
                d.variables
                    .iter()
                    .map(|v| (v.var.name.clone(), v.var.var_type))
                    .collect()
            };
            assert_eq!(
                names(definition),
                names(generic),
                "{id}: the variables of {generic_id}"
            );
            let preset_start = definition.variable("preset").unwrap().var.start.clone();
            assert_eq!(
                preset_start,
                Some(Value::String(vehicle.preset.into())),
                "{id}"
            );
        }
    }
}

/// The six-motor vehicle's own Motor and Battery start at its preset's numbers; its plant
/// and controller need none of their own, as the generic ones start at that preset.
#[test]
fn the_six_motor_fmus_start_at_the_six_motor_preset() {
    let preset = Preset::shipped("six-motor").unwrap();
    let six = Some(Value::String("six-motor".into()));
    assert_eq!(start(&Host::new::<SixMotor>("plant"), "preset"), six);
    assert_eq!(
        start(&Host::new::<SixMotorController>("controller"), "preset"),
        six
    );
    let battery = Host::new::<BatterySixMotor>("battery");
    assert_eq!(start(&battery, "preset"), six);
    let b = &preset.battery;
    for (name, value) in [
        ("capacity", real(b.capacity_ah)),
        ("internal_resistance", real(b.internal_resistance_ohm)),
        ("initial_state_of_charge", real(b.initial_state_of_charge)),
        ("cells", Some(Value::Integer(b.cells as i32))),
    ] {
        assert_eq!(start(&battery, name), value, "battery {name}");
    }
    let motor = Host::new::<MotorSixMotor>("motor");
    assert_eq!(start(&motor, "preset"), six);
    let (m, p) = (&preset.motor, &preset.propeller);
    for (name, value) in [
        ("resistance", m.resistance_ohm),
        ("torque_constant", m.torque_constant_n_m_a),
        ("max_voltage", m.max_voltage_v),
        ("thrust_coefficient", p.thrust_coefficient_n_s2),
        ("propeller_diameter", p.diameter_m),
    ] {
        assert_eq!(start(&motor, name), real(value), "motor {name}");
    }
    // With nothing set, each runs as the generic FMU does with `preset` = "six-motor": the
    // same outputs, bit for bit.
    let mut own = Host::new::<BatterySixMotor>("own");
    let mut generic = Host::new::<Battery>("generic");
    assert_eq!(generic.set_str("preset", "six-motor"), Status::Ok);
    for host in [&mut own, &mut generic] {
        assert_eq!(host.set("current_1", 3.0), Status::Ok);
        host.initialize();
        for _ in 0..100 {
            host.step(1e-3);
        }
    }
    for name in ["voltage", "state_of_charge", "energy_drawn"] {
        assert_eq!(own.get(name), generic.get(name), "battery {name}");
    }
    let mut own = Host::new::<MotorSixMotor>("own");
    let mut generic = Host::new::<Motor>("generic");
    assert_eq!(generic.set_str("preset", "six-motor"), Status::Ok);
    for host in [&mut own, &mut generic] {
        let rotor = host.vr("rotor", VarType::Integer);
        assert_eq!(
            host.inst.set_integer(&[rotor], &[5]),
            Status::Ok,
            "a pusher"
        );
        host.initialize();
        assert_eq!(host.set("voltage", 3.0), Status::Ok);
        assert_eq!(host.set("supply_voltage", 4.0), Status::Ok);
        for _ in 0..100 {
            host.step(1e-3);
        }
    }
    for name in ["rotor_speed", "current", "thrust", "supply_current"] {
        assert_eq!(own.get(name), generic.get(name), "motor {name}");
    }
    assert!(own.get("rotor_speed") > 0.0);
}

/// The thesis-law controllers: `law` starts at "thesis", and with nothing set they command
/// what the generic controller commands with `law` = "thesis" (and not what it commands with
/// its own start, "cascaded").
#[test]
fn the_thesis_law_controllers_fly_the_thesis_law_with_nothing_set() {
    fn compare<Own: fmi_export::FmuModel, Generic: fmi_export::FmuModel>(rotors: usize) {
        let own = Host::new::<Own>("own");
        assert_eq!(start(&own, "law"), Some(Value::String("thesis".into())));
        let generic = Host::new::<Generic>("generic");
        assert_eq!(
            start(&generic, "law"),
            Some(Value::String("cascaded".into()))
        );
        let run = |mut host: Host, law: Option<&str>| -> Vec<f64> {
            if let Some(law) = law {
                assert_eq!(host.set_str("law", law), Status::Ok);
            }
            // Hovering at 10 m with a 0.2 rad roll command and a 1 m climb command.
            assert_eq!(host.set("z", 10.0), Status::Ok);
            assert_eq!(host.set("z_ref", 11.0), Status::Ok);
            assert_eq!(host.set("phi_ref", 0.2), Status::Ok);
            host.initialize();
            for _ in 0..20 {
                host.step(1e-3);
            }
            (1..=rotors)
                .map(|i| host.get(&format!("voltage_{i}")))
                .collect()
        };
        let own = run(own, None);
        let thesis = run(Host::new::<Generic>("thesis"), Some("thesis"));
        let cascaded = run(Host::new::<Generic>("cascaded"), None);
        assert_eq!(own, thesis);
        assert_ne!(own, cascaded);
    }
    compare::<QuadControllerThesisLaw, QuadController>(4);
    compare::<SixMotorControllerThesisLaw, SixMotorController>(6);
}

#[test]
fn per_vehicle_start_values_are_the_presets_numbers() {
    let preset = Preset::shipped("crazyflie21-brushed").unwrap();
    let plant = Host::new::<QuadrotorCrazyflie21Brushed>("plant");
    assert_eq!(
        start(&plant, "preset"),
        Some(Value::String("crazyflie21-brushed".into()))
    );
    let p = &preset.propeller;
    for (name, value) in [
        ("mass", preset.body.mass_kg),
        ("inertia_xx", preset.body.inertia_xx_kg_m2),
        ("inertia_zz", preset.body.inertia_zz_kg_m2),
        ("thrust_coefficient", p.thrust_coefficient_n_s2),
        ("drag_torque_coefficient", p.drag_torque_coefficient_n_m_s2),
        ("rotor_inertia", p.rotor_inertia_kg_m2),
        ("max_rotor_speed", p.max_speed_rad_s),
        ("frontal_area", preset.body.frontal_area_m2),
        ("rotor_1_position_x", preset.rotors[0].position_m[0]),
        ("rotor_3_position_y", preset.rotors[2].position_m[1]),
        ("rotor_2_thrust_coefficient", p.thrust_coefficient_n_s2),
    ] {
        assert_eq!(start(&plant, name), real(value), "plant {name}");
    }
    assert_ne!(
        start(&plant, "mass"),
        start(&Host::new::<Quadrotor>("generic"), "mass"),
        "the vehicles differ in mass"
    );
    let motor = Host::new::<MotorCrazyflie21Brushed>("motor");
    let m = &preset.motor;
    for (name, value) in [
        ("resistance", m.resistance_ohm),
        ("back_emf_constant", m.back_emf_constant_v_s_rad),
        ("torque_constant", m.torque_constant_n_m_a),
        ("gear_ratio", m.gear_ratio),
        ("max_voltage", m.max_voltage_v),
        ("thrust_coefficient", p.thrust_coefficient_n_s2),
        ("propeller_diameter", p.diameter_m),
    ] {
        assert_eq!(start(&motor, name), real(value), "motor {name}");
    }
}

#[test]
fn the_per_vehicle_plant_hovers_at_its_vehicles_trim_with_no_parameter_set() {
    let preset = Preset::shipped("crazyflie21-brushed").unwrap();
    let vehicle = preset.build().unwrap();
    let trim = trim::hover(&vehicle).unwrap().rotor_speeds_rad_s;
    let mut plant = Host::new::<QuadrotorCrazyflie21Brushed>("plant");
    plant.initialize();
    assert_eq!(plant.get("mass"), preset.body.mass_kg);
    let hover: Vec<f64> = (1..=4)
        .map(|i| plant.get(&format!("hover_rotor_speed_{i}")))
        .collect();
    assert_eq!(hover, trim);

    // Flying at its own hover speeds (from 1 m up) the vehicle holds still.
    let mut plant = Host::new::<QuadrotorCrazyflie21Brushed>("plant");
    assert_eq!(plant.set("z_start", 1.0), Status::Ok);
    for (i, w) in trim.iter().enumerate() {
        assert_eq!(plant.set(&format!("rotor_speed_{}", i + 1), *w), Status::Ok);
    }
    plant.initialize();
    for _ in 0..500 {
        plant.step(1e-3);
    }
    let drift = [plant.get("x"), plant.get("y"), plant.get("z") - 1.0]
        .iter()
        .fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(drift < 1e-9, "drifted {drift} m at the trim");

    let mut motor = Host::new::<MotorCrazyflie21Brushed>("motor");
    motor.initialize();
    let expected = trim::motor_for_rotor(&vehicle, 0)
        .unwrap()
        .steady_voltage(trim[0]);
    assert_eq!(motor.get("hover_voltage"), expected);
}

#[test]
fn a_default_start_value_set_with_another_preset_warns_naming_the_parameter() {
    // The generic plant with every start value written and preset = crazyflie21-brushed:
    // the host's values win, so the model flies syma-x5c's mass; a warning says so.
    let syma = Preset::shipped("syma-x5c").unwrap();
    let mut plant = Host::new::<Quadrotor>("plant");
    set_every_start_value(&mut plant);
    assert_eq!(plant.set_str("preset", "crazyflie21-brushed"), Status::Ok);
    plant.initialize();
    assert_eq!(
        plant.get("mass"),
        syma.body.mass_kg,
        "the host's value wins"
    );
    let found = warnings(&plant);
    let warning = found
        .iter()
        .find(|w| w.contains("default preset \"syma-x5c\""))
        .unwrap_or_else(|| panic!("no warning: {found:?}"));
    for part in [
        "`mass`",
        "`thrust_coefficient`",
        "\"crazyflie21-brushed\"",
        "Quadrotor_crazyflie21_brushed",
    ] {
        assert!(warning.contains(part), "{part} in {warning}");
    }
    // A number both presets share (the gravity) is not named.
    assert!(!warning.contains("`gravity`"), "{warning}");

    // One parameter set: that one is named.
    let mut plant = Host::new::<Quadrotor>("plant");
    assert_eq!(plant.set_str("preset", "crazyflie21-brushed"), Status::Ok);
    assert_eq!(plant.set("mass", syma.body.mass_kg), Status::Ok);
    plant.initialize();
    let found = warnings(&plant);
    assert!(
        found
            .iter()
            .any(|w| w.starts_with("1 parameter (`mass`) is set to the start value")),
        "{found:?}"
    );

    // The battery (no per-vehicle Battery of that vehicle: no such hint).
    let mut battery = Host::new::<Battery>("battery");
    assert_eq!(battery.set_str("preset", "crazyflie21-brushed"), Status::Ok);
    assert_eq!(
        battery.set("capacity", syma.battery.capacity_ah),
        Status::Ok
    );
    battery.initialize();
    let found = warnings(&battery);
    assert!(
        found
            .iter()
            .any(|w| w.contains("`capacity`") && !w.contains("per-vehicle")),
        "{found:?}"
    );

    // The motor too.
    let mut motor = Host::new::<Motor>("motor");
    assert_eq!(motor.set_str("preset", "crazyflie21-brushed"), Status::Ok);
    assert_eq!(
        motor.set("resistance", syma.motor.resistance_ohm),
        Status::Ok
    );
    motor.initialize();
    let found = warnings(&motor);
    assert!(
        found
            .iter()
            .any(|w| w.contains("`resistance`") && w.contains("Motor_crazyflie21_brushed")),
        "{found:?}"
    );
}

#[test]
fn no_warning_without_a_default_start_value_under_another_preset() {
    let syma = Preset::shipped("syma-x5c").unwrap();
    let precedence = |host: &Host| {
        warnings(host)
            .into_iter()
            .filter(|w| w.contains("default preset"))
            .collect::<Vec<_>>()
    };
    // Another preset, nothing set.
    let mut plant = Host::new::<Quadrotor>("plant");
    assert_eq!(plant.set_str("preset", "crazyflie21-brushed"), Status::Ok);
    plant.initialize();
    assert_eq!(precedence(&plant), Vec::<String>::new());
    // Another preset, a value that is not the default's.
    let mut plant = Host::new::<Quadrotor>("plant");
    assert_eq!(plant.set_str("preset", "crazyflie21-brushed"), Status::Ok);
    assert_eq!(plant.set("mass", 0.05), Status::Ok);
    plant.initialize();
    assert_eq!(precedence(&plant), Vec::<String>::new());
    // The default preset with every start value written.
    let mut plant = Host::new::<Quadrotor>("plant");
    set_every_start_value(&mut plant);
    assert_eq!(plant.set("mass", syma.body.mass_kg), Status::Ok);
    plant.initialize();
    assert_eq!(precedence(&plant), Vec::<String>::new());
    // The per-vehicle FMUs with every start value written: their own vehicle.
    let mut plant = Host::new::<QuadrotorCrazyflie21Brushed>("plant");
    set_every_start_value(&mut plant);
    plant.initialize();
    assert_eq!(precedence(&plant), Vec::<String>::new());
    let mut motor = Host::new::<MotorCrazyflie21Brushed>("motor");
    set_every_start_value(&mut motor);
    motor.initialize();
    assert_eq!(precedence(&motor), Vec::<String>::new());
    // The battery with every start value written and its default preset.
    let mut battery = Host::new::<Battery>("battery");
    set_every_start_value(&mut battery);
    battery.initialize();
    assert_eq!(precedence(&battery), Vec::<String>::new());
}
