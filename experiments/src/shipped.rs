//! The SSP systems the project ships in `systems/`, generated here (they are repetitive:
//! one `Motor` per rotor, the same wiring for every test) and committed; the test
//! `master/tests/systems.rs` fails when a committed file differs from what this module writes.
//! Regenerate with `cargo run --release -- write-systems systems`.
//!
//! Every system is a flat SSP 1.0 `.ssd` whose components reference the FMUs that
//! `cargo run --release -p fmu-build` writes, by relative path from `systems/`
//! (`../target/fmu/<Model>.fmu`): no copy of the binaries is committed. [`ssp_archive`]
//! packs a system with its FMUs into a self-contained `.ssp` (sources `resources/<Model>.fmu`,
//! the parameter values also as `resources/<name>.ssv`) for tools that only read archives
//! (libcosim, fmpy): [`write_ssp_archives`] writes them all.
//!
//! No system binds a String parameter: each component is an FMU whose `preset` (and the
//! controller's `law`) starts at what the system needs: the generic FMUs for the quadrotor
//! (syma-x5c) and the six-motor plant and controller, `Motor_six_motor` and
//! `Battery_six_motor` for the six-motor vehicle, `<Controller>_thesis_law` for the step
//! tests. What is bound (start altitude, rotor numbers and speeds, references) is Real or
//! Integer, which every host we test sets.
//!
//! Wiring of a closed loop (components in this order, which is also the SSD order):
//! - `reference` (`StepReference`) or `planner` (`MissionPlanner`): `*_ref` -> `controller`;
//! - `controller` (`QuadController` / `SixMotorController`, `_thesis_law` for the step
//!   tests): plant state in by name;
//!   `voltage_i` -> `motor_i.voltage`;
//! - `motor_1..n` (`Motor` / `Motor_six_motor`, one per rotor): `rotor_speed` -> `plant.rotor_speed_i`,
//!   `supply_current` (what the driver draws from the battery) -> `battery.current_i`;
//!   `axial_airspeed` <- the plant's body velocity along the rotor's axis (`w` for the lifting rotors, `u` for the pushers along +x);
//! - `battery` (`Battery` / `Battery_six_motor`): `voltage` -> every `motor_i.supply_voltage` and
//!   `controller.supply_voltage`;
//! - `plant` (`Quadrotor` / `SixMotor`).
//!
//! The battery's voltage and the motors' rotor speeds have no direct feedthrough, so the only
//! feedthrough chain within a communication point is plant/reference -> controller ->
//! motor supply current -> battery total current: no algebraic loop.
//!
//! Step tests start hovering at `z = 10 m` (motors at the hover trim speed, as
//! `crate::step_tests::run_step_test` does: from 1 m a 1 rad roll or pitch step reaches
//! the floor), with the step at `t = 1 s` and 6 s in all. Missions start at rest on the floor
//! at A, motors stopped.

use crate::step_tests::{START_ALTITUDE_M, STEP_TEST_DURATION_S, STEP_TIME_S};
use cosim::error::{Error, Result};
use multirotor::{trim, Preset};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The two vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleKind {
    Quadrotor,
    SixMotor,
}

impl VehicleKind {
    pub const ALL: [VehicleKind; 2] = [VehicleKind::Quadrotor, VehicleKind::SixMotor];

    /// File-name stem and label.
    pub fn stem(self) -> &'static str {
        match self {
            VehicleKind::Quadrotor => "quadrotor",
            VehicleKind::SixMotor => "six-motor",
        }
    }
    /// The physically consistent preset of the vehicle.
    pub fn preset(self) -> &'static str {
        match self {
            VehicleKind::Quadrotor => "syma-x5c",
            VehicleKind::SixMotor => "six-motor",
        }
    }
    pub fn plant_model(self) -> &'static str {
        match self {
            VehicleKind::Quadrotor => "Quadrotor",
            VehicleKind::SixMotor => "SixMotor",
        }
    }
    /// The controller FMU flying `law`: the generic controller starts at "cascaded", its
    /// `_thesis_law` variant at "thesis" (each at the vehicle's preset).
    pub fn controller_model(self, law: &str) -> String {
        let generic = match self {
            VehicleKind::Quadrotor => "QuadController",
            VehicleKind::SixMotor => "SixMotorController",
        };
        match law {
            "thesis" => format!("{generic}_thesis_law"),
            _ => generic.to_string(),
        }
    }
    /// The Motor FMU whose start values are the vehicle's motor (the generic Motor's are
    /// syma-x5c's, the quadrotor's preset).
    pub fn motor_model(self) -> &'static str {
        match self {
            VehicleKind::Quadrotor => "Motor",
            VehicleKind::SixMotor => "Motor_six_motor",
        }
    }
    /// The Battery FMU whose start values are the vehicle's pack.
    pub fn battery_model(self) -> &'static str {
        match self {
            VehicleKind::Quadrotor => "Battery",
            VehicleKind::SixMotor => "Battery_six_motor",
        }
    }
}

/// One of the thesis's step tests as a shipped system.
#[derive(Debug, Clone, PartialEq)]
pub struct StepSpec {
    pub vehicle: VehicleKind,
    /// `roll`, `pitch`, `yaw`, `x`, `altitude`.
    pub axis: &'static str,
    pub figure: &'static str,
    /// The thesis's printed time to reach the command (s).
    pub thesis_reach_time_s: f64,
    /// The recorded column of the response, e.g. `plant.phi`.
    pub response: &'static str,
    /// The reference column, e.g. `reference.phi_ref`.
    pub reference: &'static str,
    pub initial: f64,
    pub target: f64,
}

impl StepSpec {
    /// File stem, e.g. `quadrotor-roll-step`.
    pub fn name(&self) -> String {
        format!("{}-{}-step", self.vehicle.stem(), self.axis)
    }
}

/// The eight step tests (thesis Figs 4-24..4-29 for the quadrotor, 4-31..4-37 for the
/// six-motor): `crate::step_tests::thesis_step_tests`, the one list of the printed tests
/// (figure, reach time, amplitude), as systems of the master: which vehicle flies it, which
/// columns hold the response and the reference, where the step starts and ends.
pub fn step_tests() -> Vec<StepSpec> {
    use crate::step_tests::{thesis_step_tests, StepAxis, ThesisLaw};
    thesis_step_tests()
        .into_iter()
        .map(|test| {
            let vehicle = match test.law {
                ThesisLaw::Quadrotor => VehicleKind::Quadrotor,
                ThesisLaw::SixMotor => VehicleKind::SixMotor,
            };
            // (axis name, response column, reference column)
            let (axis, response, reference) = match test.axis {
                StepAxis::Roll => ("roll", "plant.phi", "reference.phi_ref"),
                StepAxis::Pitch => ("pitch", "plant.theta", "reference.theta_ref"),
                StepAxis::Yaw => ("yaw", "plant.psi", "reference.psi_ref"),
                StepAxis::X => ("x", "plant.x", "reference.x_ref"),
                StepAxis::Z => ("altitude", "plant.z", "reference.z_ref"),
            };
            let initial = test.axis.initial_value();
            StepSpec {
                vehicle,
                axis,
                figure: test.figure,
                thesis_reach_time_s: test.thesis_reach_time_s,
                response,
                reference,
                initial,
                target: initial + test.amplitude,
            }
        })
        .collect()
}

/// A value in a parameter binding. There is no String binding: every component is an FMU
/// whose String parameters (`preset`, `law`) start at the values the system needs (the
/// per-vehicle and thesis-law FMUs), because some hosts set no String parameter from an SSP
/// (fmpy's `simulate_ssp`).
#[derive(Debug, Clone, PartialEq)]
pub enum Param {
    Real(f64),
    Integer(i64),
}

/// A component of a shipped system.
#[derive(Debug, Clone, PartialEq)]
pub struct Comp {
    pub name: String,
    /// The FMU's model name (`target/fmu/<model>.fmu`).
    pub model: String,
    pub parameters: Vec<(String, Param)>,
    /// Connectors: (name, kind "input"/"output"/"parameter", type "Real"/"Integer").
    pub connectors: Vec<(String, &'static str, &'static str)>,
}

/// A flat system: components, connections (from comp.var to comp.var), stop time.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemSpec {
    pub name: String,
    pub comment: String,
    pub components: Vec<Comp>,
    pub connections: Vec<(String, String, String, String)>,
    pub stop_time_s: f64,
}

const STATE: [&str; 13] = [
    "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "p", "q", "r",
];
const REFS: [&str; 6] = ["x_ref", "y_ref", "z_ref", "phi_ref", "theta_ref", "psi_ref"];

fn model_error(e: impl std::fmt::Display) -> Error {
    Error::new(format!("shipped systems: {e}"))
}

/// Which plant output drives each motor's `axial_airspeed`: the body velocity component
/// along the rotor's thrust axis (`u`, `v` or `w`; the rotors of our presets are axis-aligned).
pub fn axial_airspeed_outputs(preset: &str) -> Result<Vec<&'static str>> {
    let vehicle = Preset::shipped(preset)
        .and_then(|p| p.build())
        .map_err(model_error)?;
    vehicle
        .airframe
        .rotors
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let a = r.axis;
            let (k, big) = [(0, a.x), (1, a.y), (2, a.z)]
                .into_iter()
                .max_by(|p, q| p.1.abs().total_cmp(&q.1.abs()))
                .expect("three");
            if big < 1.0 - 1e-9 {
                return Err(model_error(format!(
                    "rotor {} of {preset} has axis {:?}: only +x, +y, +z axes map to one plant output",
                    i + 1,
                    a
                )));
            }
            Ok(["u", "v", "w"][k])
        })
        .collect()
}

/// The closed loop of a vehicle with a reference source component already built.
fn closed_loop(
    vehicle: VehicleKind,
    source: Comp,
    law: &str,
    z_start: f64,
    name: String,
    comment: String,
    stop_time_s: f64,
) -> Result<SystemSpec> {
    let preset = vehicle.preset();
    let built = Preset::shipped(preset)
        .and_then(|p| p.build())
        .map_err(model_error)?;
    let n = built.airframe.rotor_count();
    let start_speeds = if z_start > 0.0 {
        trim::hover(&built).map_err(model_error)?.rotor_speeds_rad_s
    } else {
        vec![0.0; n]
    };
    let axial = axial_airspeed_outputs(preset)?;
    let src = source.name.clone();
    let mut components = vec![source];
    let mut conn = Vec::new();
    let c = |a: &str, b: &str, d: &str, e: &str| {
        (a.to_string(), b.to_string(), d.to_string(), e.to_string())
    };
    // Controller: its FMU starts at the vehicle's preset and at `law`.
    let mut ctrl_conn: Vec<(String, &str, &str)> = Vec::new();
    for s in STATE.iter().chain(REFS.iter()) {
        ctrl_conn.push((s.to_string(), "input", "Real"));
    }
    ctrl_conn.push(("supply_voltage".into(), "input", "Real"));
    for i in 1..=n {
        ctrl_conn.push((format!("voltage_{i}"), "output", "Real"));
    }
    components.push(Comp {
        name: "controller".into(),
        model: vehicle.controller_model(law),
        parameters: Vec::new(),
        connectors: ctrl_conn,
    });
    for r in REFS {
        conn.push(c(&src, r, "controller", r));
    }
    // Motors: their FMU starts at the vehicle's preset.
    for i in 1..=n {
        components.push(Comp {
            name: format!("motor_{i}"),
            model: vehicle.motor_model().into(),
            // Motor i drives rotor i: its propeller is that rotor's, overrides included.
            parameters: vec![
                ("rotor".into(), Param::Integer(i as i64)),
                ("rotor_speed_start".into(), Param::Real(start_speeds[i - 1])),
            ],
            connectors: vec![
                ("rotor".into(), "parameter", "Integer"),
                ("rotor_speed_start".into(), "parameter", "Real"),
                ("voltage".into(), "input", "Real"),
                ("supply_voltage".into(), "input", "Real"),
                ("axial_airspeed".into(), "input", "Real"),
                ("rotor_speed".into(), "output", "Real"),
                ("current".into(), "output", "Real"),
                ("supply_current".into(), "output", "Real"),
            ],
        });
        let m = format!("motor_{i}");
        conn.push(c("controller", &format!("voltage_{i}"), &m, "voltage"));
        conn.push(c("battery", "voltage", &m, "supply_voltage"));
        conn.push(c("plant", axial[i - 1], &m, "axial_airspeed"));
        conn.push(c(&m, "rotor_speed", "plant", &format!("rotor_speed_{i}")));
        conn.push(c(&m, "supply_current", "battery", &format!("current_{i}")));
    }
    // Battery: its FMU starts at the vehicle's preset.
    let mut bat_conn: Vec<(String, &str, &str)> = Vec::new();
    for i in 1..=n {
        bat_conn.push((format!("current_{i}"), "input", "Real"));
    }
    bat_conn.push(("voltage".into(), "output", "Real"));
    components.push(Comp {
        name: "battery".into(),
        model: vehicle.battery_model().into(),
        parameters: Vec::new(),
        connectors: bat_conn,
    });
    conn.push(c("battery", "voltage", "controller", "supply_voltage"));
    // Plant: the generic plant starts at the vehicle's preset.
    let mut plant_conn: Vec<(String, &str, &str)> = vec![("z_start".into(), "parameter", "Real")];
    for i in 1..=n {
        plant_conn.push((format!("rotor_speed_{i}"), "input", "Real"));
    }
    let mut outs: Vec<&str> = STATE.to_vec();
    outs.extend(["phi", "theta", "psi", "u", "w", "ground_speed"]);
    for o in &outs {
        plant_conn.push((o.to_string(), "output", "Real"));
    }
    components.push(Comp {
        name: "plant".into(),
        model: vehicle.plant_model().into(),
        parameters: vec![("z_start".into(), Param::Real(z_start))],
        connectors: plant_conn,
    });
    for s in STATE {
        conn.push(c("plant", s, "controller", s));
    }
    if src == "planner" {
        for (o, i) in [
            ("x", "x"),
            ("y", "y"),
            ("z", "z"),
            ("psi", "psi"),
            ("ground_speed", "speed"),
        ] {
            conn.push(c("plant", o, "planner", i));
        }
    }
    Ok(SystemSpec {
        name,
        comment,
        components,
        connections: conn,
        stop_time_s,
    })
}

fn reference_connectors(planner: bool) -> Vec<(String, &'static str, &'static str)> {
    let mut v: Vec<(String, &str, &str)> = Vec::new();
    if planner {
        for p in ["a_x", "a_y", "b_x", "b_y", "cruise_altitude"] {
            v.push((p.into(), "parameter", "Real"));
        }
        for i in ["x", "y", "z", "psi", "speed"] {
            v.push((i.into(), "input", "Real"));
        }
    }
    for r in REFS {
        v.push((r.into(), "output", "Real"));
    }
    if planner {
        v.push(("arrival_time".into(), "output", "Real"));
    }
    v
}

/// The system of a step test.
pub fn step_system(spec: &StepSpec) -> Result<SystemSpec> {
    let base = spec.axis;
    let var = match base {
        "roll" => "phi",
        "pitch" => "theta",
        "yaw" => "psi",
        "x" => "x",
        "altitude" => "z",
        other => return Err(model_error(format!("unknown axis {other}"))),
    };
    let mut params = vec![
        ("step_time".to_string(), Param::Real(STEP_TIME_S)),
        ("z_initial".to_string(), Param::Real(START_ALTITUDE_M)),
        ("z_final".to_string(), Param::Real(START_ALTITUDE_M)),
    ];
    if var == "z" {
        params[2].1 = Param::Real(spec.target);
    } else {
        params.push((format!("{var}_final"), Param::Real(spec.target)));
    }
    let mut connectors: Vec<(String, &str, &str)> = params
        .iter()
        .map(|(n, _)| (n.clone(), "parameter", "Real"))
        .collect();
    connectors.extend(reference_connectors(false));
    let source = Comp {
        name: "reference".into(),
        model: "StepReference".into(),
        parameters: params,
        connectors,
    };
    closed_loop(
        spec.vehicle,
        source,
        "thesis",
        START_ALTITUDE_M,
        spec.name(),
        format!(
            "Thesis Fig {}: {} {} step of {} at t = {STEP_TIME_S} s from hover at {START_ALTITUDE_M} m, thesis PD law, preset {} (printed reach time {} s)",
            spec.figure,
            spec.vehicle.stem(),
            spec.axis,
            spec.target - spec.initial,
            spec.vehicle.preset(),
            spec.thesis_reach_time_s
        ),
        STEP_TEST_DURATION_S,
    )
}

/// Mission: B's position and the cruise altitude (the MissionPlanner defaults: A at the
/// origin, B 100 m along +y so the vehicle turns 90 deg to face it).
pub const MISSION_B_M: (f64, f64) = (0.0, 100.0);
pub const MISSION_CRUISE_ALTITUDE_M: f64 = 5.0;
/// Longest mission the runner simulates (s); the runner stops earlier, once landed.
pub const MISSION_STOP_TIME_S: f64 = 120.0;

/// The mission system of a vehicle: MissionPlanner + cascaded controller + motors + battery +
/// plant, on the floor at A.
pub fn mission_system(vehicle: VehicleKind) -> Result<SystemSpec> {
    let params = vec![
        ("a_x".to_string(), Param::Real(0.0)),
        ("a_y".to_string(), Param::Real(0.0)),
        ("b_x".to_string(), Param::Real(MISSION_B_M.0)),
        ("b_y".to_string(), Param::Real(MISSION_B_M.1)),
        (
            "cruise_altitude".to_string(),
            Param::Real(MISSION_CRUISE_ALTITUDE_M),
        ),
    ];
    let source = Comp {
        name: "planner".into(),
        model: "MissionPlanner".into(),
        parameters: params,
        connectors: reference_connectors(true),
    };
    closed_loop(
        vehicle,
        source,
        "cascaded",
        0.0,
        format!("{}-mission", vehicle.stem()),
        format!(
            "Thesis mission (1-7): take off at A (0, 0) to {MISSION_CRUISE_ALTITUDE_M} m, face B ({}, {}), fly, turn back, land at B; cascaded controller, preset {}",
            MISSION_B_M.0,
            MISSION_B_M.1,
            vehicle.preset()
        ),
        MISSION_STOP_TIME_S,
    )
}

/// The mission system of a vehicle in wind: [`mission_system`] plus a `wind` component (the
/// Wind FMU: constant wind plus Dryden turbulence) feeding the plant's `wind_x/y/z`. Its
/// parameters start calm (no mean wind, no turbulence), so the system flies the calm mission
/// until a sweep or `--param` sets `wind.mean_wind_y`, `wind.wind_speed_at_20_ft`, etc.
pub fn wind_mission_system(vehicle: VehicleKind) -> Result<SystemSpec> {
    let mut system = mission_system(vehicle)?;
    system.name = format!("{}-mission-wind", vehicle.stem());
    system.comment = format!(
        "{}; in wind: the Wind FMU's mean wind plus Dryden turbulence on the plant",
        system.comment
    );
    let axes = ["wind_x", "wind_y", "wind_z"];
    system.components.push(Comp {
        name: "wind".into(),
        model: "Wind".into(),
        parameters: vec![
            ("mean_wind_x".into(), Param::Real(0.0)),
            ("mean_wind_y".into(), Param::Real(0.0)),
            ("mean_wind_z".into(), Param::Real(0.0)),
            ("wind_speed_at_20_ft".into(), Param::Real(0.0)),
        ],
        connectors: [
            "mean_wind_x",
            "mean_wind_y",
            "mean_wind_z",
            "wind_speed_at_20_ft",
        ]
        .iter()
        .map(|p| (p.to_string(), "parameter", "Real"))
        .chain(axes.iter().map(|a| (a.to_string(), "output", "Real")))
        .collect(),
    });
    let plant = system
        .components
        .iter_mut()
        .find(|c| c.name == "plant")
        .ok_or_else(|| model_error("the mission system has no plant"))?;
    for a in axes {
        plant.connectors.push((a.to_string(), "input", "Real"));
        system
            .connections
            .push(("wind".into(), a.into(), "plant".into(), a.into()));
    }
    Ok(system)
}

/// Every shipped system: the eight step tests, the two missions, the two missions in wind.
pub fn all_systems() -> Result<Vec<SystemSpec>> {
    let mut out = Vec::new();
    for s in step_tests() {
        out.push(step_system(&s)?);
    }
    for v in VehicleKind::ALL {
        out.push(mission_system(v)?);
    }
    // The missions in wind, for sweeps over the wind.
    for v in VehicleKind::ALL {
        out.push(wind_mission_system(v)?);
    }
    Ok(out)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn real(v: f64) -> String {
    // Shortest text that reads back to the same f64.
    format!("{v:?}")
}

/// The `.ssd` text of a system in `systems/`: FMU sources as `<fmu_prefix><Model>.fmu`
/// (`../target/fmu/`), parameters inline on each component.
pub fn ssd_text(system: &SystemSpec, fmu_prefix: &str) -> String {
    ssd_text_with(system, fmu_prefix, None)
}

/// The `.ssd` text of a system inside its `.ssp` ([`ssp_archive`]): FMU sources
/// `resources/<Model>.fmu`, parameters inline on each component (libcosim reads those only)
/// and the same values again in [`ssv_path`], bound on the system (our master reads both;
/// a user of fmpy passes that file as `parameter_set`).
pub fn archive_ssd_text(system: &SystemSpec) -> String {
    let ssv = (!system_parameters(system).is_empty()).then(|| ssv_path(system));
    ssd_text_with(system, "resources/", ssv.as_deref())
}

/// Where an archive keeps the system's parameter values: `resources/<system>.ssv`.
pub fn ssv_path(system: &SystemSpec) -> String {
    format!("resources/{}.ssv", system.name)
}

/// Every parameter binding of `system` by its name in the system, `component.variable`.
pub fn system_parameters(system: &SystemSpec) -> Vec<(String, Param)> {
    system
        .components
        .iter()
        .flat_map(|c| {
            c.parameters
                .iter()
                .map(move |(name, value)| (format!("{}.{name}", c.name), value.clone()))
        })
        .collect()
}

fn ssv_value(value: &Param) -> String {
    match value {
        Param::Real(v) => format!(r#"<ssv:Real value="{}"/>"#, real(*v)),
        Param::Integer(v) => format!(r#"<ssv:Integer value="{v}"/>"#),
    }
}

/// The SSP 1.0 `.ssv` (ParameterValues) of every binding of `system`, named
/// `component.variable` as a binding on the system names them: what fmpy's
/// `simulate_ssp(..., parameter_set=read_ssv(...))` applies, to each component by that prefix.
pub fn ssv_text(system: &SystemSpec) -> String {
    let mut o = String::new();
    let _ = writeln!(o, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        o,
        "<!-- Generated by experiments/src/shipped.rs (multirotor write-ssp); do not edit. -->"
    );
    let _ = writeln!(
        o,
        r#"<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{}">"#,
        xml_escape(&system.name)
    );
    let _ = writeln!(o, "  <ssv:Parameters>");
    for (name, value) in system_parameters(system) {
        let _ = writeln!(
            o,
            r#"    <ssv:Parameter name="{}">{}</ssv:Parameter>"#,
            xml_escape(&name),
            ssv_value(&value)
        );
    }
    let _ = writeln!(o, "  </ssv:Parameters>");
    let _ = writeln!(o, "</ssv:ParameterSet>");
    o
}

fn ssd_text_with(system: &SystemSpec, fmu_prefix: &str, ssv: Option<&str>) -> String {
    let mut o = String::new();
    let _ = writeln!(o, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let command = if ssv.is_some() {
        "multirotor write-ssp"
    } else {
        "multirotor write-systems systems"
    };
    let _ = writeln!(
        o,
        "<!-- Generated by experiments/src/shipped.rs ({command}); do not edit. -->"
    );
    let _ = writeln!(
        o,
        "<!-- {} -->",
        xml_escape(&system.comment).replace("--", "- -")
    );
    let _ = writeln!(
        o,
        r#"<ssd:SystemStructureDescription version="1.0" name="{}"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">"#,
        xml_escape(&system.name)
    );
    let _ = writeln!(o, r#"  <ssd:System name="{}">"#, xml_escape(&system.name));
    if let Some(ssv) = ssv {
        // SSP 1.0: a system's bindings come before its elements and name each parameter
        // `component.variable`.
        let _ = writeln!(o, "    <ssd:ParameterBindings>");
        let _ = writeln!(
            o,
            r#"      <ssd:ParameterBinding source="{}"/>"#,
            xml_escape(ssv)
        );
        let _ = writeln!(o, "    </ssd:ParameterBindings>");
    }
    let _ = writeln!(o, "    <ssd:Elements>");
    for comp in &system.components {
        let _ = writeln!(
            o,
            r#"      <ssd:Component name="{}" source="{}{}.fmu" type="application/x-fmu-sharedlibrary">"#,
            comp.name, fmu_prefix, comp.model
        );
        let _ = writeln!(o, "        <ssd:Connectors>");
        for (name, kind, ty) in &comp.connectors {
            let _ = writeln!(
                o,
                r#"          <ssd:Connector name="{name}" kind="{kind}"><ssc:{ty}/></ssd:Connector>"#
            );
        }
        let _ = writeln!(o, "        </ssd:Connectors>");
        if !comp.parameters.is_empty() {
            let _ = writeln!(o, "        <ssd:ParameterBindings>");
            let _ = writeln!(o, "          <ssd:ParameterBinding>");
            let _ = writeln!(o, "            <ssd:ParameterValues>");
            let _ = writeln!(
                o,
                r#"              <ssv:ParameterSet version="1.0" name="{}">"#,
                comp.name
            );
            let _ = writeln!(o, "                <ssv:Parameters>");
            for (name, value) in &comp.parameters {
                let v = ssv_value(value);
                let _ = writeln!(
                    o,
                    r#"                  <ssv:Parameter name="{name}">{v}</ssv:Parameter>"#
                );
            }
            let _ = writeln!(o, "                </ssv:Parameters>");
            let _ = writeln!(o, "              </ssv:ParameterSet>");
            let _ = writeln!(o, "            </ssd:ParameterValues>");
            let _ = writeln!(o, "          </ssd:ParameterBinding>");
            let _ = writeln!(o, "        </ssd:ParameterBindings>");
        }
        let _ = writeln!(o, "      </ssd:Component>");
    }
    let _ = writeln!(o, "    </ssd:Elements>");
    let _ = writeln!(o, "    <ssd:Connections>");
    for (a, b, c, d) in &system.connections {
        let _ = writeln!(
            o,
            r#"      <ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>"#
        );
    }
    let _ = writeln!(o, "    </ssd:Connections>");
    let _ = writeln!(o, "  </ssd:System>");
    // libcosim takes its algorithm and base step from this annotation (without it, and
    // without a step from the caller, it has no algorithm); SSP readers that do not know the
    // annotation skip it, as the standard's Annotations allow.
    let _ = writeln!(
        o,
        r#"  <ssd:DefaultExperiment startTime="0" stopTime="{}">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm>
          <osp:FixedStepAlgorithm baseStepSize="{}"/>
        </osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>"#,
        real(system.stop_time_s),
        real(COMMUNICATION_STEP_S)
    );
    let _ = writeln!(o, "</ssd:SystemStructureDescription>");
    o
}

/// The communication step of every shipped system (s): the FMUs' DefaultExperiment
/// stepSize, which `cosim run` takes when no `--step` is given, and the
/// `osp:FixedStepAlgorithm` base step the `.ssd` declares for libcosim.
pub const COMMUNICATION_STEP_S: f64 = 1e-3;

/// Prefix of the FMU sources in `systems/`.
pub const SYSTEMS_FMU_PREFIX: &str = "../target/fmu/";

/// `(file name, text)` of every shipped `.ssd`.
pub fn shipped_files() -> Result<Vec<(String, String)>> {
    Ok(all_systems()?
        .iter()
        .map(|s| (format!("{}.ssd", s.name), ssd_text(s, SYSTEMS_FMU_PREFIX)))
        .collect())
}

/// Writes every shipped `.ssd` into `dir`.
pub fn write_systems(dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)
        .map_err(|e| Error::new(format!("cannot create {}: {e}", dir.display())).file(dir))?;
    let mut out = Vec::new();
    for (name, text) in shipped_files()? {
        let path = dir.join(name);
        std::fs::write(&path, text)
            .map_err(|e| Error::new(format!("cannot write {}: {e}", path.display())).file(&path))?;
        out.push(path);
    }
    Ok(out)
}

/// Packs a system and the FMUs it uses (from `fmu_dir`) into a self-contained `.ssp`.
pub fn ssp_archive(system: &SystemSpec, fmu_dir: &Path, out: &Path) -> Result<()> {
    use std::io::Write;
    let io = |e: std::io::Error| Error::new(format!("cannot write {}: {e}", out.display()));
    let file = std::fs::File::create(out).map_err(io)?;
    let mut z = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default();
    let zerr = |e: zip::result::ZipError| Error::new(format!("{}: {e}", out.display()));
    z.start_file("SystemStructure.ssd", opts).map_err(zerr)?;
    z.write_all(archive_ssd_text(system).as_bytes())
        .map_err(io)?;
    if !system_parameters(system).is_empty() {
        z.start_file(ssv_path(system), opts).map_err(zerr)?;
        z.write_all(ssv_text(system).as_bytes()).map_err(io)?;
    }
    let mut models: Vec<&str> = system.components.iter().map(|c| c.model.as_str()).collect();
    models.sort();
    models.dedup();
    for m in models {
        let src = fmu_dir.join(format!("{m}.fmu"));
        let bytes = std::fs::read(&src).map_err(|e| {
            Error::new(format!(
                "missing FMU file {} ({e}): run `cargo run --release -p fmu-build`",
                src.display()
            ))
            .file(&src)
        })?;
        z.start_file(format!("resources/{m}.fmu"), opts)
            .map_err(zerr)?;
        z.write_all(&bytes).map_err(io)?;
    }
    z.finish().map_err(zerr)?;
    Ok(())
}

/// Writes every shipped system as a self-contained `<name>.ssp` into `out_dir` (FMUs from
/// `fmu_dir`, as `cargo run --release -p fmu-build` writes them into `target/fmu/`).
///
/// What other hosts read of an archive (no binding is a String: [`Param`]):
/// - libcosim (OSP): the FMUs, the connections, the inline ParameterBindings of each
///   component and the `osp:FixedStepAlgorithm` base step; it runs with no caller step. It
///   reads no binding on the system, so the inline ones stay beside the `.ssv`.
/// - fmpy's `simulate_ssp` (0.3): the FMUs and the connections. It applies no
///   ParameterBinding of the `.ssd` and reads no DefaultExperiment; the caller passes stop
///   time, step and `parameter_set=fmpy.ssp.ssd.read_ssv(archive, "resources/<name>.ssv")`
///   ([`ssv_path`]), which it sets on every component, Real and Integer alike.
/// - our master: the inline bindings, then the `.ssv` bound on the system (the same values).
pub fn write_ssp_archives(fmu_dir: &Path, out_dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir).map_err(|e| {
        Error::new(format!("cannot create {}: {e}", out_dir.display())).file(out_dir)
    })?;
    let mut out = Vec::new();
    for system in all_systems()? {
        let path = out_dir.join(format!("{}.ssp", system.name));
        ssp_archive(&system, fmu_dir, &path)?;
        out.push(path);
    }
    Ok(out)
}
