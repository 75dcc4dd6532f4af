//! A failed rotor-speed sensor replaced by its motor's model.
//!
//! A multirotor does not fly for long with one lift rotor at half the others' speed, so a
//! rotor that reads below half of the median of its peers in more than 10 % of the airborne
//! samples has a failed speed sensor (a dropped RPM-deck channel reading 0 or half the
//! pulses), and the equation error would blame the model for it. When the log carries that
//! motor's command (the duty fraction of the supply the driver applies, `voltage_N` columns
//! in the mapping: `pwm / 65535` on a Crazyflie), its speed is the calibrated motor model's:
//! the steady speed at the terminal voltage `duty * supply` ([`DcMotor::steady_speed`])
//! through a first-order lag. The supply is the logged `vbat` when it varies; a constant
//! logged value is not a measurement, and then the supply is estimated from the working
//! motors by inverting the same model on them (`supply = steady_voltage(w + tau w') / duty`,
//! median over the working motors, smoothed over half a second). The lag is chosen from a
//! grid by predicting each working motor from the supply estimated on the *other* working
//! motors (leave one out), and that prediction error is reported.

use crate::flight_log::{median, running_median, FlightLog};
use multirotor::motor::DcMotor;

/// A rotor whose speed sensor failed.
#[derive(Debug, Clone, PartialEq)]
pub struct DeadRotor {
    /// Rotor index (0-based).
    pub rotor: usize,
    /// Share of the airborne samples it read below half of its peers' median.
    pub low_fraction: f64,
    /// First such sample and its time.
    pub first_sample: usize,
    pub first_time_s: f64,
}

/// What replaced a dead rotor's speeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Substitution {
    pub source: String,
    pub dead: DeadRotor,
    /// Lag of the speed behind the steady speed of the command (s).
    pub lag_s: f64,
    /// The supply came from the working motors (the logged one is constant or absent).
    pub supply_estimated: bool,
    /// Median supply voltage used (V).
    pub supply_median_v: f64,
    /// RMS relative error of the model on each working motor in flight (leave one out).
    pub working_motor_errors: Vec<(usize, f64)>,
}

impl Substitution {
    pub fn describe(&self) -> String {
        let errors: Vec<String> = self
            .working_motor_errors
            .iter()
            .map(|(r, e)| format!("omega_{} {:.1} %", r + 1, 100.0 * e))
            .collect();
        format!(
            "{}: omega_{} (rotor {}) reads below half of the median speed of the rotors with its axis in {:.1} % of the airborne samples (first at sample {}, t = {:.3} s): a rotor-speed sensor dropout. Its speed is replaced by the calibrated motor model driven by its logged command and the supply voltage {} (median {:.3} V), through a first-order lag of {:.0} ms; the same model predicts the working motors to {} (RMS in flight, supply estimated without the motor predicted)",
            self.source,
            self.dead.rotor + 1,
            self.dead.rotor + 1,
            100.0 * self.dead.low_fraction,
            self.dead.first_sample,
            self.dead.first_time_s,
            if self.supply_estimated {
                "estimated from the working motors (the logged one is constant or absent)"
            } else {
                "logged"
            },
            self.supply_median_v,
            1e3 * self.lag_s,
            errors.join(", ")
        )
    }
}

/// Rotors of a log that read below half of the median of the lift rotors with the same
/// axis in more than 10 % of the `airborne` samples.
pub fn find_dead_rotors(
    log: &FlightLog,
    airframe: &multirotor::airframe::Airframe,
    airborne: &[bool],
) -> Vec<DeadRotor> {
    let m = log.rotor_count();
    if m < 2 || airframe.rotors.len() != m {
        return Vec::new();
    }
    let peers = peers(airframe);
    let mut count = 0usize;
    let mut low = vec![0usize; m];
    let mut first = vec![None; m];
    let mut others = Vec::with_capacity(m);
    for (k, w) in log.rotor_speeds_rad_s.iter().enumerate() {
        if !airborne[k] {
            continue;
        }
        count += 1;
        for r in 0..m {
            if peers[r].is_empty() {
                continue;
            }
            others.clear();
            others.extend(peers[r].iter().map(|&o| w[o]));
            let reference = median(&mut others);
            if reference > 0.0 && w[r] < 0.5 * reference {
                low[r] += 1;
                first[r].get_or_insert(k);
            }
        }
    }
    (0..m)
        .filter(|&r| count > 0 && low[r] as f64 > 0.1 * count as f64)
        .map(|r| {
            let k = first[r].unwrap();
            DeadRotor {
                rotor: r,
                low_fraction: low[r] as f64 / count as f64,
                first_sample: k,
                first_time_s: log.time_s[k],
            }
        })
        .collect()
}

/// Per rotor, the other lift rotors with its axis (pushers and tilted rotors run at their
/// own speeds).
fn peers(airframe: &multirotor::airframe::Airframe) -> Vec<Vec<usize>> {
    let m = airframe.rotors.len();
    (0..m)
        .map(|r| {
            (0..m)
                .filter(|&o| {
                    o != r
                        && airframe.rotors[r].axis.z > 0.9
                        && (airframe.rotors[o].axis - airframe.rotors[r].axis).norm() < 1e-6
                })
                .collect()
        })
        .collect()
}

/// Lags tried (s).
const LAG_GRID_S: [f64; 8] = [0.01, 0.02, 0.03, 0.045, 0.06, 0.08, 0.1, 0.13];
/// Time at a log's start left out of the motor model's error (s): the transient of a
/// model started from the wrong speed falls below a twentieth of its start in that time
/// for lags up to 30 ms.
const START_S: f64 = 0.1;
/// Smallest duty at which a motor's speed says anything about the supply.
const MIN_DUTY: f64 = 0.05;

/// Replaces the speeds of the dead rotors of `log` (all of its samples) by the motor model
/// driven by `duty` (per sample, per rotor, fraction of the supply). `None` when no rotor is
/// left to estimate the supply from and the logged one is constant.
pub fn substitute(
    log: &mut FlightLog,
    duty: &[Vec<f64>],
    dead: &[DeadRotor],
    motors: &[DcMotor],
    airborne: &[bool],
) -> Option<Vec<Substitution>> {
    let n = log.len();
    let m = log.rotor_count();
    let dt = log.sample_interval_s();
    let dead_set: Vec<usize> = dead.iter().map(|d| d.rotor).collect();
    let working: Vec<usize> = (0..m).filter(|r| !dead_set.contains(r)).collect();
    let logged_supply = log.vbat_v.as_ref().filter(|v| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        hi - lo > 1e-3
    });
    let supply_estimated = logged_supply.is_none();
    if supply_estimated && working.len() < 2 {
        return None;
    }
    // Smoothed working speeds and their derivatives (a zero-phase 8 Hz low-pass: the motor
    // lag is tens of milliseconds, the speed noise white).
    let filter = super::signal::ZeroPhaseLowPass::new(8.0, 1.0 / dt);
    let smoothed: Vec<Vec<f64>> = (0..m)
        .map(|r| {
            let mut x: Vec<f64> = log.rotor_speeds_rad_s.iter().map(|w| w[r]).collect();
            filter.apply(&mut x);
            x
        })
        .collect();
    let derivative: Vec<Vec<f64>> = smoothed
        .iter()
        .map(|x| super::signal::central_difference(x, dt))
        .collect();
    let half_second = ((0.25 / dt).round() as usize).max(1);
    // The supply from the motors `from` at lag `tau` (median over them, then a running
    // median over half a second; samples with too small a duty hold the neighbours' value).
    let supply_from = |from: &[usize], tau: f64| -> Vec<f64> {
        let mut raw = vec![f64::NAN; n];
        let mut values = Vec::with_capacity(from.len());
        for (k, out) in raw.iter_mut().enumerate() {
            values.clear();
            for &r in from {
                if duty[k][r] > MIN_DUTY {
                    let steady = smoothed[r][k] + tau * derivative[r][k];
                    values.push(motors[r].steady_voltage(steady.max(0.0)) / duty[k][r]);
                }
            }
            if !values.is_empty() {
                *out = median(&mut values);
            }
        }
        let known: Vec<f64> = raw.iter().copied().filter(|v| v.is_finite()).collect();
        let fallback = if known.is_empty() {
            3.7
        } else {
            median(&mut known.clone())
        };
        let mut last = fallback;
        for v in raw.iter_mut() {
            if v.is_finite() {
                last = *v;
            } else {
                *v = last;
            }
        }
        running_median(&raw, half_second)
    };
    let supply = |from: &[usize], tau: f64| -> Vec<f64> {
        match logged_supply {
            Some(v) => v.clone(),
            None => supply_from(from, tau),
        }
    };
    // The motor model's speed of rotor `r` at supply `v` and lag `tau`.
    let model = |r: usize, v: &[f64], tau: f64| -> Vec<f64> {
        let a = (-dt / tau).exp();
        let mut w = motors[r].steady_speed(duty[0][r] * v[0]);
        (0..n)
            .map(|k| {
                let steady = motors[r].steady_speed((duty[k][r] * v[k]).max(0.0));
                let out = w;
                w = a * w + (1.0 - a) * steady;
                out
            })
            .collect()
    };
    // The model starts at the steady speed of the first duty, the rotors at whatever speed
    // they had: at a flight that starts with a step of the command the two differ by most of
    // the speed, and that start's transient, shortest at the shortest lag, would decide the
    // lag. The first START_S are left out of every lag's error alike.
    let start = ((START_S / dt).ceil() as usize).min(n / 4);
    let relative_error = |r: usize, predicted: &[f64]| -> f64 {
        let (mut se, mut ss) = (0.0, 0.0);
        for k in start..n {
            if airborne[k] {
                let w = log.rotor_speeds_rad_s[k][r];
                se += (predicted[k] - w).powi(2);
                ss += w * w;
            }
        }
        (se / ss.max(1e-300)).sqrt()
    };
    // Leave-one-out error of each working motor at each lag; the lag of the smallest mean.
    let errors_at = |tau: f64| -> Vec<(usize, f64)> {
        working
            .iter()
            .map(|&r| {
                let others: Vec<usize> = working.iter().copied().filter(|o| *o != r).collect();
                (r, relative_error(r, &model(r, &supply(&others, tau), tau)))
            })
            .collect()
    };
    let (lag_s, working_motor_errors) = LAG_GRID_S
        .iter()
        .map(|&tau| (tau, errors_at(tau)))
        .min_by(|a, b| {
            let mean = |e: &[(usize, f64)]| e.iter().map(|x| x.1).sum::<f64>();
            mean(&a.1).total_cmp(&mean(&b.1))
        })?;
    let v = supply(&working, lag_s);
    let supply_median_v = median(&mut v.clone());
    let mut out = Vec::new();
    for d in dead {
        let w = model(d.rotor, &v, lag_s);
        for (k, speeds) in log.rotor_speeds_rad_s.iter_mut().enumerate() {
            speeds[d.rotor] = w[k];
        }
        out.push(Substitution {
            source: log.source.clone(),
            dead: d.clone(),
            lag_s,
            supply_estimated,
            supply_median_v,
            working_motor_errors: working_motor_errors.clone(),
        });
    }
    Some(out)
}
