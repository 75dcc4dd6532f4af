//! The residual analysis on real Crazyflie 2.1 flights (IMRCLab crazyflie-data-collection):
//! fit on some flights, report before/after on others. The data are read from
//! `MULTIROTOR_DATA_DIR` or `../shared/data`; without them the test fails under `CI=true` and
//! passes with a notice otherwise.

use multirotor::residual::model::CHANNELS;
use multirotor::residual::{data_dir, run, Options, ResidualArgs};
use std::path::PathBuf;

fn flights() -> Option<PathBuf> {
    let dir = data_dir().join("crazyflie/flights");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!(
            "CI=true but the Crazyflie flights are missing at {} (set MULTIROTOR_DATA_DIR)",
            dir.display()
        );
    }
    eprintln!(
        "notice: no Crazyflie data at {}: real-flight residual test skipped",
        dir.display()
    );
    None
}

#[test]
fn brushed_flights_fit_on_one_report_on_another() {
    let Some(dir) = flights() else { return };
    let out = std::env::temp_dir().join(format!("residual_cf_{}", std::process::id()));
    let args = ResidualArgs {
        logs: vec![dir.join("brushed_jana20_fixedFrequency.csv")],
        heldout_logs: vec![dir.join("brushed_jana24_fixedFrequency.csv")],
        mapping: Some(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("mappings/crazyflie.toml")),
        airframe: "crazyflie21-brushed".into(),
        out: out.clone(),
        options: Options::default(),
    };
    let a = run(&args).unwrap();
    for s in &a.selected {
        println!(
            "selected {} {:?} ci {:?}",
            s.effect.name(),
            s.coefficients,
            s.ci95
        );
    }
    for c in 0..6 {
        println!(
            "{} floor {:.4} before {:.4} after {:.4} fit% {:.1} -> {:.1}",
            CHANNELS[c],
            a.noise_floor[c],
            a.before.rmse[c],
            a.after.rmse[c],
            a.before.fit_percent[c],
            a.after.fit_percent[c]
        );
    }
    // The mapping's signs and units: hovering flight reads about +1 g on z.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for key in ["selected", "refused", "ambiguous"] {
        assert!(json.get(key).is_some(), "report.json lacks {key}");
    }
    for side in ["before", "after"] {
        for c in CHANNELS {
            assert!(json["heldout"][side][c].is_number(), "heldout.{side}.{c}");
            assert!(json["heldout"][side]["fit_percent"].get(c).is_some());
        }
    }
    assert!(out.join("report.md").exists() && out.join("corrected_preset.toml").exists());
    let corrected = multirotor::Preset::from_file(&out.join("corrected_preset.toml")).unwrap();
    corrected.build().unwrap();
    // The model misses something on real data; whatever is accepted must lower the held-out
    // error summed over the channels (each divided by its noise floor).
    assert!(
        !a.refused,
        "the declared model is not at the noise floor on real flights"
    );
    let total = |m: &[f64; 6]| {
        (0..6)
            .map(|c| (m[c] / a.noise_floor[c]).powi(2))
            .sum::<f64>()
    };
    assert!(total(&a.after.rmse) < total(&a.before.rmse));
    let _ = std::fs::remove_dir_all(out);
}
