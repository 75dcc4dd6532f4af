//! Benchmark of the residual analysis: a 10^5-sample synthetic log (200 s at 500 Hz, hidden
//! rotor drag) analysed with the whole candidate library. Writes the first-step regression
//! to `target/residual-bench/regression.csv` so that `benches/pysindy_peer.py` can time
//! PySINDy's STLSQ on the same regression.
//!
//! `cargo bench --bench residual`

use multirotor::flight_log::FlightLog;
use multirotor::residual::model::Effect;
use multirotor::residual::synthetic::{Scenario, Trajectory};
use multirotor::residual::{analyse, first_step_regression, Options};
use multirotor::Preset;
use std::io::Write;
use std::time::Instant;

fn main() {
    let declared = Preset::shipped("crazyflie21-brushed").unwrap();
    let mut scenario = Scenario::new(
        declared.clone(),
        Trajectory::Excitation {
            amplitude_m: 1.6,
            height_m: 1.0,
        },
        7,
    );
    scenario.duration_s = 200.0;
    scenario.hide(Effect::RotorDrag);
    let t0 = Instant::now();
    let log = scenario.generate().unwrap();
    let generated = t0.elapsed().as_secs_f64();
    let text = log.to_canonical_csv();
    let t1 = Instant::now();
    let log = FlightLog::parse(&text, "bench.csv", None).unwrap();
    let read = t1.elapsed().as_secs_f64();
    let options = Options::default();
    let t2 = Instant::now();
    let analysis = analyse(&declared, &[log.clone()], &[], &options).unwrap();
    let analysed = t2.elapsed().as_secs_f64();
    let t3 = Instant::now();
    let (columns, y, names) = first_step_regression(&declared, &log, &options).unwrap();
    let regression = t3.elapsed().as_secs_f64();
    // Our solve of that regression alone (all columns, one least-squares fit), for the ratio.
    let x = nalgebra::DMatrix::from_fn(y.len(), columns.len(), |i, j| columns[j][i]);
    let t4 = Instant::now();
    let mut solves = 0;
    while t4.elapsed().as_secs_f64() < 0.5 {
        let design = multirotor::residual::select::Design::new(
            x.clone(),
            nalgebra::DVector::from_vec(y.clone()),
        );
        let all: Vec<usize> = (0..columns.len()).collect();
        std::hint::black_box(design.fit(&all));
        solves += 1;
    }
    let solve = t4.elapsed().as_secs_f64() / solves as f64;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/residual-bench");
    std::fs::create_dir_all(&dir).unwrap();
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join("regression.csv")).unwrap());
    writeln!(f, "y,{}", names.join(",")).unwrap();
    for i in 0..y.len() {
        write!(f, "{}", y[i]).unwrap();
        for c in &columns {
            write!(f, ",{}", c[i]).unwrap();
        }
        writeln!(f).unwrap();
    }
    println!("samples: {}", log.len());
    println!("simulate: {generated:.3} s, read CSV: {read:.3} s");
    println!("analyse (whole pipeline, fit + held-out, report data): {analysed:.3} s");
    println!("first-step regression ({} rows x {} columns): build {regression:.3} s, weighted LS solve {:.6} s", y.len(), columns.len(), solve);
    println!(
        "selected: {:?}",
        analysis
            .selected
            .iter()
            .map(|s| (s.effect.name(), s.coefficients.clone()))
            .collect::<Vec<_>>()
    );
    println!(
        "regression written to {}",
        dir.join("regression.csv").display()
    );
}
