//! `cosim run SYSTEM.ssd|.ssp [--step S] [--stop T] [--out results.csv] [--log-fmi-calls]
//! [--param comp.var=value ...]`

#![allow(clippy::result_large_err)]

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cosim",
    version,
    about = "FMI 2.0 co-simulation master for SSP systems"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a system with a fixed communication step and write the outputs to CSV.
    Run {
        /// The system: an SSP 1.0 .ssd file or .ssp archive.
        system: PathBuf,
        /// Communication step (s) [default: the first FMU's DefaultExperiment stepSize, else 1e-3].
        #[arg(long)]
        step: Option<f64>,
        /// Start time (s) [default: the .ssd's DefaultExperiment, else 0].
        #[arg(long)]
        start: Option<f64>,
        /// Stop time (s) [default: the .ssd's DefaultExperiment, else 1].
        #[arg(long)]
        stop: Option<f64>,
        /// The results file.
        #[arg(long, default_value = "results.csv")]
        out: PathBuf,
        /// Log every fmi2 call and every FMU message to stderr.
        #[arg(long)]
        log_fmi_calls: bool,
        /// A start value, comp.var=value (after the .ssd's parameter bindings); repeatable.
        #[arg(long = "param", value_name = "COMP.VAR=VALUE")]
        params: Vec<String>,
        /// Where FMUs are unpacked [default: the system's temporary folder].
        #[arg(long)]
        workdir: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            system,
            step,
            start,
            stop,
            out,
            log_fmi_calls,
            params,
            workdir,
        } => {
            let mut parsed = Vec::new();
            for p in params {
                match p.split_once('=') {
                    Some((k, v)) => parsed.push((k.to_string(), v.to_string())),
                    None => {
                        eprintln!("cosim: --param {p}: expected comp.var=value");
                        return ExitCode::from(2);
                    }
                }
            }
            let options = cosim::Options {
                step,
                start,
                stop,
                params: parsed,
                log_fmi_calls,
                workdir,
                ..Default::default()
            };
            match cosim::run_to_csv(&system, &options, &out, true) {
                Ok(summary) => match summary.error {
                    None => {
                        eprintln!(
                            "cosim: {} rows to t = {} s written to {}",
                            summary.rows,
                            summary.end_time,
                            out.display()
                        );
                        ExitCode::SUCCESS
                    }
                    Some(e) => {
                        eprintln!("cosim: error: {e}");
                        eprintln!(
                            "cosim: partial results ({} rows, to t = {} s) kept in {}; the error is in {}",
                            summary.rows,
                            summary.end_time,
                            out.display(),
                            summary.error_file.unwrap().display()
                        );
                        ExitCode::FAILURE
                    }
                },
                Err(e) => {
                    eprintln!("cosim: error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}
