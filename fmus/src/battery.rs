//! `Battery` FMU: a LiPo pack with open-circuit voltage as a function of state of charge and
//! an internal resistance.
//!
//! Inputs `current_1`..`current_6` (A, one per motor; unconnected ones stay 0) are summed
//! inside the FMU, so plain SSP connections wire any of our systems. The terminal voltage at
//! the end of a step is `OCV(soc) - R_int * i` with `i` the mean current held during the last two steps: the
//! voltage does not depend on the present inputs directly, which breaks the algebraic loop
//! battery -> motor -> battery in a co-simulation (the sag lags by one communication step).
//! When the charge is used up the state of charge stays at 0, a warning is logged and the
//! voltage follows the empty-cell curve.

use crate::parameters::{Binding, BoundParameters};
use crate::resources;
use fmi_export::{
    FmuModel, InstantiateContext, Logger, ModelInfo, RealRef, StateReader, StateWriter,
    StepOutcome, StrRef, Values, Variable,
};
use multirotor::battery::{Battery as LipoBattery, BatteryPack};
use multirotor::Preset;

/// Which preset a Battery FMU takes its start values from.
pub trait BatteryChoice: Send + 'static {
    const MODEL_IDENTIFIER: &'static str;
    const DEFAULT_PRESET: &'static str;
}

/// The generic Battery FMU: syma-x5c's pack as start values, any preset by `preset`.
pub struct GenericBattery;
impl BatteryChoice for GenericBattery {
    const MODEL_IDENTIFIER: &'static str = "Battery";
    const DEFAULT_PRESET: &'static str = "syma-x5c";
}

/// The Battery FMU made for the six-motor vehicle: its start values (and `preset`) are that
/// preset's pack, so that a system of it needs no String binding.
pub struct SixMotorBattery;
impl BatteryChoice for SixMotorBattery {
    const MODEL_IDENTIFIER: &'static str = "Battery_six_motor";
    const DEFAULT_PRESET: &'static str = "six-motor";
}

pub const CURRENT_INPUTS: usize = 6;

/// The Battery FMU's bound parameters, in declaration order (after `preset`).
fn battery_bindings() -> Vec<Binding<Preset>> {
    let mut cells = Binding::integer(
        "cells",
        "Cells in series",
        |p: &Preset| p.battery.cells as i32,
        |p, cells| {
            if cells < 1 {
                return Err(format!(
                    "parameter `cells` = {cells} is out of range: allowed >= 1"
                ));
            }
            p.battery.cells = cells as u32;
            Ok(())
        },
    );
    cells.min = Some(1.0);
    let cells = cells.at("battery.cells");
    vec![
        Binding::real(
            "capacity",
            "A.h",
            "Rated capacity",
            |p: &Preset| p.battery.capacity_ah,
            |p, v| p.battery.capacity_ah = v,
        )
        .at("battery.capacity_ah")
        .non_negative(),
        Binding::real(
            "internal_resistance",
            "Ohm",
            "Internal resistance of the pack",
            |p: &Preset| p.battery.internal_resistance_ohm,
            |p, v| p.battery.internal_resistance_ohm = v,
        )
        .at("battery.internal_resistance_ohm")
        .non_negative(),
        cells,
        Binding::real(
            "initial_state_of_charge",
            "1",
            "State of charge at the start",
            |p: &Preset| p.battery.initial_state_of_charge,
            |p, v| p.battery.initial_state_of_charge = v,
        )
        .at("battery.initial_state_of_charge")
        .range(0.0, 1.0),
    ]
}

/// The generic Battery FMU.
pub type Battery = BatteryModel<GenericBattery>;

pub struct BatteryModel<V: BatteryChoice> {
    preset: StrRef,
    parameters: BoundParameters<Preset>,
    /// The preset the pack was built from, with the host's parameters (after initialisation):
    /// the configuration a saved state carries, as the other FMUs' (preset TOML).
    config: Option<Preset>,
    currents: Vec<RealRef>,
    voltage: RealRef,
    state_of_charge: RealRef,
    total_current: RealRef,
    energy_drawn: RealRef,
    resource_dir: Option<std::path::PathBuf>,
    /// The pack and its sampled state (held currents: [`BatteryPack`]).
    pack: Option<BatteryPack>,
    empty_reported: bool,
    _choice: std::marker::PhantomData<V>,
}

impl<V: BatteryChoice> BatteryModel<V> {
    fn total_input_current(&self, values: &Values) -> f64 {
        self.currents.iter().map(|h| values.real(*h)).sum()
    }

    fn write_outputs(&self, values: &mut Values) {
        let Some(pack) = &self.pack else { return };
        values.set_real(self.voltage, pack.voltage_v());
        values.set_real(self.state_of_charge, pack.state_of_charge);
        values.set_real(self.total_current, self.total_input_current(values));
        values.set_real(self.energy_drawn, pack.energy_j);
    }
}

impl<V: BatteryChoice> FmuModel for BatteryModel<V> {
    fn info() -> ModelInfo {
        crate::info::model_info(V::MODEL_IDENTIFIER, "LiPo battery: open-circuit voltage from state of charge, internal resistance, capacity; sums up to six motor currents", "Model events: battery empty", 60.0)
    }

    fn variables() -> Result<Vec<Variable>, String> {
        let default = Preset::shipped(V::DEFAULT_PRESET).map_err(|e| e.to_string())?;
        let none: [&str; 0] = [];
        let mut variables = vec![
            Variable::parameter("preset", 0.0)
                .start_str(V::DEFAULT_PRESET)
                .description("Preset whose battery gives the defaults (a name from resources/presets/ or a path); its open-circuit voltage table is used"),
        ];
        variables.extend(battery_bindings().iter().map(|b| b.variable(&default)));
        for i in 1..=CURRENT_INPUTS {
            variables.push(
                Variable::input(format!("current_{i}"), 0.0)
                    .unit("A")
                    .description(format!("Current drawn from the battery by the driver of motor {i} (its supply_current; negative while a synchronous driver brakes: the pack charges; 0 when unconnected)")),
            );
        }
        variables.push(Variable::output("voltage").unit("V").description("Terminal voltage OCV(soc) - R_int i, i the mean of the currents held during the last two steps (stable with saturated motor drivers)").depends_on(&none));
        variables.push(
            Variable::output("state_of_charge")
                .unit("1")
                .description("Remaining charge over capacity")
                .depends_on(&none),
        );
        let inputs: Vec<String> = (1..=CURRENT_INPUTS)
            .map(|i| format!("current_{i}"))
            .collect();
        variables.push(
            Variable::output("total_current")
                .unit("A")
                .description("Sum of the current inputs")
                .depends_on(&inputs),
        );
        variables.push(
            Variable::output("energy_drawn")
                .unit("J")
                .description("Energy delivered at the terminals since the start")
                .depends_on(&none),
        );
        Ok(variables)
    }

    fn new(ctx: &InstantiateContext) -> Result<Self, String> {
        Ok(BatteryModel {
            preset: ctx.str("preset")?,
            parameters: BoundParameters::new(ctx, battery_bindings())?,
            config: None,
            currents: (1..=CURRENT_INPUTS)
                .map(|i| ctx.real(&format!("current_{i}")))
                .collect::<Result<_, _>>()?,
            voltage: ctx.real("voltage")?,
            state_of_charge: ctx.real("state_of_charge")?,
            total_current: ctx.real("total_current")?,
            energy_drawn: ctx.real("energy_drawn")?,
            resource_dir: ctx.resource_dir.map(|p| p.to_path_buf()),
            pack: None,
            empty_reported: false,
            _choice: std::marker::PhantomData,
        })
    }

    /// Outputs are InitialUnknowns: in Initialization Mode they are the initial values that
    /// the present parameters give (a master reads them before fmi2ExitInitializationMode and
    /// passes them on, e.g. the attitude quaternion to a controller). Setting up is
    /// idempotent, so this is the same as leaving Initialization Mode now.
    fn evaluate_initial(&mut self, values: &mut Values, log: &Logger) -> Result<(), String> {
        self.exit_initialization(values, log)
    }

    fn exit_initialization(&mut self, values: &mut Values, log: &Logger) -> Result<(), String> {
        let name = values.str(self.preset).to_string();
        let mut config = resources::load_preset(&name, self.resource_dir.as_deref())?;
        if config.name != V::DEFAULT_PRESET {
            self.parameters.default_echoes(values, &config).warn(
                log,
                V::DEFAULT_PRESET,
                &config.name,
                None,
            );
        }
        self.parameters.apply(values, &mut config)?;
        self.parameters.report(&config, values);
        let battery = LipoBattery::new(config.battery.clone())
            .map_err(|e| format!("{e} (preset {name:?} with the parameters set by the host)"))?;
        self.config = Some(config);
        // No current has flowed before the start: the pack starts at its open-circuit voltage
        // (the motors' stall currents at t = 0 act from the first step on).
        self.pack = Some(BatteryPack::new(battery));
        self.empty_reported = false;
        self.write_outputs(values);
        Ok(())
    }

    fn evaluate_outputs(&mut self, values: &mut Values, _log: &Logger) -> Result<(), String> {
        self.write_outputs(values);
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, values: &mut Values, log: &Logger) -> StepOutcome {
        let Some(pack) = &mut self.pack else {
            return StepOutcome::Error("doStep before initialisation".into());
        };
        let current: f64 = self.currents.iter().map(|h| values.real(*h)).sum();
        if let Err(energy_j) = pack.step(current, h) {
            // An absurd step length (the fuzz run's h = f64::MAX) or absurd currents (the
            // current inputs have no declared range: a battery is not asked what it can give).
            let terminal = pack.battery.terminal_voltage(pack.state_of_charge, current);
            return StepOutcome::Discard(format!(
                "the drawn energy overflows ({energy_j} J) in a step of {h} s at a total current of {current} A (the sum of the current inputs) and {terminal} V; the state is kept at the start of the step: check the current inputs and the communication step"
            ));
        }
        if pack.state_of_charge == 0.0 && current > 0.0 && !self.empty_reported {
            log.warning(format_args!("battery empty at t = {} s: state of charge held at 0, the voltage follows the empty-cell curve", t + h));
            self.empty_reported = true;
        }
        self.write_outputs(values);
        StepOutcome::Ok
    }

    fn serialize_state(&self, out: &mut Vec<u8>) {
        let mut writer = StateWriter::new(out);
        match (&self.config, &self.pack) {
            (Some(config), Some(_)) => {
                writer.bool(true);
                writer.str(&config.to_toml_string());
            }
            _ => writer.bool(false),
        }
        // Before initialisation the state numbers are those of an empty instance.
        let pack = self.pack.as_ref();
        writer.f64s(&[
            pack.map_or(1.0, |p| p.state_of_charge),
            pack.map_or(0.0, |p| p.held_current_a),
            pack.map_or(0.0, |p| p.energy_j),
            pack.map_or(0.0, |p| p.previous_current_a),
        ]);
        writer.bool(self.empty_reported);
    }

    fn deserialize_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut reader = StateReader::new(bytes);
        let restored = if reader.bool()? {
            let config = Preset::from_toml_str(&reader.string()?, "serialized FMU state")
                .map_err(|e| e.to_string())?;
            let battery = LipoBattery::new(config.battery.clone())
                .map_err(|e| format!("the saved battery configuration is invalid: {e}"))?;
            Some((config, battery))
        } else {
            None
        };
        let mut a = [0.0; 4];
        reader.f64s_into(&mut a)?;
        let empty_reported = reader.bool()?;
        reader.finish()?;
        if !a.iter().all(|x| x.is_finite()) || !(0.0..=1.0).contains(&a[0]) {
            return Err(
                "the saved battery state is not finite or its state of charge is outside [0, 1]"
                    .into(),
            );
        }
        let (config, battery) = restored.unzip();
        self.config = config;
        self.pack = battery.map(|battery| BatteryPack {
            battery,
            state_of_charge: a[0],
            held_current_a: a[1],
            energy_j: a[2],
            previous_current_a: a[3],
        });
        self.empty_reported = empty_reported;
        Ok(())
    }
}
