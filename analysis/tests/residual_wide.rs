//! The residual analysis on synthetic logs widened to what real flights have: gentle and
//! aggressive flights, logs sampled below the control rate, a known delay of the IMU behind
//! the rotor speeds, several seeds per case at realistic and at low sensor noise. Every
//! case: a null log is refused, a hidden effect is found with its truth inside the 95 %
//! interval and nothing else is selected, and the delay is recovered inside its interval.

use multirotor::Preset;
use multirotor_analysis::flight_log::FlightLog;
use multirotor_analysis::residual::model::Effect;
use multirotor_analysis::residual::synthetic::{Scenario, SensorNoise, Trajectory};
use multirotor_analysis::residual::{analyse, Analysis, Options};

const CF: &str = "crazyflie21-brushed";

#[derive(Clone, Copy, Debug)]
struct Case {
    gentle: bool,
    /// Sensor noise scale (1 = realistic).
    noise: f64,
    delay_s: f64,
    /// Control (simulation) rate over the log rate.
    log_every: usize,
    seed: u64,
}

type Truths = Vec<(Effect, Vec<(String, f64)>)>;

fn fly(case: Case, hidden: &[Effect], options: &Options) -> (Analysis, Truths) {
    let declared = Preset::shipped(CF).unwrap();
    let trajectory = if case.gentle {
        Trajectory::Gentle { height_m: 1.0 }
    } else {
        Trajectory::Excitation {
            amplitude_m: 1.6,
            height_m: 1.0,
        }
    };
    let mut scenario = Scenario::new(declared.clone(), trajectory, case.seed);
    scenario.duration_s = if case.gentle { 20.0 } else { 10.0 };
    scenario.rate_hz = 500.0 * case.log_every as f64;
    scenario.log_every = case.log_every;
    let mut noise = SensorNoise::realistic();
    noise.accel_m_s2 *= case.noise;
    noise.gyro_rad_s *= case.noise;
    noise.rotor_rad_s *= case.noise;
    scenario.noise = noise;
    scenario.sensor_delay_s = case.delay_s;
    let truths = hidden
        .iter()
        .map(|&e| (e, scenario.hide(e).truth_coefficients))
        .collect();
    let text = scenario.generate().unwrap().to_canonical_csv();
    let log = FlightLog::parse(&text, "wide.csv", None).unwrap();
    let a = analyse(&declared, &[log], &[], options).unwrap();
    println!(
        "{case:?} hidden {:?}: selected {:?} delay {:?} ({:.2} s)",
        hidden.iter().map(|e| e.name()).collect::<Vec<_>>(),
        a.selected
            .iter()
            .map(|s| (s.effect.name(), s.coefficients.clone(), s.ci95.clone()))
            .collect::<Vec<_>>(),
        a.sensor_delay,
        a.elapsed_s
    );
    (a, truths)
}

fn names(a: &Analysis) -> Vec<&'static str> {
    a.selected.iter().map(|s| s.effect.name()).collect()
}

/// Each hidden effect selected with every truth inside its 95 % interval (Bonferroni over
/// the coefficients checked), and nothing else.
fn assert_found(case: Case, a: &Analysis, truths: &Truths) {
    let count: usize = truths.iter().map(|t| t.1.len()).sum();
    let widen = {
        use statrs::distribution::{ContinuousCDF, Normal};
        let normal = Normal::new(0.0, 1.0).unwrap();
        normal.inverse_cdf(1.0 - 0.05 / (2.0 * count.max(1) as f64)) / normal.inverse_cdf(0.975)
    };
    for (effect, coefficients) in truths {
        let s = a
            .selected
            .iter()
            .find(|s| s.effect == *effect)
            .unwrap_or_else(|| panic!("{case:?}: {} not selected ({:?})", effect.name(), names(a)));
        for ((name, estimate), (_, lo, hi)) in s.coefficients.iter().zip(&s.ci95) {
            let truth = coefficients.iter().find(|(n, _)| n == name).unwrap().1;
            let (lo, hi) = (
                estimate - widen * (estimate - lo),
                estimate + widen * (hi - estimate),
            );
            assert!(
                lo <= truth && truth <= hi,
                "{case:?}: {}.{name} truth {truth} outside [{lo}, {hi}]",
                effect.name()
            );
        }
    }
    for s in &a.selected {
        assert!(
            truths.iter().any(|t| t.0 == s.effect),
            "{case:?}: spurious {} selected ({:?})",
            s.effect.name(),
            names(a)
        );
    }
}

const AGGRESSIVE: Case = Case {
    gentle: false,
    noise: 1.0,
    delay_s: 0.0,
    log_every: 1,
    seed: 1,
};

/// The IMU 6 ms behind the rotor speeds (three samples at 500 Hz): recovered inside its
/// 95 % interval and removed before the fit; then no motor lag is named, and a hidden rotor
/// drag is found with its truth inside its interval; at realistic and at low noise, over
/// seven seeds.
#[test]
fn a_known_sensor_delay_is_recovered_and_removed_before_the_fit() {
    for (seed, noise, hidden) in [
        (1, 1.0, &[][..]),
        (2, 1.0, &[][..]),
        (3, 0.3, &[][..]),
        (4, 1.0, &[Effect::RotorDrag][..]),
        (5, 0.3, &[Effect::RotorDrag][..]),
        (6, 1.0, &[][..]),
        (7, 1.0, &[][..]),
    ] {
        let case = Case {
            delay_s: 0.006,
            noise,
            seed,
            ..AGGRESSIVE
        };
        let (a, truths) = fly(case, hidden, &Options::default());
        let d = a.sensor_delay.expect("the delay is searched by default");
        assert!(
            d.ci95_s.0 <= 0.006 && 0.006 <= d.ci95_s.1 && d.ci95_s.0 > 0.0,
            "{case:?}: delay {:?}",
            d
        );
        assert!(
            d.significant && d.applied_s == d.estimate_s,
            "{case:?}: {d:?}"
        );
        // Removed, the delay is no longer read as a motor lag (as it is when not removed,
        // see the test below), a hidden rotor drag is found with its truth inside its
        // interval, and nothing else is selected: what the estimate's error leaves (a few
        // tenths of a millisecond) is fitted beside every test as a residual delay, not
        // taken by a rate-damping candidate.
        assert_found(case, &a, &truths);
    }
}

/// The control of the test above: the same delayed flights taken as simultaneous name
/// effects that are not there (the delay is read as a motor lag or the like).
#[test]
fn an_unremoved_sensor_delay_is_read_as_an_effect() {
    let options = Options {
        sensor_delay_range_s: None,
        ..Options::default()
    };
    let case = Case {
        delay_s: 0.006,
        ..AGGRESSIVE
    };
    let (a, _) = fly(case, &[], &options);
    assert!(a.sensor_delay.is_none());
    assert!(
        !a.refused,
        "the delayed null log was refused without the delay"
    );
}

/// The declared model's own flights, gentle and aggressive, logged at the control rate and
/// at half of it, at realistic and at a third of that noise: every one refused, and no delay
/// applied where there is none.
#[test]
fn null_logs_are_refused_across_flights_rates_and_noise() {
    let mut seed = 20;
    for gentle in [false, true] {
        for log_every in [1, 2] {
            for noise in [1.0, 1.0 / 3.0] {
                seed += 1;
                let case = Case {
                    gentle,
                    noise,
                    delay_s: 0.0,
                    log_every,
                    seed,
                };
                let (a, _) = fly(case, &[], &Options::default());
                assert!(a.refused, "{case:?}: selected {:?}", names(&a));
                let d = a.sensor_delay.unwrap();
                assert_eq!(d.applied_s, 0.0, "{case:?}: {d:?}");
            }
        }
    }
}

/// One hidden effect each in gentle and aggressive flights, logged below the control rate,
/// at realistic and at low noise: found with the truth inside its interval, nothing else.
#[test]
fn hidden_effects_are_found_across_flights_rates_and_noise() {
    for (effect, gentle, log_every, noise, seed) in [
        (Effect::RotorDrag, false, 2, 1.0, 31),
        (Effect::RotorDrag, true, 2, 1.0 / 3.0, 32),
        (Effect::CgOffset, false, 2, 1.0 / 3.0, 33),
        (Effect::CgOffset, true, 1, 1.0, 34),
        (Effect::MotorLag, false, 1, 1.0, 35),
    ] {
        let case = Case {
            gentle,
            noise,
            delay_s: 0.0,
            log_every,
            seed,
        };
        let (a, truths) = fly(case, &[effect], &Options::default());
        assert_found(case, &a, &truths);
    }
}

/// The report leads with the held-out before/after per channel: for a hidden rotor drag
/// the in-plane force channels name it as what was found and are left at the noise floor;
/// the vertical force, which the in-plane drag does not move, names nothing; for the
/// declared model's own flight every channel is noise and nothing is found.
#[test]
fn the_report_leads_with_the_heldout_budget_per_channel() {
    use multirotor_analysis::residual::report::{channel_summary, to_json, to_markdown};
    let (a, _) = fly(AGGRESSIVE, &[Effect::RotorDrag], &Options::default());
    let md = to_markdown(&a, &[]);
    let first = md.lines().find(|l| l.starts_with("## ")).unwrap();
    assert_eq!(first, "## Held-out flights: before and after");
    // The coefficient goes by its preset path, the name the core's table gives it.
    assert!(
        md.contains("| rotor_drag | effects.rotor_drag.coefficient_kg | "),
        "{md}"
    );
    let json = to_json(&a);
    let selected = json["selected"].as_array().unwrap();
    assert!(
        selected
            .iter()
            .any(|s| s["coefficients"]["effects.rotor_drag.coefficient_kg"].is_number()),
        "{selected:?}"
    );
    let rows = channel_summary(&a);
    for c in [0, 1] {
        assert_eq!(rows[c].found_by, "rotor_drag", "{c}: {:?}", rows[c]);
        assert_eq!(rows[c].left, "noise", "{c}: {:?}", rows[c]);
    }
    assert_eq!(rows[2].found_by, "-", "{:?}", rows[2]);
    let (null, _) = fly(AGGRESSIVE, &[], &Options::default());
    for row in channel_summary(&null) {
        assert_eq!((row.found_by.as_str(), row.left.as_str()), ("-", "noise"));
    }
}

/// A hidden 30 ms motor lag in short aggressive flights (3 s) at realistic and at low noise,
/// logged at the control rate and at half of it, over eight seeds each: the lag is found
/// with the truth inside its 95 % interval in every one, and nothing else is selected. The
/// logs go through the reader, whose first rotor-speed sample is the hover speed before the
/// first command: kept as logged, the lag model starts from the speeds the rotors had.
#[test]
fn a_hidden_motor_lag_is_inside_its_interval_for_every_seed() {
    let declared = Preset::shipped(CF).unwrap();
    for (log_every, noise) in [(1, 1.0), (2, 1.0), (1, 0.3)] {
        for seed in 1..=8 {
            let mut scenario = Scenario::new(
                declared.clone(),
                Trajectory::Excitation {
                    amplitude_m: 1.6,
                    height_m: 1.0,
                },
                seed,
            );
            scenario.duration_s = 3.0;
            scenario.rate_hz = 500.0 * log_every as f64;
            scenario.log_every = log_every;
            let mut sensors = SensorNoise::realistic();
            sensors.accel_m_s2 *= noise;
            sensors.gyro_rad_s *= noise;
            sensors.rotor_rad_s *= noise;
            scenario.noise = sensors;
            let truth = scenario.hide(Effect::MotorLag).truth_coefficients[0].1;
            let text = scenario.generate().unwrap().to_canonical_csv();
            let log = FlightLog::parse(&text, "lag.csv", None).unwrap();
            let a = analyse(&declared, &[log], &[], &Options::default()).unwrap();
            let case = format!("seed {seed}, logged every {log_every}, noise x{noise}");
            assert_eq!(names(&a), ["motor_lag"], "{case}");
            let (_, lo, hi) = a.selected[0].ci95[0];
            assert!(
                lo <= truth && truth <= hi,
                "{case}: truth {truth} s outside [{lo}, {hi}] s"
            );
        }
    }
}
