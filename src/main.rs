//! `multirotor`: the command line of the physics core.

use clap::{Parser, Subcommand};
use multirotor::{preset, reproduction, trim, Preset};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "multirotor",
    version,
    about = "Multirotor flight dynamics: presets, trim, thesis reproduction"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The thesis's printed results beside the model's: step tests, (3-1), Table 4-1.
    Reproduce,
    /// Hover trim of a preset: rotor speeds, voltages, currents, power, endurance.
    Trim {
        /// A shipped preset name or a preset file.
        #[arg(long, default_value = "syma-x5c")]
        preset: String,
    },
    /// The shipped presets.
    Presets,
    /// Residual analysis of flight logs: what the model misses, fitted, before/after.
    Residual(multirotor::residual::cli::ResidualCommand),
}

fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Reproduce => {
            print!("{}", multirotor::simulation::reproduction_report());
            println!();
            print!(
                "{}",
                reproduction::format_table(&reproduction::static_claims()?)
            );
        }
        Command::Trim { preset } => {
            let vehicle = Preset::load(&preset)?.build()?;
            let trim = trim::hover(&vehicle)?;
            println!(
                "preset {preset}: {} rotors, mass {} kg",
                vehicle.airframe.rotor_count(),
                vehicle.airframe.mass_kg
            );
            println!("rotor | speed rad/s | voltage V | current A | power W");
            for i in 0..trim.rotor_speeds_rad_s.len() {
                println!(
                    "{:>5} | {:>11.2} | {:>9.3} | {:>9.4} | {:>7.3}",
                    i + 1,
                    trim.rotor_speeds_rad_s[i],
                    trim.voltages_v[i],
                    trim.currents_a[i],
                    trim.electrical_power_w[i]
                );
            }
            println!(
                "total current {:.3} A, power {:.3} W, endurance {:.2} min ({:.0} % of the charge), thrust/weight {:.2}",
                trim.total_current_a,
                trim.total_power_w,
                trim.endurance_s / 60.0,
                trim::USABLE_CHARGE_FRACTION * 100.0,
                trim.thrust_to_weight
            );
        }
        Command::Residual(command) => multirotor::residual::cli::run(command)?,
        Command::Presets => {
            for name in preset::shipped_preset_names() {
                let preset = Preset::shipped(&name)?;
                println!("{name}: {}", preset.summary);
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
    }
}
