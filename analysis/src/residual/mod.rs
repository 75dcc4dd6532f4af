//! Residual analysis: run the declared model against a measured flight log, find what it
//! misses, name the physical effect, fit it, and show the error before and after.
//!
//! Method (stated in every report):
//! 1. **Equation error.** At every sample the physics core predicts the body specific force and
//!    angular acceleration from the logged state (attitude, velocity, rate, height) and rotor
//!    speeds. The measurement is the accelerometer and the centred derivative of the gyro.
//!    Measurements, predictions and every regressor pass through the *same* zero-phase
//!    low-pass (second-order Butterworth, forward-backward), so the comparison is fair; the
//!    filtered samples are decimated to the filter's bandwidth (so that neighbouring rows are
//!    nearly independent) and each channel is divided by its noise floor.
//!    Before that, the delay of the IMU channels behind the rotor speeds is estimated on the
//!    fitting segments and, when the data demand it, removed from every log ([`delay`]).
//! 2. **Segments.** Each log is either a fitting or a held-out log, or (one log alone) split
//!    into a contiguous fitting part followed by a contiguous held-out part.
//! 3. **Candidates** ([`model::Effect`]): regressors are derivatives of the model's own
//!    predictions with respect to each effect's coefficients. **Forward stepwise** selection
//!    with Huber-IRLS weights: at each step every remaining candidate is added in turn; it
//!    passes when the partial F-test (p < alpha), BIC (decreases) and the held-out segment
//!    (weighted RSS falls by more than a margin) agree and its 95 % interval excludes zero
//!    with the physically expected sign. The best passing candidate is accepted unless
//!    another passing candidate is collinear with it (largest canonical correlation above
//!    the threshold, i.e. variance inflation above 1/(1-rho^2)): then the group is reported
//!    as ambiguous and none of it is taken. Motor lag is a dynamic candidate: its time
//!    constant is chosen by a 1-D search. The accepted set is refined by Gauss-Newton steps
//!    through the full model.
//! 4. **Refusal** when nothing passes: the residual RMS against the noise floor, Ljung-Box
//!    whiteness and the largest cross-correlations with the candidates say why.
//! 5. **Correction.** The accepted effects are written into a corrected preset, which is
//!    loaded back, built and re-run on the held-out segment (RMSE, fit %, whiteness).

pub mod dead_rotor;
pub mod delay;
pub mod model;
pub mod report;
pub mod select;
pub mod signal;
mod stepwise;
pub mod synthetic;

use crate::flight_log::{FlightLog, Mapping};
use model::{corrected_model, CorrectedModel, Effect, ExpectedSign, Segment, Wrenches, CHANNELS};
use multirotor::preset::Preset;
use nalgebra::{DMatrix, DVector};
use select::Design;
use signal::ZeroPhaseLowPass;
use std::path::{Path, PathBuf};

/// Settings of one analysis.
#[derive(Debug, Clone)]
pub struct Options {
    /// Cut-off of the zero-phase low-pass (Hz).
    pub cutoff_hz: f64,
    /// Fitting share of a log that is split (the rest is held out).
    pub fit_fraction: f64,
    /// Significance level of the partial F-test.
    pub alpha: f64,
    /// Smallest relative fall of the held-out weighted RSS that counts as agreement.
    pub heldout_min_improvement: f64,
    /// Canonical correlation above which two candidates are reported as ambiguous.
    pub collinearity_threshold: f64,
    /// Effects tried (default: the whole library).
    pub candidates: Vec<Effect>,
    /// Time constants tried by the motor-lag search (s).
    pub motor_lag_grid_s: Vec<f64>,
    pub gauss_newton_iterations: usize,
    /// Length of the restarted simulations of the simulation error (s).
    pub simulation_window_s: f64,
    /// Worker threads for the regressor columns.
    pub threads: usize,
    /// Instrument the regressions against the measurement noise of the rotor speeds (paired
    /// halves, see [`select`]); off, ordinary least squares on the full-rate rows, which
    /// noisy speeds bias (for comparisons only).
    pub instrumented: bool,
    /// Range of the sensor delay (IMU behind the rotor speeds) searched before the fit
    /// (s, see [`delay`]); `None`: the channels are taken as simultaneous.
    pub sensor_delay_range_s: Option<(f64, f64)>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            cutoff_hz: 20.0,
            fit_fraction: 0.7,
            alpha: 1e-3,
            heldout_min_improvement: 2e-3,
            collinearity_threshold: 0.95,
            candidates: Effect::ALL.to_vec(),
            motor_lag_grid_s: vec![0.005, 0.01, 0.015, 0.02, 0.03, 0.045, 0.065, 0.1, 0.15],
            gauss_newton_iterations: 3,
            simulation_window_s: 0.25,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get().min(2)),
            instrumented: true,
            sensor_delay_range_s: Some((0.0, 0.03)),
        }
    }
}

/// Why an analysis could not run.
#[derive(Debug)]
pub enum AnalysisError {
    Log(crate::flight_log::LogError),
    Model(multirotor::error::ModelError),
    Input(String),
    Io(String),
}

impl std::fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AnalysisError::Log(e) => write!(f, "{e}"),
            AnalysisError::Model(e) => write!(f, "{e}"),
            AnalysisError::Input(e) | AnalysisError::Io(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for AnalysisError {}

impl From<crate::flight_log::LogError> for AnalysisError {
    fn from(e: crate::flight_log::LogError) -> Self {
        AnalysisError::Log(e)
    }
}
impl From<multirotor::error::ModelError> for AnalysisError {
    fn from(e: multirotor::error::ModelError) -> Self {
        AnalysisError::Model(e)
    }
}

/// One accepted effect.
#[derive(Debug, Clone)]
pub struct Selected {
    pub effect: Effect,
    pub coefficients: Vec<(String, f64)>,
    pub ci95: Vec<(String, f64, f64)>,
    pub f_statistic: f64,
    pub p_value: f64,
    pub delta_bic: f64,
    pub heldout_improvement: f64,
    pub max_vif: f64,
    /// What else the data would equally explain this effect by, when it cannot be told
    /// apart from it (a constant wind: a constant force offset).
    pub ambiguity: Option<String>,
}

/// The outcome for a candidate that was tried at the step it was last considered.
#[derive(Debug, Clone)]
pub struct CandidateVerdict {
    pub effect: Effect,
    pub step: usize,
    pub f_statistic: f64,
    pub p_value: f64,
    pub delta_bic: f64,
    pub heldout_improvement: f64,
    pub sign_ok: bool,
    pub passed: bool,
    pub note: String,
}

/// Error metrics of one model on the held-out rows.
#[derive(Debug, Clone, Default)]
pub struct Metrics {
    pub rmse: [f64; 6],
    pub fit_percent: [f64; 6],
    pub ljung_box_p: [f64; 6],
    /// RMS of the velocity and rate errors at the end of restarted simulations.
    pub simulation_velocity_rmse_m_s: f64,
    pub simulation_rate_rmse_rad_s: f64,
    pub simulation_windows: usize,
}

/// Everything an analysis found.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub airframe: String,
    pub fit_segments: Vec<(String, f64, f64)>,
    pub heldout_segments: Vec<(String, f64, f64)>,
    pub fit_rows: usize,
    pub heldout_rows: usize,
    pub decimation: usize,
    pub cutoff_hz: f64,
    pub noise_floor: [f64; 6],
    pub selected: Vec<Selected>,
    pub ambiguous: Vec<Vec<Effect>>,
    pub verdicts: Vec<CandidateVerdict>,
    pub not_applicable: Vec<(Effect, String)>,
    pub refused: bool,
    pub refusal_reason: Option<String>,
    /// Remarks of the selection (nested candidates resolved by parsimony).
    pub notes: Vec<String>,
    /// Layout check (roll, pitch, yaw): gain of the measured on the predicted angular
    /// acceleration and its 95 % half-width, for the declared layout and the one used.
    pub layout_declared: [(f64, f64); 3],
    pub layout_used: [(f64, f64); 3],
    /// The data showed the declared spin directions reversed; the analysis flipped them.
    pub spins_reversed: bool,
    pub cross_correlations: Vec<(String, String, f64)>,
    /// Held-out error of the declared and the corrected model.
    pub before: Metrics,
    pub after: Metrics,
    /// The same on the fitting segments.
    pub fit_before: Metrics,
    pub fit_after: Metrics,
    pub theta: [f64; model::PARAMETER_COUNT],
    pub corrected_preset: Preset,
    pub corrected_notes: Vec<String>,
    pub rotor_outliers: usize,
    pub residual_outliers: usize,
    pub robust_downweighted: usize,
    /// Held-out series for the plots: time, before and after residuals (filtered).
    pub plot_time_s: Vec<f64>,
    pub plot_before: [Vec<f64>; 6],
    pub plot_after: [Vec<f64>; 6],
    pub candidate_correlations: Vec<(String, [f64; 6])>,
    pub elapsed_s: f64,
    /// Dead rotor-speed sensors replaced by the motor model (see [`dead_rotor`]).
    pub substituted_rotors: Vec<dead_rotor::Substitution>,
    /// Measurement noise of the inputs, estimated from the fitting segments.
    pub input_noise: InputNoise,
    /// Delay of the IMU channels behind the rotor speeds, estimated on the fitting segments
    /// and removed from every log before the fit (`None` when not searched).
    pub sensor_delay: Option<delay::SensorDelay>,
}

/// White measurement noise of each input, from the MAD of its second differences on the
/// fitting segments (see [`signal::white_noise_std`]), and the share of the rotor speeds'
/// variation (about their 1 s running mean) that noise makes: the larger it is, the more a
/// least-squares fit would be attenuated by it, and the more the instruments matter.
#[derive(Debug, Clone, Default)]
pub struct InputNoise {
    pub rotor_speed_rad_s: Vec<f64>,
    pub rotor_speed_noise_share: Vec<f64>,
    pub gyro_rad_s: [f64; 3],
    pub accel_m_s2: [f64; 3],
}

fn input_noise(prepared: &Prepared) -> InputNoise {
    let rotors = prepared
        .segments
        .first()
        .and_then(|s| s.speeds.first())
        .map_or(0, |w| w.len());
    let mut out = InputNoise {
        rotor_speed_rad_s: vec![0.0; rotors],
        rotor_speed_noise_share: vec![0.0; rotors],
        ..InputNoise::default()
    };
    let mut weight = 0.0;
    let mut variation = vec![0.0; rotors];
    for segment in &prepared.segments {
        let n = segment.len() as f64;
        weight += n;
        for r in 0..rotors {
            let x: Vec<f64> = segment.speeds.iter().map(|w| w[r]).collect();
            out.rotor_speed_rad_s[r] += n * signal::white_noise_std(&x).powi(2);
            let half = ((0.5 / segment.dt_s).round() as usize).max(1);
            let mean = crate::flight_log::running_median(&x, half);
            variation[r] += x
                .iter()
                .zip(&mean)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>();
        }
        for a in 0..3 {
            out.gyro_rad_s[a] += n * signal::white_noise_std(&segment.gyro_raw[a]).powi(2);
            out.accel_m_s2[a] += n * signal::white_noise_std(&segment.measured_raw[a]).powi(2);
        }
    }
    let w = weight.max(1.0);
    for ((noise, share), variation) in out
        .rotor_speed_rad_s
        .iter_mut()
        .zip(&mut out.rotor_speed_noise_share)
        .zip(&variation)
    {
        *share = *noise / variation.max(1e-300);
        *noise = (*noise / w).sqrt();
    }
    out.gyro_rad_s = out.gyro_rad_s.map(|v| (v / w).sqrt());
    out.accel_m_s2 = out.accel_m_s2.map(|v| (v / w).sqrt());
    out
}

/// Filtered segment data kept between steps.
struct Prepared {
    segments: Vec<Segment>,
    /// Per segment, the filtered measurements.
    measured: Vec<[Vec<f64>; 6]>,
    /// Per segment, the kept (decimated, in-flight, away from the ends) sample indices.
    rows: Vec<Vec<usize>>,
    filter: ZeroPhaseLowPass,
    /// Per segment, the declared model's predictions (raw and filtered) and its rotors'
    /// wrenches: the outlier test, the noise floor, the layout check, the first
    /// linearisation, the before-metrics and the plots all use them.
    declared_raw: Vec<[Vec<f64>; 6]>,
    declared_filtered: Vec<[Vec<f64>; 6]>,
    declared_wrenches: Vec<Vec<multirotor::airframe::Wrench>>,
    /// The segments come in pairs (odd and even rotor-speed halves of one log segment, see
    /// [`Prepared::paired`]).
    paired: bool,
}

impl Prepared {
    fn new(
        segments: Vec<Segment>,
        options: &Options,
        decimation: usize,
        declared: &CorrectedModel,
    ) -> (Prepared, usize) {
        Prepared::build(segments, options, decimation, declared, true)
    }

    /// The errors-in-variables data of these segments: every segment as its two halves of
    /// alternate samples (see [`Segment::half`]), the measurements as cleaned here, each
    /// half's rows those of its partner too. Stacked, each row's partner (the same row of
    /// the other half, one sample apart) is its instrument ([`Prepared::partner`]).
    ///
    /// `same_model`: `declared` is the model this data was prepared with, so the halves take
    /// their rotors' wrenches from it (a half's sample has the full segment's state and
    /// speeds at that sample, hence the same wrench).
    fn paired(
        &self,
        options: &Options,
        decimation: usize,
        declared: &CorrectedModel,
        same_model: bool,
    ) -> Prepared {
        let halves = self
            .segments
            .iter()
            .flat_map(|s| [s.half(1), s.half(0)])
            .collect();
        let wrenches = same_model.then(|| {
            self.declared_wrenches
                .iter()
                .flat_map(|w| {
                    [1, 0].map(|parity| {
                        (0..w.len() / 2)
                            .map(|k| w[2 * k + parity])
                            .collect::<Vec<_>>()
                    })
                })
                .collect()
        });
        let mut prepared = Prepared::build_with(
            halves,
            options,
            decimation.div_ceil(2),
            declared,
            false,
            wrenches,
        )
        .0;
        for pair in prepared.rows.chunks_mut(2) {
            let common: Vec<usize> = pair[0]
                .iter()
                .copied()
                .filter(|k| pair[1].binary_search(k).is_ok())
                .collect();
            pair[0] = common.clone();
            pair[1] = common;
        }
        prepared.paired = true;
        prepared
    }

    /// For the stacked rows of a paired [`Prepared`], the index of each row's partner.
    fn partner(&self) -> Option<Vec<usize>> {
        if !self.paired {
            return None;
        }
        let n = self.row_count();
        let mut starts = Vec::with_capacity(self.rows.len());
        let mut at = 0;
        for rows in &self.rows {
            starts.push(at);
            at += rows.len();
        }
        let mut partner = vec![0; 6 * n];
        for c in 0..6 {
            for s in 0..self.rows.len() {
                let other = s ^ 1;
                for i in 0..self.rows[s].len() {
                    partner[c * n + starts[s] + i] = c * n + starts[other] + i;
                }
            }
        }
        Some(partner)
    }

    fn build(
        segments: Vec<Segment>,
        options: &Options,
        decimation: usize,
        declared: &CorrectedModel,
        reject_outliers: bool,
    ) -> (Prepared, usize) {
        Prepared::build_with(
            segments,
            options,
            decimation,
            declared,
            reject_outliers,
            None,
        )
    }

    /// [`Prepared::build`] with the declared model's rotor wrenches given per segment
    /// (`known`) instead of computed.
    fn build_with(
        segments: Vec<Segment>,
        options: &Options,
        decimation: usize,
        declared: &CorrectedModel,
        reject_outliers: bool,
        known: Option<Vec<Vec<multirotor::airframe::Wrench>>>,
    ) -> (Prepared, usize) {
        let mut known = known.map(|k| k.into_iter());
        let mut outliers = 0;
        let mut measured = Vec::new();
        let mut rows = Vec::new();
        let mut segments = segments;
        let rate = 1.0 / segments.first().map_or(0.002, |s| s.dt_s);
        let filter = ZeroPhaseLowPass::new(options.cutoff_hz, rate);
        let edge = signal::edge_samples(options.cutoff_hz, rate);
        let (mut declared_raw, mut declared_filtered, mut declared_wrenches) =
            (Vec::new(), Vec::new(), Vec::new());
        for segment in &mut segments {
            segment.cache_still_air(&declared.vehicle.airframe);
            let n = segment.len();
            let mut raw: [Vec<f64>; 6] = std::array::from_fn(|_| vec![0.0; n]);
            let wrenches = match known.as_mut().and_then(|k| k.next()) {
                Some(given) => {
                    segment.predict_parallel(
                        declared,
                        &mut raw,
                        Wrenches::Reuse(&given),
                        options.threads,
                    );
                    given
                }
                None => {
                    let mut wrenches = Vec::new();
                    segment.predict_parallel(
                        declared,
                        &mut raw,
                        Wrenches::Store(&mut wrenches),
                        options.threads,
                    );
                    wrenches
                }
            };
            if reject_outliers {
                outliers += reject_measurement_outliers(segment, &raw, options.threads);
            }
            // Twelve independent series (declared predictions, measurements) through the
            // filter, four at a time.
            let mut series: Vec<Vec<f64>> =
                raw.iter().chain(&segment.measured_raw).cloned().collect();
            filter.apply_all(&mut series);
            let mut series = series.into_iter();
            let filtered: [Vec<f64>; 6] = std::array::from_fn(|_| series.next().unwrap());
            declared_raw.push(raw);
            declared_filtered.push(filtered);
            declared_wrenches.push(wrenches);
            measured.push(std::array::from_fn(|_| series.next().unwrap()));
            let mut kept = Vec::new();
            let mut k = edge;
            while k + edge < n {
                // Away from take-off and landing too (the filter spreads the contact).
                let lo = k.saturating_sub(edge);
                let hi = (k + edge).min(n - 1);
                if segment.in_flight[lo..=hi].iter().all(|f| *f) {
                    kept.push(k);
                }
                k += decimation;
            }
            rows.push(kept);
        }
        (
            Prepared {
                segments,
                measured,
                rows,
                filter,
                declared_raw,
                declared_filtered,
                declared_wrenches,
                paired: false,
            },
            outliers,
        )
    }

    fn row_count(&self) -> usize {
        self.rows.iter().map(|r| r.len()).sum()
    }

    /// Filtered predictions of a model at the kept rows, channel-major.
    fn predictions(&self, model: &CorrectedModel) -> Vec<[Vec<f64>; 6]> {
        self.predictions_with(model, None, None, 1)
    }

    /// The unfiltered predictions of [`Prepared::predictions_with`].
    fn predictions_raw(
        &self,
        model: &CorrectedModel,
        reuse: Option<&[Vec<multirotor::airframe::Wrench>]>,
        mut keep: Option<&mut Vec<Vec<multirotor::airframe::Wrench>>>,
        threads: usize,
    ) -> Vec<[Vec<f64>; 6]> {
        if let Some(kept) = keep.as_mut() {
            kept.resize_with(self.segments.len(), Vec::new);
        }
        self.segments
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let n = s.len();
                let mut p: [Vec<f64>; 6] = std::array::from_fn(|_| vec![0.0; n]);
                let wrenches = match (reuse, keep.as_mut()) {
                    (Some(r), _) => Wrenches::Reuse(&r[i]),
                    (None, Some(k)) => Wrenches::Store(&mut k[i]),
                    (None, None) => Wrenches::Compute,
                };
                s.predict_parallel(model, &mut p, wrenches, threads);
                p
            })
            .collect()
    }

    /// Every segment's six channels through the filter, interleaved
    /// ([`ZeroPhaseLowPass::apply_many`]: the same numbers as one at a time).
    fn filter_all(&self, series: &mut [[Vec<f64>; 6]]) {
        series.iter_mut().for_each(|p| self.filter.apply_many(p));
    }

    /// [`Prepared::predictions`], reusing the rotors' wrenches given per segment (see
    /// [`Wrenches::Reuse`]) or keeping them.
    fn predictions_with(
        &self,
        model: &CorrectedModel,
        reuse: Option<&[Vec<multirotor::airframe::Wrench>]>,
        keep: Option<&mut Vec<Vec<multirotor::airframe::Wrench>>>,
        threads: usize,
    ) -> Vec<[Vec<f64>; 6]> {
        let mut predictions = self.predictions_raw(model, reuse, keep, threads);
        self.filter_all(&mut predictions);
        predictions
    }

    /// Stacks per-segment channel series at the kept rows, divided by the noise floor.
    fn stack(&self, series: &[[Vec<f64>; 6]], floor: &[f64; 6]) -> Vec<f64> {
        let n = self.row_count();
        let mut out = vec![0.0; 6 * n];
        for c in 0..6 {
            let mut i = 0;
            for (s, rows) in self.rows.iter().enumerate() {
                for &k in rows {
                    out[c * n + i] = series[s][c][k] / floor[c];
                    i += 1;
                }
            }
        }
        out
    }

    /// The time derivative (centred difference) of per-segment channel series at the kept
    /// rows, stacked like [`Prepared::stack`]: how the stacked series moves when the
    /// measurements are shifted in time, the column of a residual delay.
    fn stack_rate(&self, series: &[[Vec<f64>; 6]], floor: &[f64; 6]) -> Vec<f64> {
        let n = self.row_count();
        let mut out = vec![0.0; 6 * n];
        for c in 0..6 {
            let mut i = 0;
            for (s, rows) in self.rows.iter().enumerate() {
                let (x, dt) = (&series[s][c], self.segments[s].dt_s);
                for &k in rows {
                    let (a, b) = (k.saturating_sub(1), (k + 1).min(x.len() - 1));
                    out[c * n + i] = (x[b] - x[a]) / ((b - a).max(1) as f64 * dt) / floor[c];
                    i += 1;
                }
            }
        }
        out
    }

    fn residual(&self, model: &CorrectedModel, floor: &[f64; 6]) -> Vec<f64> {
        let predicted = self.predictions(model);
        let m = self.stack(&self.measured, floor);
        let p = self.stack(&predicted, floor);
        m.iter().zip(&p).map(|(a, b)| a - b).collect()
    }
}

/// Replaces isolated spikes of the measured channels (far from the running median of the raw
/// residual against the declared model's raw `predicted` channels) and returns how many
/// samples were replaced.
fn reject_measurement_outliers(
    segment: &mut Segment,
    predicted: &[Vec<f64>; 6],
    threads: usize,
) -> usize {
    let mut channels: Vec<(&mut Vec<f64>, &Vec<f64>, usize)> = segment
        .measured_raw
        .iter_mut()
        .zip(predicted)
        .map(|(m, p)| (m, p, 0))
        .collect();
    parallel_for_each_mut(&mut channels, threads, |(measured, predicted, count)| {
        *count = reject_channel_outliers(measured, predicted)
    });
    channels.iter().map(|c| c.2).sum()
}

/// [`reject_measurement_outliers`] of one channel.
fn reject_channel_outliers(measured: &mut [f64], predicted: &[f64]) -> usize {
    let residual: Vec<f64> = measured.iter().zip(predicted).map(|(m, p)| m - p).collect();
    let medians = crate::flight_log::running_median(&residual, 5);
    let mut deviations: Vec<f64> = residual
        .iter()
        .zip(&medians)
        .map(|(r, m)| (r - m).abs())
        .collect();
    let scale = 1.4826 * crate::flight_log::median(&mut deviations);
    if scale <= 0.0 {
        return 0;
    }
    let mut count = 0;
    for k in 0..residual.len() {
        if (residual[k] - medians[k]).abs() > 8.0 * scale {
            measured[k] = predicted[k] + medians[k];
            count += 1;
        }
    }
    count
}

/// Noise floor of each filtered channel (see the module doc): white-noise level of the raw
/// measurement and of the raw prediction from second differences, times the noise gain of
/// the filtering pipeline, added in quadrature.
fn noise_floor(prepared: &Prepared) -> [f64; 6] {
    let mut sum = [0.0; 6];
    let mut weight = 0.0;
    for (segment, predicted) in prepared.segments.iter().zip(&prepared.declared_raw) {
        let dt = segment.dt_s;
        let gain = prepared.filter.noise_gain(None);
        let gain_derivative = prepared.filter.noise_gain(Some(dt));
        let n = segment.len() as f64;
        for c in 0..6 {
            let measured = if c < 3 {
                signal::white_noise_std(&segment.measured_raw[c]) * gain
            } else {
                signal::white_noise_std(&segment.gyro_raw[c - 3]) * gain_derivative
            };
            let predicted = signal::white_noise_std(&predicted[c]) * gain;
            sum[c] += n * (measured * measured + predicted * predicted);
        }
        weight += n;
    }
    sum.map(|s| (s / weight.max(1.0)).sqrt().max(1e-9))
}

/// Regressor columns of the given coefficients at `theta` (stacked, floor-normalised):
/// forward differences of the model's own predictions.
fn columns(
    prepared: &Prepared,
    base: &multirotor::airframe::Airframe,
    theta: &[f64; model::PARAMETER_COUNT],
    coefficients: &[(Effect, usize)],
    floor: &[f64; 6],
    threads: usize,
) -> Vec<Vec<f64>> {
    let reference = prepared.stack(&prepared.predictions(&corrected_model(base, theta)), floor);
    let work = |&(effect, index): &(Effect, usize)| -> Vec<f64> {
        let step = effect.step();
        let mut moved = *theta;
        moved[index] += step;
        let shifted = prepared.stack(&prepared.predictions(&corrected_model(base, &moved)), floor);
        shifted
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b) / step)
            .collect()
    };
    parallel_map(coefficients, threads, work)
}

/// `f` on every item, the items split into `threads` contiguous parts.
fn parallel_for_each_mut<T: Send>(items: &mut [T], threads: usize, f: impl Fn(&mut T) + Sync) {
    if threads <= 1 || items.len() < 2 {
        items.iter_mut().for_each(f);
        return;
    }
    let chunk = items.len().div_ceil(threads);
    std::thread::scope(|scope| {
        for part in items.chunks_mut(chunk) {
            scope.spawn(|| part.iter_mut().for_each(&f));
        }
    });
}

fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    if threads <= 1 || items.len() < 2 {
        return items.iter().map(&f).collect();
    }
    let chunk = items.len().div_ceil(threads);
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|part| scope.spawn(|| part.iter().map(&f).collect::<Vec<R>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a regressor worker panicked"))
            .collect()
    })
}

/// Refuses a segment in which a rotor's speed reads below half of the median of the lift
/// rotors with the same axis in more than 10 % of the airborne samples: a multirotor does not fly
/// for long with one lift rotor at half the others' speed, so that is a failed speed sensor
/// (e.g. a dropped RPM-deck channel reading 0 or half the pulses), and the equation error
/// would blame the model for it. (Brief excursions in aggressive manoeuvres stay far below
/// 10 %; the failed channel of the Crazyflie random flights reads low 80-99 % of the time.)
fn check_rotor_speed_dropouts(
    segment: &Segment,
    airframe: &multirotor::airframe::Airframe,
) -> Result<(), AnalysisError> {
    let m = segment.speeds.first().map_or(0, |w| w.len());
    if m < 2 || airframe.rotors.len() != m {
        return Ok(());
    }
    let peers: Vec<Vec<usize>> = (0..m)
        .map(|r| {
            (0..m)
                .filter(|&o| {
                    // Lift rotors only: pushers and tilted rotors run at their own speeds.
                    o != r
                        && airframe.rotors[r].axis.z > 0.9
                        && (airframe.rotors[o].axis - airframe.rotors[r].axis).norm() < 1e-6
                })
                .collect()
        })
        .collect();
    let mut airborne = 0usize;
    let mut low = vec![0usize; m];
    let mut first = vec![None; m];
    let mut others = Vec::with_capacity(m);
    for (k, w) in segment.speeds.iter().enumerate() {
        if !segment.in_flight[k] {
            continue;
        }
        airborne += 1;
        for r in 0..m {
            if peers[r].is_empty() {
                continue;
            }
            others.clear();
            others.extend(peers[r].iter().map(|&o| w[o]));
            let reference = crate::flight_log::median(&mut others);
            if reference > 0.0 && w[r] < 0.5 * reference {
                low[r] += 1;
                first[r].get_or_insert(k);
            }
        }
    }
    for r in 0..m {
        if airborne > 0 && low[r] as f64 > 0.1 * airborne as f64 {
            let k = first[r].unwrap();
            return Err(AnalysisError::Input(format!(
                "{}: column omega_{} (rotor {}) reads below half of the median speed of the rotors with its axis in {:.1} % of the airborne samples (first at sample {}, t = {:.3} s): a rotor-speed sensor dropout, not a model error; use a log whose rotor speeds are all valid",
                segment.source,
                r + 1,
                r + 1,
                100.0 * low[r] as f64 / airborne as f64,
                segment.first_sample + k,
                segment.time_s[k]
            )));
        }
    }
    Ok(())
}

/// Per axis (roll, pitch, yaw): the gain of the measured angular acceleration on the model's
/// predicted one and its 95 % half-width, both high-passed (a centred 1 s running mean
/// removed, so that constant offsets such as a thrust imbalance do not count) at the kept
/// rows. A layout that agrees with the data gives a positive gain (below 1 where speed noise
/// attenuates it); a wrong rotor order or spin direction a negative one.
fn layout_gains(prepared: &Prepared, predicted: &[[Vec<f64>; 6]]) -> [(f64, f64); 3] {
    let high_pass = |x: &[f64], half: usize| -> Vec<f64> {
        let mut prefix = vec![0.0; x.len() + 1];
        for (k, v) in x.iter().enumerate() {
            prefix[k + 1] = prefix[k] + v;
        }
        (0..x.len())
            .map(|k| {
                let (lo, hi) = (k.saturating_sub(half), (k + half + 1).min(x.len()));
                x[k] - (prefix[hi] - prefix[lo]) / (hi - lo) as f64
            })
            .collect()
    };
    std::array::from_fn(|axis| {
        let c = axis + 3;
        let (mut sxx, mut sxy, mut syy, mut n) = (0.0, 0.0, 0.0, 0.0);
        for (s, segment) in prepared.segments.iter().enumerate() {
            let half = ((0.5 / segment.dt_s).round() as usize).max(1);
            let x = high_pass(&predicted[s][c], half);
            let y = high_pass(&prepared.measured[s][c], half);
            for &k in &prepared.rows[s] {
                sxx += x[k] * x[k];
                sxy += x[k] * y[k];
                syy += y[k] * y[k];
                n += 1.0;
            }
        }
        if sxx <= 0.0 || n < 3.0 {
            return (f64::NAN, f64::NAN);
        }
        let gain = sxy / sxx;
        let variance = ((syy - gain * sxy) / (n - 1.0)).max(0.0);
        // 1.96 standard errors, doubled for the residual's remaining correlation.
        (gain, 2.0 * 1.96 * (variance / sxx).sqrt())
    })
}

/// A lag search: the point, the best time constant, its fitting and held-out columns.
type LagSearch = ([f64; model::PARAMETER_COUNT], f64, Column, Option<Column>);

/// A regressor column (stacked, floor-normalised), shared between the cache and the designs
/// built from it.
type Column = std::sync::Arc<Vec<f64>>;

/// A column of the design and the parameter vector it was computed at.
type CachedColumn = ([f64; model::PARAMETER_COUNT], Column);

/// Stacked reference predictions at a parameter vector and the rotors' wrenches (per
/// segment) that gave them.
type Reference = (
    [f64; model::PARAMETER_COUNT],
    Vec<f64>,
    Vec<Vec<multirotor::airframe::Wrench>>,
    Vec<[Vec<f64>; 6]>,
    Vec<f64>,
);

/// Regressor columns as a `rows x columns` matrix.
fn to_matrix<C: std::borrow::Borrow<Vec<f64>>>(cols: &[C], rows: usize) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(rows, cols.len());
    for (out, column) in m.as_mut_slice().chunks_exact_mut(rows.max(1)).zip(cols) {
        out.copy_from_slice(&column.borrow()[..rows]);
    }
    m
}

/// Residuals and regressor columns of the fitting and held-out segments at a parameter
/// vector, with what does not change between linearisation points kept:
/// - the reference predictions at a point serve both the residual and the columns;
/// - a column is re-computed only when a coefficient of an effect it depends on has moved
///   ([`Effect::column_depends_on`]): the columns of effects linear in their coefficients
///   and decoupled from the accepted ones are exact at any point;
/// - motor lag, while not selected, is screened by a 1-D search of its time constant
///   (column: the change of the predictions from the present lag to the searched one, per
///   second) on the fitting rows; the search's best column is kept, and the held-out one is
///   computed only when asked. Once selected its column is the derivative at the fitted
///   value, like every other.
struct Linearisation<'a> {
    fit: &'a Prepared,
    heldout: &'a Prepared,
    base: &'a multirotor::airframe::Airframe,
    floor: [f64; 6],
    options: &'a Options,
    measured_fit: Vec<f64>,
    measured_heldout: Vec<f64>,
    /// Stacked predictions at the last point and the rotors' wrenches there, per side.
    reference: [Option<Reference>; 2],
    columns: [std::collections::HashMap<(Effect, usize), CachedColumn>; 2],
    /// Last lag search: point, best time constant, fitting and held-out columns.
    lag: Option<LagSearch>,
    /// Per side, the instrument partner of each stacked row (paired data, see
    /// [`select`]).
    partner: [Option<Vec<usize>>; 2],
    /// Whether a sensor delay was removed before the fit: then what its estimate's error
    /// leaves (a residual delay) is a nuisance column of every test ([`Linearisation::
    /// residual_delay_column`]).
    pub residual_delay: bool,
}

impl<'a> Linearisation<'a> {
    fn new(
        fit: &'a Prepared,
        heldout: &'a Prepared,
        base: &'a multirotor::airframe::Airframe,
        floor: [f64; 6],
        options: &'a Options,
        base_is_declared: bool,
    ) -> Self {
        // At the declared point (theta = 0) the predictions are those `Prepared` made.
        let seed = |p: &Prepared| {
            base_is_declared.then(|| {
                (
                    [0.0; model::PARAMETER_COUNT],
                    p.stack(&p.declared_filtered, &floor),
                    p.declared_wrenches.clone(),
                    p.declared_raw.clone(),
                    p.stack_rate(&p.declared_filtered, &floor),
                )
            })
        };
        Linearisation {
            partner: [fit.partner(), heldout.partner()],
            reference: [seed(fit), seed(heldout)],
            measured_fit: fit.stack(&fit.measured, &floor),
            measured_heldout: heldout.stack(&heldout.measured, &floor),
            fit,
            heldout,
            base,
            floor,
            options,
            columns: Default::default(),
            lag: None,
            residual_delay: false,
        }
    }

    /// The column of a residual sensor delay on one side at `theta`: the time derivative of
    /// the predictions (a measurement late by `e` reads `p(t - e) = p(t) - e dp/dt`; the
    /// column's coefficient is `-e`).
    fn residual_delay_column(
        &mut self,
        side: usize,
        theta: &[f64; model::PARAMETER_COUNT],
    ) -> Column {
        self.reference(side, theta);
        Column::new(
            self.reference[side]
                .as_ref()
                .expect("a reference")
                .4
                .clone(),
        )
    }

    fn side(&self, side: usize) -> &'a Prepared {
        if side == 0 {
            self.fit
        } else {
            self.heldout
        }
    }

    fn reference(&mut self, side: usize, theta: &[f64; model::PARAMETER_COUNT]) -> Vec<f64> {
        if let Some((at, r, ..)) = &self.reference[side] {
            if at == theta {
                return r.clone();
            }
        }
        let prepared = self.side(side);
        let mut wrenches = Vec::new();
        let raw = prepared.predictions_raw(
            &corrected_model(self.base, theta),
            None,
            Some(&mut wrenches),
            self.options.threads,
        );
        let mut filtered = raw.clone();
        prepared.filter_all(&mut filtered);
        let r = prepared.stack(&filtered, &self.floor);
        let rate = prepared.stack_rate(&filtered, &self.floor);
        self.reference[side] = Some((*theta, r.clone(), wrenches, raw, rate));
        r
    }

    /// Columns of `coefficients` at `theta` on one side, from the cache where still exact.
    fn columns(
        &mut self,
        side: usize,
        theta: &[f64; model::PARAMETER_COUNT],
        coefficients: &[(Effect, usize)],
        reference: &[f64],
    ) -> Vec<Column> {
        let valid = |effect: Effect, at: &[f64; model::PARAMETER_COUNT]| {
            (0..model::PARAMETER_COUNT).all(|j| {
                at[j] == theta[j]
                    || !Effect::of_index(j).is_some_and(|other| effect.column_depends_on(other))
            })
        };
        let todo: Vec<(Effect, usize)> = coefficients
            .iter()
            .copied()
            .filter(|key| {
                self.columns[side]
                    .get(key)
                    .is_none_or(|(at, _)| !valid(key.0, at))
            })
            .collect();
        let prepared = self.side(side);
        let (base, floor) = (self.base, self.floor);
        let rows = prepared.row_count();
        // The rotors' wrenches at `theta`, for the columns that do not move them.
        let here = self.reference[side].as_ref().filter(|(at, ..)| at == theta);
        let wrenches_here = here.map(|(_, _, w, ..)| w.as_slice());
        // The raw predictions at `theta`: a channel the moved coefficient leaves exactly as it
        // was has a zero column there, with no pass through the filter.
        let raw_here = here.map(|(_, _, _, raw, _)| raw.as_slice());
        let work = |&(effect, index): &(Effect, usize)| -> Vec<f64> {
            if effect == Effect::ImuBias {
                // An offset added to the specific force: the column is 1 (divided by the
                // floor) on its channel; no pass through the model needed.
                let c = index - effect.range().start;
                let mut column = vec![0.0; 6 * rows];
                column[c * rows..(c + 1) * rows].fill(1.0 / floor[c]);
                return column;
            }
            let step = effect.step();
            let mut moved = *theta;
            moved[index] += step;
            let reuse = wrenches_here.filter(|_| !effect.moves_rotor_wrench());
            let mut raw = prepared.predictions_raw(&corrected_model(base, &moved), reuse, None, 1);
            let unchanged: [bool; 6] = std::array::from_fn(|c| {
                raw_here.is_some_and(|r| raw.iter().zip(r).all(|(a, b)| a[c] == b[c]))
            });
            for series in &mut raw {
                let mut changed: Vec<Vec<f64>> = (0..6)
                    .filter(|&c| !unchanged[c])
                    .map(|c| std::mem::take(&mut series[c]))
                    .collect();
                prepared.filter.apply_all(&mut changed);
                let mut changed = changed.into_iter();
                for c in (0..6).filter(|&c| !unchanged[c]) {
                    series[c] = changed.next().unwrap();
                }
            }
            let mut column = vec![0.0; 6 * rows];
            for c in (0..6).filter(|&c| !unchanged[c]) {
                let mut i = c * rows;
                for (s, kept) in prepared.rows.iter().enumerate() {
                    for &k in kept {
                        column[i] = (raw[s][c][k] / floor[c] - reference[i]) / step;
                        i += 1;
                    }
                }
            }
            column
        };
        let computed = parallel_map(&todo, self.options.threads, work);
        for (key, column) in todo.into_iter().zip(computed) {
            self.columns[side].insert(key, (*theta, Column::new(column)));
        }
        coefficients
            .iter()
            .map(|key| self.columns[side][key].1.clone())
            .collect()
    }

    /// The lag column of the time constant `tau` on one side: the change of the predictions
    /// from `theta`'s lag to `tau`, per second.
    fn lag_column(
        &self,
        side: usize,
        theta: &[f64; model::PARAMETER_COUNT],
        tau: f64,
        reference: &[f64],
    ) -> Vec<f64> {
        let prepared = self.side(side);
        let mut moved_theta = *theta;
        moved_theta[Effect::MotorLag.range().start] = tau;
        let moved = prepared.stack(
            &prepared.predictions(&corrected_model(self.base, &moved_theta)),
            &self.floor,
        );
        moved
            .iter()
            .zip(reference)
            .map(|(a, b)| (a - b) / tau)
            .collect()
    }

    /// Gauss-Newton refinement of the chosen coefficients through the full model: each
    /// iteration re-linearises at `theta`, fits the increment by robust (re-weighted) least
    /// squares and keeps the motor-lag time constant non-negative. A step is kept only when
    /// the model it gives is finite and does not raise the robust cost (see
    /// [`guarded_gauss_newton`]); when no damped step does, `theta` stays at the last good
    /// model and the rejection is returned.
    fn refine(
        &mut self,
        theta: &mut [f64; model::PARAMETER_COUNT],
        coefficients: &[(Effect, usize)],
        lag_selected: bool,
        iterations: usize,
    ) -> Option<RefinementRejected> {
        let lag_index = Effect::MotorLag.range().start;
        let reference = self.reference(0, theta);
        let start: Vec<f64> = self
            .measured_fit
            .iter()
            .zip(&reference)
            .map(|(m, p)| m - p)
            .collect();
        let scale = huber_scale(&start);
        let mut current: Vec<f64> = coefficients.iter().map(|(_, i)| theta[*i]).collect();
        let at = |theta: &mut [f64; model::PARAMETER_COUNT], values: &[f64]| {
            for ((_, index), v) in coefficients.iter().zip(values) {
                theta[*index] = *v;
            }
            theta[lag_index] = theta[lag_index].max(0.0);
        };
        let theta_cell = std::cell::RefCell::new(*theta);
        let this = std::cell::RefCell::new(self);
        let outcome = guarded_gauss_newton(
            &mut current,
            iterations.max(1),
            |values| {
                let mut t = theta_cell.borrow_mut();
                at(&mut t, values);
                let mut lin = this.borrow_mut();
                let (y_f, _, cf, _, _) = lin.build(&t, coefficients, lag_selected, false);
                let (mut design, _) = lin.robust_design(0, &cf, y_f);
                let all: Vec<usize> = (0..cf.len()).collect();
                let first = design.fit(&all);
                design.reweight(&all, &first.theta);
                design.fit(&all).theta.iter().copied().collect()
            },
            |values| {
                let mut t = theta_cell.borrow_mut();
                at(&mut t, values);
                let mut lin = this.borrow_mut();
                let reference = lin.reference(0, &t);
                let residual: Vec<f64> = lin
                    .measured_fit
                    .iter()
                    .zip(&reference)
                    .map(|(m, p)| m - p)
                    .collect();
                huber_cost(&residual, scale)
            },
        );
        at(theta, &current);
        outcome.map(|mut rejected| {
            rejected.effects = coefficients.iter().map(|(e, _)| *e).collect();
            rejected.effects.dedup();
            rejected
        })
    }

    /// The regression of one side's columns and residual (paired when the side's data is),
    /// with the Huber weights of the empty model, and the number of rows they down-weight.
    fn robust_design(&self, side: usize, columns: &[Column], y: Vec<f64>) -> (Design, usize) {
        Design::paired_robust(
            to_matrix(columns, y.len()),
            DVector::from_vec(y),
            self.partner[side].clone(),
        )
    }

    /// Fitting residual, held-out residual (empty unless `with_heldout`), fitting and
    /// held-out columns (in the order of `coefficients`), and the lag search's time constant.
    #[allow(clippy::type_complexity)]
    fn build(
        &mut self,
        theta: &[f64; model::PARAMETER_COUNT],
        coefficients: &[(Effect, usize)],
        lag_selected: bool,
        with_heldout: bool,
    ) -> (Vec<f64>, Vec<f64>, Vec<Column>, Vec<Column>, f64) {
        let lag_index = Effect::MotorLag.range().start;
        let statics: Vec<(Effect, usize)> = coefficients
            .iter()
            .copied()
            .filter(|(e, _)| *e != Effect::MotorLag || lag_selected)
            .collect();
        let reference_f = self.reference(0, theta);
        let y_f: Vec<f64> = self
            .measured_fit
            .iter()
            .zip(&reference_f)
            .map(|(m, p)| m - p)
            .collect();
        let mut cf = self.columns(0, theta, &statics, &reference_f);
        let (mut y_h, mut ch, mut reference_h) = (Vec::new(), Vec::new(), Vec::new());
        if with_heldout {
            reference_h = self.reference(1, theta);
            y_h = self
                .measured_heldout
                .iter()
                .zip(&reference_h)
                .map(|(m, p)| m - p)
                .collect();
            ch = self.columns(1, theta, &statics, &reference_h);
        }
        let mut tau_best = theta[lag_index];
        if !lag_selected && coefficients.iter().any(|(e, _)| *e == Effect::MotorLag) {
            if self.lag.as_ref().is_none_or(|(at, ..)| at != theta) {
                // Coarse to fine: every other grid point, then the neighbours of the best
                // (the same choice as the whole grid when the gain is unimodal along it).
                let grid = &self.options.motor_lag_grid_s;
                // The explained sum of squares of each time constant's column alone; on paired
                // data through the instruments (the column's noise does not count).
                let partner = self.partner[0].as_deref();
                let gain = |&i: &usize| {
                    let column = self.lag_column(0, theta, grid[i], &reference_f);
                    let (zx, zy): (f64, f64) = match partner {
                        Some(p) => (
                            (0..column.len()).map(|k| column[p[k]] * column[k]).sum(),
                            (0..column.len()).map(|k| column[p[k]] * y_f[k]).sum(),
                        ),
                        None => (
                            column.iter().map(|v| v * v).sum(),
                            column.iter().zip(&y_f).map(|(a, b)| a * b).sum(),
                        ),
                    };
                    (i, if zx > 0.0 { zy * zy / zx } else { 0.0 }, column)
                };
                let coarse: Vec<usize> = (0..grid.len()).step_by(2).collect();
                let mut tried = parallel_map(&coarse, self.options.threads, gain);
                let best_coarse = tried
                    .iter()
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .map_or(0, |t| t.0);
                let fine: Vec<usize> = [best_coarse.wrapping_sub(1), best_coarse + 1]
                    .into_iter()
                    .filter(|i| *i < grid.len())
                    .collect();
                tried.extend(parallel_map(&fine, self.options.threads, gain));
                let (best, column) = tried
                    .into_iter()
                    .max_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
                    .map(|(i, _, column)| (grid[i], column))
                    .expect("a motor-lag grid");
                self.lag = Some((*theta, best, Column::new(column), None));
            }
            let (_, best, _, held) = self.lag.as_ref().unwrap();
            let best = *best;
            if with_heldout && held.is_none() {
                let column = self.lag_column(1, theta, best, &reference_h);
                self.lag.as_mut().unwrap().3 = Some(Column::new(column));
            }
            let (_, _, column_f, column_h) = self.lag.as_ref().unwrap();
            tau_best = best;
            let position = coefficients
                .iter()
                .position(|(e, _)| *e == Effect::MotorLag)
                .unwrap();
            cf.insert(position, column_f.clone());
            if with_heldout {
                ch.insert(position, column_h.clone().unwrap());
            }
        }
        (y_f, y_h, cf, ch, tau_best)
    }
}

/// A Gauss-Newton refinement that was stopped: the step from the last good model gave
/// non-finite values or raised the robust cost even when damped.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinementRejected {
    /// The effects being refined together.
    pub effects: Vec<Effect>,
    /// The iteration (from 1) whose step was rejected.
    pub iteration: usize,
    /// Why: non-finite increment, non-finite model, or a cost that rose.
    pub reason: String,
}

impl RefinementRejected {
    /// The report's sentence, naming the effects.
    pub fn note(&self) -> String {
        format!(
            "the Gauss-Newton refinement of {} was stopped at iteration {} ({}); the last good coefficients were kept",
            self.effects
                .iter()
                .map(|e| e.name())
                .collect::<Vec<_>>()
                .join(" + "),
            self.iteration,
            self.reason
        )
    }
}

/// Robust scale (1.4826 median absolute value) of a residual, floored above zero.
fn huber_scale(residual: &[f64]) -> f64 {
    let mut abs: Vec<f64> = residual.iter().map(|v| v.abs()).collect();
    (1.4826 * crate::flight_log::median(&mut abs)).max(1e-300)
}

/// Huber cost of a residual at a fixed scale: quadratic within `HUBER_K` scales, linear
/// beyond (the loss whose minimiser the re-weighted fits approach). Non-finite when any
/// residual is.
fn huber_cost(residual: &[f64], scale: f64) -> f64 {
    let k = select::HUBER_K;
    residual
        .iter()
        .map(|r| {
            let u = (r / scale).abs();
            if u <= k {
                0.5 * u * u
            } else {
                k * u - 0.5 * k * k
            }
        })
        .sum()
}

/// Relative rise of the cost a full step may cause and still be taken: a converged
/// refinement moves the cost by round-off and by the difference between the instrumented
/// and the least-squares solution, far below this.
const REFINEMENT_COST_TOLERANCE: f64 = 0.01;
/// Halvings of a step tried before it is rejected.
const REFINEMENT_HALVINGS: usize = 6;

/// Damped Gauss-Newton on `values`: `increment` gives the step at a point, `cost` the
/// objective. A step (or its halves) is taken when its increment and cost are finite and the
/// cost does not rise by more than `REFINEMENT_COST_TOLERANCE`; when no half is, `values` keeps
/// the last good point and the rejection is returned. Ill-conditioned normal equations give
/// huge or non-finite increments, which this stops instead of carrying into the model.
pub fn guarded_gauss_newton(
    values: &mut Vec<f64>,
    iterations: usize,
    mut increment: impl FnMut(&[f64]) -> Vec<f64>,
    mut cost: impl FnMut(&[f64]) -> f64,
) -> Option<RefinementRejected> {
    let mut current_cost = cost(values);
    if !current_cost.is_finite() {
        return Some(RefinementRejected {
            effects: Vec::new(),
            iteration: 0,
            reason: "the starting model is not finite".into(),
        });
    }
    for iteration in 1..=iterations {
        let step = increment(values);
        if step.len() != values.len() || step.iter().any(|v| !v.is_finite()) {
            return Some(RefinementRejected {
                effects: Vec::new(),
                iteration,
                reason: "the increment is not finite (singular normal equations)".into(),
            });
        }
        let mut factor = 1.0;
        let mut taken = false;
        let mut full_cost = f64::NAN;
        for halving in 0..=REFINEMENT_HALVINGS {
            let trial: Vec<f64> = values
                .iter()
                .zip(&step)
                .map(|(v, d)| v + factor * d)
                .collect();
            let c = if trial.iter().all(|v| v.is_finite()) {
                cost(&trial)
            } else {
                f64::NAN
            };
            if halving == 0 {
                full_cost = c;
            }
            if c.is_finite() && c <= current_cost * (1.0 + REFINEMENT_COST_TOLERANCE) {
                *values = trial;
                current_cost = c;
                taken = true;
                break;
            }
            factor *= 0.5;
        }
        if !taken {
            return Some(RefinementRejected {
                effects: Vec::new(),
                iteration,
                reason: if full_cost.is_finite() {
                    format!(
                        "the step raised the robust cost from {current_cost:.4e} to {full_cost:.4e} and no damped step lowered it"
                    )
                } else {
                    "the step gave a non-finite model and no damped step a finite one".into()
                },
            });
        }
    }
    None
}

/// Splits logs into fitting and held-out segments.
fn split_segments(
    fit_logs: &[FlightLog],
    heldout_logs: &[FlightLog],
    fit_fraction: f64,
) -> Result<(Vec<Segment>, Vec<Segment>), AnalysisError> {
    let mut fit = Vec::new();
    let mut heldout = Vec::new();
    if heldout_logs.is_empty() {
        if !(0.1..=0.95).contains(&fit_fraction) {
            return Err(AnalysisError::Input(format!(
                "--fit-fraction {fit_fraction} must be within 0.1..0.95"
            )));
        }
        for log in fit_logs {
            let cut = ((log.len() as f64) * fit_fraction).round() as usize;
            fit.push(Segment::from_log(log, 0..cut));
            heldout.push(Segment::from_log(log, cut..log.len()));
        }
    } else {
        fit.extend(fit_logs.iter().map(|l| Segment::from_log(l, 0..l.len())));
        heldout.extend(
            heldout_logs
                .iter()
                .map(|l| Segment::from_log(l, 0..l.len())),
        );
    }
    Ok((fit, heldout))
}

/// Runs the whole analysis on logs already read.
pub fn analyse(
    preset: &Preset,
    fit_logs: &[FlightLog],
    heldout_logs: &[FlightLog],
    options: &Options,
) -> Result<Analysis, AnalysisError> {
    analyse_with_commands(preset, fit_logs, &[], heldout_logs, &[], options)
}

/// Motor commands of a log: per sample, per rotor, the fraction of the supply voltage the
/// driver applies (PWM duty).
pub type MotorCommands = Vec<Vec<f64>>;

/// Samples of a log in flight: above the floor and lifted (as [`Segment::from_log`] says).
fn airborne(log: &FlightLog) -> Vec<bool> {
    (0..log.len())
        .map(|k| {
            log.position_m.as_ref().is_none_or(|p| p[k][2] > 0.01)
                && log.accel_m_s2[k][2] > 0.3 * 9.81
        })
        .collect()
}

/// The logs with every dead rotor-speed sensor replaced by its motor's model (see
/// [`dead_rotor`]), and what was replaced; `None` when no log has one. A dead sensor in a
/// log without motor commands is refused, naming the rotor.
fn replace_dead_rotors(
    vehicle: &multirotor::Vehicle,
    logs: &[FlightLog],
    commands: &[Option<MotorCommands>],
) -> Result<(Option<Vec<FlightLog>>, Vec<dead_rotor::Substitution>), AnalysisError> {
    let mut replaced: Option<Vec<FlightLog>> = None;
    let mut substitutions = Vec::new();
    for (i, log) in logs.iter().enumerate() {
        let flying = airborne(log);
        let dead = dead_rotor::find_dead_rotors(log, &vehicle.airframe, &flying);
        if dead.is_empty() {
            continue;
        }
        let command = commands
            .get(i)
            .and_then(|c| c.as_ref())
            .filter(|c| c.len() == log.len());
        let refuse = |why: &str| {
            let d = &dead[0];
            AnalysisError::Input(format!(
                "{}: column omega_{} (rotor {}) reads below half of the median speed of the rotors with its axis in {:.1} % of the airborne samples (first at sample {}, t = {:.3} s): a rotor-speed sensor dropout, not a model error, and {why}; use a log whose rotor speeds are all valid, or give the motor commands (PWM duty: `voltage_N` columns of a NAME.commands.toml beside the mapping NAME.toml)",
                log.source,
                d.rotor + 1,
                d.rotor + 1,
                100.0 * d.low_fraction,
                d.first_sample,
                d.first_time_s
            ))
        };
        let Some(command) = command else {
            return Err(refuse(
                "the log carries no motor command to replace it by the motor model",
            ));
        };
        let motors = multirotor::trim::motors_for_rotors(vehicle)?;
        let mut fixed = log.clone();
        let Some(done) = dead_rotor::substitute(&mut fixed, command, &dead, &motors, &flying)
        else {
            return Err(refuse(
                "the supply voltage is neither logged nor can be estimated from two working motors",
            ));
        };
        substitutions.extend(done);
        replaced.get_or_insert_with(|| logs.to_vec())[i] = fixed;
    }
    Ok((replaced, substitutions))
}

/// Prints the time of each phase of an analysis on stderr when
/// `MULTIROTOR_RESIDUAL_TIMING` is set (for profiling).
struct PhaseTimer {
    enabled: bool,
    last: std::cell::Cell<std::time::Instant>,
}

impl PhaseTimer {
    fn new(started: std::time::Instant) -> Self {
        PhaseTimer {
            enabled: std::env::var_os("MULTIROTOR_RESIDUAL_TIMING").is_some(),
            last: std::cell::Cell::new(started),
        }
    }

    fn phase(&self, name: &str) {
        if self.enabled {
            let now = std::time::Instant::now();
            eprintln!(
                "residual phase {name}: {:.3} s",
                (now - self.last.get()).as_secs_f64()
            );
            self.last.set(now);
        }
    }
}

/// The logs made ready for the regressions: dead rotor-speed sensors replaced, split into
/// fitting and held-out segments, filtered, trimmed and cleaned of outliers.
struct Data {
    fit: Prepared,
    heldout: Prepared,
    rate_hz: f64,
    decimation: usize,
    floor: [f64; 6],
    substitutions: Vec<dead_rotor::Substitution>,
    rotor_outliers: usize,
    residual_outliers: usize,
    sensor_delay: Option<delay::SensorDelay>,
}

#[allow(clippy::too_many_arguments)]
fn prepare_data(
    preset: &Preset,
    vehicle: &multirotor::Vehicle,
    fit_logs: &[FlightLog],
    fit_commands: &[Option<MotorCommands>],
    heldout_logs: &[FlightLog],
    heldout_commands: &[Option<MotorCommands>],
    options: &Options,
    declared: &CorrectedModel,
) -> Result<Data, AnalysisError> {
    let base = &vehicle.airframe;
    for log in fit_logs.iter().chain(heldout_logs) {
        if log.rotor_count() != base.rotor_count() {
            return Err(AnalysisError::Input(format!(
                "{}: {} rotor speed columns, the airframe '{}' has {} rotors",
                log.source,
                log.rotor_count(),
                preset.name,
                base.rotor_count()
            )));
        }
    }
    if fit_logs.is_empty() {
        return Err(AnalysisError::Input("no fitting log".into()));
    }
    let (fit_replaced, mut substitutions) = replace_dead_rotors(vehicle, fit_logs, fit_commands)?;
    let (heldout_replaced, more) = replace_dead_rotors(vehicle, heldout_logs, heldout_commands)?;
    substitutions.extend(more);
    let fit_logs = fit_replaced.as_deref().unwrap_or(fit_logs);
    let heldout_logs = heldout_replaced.as_deref().unwrap_or(heldout_logs);
    let (fit_segments, heldout_segments) =
        split_segments(fit_logs, heldout_logs, options.fit_fraction)?;
    let rate_hz = 1.0 / fit_segments[0].dt_s;
    let decimation = ((rate_hz / (2.0 * options.cutoff_hz)).floor() as usize).max(1);
    for segment in fit_segments.iter().chain(&heldout_segments) {
        check_rotor_speed_dropouts(segment, base)?;
    }
    let (mut fit, mut fit_outliers) = Prepared::new(fit_segments, options, decimation, declared);
    // The sensor delay, from the fitting segments; when it is applied, every log's IMU
    // channels are moved by it and the segments prepared again.
    let mut sensor_delay = None;
    let mut heldout_segments = heldout_segments;
    if let Some(range) = options.sensor_delay_range_s {
        if fit.row_count() >= 20 {
            let found = delay::estimate(
                &fit,
                &noise_floor(&fit),
                range,
                &options.motor_lag_grid_s,
                options.alpha,
                options.threads,
            );
            if found.applied_s != 0.0 {
                let shift = |logs: &[FlightLog]| -> Vec<FlightLog> {
                    logs.iter()
                        .map(|l| delay::advance_imu(l, found.applied_s))
                        .collect()
                };
                let (fit_shifted, heldout_shifted) = (shift(fit_logs), shift(heldout_logs));
                let (f, h) = split_segments(&fit_shifted, &heldout_shifted, options.fit_fraction)?;
                (fit, fit_outliers) = Prepared::new(f, options, decimation, declared);
                heldout_segments = h;
            }
            sensor_delay = Some(found);
        }
    }
    let (heldout, heldout_outliers) =
        Prepared::new(heldout_segments, options, decimation, declared);
    if fit.row_count() < 20 || heldout.row_count() < 20 {
        return Err(AnalysisError::Input(format!(
            "too little flight to analyse: {} fitting and {} held-out rows after trimming \
             (samples on the floor and the filter's end transients are dropped)",
            fit.row_count(),
            heldout.row_count()
        )));
    }
    let floor = noise_floor(&fit);
    let rotor_outliers = fit_logs
        .iter()
        .chain(heldout_logs)
        .map(|l| l.rotor_outliers)
        .sum();
    Ok(Data {
        fit,
        heldout,
        rate_hz,
        decimation,
        floor,
        substitutions,
        rotor_outliers,
        residual_outliers: fit_outliers + heldout_outliers,
        sensor_delay,
    })
}

/// The outcome of the layout check: the airframe the analysis uses (the declared one, or
/// with every spin reversed), the gains for the declared and the used layout, and remarks.
struct Layout {
    base: multirotor::airframe::Airframe,
    spins_reversed: bool,
    declared: [(f64, f64); 3],
    used: [(f64, f64); 3],
    notes: Vec<String>,
}

/// The declared rotor layout against the data (see `layout_gains`): roll and pitch torques
/// of the rotor-speed differences must move the measured rates the way the declared
/// positions say; the yaw reaction torques the way the declared spins say. A reversed roll
/// or pitch is a rotor-order or position error the analysis cannot repair (refused);
/// reversed spins are corrected (every spin flipped) before the candidates are tried,
/// reported, and written into the corrected preset.
fn check_layout(
    fit: &Prepared,
    mut base: multirotor::airframe::Airframe,
    options: &Options,
) -> Result<Layout, AnalysisError> {
    let zero = [0.0; model::PARAMETER_COUNT];
    let layout_declared = layout_gains(fit, &fit.declared_filtered);
    for (axis, (gain, half)) in ["roll", "pitch"].iter().zip(&layout_declared[..2]) {
        if gain + half < 0.0 {
            return Err(AnalysisError::Input(format!(
                "the declared rotor layout contradicts the data: the measured {axis} acceleration moves against the {axis} torque of the rotor-speed differences (gain {gain:.3} +- {half:.3}); check the rotor order (omega_1..omega_N = the preset's [[rotor]] order) and positions"
            )));
        }
    }
    let spins_reversed = layout_declared[2].0 + layout_declared[2].1 < 0.0;
    let mut notes = Vec::new();
    if spins_reversed {
        for rotor in &mut base.rotors {
            rotor.spin = match rotor.spin {
                multirotor::airframe::Spin::Cw => multirotor::airframe::Spin::Ccw,
                multirotor::airframe::Spin::Ccw => multirotor::airframe::Spin::Cw,
            };
        }
    }
    let layout_after = if spins_reversed {
        layout_gains(
            fit,
            &fit.predictions_with(&corrected_model(&base, &zero), None, None, options.threads),
        )
    } else {
        layout_declared
    };
    if spins_reversed {
        notes.push(format!(
            "the declared spin directions contradict the data: the measured yaw acceleration moves against the rotors' reaction torque (gain {:.3} +- {:.3}); with every spin reversed it is {:.3} +- {:.3}. The analysis uses the reversed spins, and the corrected preset carries them",
            layout_declared[2].0, layout_declared[2].1, layout_after[2].0, layout_after[2].1
        ));
    }
    Ok(Layout {
        base,
        spins_reversed,
        declared: layout_declared,
        used: layout_after,
        notes,
    })
}

/// Effects a log cannot support, each with the reason.
type NotApplicable = Vec<(Effect, String)>;

/// Candidate coefficients (effect, parameter index) the options ask for, and the effects
/// the log cannot support with the reason. The motor lag, a dynamic candidate searched
/// separately, comes last.
fn candidate_coefficients(
    options: &Options,
    fit: &Prepared,
    base: &multirotor::airframe::Airframe,
) -> (Vec<(Effect, usize)>, NotApplicable) {
    let mut not_applicable = Vec::new();
    let mut candidate_coefficients = Vec::new();
    let has_vbat = fit.segments.iter().all(|s| s.vbat_v.is_some());
    let has_position = fit.segments.iter().all(|s| s.has_position);
    for &effect in &options.candidates {
        if effect == Effect::BatterySag && !has_vbat {
            not_applicable.push((effect, "the log has no battery voltage (vbat)".to_string()));
            continue;
        }
        if effect == Effect::GroundEffect && !has_position {
            not_applicable.push((effect, "the log has no height (x, y, z)".to_string()));
            continue;
        }
        if effect == Effect::MotorLag {
            continue; // dynamic: searched separately
        }
        for index in effect.coefficients_for(base.rotor_count()) {
            candidate_coefficients.push((effect, index));
        }
    }
    if options.candidates.contains(&Effect::MotorLag) {
        candidate_coefficients.push((Effect::MotorLag, Effect::MotorLag.range().start));
    }
    (candidate_coefficients, not_applicable)
}

/// The paired (odd and even rotor-speed halves) data of the fitting and held-out segments,
/// on which the regressions run: the instruments keep the fit consistent under the speeds'
/// measurement noise. `None` (ordinary least squares, noted) when the instruments are off
/// or the log is too slow for them: the halves run at half the rate, and their filter needs
/// the cut-off well below their Nyquist frequency (a quarter of the log's rate).
fn paired_data(
    data: &Data,
    options: &Options,
    declared_used: &CorrectedModel,
    same_model: bool,
    notes: &mut Vec<String>,
) -> Option<(Prepared, Prepared)> {
    let rate = data.rate_hz;
    let halves_resolve = rate > 5.0 * options.cutoff_hz;
    if options.instrumented && !halves_resolve {
        notes.push(format!(
            "the log's rate ({rate:.0} Hz) is too low for the instrumented fit at a {} Hz cut-off (its halves of alternate samples need a rate above {:.0} Hz): ordinary least squares is used, whose coefficients noisy rotor speeds attenuate and whose tests they can mislead",
            options.cutoff_hz,
            5.0 * options.cutoff_hz
        ));
    }
    (options.instrumented && halves_resolve).then(|| {
        (
            data.fit
                .paired(options, data.decimation, declared_used, same_model),
            data.heldout
                .paired(options, data.decimation, declared_used, same_model),
        )
    })
}

/// Drops the coefficients the flight does not excite (regressor far below the noise) and
/// notes the effects left without any; returns the kept ones and their fitting columns.
fn screen_candidates(
    candidate_coefficients: &[(Effect, usize)],
    fit_columns: Vec<Column>,
    rows_fit: f64,
    options: &Options,
    not_applicable: &mut Vec<(Effect, String)>,
) -> (stepwise::Candidates, Vec<Column>) {
    let mut kept_coefficients = Vec::new();
    let mut kept_fit = Vec::new();
    for (coef, col_f) in candidate_coefficients.iter().zip(fit_columns) {
        let size = coef.0.step() * (col_f.iter().map(|v| v * v).sum::<f64>() / rows_fit).sqrt();
        if size > 1e-4 && col_f.iter().all(|v| v.is_finite()) {
            kept_coefficients.push(*coef);
            kept_fit.push(col_f);
        }
    }
    for &effect in &options.candidates {
        let present = kept_coefficients.iter().any(|(e, _)| *e == effect);
        let already = not_applicable.iter().any(|(e, _)| *e == effect);
        if !present && !already {
            not_applicable.push((
                effect,
                "not excited: its regressor is far below the noise floor in this flight (for wind: no airspeed-dependent force in the model)".to_string(),
            ));
        }
    }
    let available = options
        .candidates
        .iter()
        .copied()
        .filter(|e| kept_coefficients.iter().any(|(k, _)| k == e))
        .collect();
    (
        stepwise::Candidates {
            kept: kept_coefficients,
            available,
        },
        kept_fit,
    )
}

/// Per-channel correlations of the declared model's residual with every kept candidate
/// column (`rows_per_channel` rows a channel), and the eight largest of them.
type Correlations = (Vec<(String, [f64; 6])>, Vec<(String, String, f64)>);

fn candidate_correlations(
    y_fit: &[f64],
    kept_fit: &[Column],
    kept: &[(Effect, usize)],
    rows_per_channel: usize,
) -> Correlations {
    let mut candidate_correlations = Vec::new();
    let mut cross = Vec::new();
    for (j, (effect, index)) in kept.iter().enumerate() {
        let name = format!(
            "{}.{}",
            effect.name(),
            effect.coefficient_names()[index - effect.range().start]
        );
        let mut per_channel = [0.0; 6];
        for (c, value) in per_channel.iter_mut().enumerate() {
            let slice = c * rows_per_channel..(c + 1) * rows_per_channel;
            *value = signal::correlation(&y_fit[slice.clone()], &kept_fit[j][slice]);
            cross.push((name.clone(), CHANNELS[c].to_string(), *value));
        }
        candidate_correlations.push((name, per_channel));
    }
    cross.sort_by(|a, b| b.2.abs().total_cmp(&a.2.abs()));
    cross.truncate(8);
    (candidate_correlations, cross)
}

/// The corrected preset (written, read back and built) and the model that re-runs it: the
/// rebuilt airframe with the inputs' effects (wind, motor lag, battery sag) and the
/// accelerometer offset the preset carries.
fn corrected_after_model(
    preset: &Preset,
    theta: &[f64; model::PARAMETER_COUNT],
    selected_effects: &[Effect],
    base: &multirotor::airframe::Airframe,
    spins_reversed: bool,
    declared: &CorrectedModel,
) -> Result<(Preset, Vec<String>, CorrectedModel), AnalysisError> {
    let (corrected_preset, corrected_notes) =
        report::corrected_preset(preset, theta, selected_effects, base, spins_reversed)?;
    let reloaded = Preset::from_toml_str(&corrected_preset.to_toml_string(), "corrected preset")?;
    let rebuilt = reloaded.build()?;
    let mut inputs_only = [0.0; model::PARAMETER_COUNT];
    for index in Effect::Wind
        .range()
        .chain(Effect::MotorLag.range())
        .chain(Effect::BatterySag.range())
    {
        inputs_only[index] = theta[index];
    }
    let mut after_model = corrected_model(&rebuilt.airframe, &inputs_only);
    if selected_effects.contains(&Effect::ImuBias) {
        // The preset's imu_bias carries the offset; the prediction of an accelerometer adds it.
        after_model.accel_bias_m_s2 =
            nalgebra::Vector3::from(reloaded.effects.imu_bias.accel_bias_m_s2)
                - nalgebra::Vector3::from(preset.effects.imu_bias.accel_bias_m_s2)
                + declared.accel_bias_m_s2;
    }
    Ok((corrected_preset, corrected_notes, after_model))
}

/// Why nothing was selected: the held-out residual against the noise floor, its whiteness
/// and the largest cross-correlations with the candidates.
fn refusal_reason(
    before: &Metrics,
    floor: &[f64; 6],
    y_heldout: &[f64],
    cross: &[(String, String, f64)],
) -> String {
    let weighted_rms: f64 =
        (y_heldout.iter().map(|v| v * v).sum::<f64>() / y_heldout.len() as f64).sqrt();
    let ratio: Vec<String> = (0..6)
        .map(|c| format!("{} {:.2}", CHANNELS[c], before.rmse[c] / floor[c]))
        .collect();
    let lb: Vec<String> = (0..6)
        .map(|c| format!("{} {:.3}", CHANNELS[c], before.ljung_box_p[c]))
        .collect();
    let top: Vec<String> = cross
        .iter()
        .take(3)
        .map(|(n, c, r)| format!("{n} vs {c}: {r:.3}"))
        .collect();
    format!(
        "no candidate explains the residual: held-out residual RMS / noise floor per channel: {} (all channels together {:.2}); Ljung-Box p-values: {}; largest cross-correlations with the candidates: {}",
        ratio.join(", "),
        weighted_rms,
        lb.join(", "),
        top.join(", ")
    )
}

/// Plot series on the first held-out segment: time from its start, and the filtered
/// residuals of the declared and the corrected model.
type PlotSeries = (Vec<f64>, [Vec<f64>; 6], [Vec<f64>; 6]);

fn plot_series(heldout: &Prepared, after_predicted: &[[Vec<f64>; 6]]) -> PlotSeries {
    let seg = &heldout.segments[0];
    let rows = &heldout.rows[0];
    let (pb, pa) = (&heldout.declared_filtered[0], &after_predicted[0]);
    let plot_time_s: Vec<f64> = rows
        .iter()
        .map(|&k| seg.time_s[k] - seg.time_s[0])
        .collect();
    let plot_before = std::array::from_fn(|c| {
        rows.iter()
            .map(|&k| heldout.measured[0][c][k] - pb[c][k])
            .collect()
    });
    let plot_after = std::array::from_fn(|c| {
        rows.iter()
            .map(|&k| heldout.measured[0][c][k] - pa[c][k])
            .collect()
    });
    (plot_time_s, plot_before, plot_after)
}

/// [`analyse`] with the motor commands of the logs (one entry per log, or none at all):
/// a dead rotor-speed sensor is then replaced by its motor's model instead of refused.
pub fn analyse_with_commands(
    preset: &Preset,
    fit_logs: &[FlightLog],
    fit_commands: &[Option<MotorCommands>],
    heldout_logs: &[FlightLog],
    heldout_commands: &[Option<MotorCommands>],
    options: &Options,
) -> Result<Analysis, AnalysisError> {
    let started = std::time::Instant::now();
    let timer = PhaseTimer::new(started);
    let vehicle = preset.build()?;
    let zero = [0.0; model::PARAMETER_COUNT];
    let declared = corrected_model(&vehicle.airframe, &zero);
    let data = prepare_data(
        preset,
        &vehicle,
        fit_logs,
        fit_commands,
        heldout_logs,
        heldout_commands,
        options,
        &declared,
    )?;
    let (fit, heldout, floor) = (&data.fit, &data.heldout, data.floor);
    let layout = check_layout(fit, vehicle.airframe.clone(), options)?;
    let mut layout_notes = layout.notes.clone();
    let (base, spins_reversed) = (&layout.base, layout.spins_reversed);
    timer.phase("prepare");

    let (candidate_coefficients, mut not_applicable) = candidate_coefficients(options, fit, base);
    let declared_used = corrected_model(base, &zero);
    // The data were prepared with the declared model; the pairs reuse its rotors' wrenches
    // unless the layout check reversed the spins.
    let pairs = paired_data(
        &data,
        options,
        &declared_used,
        !spins_reversed,
        &mut layout_notes,
    );
    let (fit_pairs, heldout_pairs) = match &pairs {
        Some((f, h)) => (f, h),
        None => (fit, heldout),
    };
    timer.phase("pairs");
    // Residual and regressor columns at a parameter vector (see [`Linearisation`]).
    let mut lin = Linearisation::new(
        fit_pairs,
        heldout_pairs,
        base,
        floor,
        options,
        pairs.is_some() || !spins_reversed,
    );
    lin.residual_delay = data.sensor_delay.is_some_and(|d| d.applied_s != 0.0);
    // The fitting columns of every candidate (to screen them); the held-out ones are
    // computed for the kept candidates only, when the search builds its designs.
    let (y_fit, _, fit_columns, _, _) = lin.build(&zero, &candidate_coefficients, false, false);
    let reference_heldout = lin.reference(1, &zero);
    let y_heldout: Vec<f64> = lin
        .measured_heldout
        .iter()
        .zip(&reference_heldout)
        .map(|(m, p)| m - p)
        .collect();
    timer.phase("first linearisation");
    let (candidates, kept_fit) = screen_candidates(
        &candidate_coefficients,
        fit_columns,
        y_fit.len() as f64,
        options,
        &mut not_applicable,
    );
    let (candidate_correlations, cross) =
        candidate_correlations(&y_fit, &kept_fit, &candidates.kept, fit_pairs.row_count());

    let mut search = stepwise::Search::new(lin, &candidates, fit, base, options);
    search.forward();
    timer.phase("stepwise");
    search.backward();
    timer.phase("backward");
    let wind_ambiguity = search.wind_ambiguity();
    let selected = search.intervals(&wind_ambiguity);
    let theta = search.theta;

    let (corrected_preset, corrected_notes, after_model) = corrected_after_model(
        preset,
        &theta,
        &search.selected_effects,
        base,
        spins_reversed,
        &declared,
    )?;
    timer.phase("intervals+preset");
    let before = metrics(heldout, &declared, &heldout.declared_filtered, options);
    let after_predicted = heldout.predictions_with(&after_model, None, None, options.threads);
    let after = metrics(heldout, &after_model, &after_predicted, options);
    let fit_before = metrics(fit, &declared, &fit.declared_filtered, options);
    let fit_after = metrics(
        fit,
        &after_model,
        &fit.predictions_with(&after_model, None, None, options.threads),
        options,
    );
    let refused = selected.is_empty();
    let refusal_reason = refused.then(|| refusal_reason(&before, &floor, &y_heldout, &cross));
    timer.phase("metrics");
    let (plot_time_s, plot_before, plot_after) = plot_series(heldout, &after_predicted);
    let describe = |p: &Prepared| {
        p.segments
            .iter()
            .map(|s| (s.source.clone(), s.time_s[0], *s.time_s.last().unwrap()))
            .collect::<Vec<_>>()
    };
    timer.phase("plots");
    let stepwise::Search {
        ambiguous,
        verdicts,
        nested_notes,
        robust_downweighted,
        ..
    } = search;
    Ok(Analysis {
        airframe: preset.name.clone(),
        fit_segments: describe(fit),
        heldout_segments: describe(heldout),
        fit_rows: fit.row_count(),
        heldout_rows: heldout.row_count(),
        decimation: data.decimation,
        cutoff_hz: options.cutoff_hz,
        noise_floor: floor,
        selected,
        ambiguous,
        verdicts,
        not_applicable,
        refused,
        refusal_reason,
        notes: data
            .substitutions
            .iter()
            .map(|s| s.describe())
            .chain(layout_notes)
            .chain(nested_notes)
            .collect(),
        layout_declared: layout.declared,
        layout_used: layout.used,
        spins_reversed,
        cross_correlations: cross,
        before,
        after,
        fit_before,
        fit_after,
        theta,
        corrected_preset,
        corrected_notes,
        rotor_outliers: data.rotor_outliers,
        residual_outliers: data.residual_outliers,
        robust_downweighted,
        plot_time_s,
        plot_before,
        plot_after,
        candidate_correlations,
        elapsed_s: started.elapsed().as_secs_f64(),
        input_noise: input_noise(fit),
        substituted_rotors: data.substitutions,
        sensor_delay: data.sensor_delay,
    })
}

/// The physically expected sign of an effect's fitted coefficients and its 95 % interval.
#[allow(clippy::too_many_arguments)]
fn sign_check(
    effect: Effect,
    own: &[usize],
    fit: &select::SubsetFit,
    offset: usize,
    theta: &[f64; model::PARAMETER_COUNT],
    prepared: &Prepared,
    base: &multirotor::airframe::Airframe,
) -> (bool, String) {
    let dof = (fit.columns.len() as f64 * 10.0).max(1e3);
    let t = select::t_975(dof);
    // The fitted increment plus the value at which the columns were linearised.
    let value = |j: usize| fit.theta[offset + j] + theta[effect.range().start + j];
    let half = |j: usize| t * fit.covariance[(offset + j, offset + j)].max(0.0).sqrt();
    if effect == Effect::MotorLag {
        // A lag shorter than one sample cannot be told from smoothing the speeds' noise.
        let dt = prepared.segments.first().map_or(0.0, |s| s.dt_s);
        if value(0) - half(0) <= dt || value(0) > MAX_MOTOR_LAG_S {
            return (
                false,
                format!(
                    "time constant {:.4} +- {:.4} s not resolved above one sample ({dt:.4} s)",
                    value(0),
                    half(0)
                ),
            );
        }
        return (true, String::new());
    }
    match effect.expected_sign() {
        ExpectedSign::Positive => {
            let significant_negative = (0..own.len()).any(|j| value(j) + half(j) < 0.0);
            let significant_positive = (0..own.len()).any(|j| value(j) - half(j) > 0.0);
            if significant_negative {
                (
                    false,
                    "a coefficient is significantly negative (unphysical)".into(),
                )
            } else if !significant_positive {
                (false, "the 95 % interval includes zero".into())
            } else {
                (true, String::new())
            }
        }
        ExpectedSign::ThrustLoss => {
            // Thrust-ratio change at the median advance ratio seen by the rotors.
            let j = median_advance_ratio(prepared, base);
            let g = [j, j * j];
            let mut mean = 0.0;
            let mut var = 0.0;
            for a in 0..own.len().min(2) {
                mean += g[a] * value(a);
                for b in 0..own.len().min(2) {
                    var += g[a] * g[b] * fit.covariance[(offset + a, offset + b)];
                }
            }
            let half = t * var.max(0.0).sqrt();
            if mean + half < 0.0 {
                (true, String::new())
            } else {
                (
                    false,
                    format!("thrust ratio change at J = {j:.2} is {mean:.4} +- {half:.4}: not a significant loss"),
                )
            }
        }
        ExpectedSign::Any => {
            let values: Vec<f64> = (0..own.len()).map(value).collect();
            if !plausible(effect, &values) {
                return (
                    false,
                    format!("fitted values {values:?} outside the physically plausible range"),
                );
            }
            let k = own.len();
            let cov = DMatrix::from_fn(k, k, |a, b| fit.covariance[(offset + a, offset + b)]);
            any_sign_check(&DVector::from_vec(values), &cov, t)
        }
    }
}

/// The test of an effect of either sign: the joint 95 % region of its `values` (covariance
/// `cov`) excludes zero, and so does at least one coefficient's own 95 % interval (`t`
/// standard errors): the report names an effect by its coefficients, so one of them must be
/// significant on its own, not only jointly.
fn any_sign_check(values: &DVector<f64>, cov: &DMatrix<f64>, t: f64) -> (bool, String) {
    let k = values.len();
    let wald = cov
        .clone()
        .pseudo_inverse(1e-14 * cov.amax().max(1e-300))
        .map(|inv| (values.transpose() * inv * values)[(0, 0)])
        .unwrap_or(0.0);
    let critical = statrs::distribution::ChiSquared::new(k as f64)
        .map(|d| statrs::distribution::ContinuousCDF::inverse_cdf(&d, 0.95))
        .unwrap_or(3.84);
    if wald <= critical {
        return (false, "the joint 95 % region includes zero".into());
    }
    if (0..k).all(|j| values[j].abs() <= t * cov[(j, j)].max(0.0).sqrt()) {
        return (
            false,
            "every coefficient's 95 % interval includes zero (only the joint region excludes it)"
                .into(),
        );
    }
    (true, String::new())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Noisy data made with `a = b = 0.5` for the predictions `a x + b z + (a - b)^3 x`,
    /// `z = x + tilt u`, and the plain Gauss-Newton step of their normal equations solved by
    /// Cramer's rule: near `a = b` the two columns differ only by `tilt`, so the normal
    /// equations are singular (tilt 0) or nearly (tilt 1e-9), well conditioned at tilt 1.
    fn cubic_case(tilt: f64, start: [f64; 2]) -> (Vec<f64>, Option<RefinementRejected>) {
        let n = 200;
        let x: Vec<f64> = (0..n).map(|k| (k as f64 * 0.37).sin() + 0.1).collect();
        let z: Vec<f64> = (0..n)
            .map(|k| x[k] + tilt * (k as f64 * 1.3).cos())
            .collect();
        let predict = |v: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|k| v[0] * x[k] + v[1] * z[k] + (v[0] - v[1]).powi(3) * x[k])
                .collect()
        };
        let measured: Vec<f64> = predict(&[0.5, 0.5])
            .iter()
            .enumerate()
            .map(|(k, p)| p + 0.01 * (k as f64 * 2.9).sin())
            .collect();
        let residual = |v: &[f64]| -> Vec<f64> {
            measured
                .iter()
                .zip(predict(v))
                .map(|(m, p)| m - p)
                .collect()
        };
        let mut values = start.to_vec();
        let outcome = guarded_gauss_newton(
            &mut values,
            10,
            |v| {
                let d = 3.0 * (v[0] - v[1]).powi(2);
                let r = residual(v);
                let (mut g00, mut g01, mut g11, mut b0, mut b1) = (0.0, 0.0, 0.0, 0.0, 0.0);
                for k in 0..n {
                    let (ca, cb) = ((1.0 + d) * x[k], z[k] - d * x[k]);
                    g00 += ca * ca;
                    g01 += ca * cb;
                    g11 += cb * cb;
                    b0 += ca * r[k];
                    b1 += cb * r[k];
                }
                let det = g00 * g11 - g01 * g01;
                vec![(g11 * b0 - g01 * b1) / det, (g00 * b1 - g01 * b0) / det]
            },
            |v| huber_cost(&residual(v), 0.01),
        );
        (values, outcome)
    }

    #[test]
    fn refinement_guard_rejects_singular_and_ill_conditioned_steps_and_keeps_the_model() {
        // Exactly singular: the increment is not finite, the start is kept.
        let (values, outcome) = cubic_case(0.0, [0.2, 0.2]);
        let rejected = outcome.expect("singular step rejected");
        assert!(rejected.reason.contains("not finite"), "{rejected:?}");
        assert_eq!(rejected.iteration, 1);
        assert_eq!(values, vec![0.2, 0.2]);
        // Nearly singular: the noise drives a step of ~1e7 along a - b, whose cubic term
        // explodes the cost at every halving; the start is kept.
        let (values, outcome) = cubic_case(1e-9, [0.2, 0.2]);
        let rejected = outcome.expect("ill-conditioned step rejected");
        assert!(
            rejected.reason.contains("raised the robust cost"),
            "{rejected:?}"
        );
        assert_eq!(values, vec![0.2, 0.2]);
        // Well conditioned: no rejection, and the fit reaches the truth within the noise.
        let (values, outcome) = cubic_case(1.0, [0.2, 0.2]);
        assert!(outcome.is_none(), "{outcome:?}");
        assert!(
            (values[0] - 0.5).abs() < 0.01 && (values[1] - 0.5).abs() < 0.01,
            "{values:?}"
        );
        // The report's sentence names the effects.
        let named = RefinementRejected {
            effects: vec![Effect::ThrustImbalance, Effect::InertiaError],
            ..rejected
        };
        assert!(
            named.note().contains("thrust_imbalance + inertia_error"),
            "{}",
            named.note()
        );
    }

    /// The halves of alternate samples take the declared model's rotor wrenches from the
    /// full-rate data they come from: the same wrenches and predictions, to the bit, as
    /// computed afresh.
    #[test]
    fn halves_reuse_the_full_rate_wrenches_exactly() {
        let preset = multirotor::Preset::shipped("crazyflie21-brushed").unwrap();
        let mut scenario = synthetic::Scenario::new(
            preset.clone(),
            synthetic::Trajectory::Excitation {
                amplitude_m: 1.6,
                height_m: 1.0,
            },
            4,
        );
        scenario.duration_s = 3.0;
        let log = scenario.generate().unwrap();
        let base = preset.build().unwrap().airframe;
        let declared = corrected_model(&base, &[0.0; model::PARAMETER_COUNT]);
        let options = Options::default();
        let segment = Segment::from_log(&log, 0..log.len());
        let (full, _) = Prepared::new(vec![segment], &options, 12, &declared);
        let (reused, fresh) = (
            full.paired(&options, 12, &declared, true),
            full.paired(&options, 12, &declared, false),
        );
        assert_eq!(reused.segments.len(), 2);
        for s in 0..2 {
            assert!(!reused.declared_wrenches[s].is_empty());
            assert!(reused.declared_wrenches[s]
                .iter()
                .zip(&fresh.declared_wrenches[s])
                .all(|(a, b)| a.force_n == b.force_n && a.torque_n_m == b.torque_n_m));
            assert_eq!(reused.declared_raw[s], fresh.declared_raw[s]);
            assert_eq!(reused.declared_filtered[s], fresh.declared_filtered[s]);
        }
    }

    #[test]
    fn an_effect_needs_one_coefficient_significant_on_its_own() {
        // Two coefficients whose errors are strongly anti-correlated: their sum is well
        // determined and far from zero, each alone spans zero.
        let cov = DMatrix::from_row_slice(2, 2, &[1.0, -0.99, -0.99, 1.0]);
        let values = DVector::from_vec(vec![1.0, 1.0]);
        let (ok, why) = any_sign_check(&values, &cov, 1.96);
        assert!(!ok && why.contains("every coefficient"), "{why}");
        let (ok, _) = any_sign_check(&DVector::from_vec(vec![2.5, 1.0]), &cov, 1.96);
        assert!(ok);
        let (ok, why) = any_sign_check(&DVector::from_vec(vec![0.1, 0.1]), &cov, 1.96);
        assert!(!ok && why.contains("joint"), "{why}");
    }
}

/// Longest motor time constant taken as physical (s): small-multirotor drives are 10-100 ms.
const MAX_MOTOR_LAG_S: f64 = 0.3;

/// Physically plausible ranges of the correction effects (relative errors of declared
/// numbers within -50 % .. +100 %, centre of mass within 5 cm, wind below 20 m/s, IMU offsets
/// below 2 m/s^2).
fn plausible(effect: Effect, values: &[f64]) -> bool {
    match effect {
        Effect::ThrustCoefficientError
        | Effect::MassError
        | Effect::InertiaError
        | Effect::ThrustImbalance => values.iter().all(|v| (-0.5..=1.0).contains(v)),
        Effect::CgOffset => values.iter().all(|v| v.abs() <= 0.05),
        Effect::Wind => values.iter().map(|v| v * v).sum::<f64>().sqrt() <= 20.0,
        Effect::ImuBias => values.iter().all(|v| v.abs() <= 2.0),
        _ => true,
    }
}

fn median_advance_ratio(prepared: &Prepared, base: &multirotor::airframe::Airframe) -> f64 {
    let mut values = Vec::new();
    for (segment, rows) in prepared.segments.iter().zip(&prepared.rows) {
        for &k in rows {
            let state = &segment.states[k];
            for (rotor, w) in base.rotors.iter().zip(&segment.speeds[k]) {
                let hub = state.velocity_body_m_s
                    + state.angular_velocity_body_rad_s.cross(&rotor.position_m);
                let j =
                    multirotor::airframe::advance_ratio(hub.dot(&rotor.axis), *w, rotor.diameter_m);
                if j.abs() > 0.05 {
                    values.push(j);
                }
            }
        }
    }
    crate::flight_log::median(&mut values)
}

/// Variance inflation for residual autocorrelation: `(1 + 2 sum rho_k)` over the first lags
/// of each channel's block (at least 1).
fn autocorrelation_inflation(residual: &DVector<f64>, channels: usize) -> f64 {
    let n = residual.len() / channels.max(1);
    let mut worst: f64 = 1.0;
    for c in 0..channels {
        let x = &residual.as_slice()[c * n..(c + 1) * n];
        let mean = x.iter().sum::<f64>() / n.max(1) as f64;
        let c0: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
        if c0 <= 0.0 {
            continue;
        }
        let mut factor = 1.0;
        for lag in 1..=5.min(n.saturating_sub(1)) {
            let ck: f64 = (lag..n).map(|k| (x[k] - mean) * (x[k - lag] - mean)).sum();
            factor += 2.0 * (ck / c0) * (1.0 - lag as f64 / 6.0);
        }
        worst = worst.max(factor);
    }
    worst
}

/// Held-out error metrics of a model.
fn metrics(
    prepared: &Prepared,
    model: &CorrectedModel,
    predicted: &[[Vec<f64>; 6]],
    options: &Options,
) -> Metrics {
    let mut m = Metrics::default();
    #[allow(clippy::needless_range_loop)]
    for c in 0..6 {
        let mut residual = Vec::new();
        let mut measured = Vec::new();
        for (s, rows) in prepared.rows.iter().enumerate() {
            for &k in rows {
                residual.push(prepared.measured[s][c][k] - predicted[s][c][k]);
                measured.push(prepared.measured[s][c][k]);
            }
        }
        let n = residual.len().max(1) as f64;
        let sse: f64 = residual.iter().map(|r| r * r).sum();
        let mean = measured.iter().sum::<f64>() / n;
        let sst: f64 = measured.iter().map(|v| (v - mean).powi(2)).sum();
        m.rmse[c] = (sse / n).sqrt();
        m.fit_percent[c] = if sst > 0.0 {
            100.0 * (1.0 - (sse / sst).sqrt())
        } else {
            f64::NAN
        };
        m.ljung_box_p[c] = signal::ljung_box(&residual, 20).1;
    }
    let (v, w, count) = simulation_error(prepared, model, options.simulation_window_s);
    m.simulation_velocity_rmse_m_s = v;
    m.simulation_rate_rmse_rad_s = w;
    m.simulation_windows = count;
    m
}

/// Short simulations restarted from the logged state every second: RMS of the world velocity
/// and body-rate errors at the end of each window.
fn simulation_error(
    prepared: &Prepared,
    model: &CorrectedModel,
    window_s: f64,
) -> (f64, f64, usize) {
    let mut sv = 0.0;
    let mut sw = 0.0;
    let mut count = 0;
    for segment in &prepared.segments {
        let speeds = segment.effective_speeds_flat(model);
        let m = segment.speeds.first().map_or(0, |w| w.len());
        let dt = segment.dt_s;
        let length = (window_s / dt).round().max(1.0) as usize;
        let every = ((1.0 / dt).round() as usize).max(length);
        let mut start = every / 2;
        while start + length < segment.len() {
            if !segment.in_flight[start..=start + length].iter().all(|f| *f) {
                start += every;
                continue;
            }
            let mut vehicle = model.vehicle.clone();
            vehicle.state = segment.states[start];
            vehicle.on_ground = false;
            let mut inputs = PlantInputsBuf::new(model);
            for k in start..start + length {
                let (now, next) = (
                    &speeds[k * m..(k + 1) * m],
                    &speeds[(k + 1) * m..(k + 2) * m],
                );
                inputs.set(now, next);
                vehicle.advance(&inputs.0, segment.time_s[k + 1] - segment.time_s[k], 1e-3);
            }
            let end = &segment.states[start + length];
            let dv = vehicle.state.velocity_world_m_s() - end.velocity_world_m_s();
            let dw = vehicle.state.angular_velocity_body_rad_s - end.angular_velocity_body_rad_s;
            sv += dv.norm_squared();
            sw += dw.norm_squared();
            count += 1;
            start += every;
        }
    }
    if count == 0 {
        return (f64::NAN, f64::NAN, 0);
    }
    (
        (sv / count as f64).sqrt(),
        (sw / count as f64).sqrt(),
        count,
    )
}

struct PlantInputsBuf(multirotor::dynamics::PlantInputs);
impl PlantInputsBuf {
    fn new(model: &CorrectedModel) -> Self {
        PlantInputsBuf(multirotor::dynamics::PlantInputs {
            rotor_speeds_rad_s: Vec::new(),
            wind_world_m_s: model.wind_world_m_s,
        })
    }
    /// The speeds between two samples: the mean of `now` and `next`.
    fn set(&mut self, now: &[f64], next: &[f64]) {
        let w = &mut self.0.rotor_speeds_rad_s;
        w.clear();
        w.extend(now.iter().zip(next).map(|(a, b)| 0.5 * (a + b)));
    }
}

/// Command-line arguments of `multirotor residual`.
#[derive(Debug, Clone)]
pub struct ResidualArgs {
    pub logs: Vec<PathBuf>,
    pub heldout_logs: Vec<PathBuf>,
    pub mapping: Option<PathBuf>,
    pub airframe: String,
    pub out: PathBuf,
    pub options: Options,
}

/// The motor-command mapping beside a mapping file: `NAME.commands.toml` next to
/// `NAME.toml`, whose `voltage_N` columns name the PWM duty (the fraction of the supply the
/// driver applies) of each rotor.
fn commands_mapping_path(mapping: &std::path::Path) -> PathBuf {
    mapping.with_extension("commands.toml")
}

/// The motor commands of a log: read by the same reader through `mapping` with the
/// `voltage_N` columns of `commands` in place of the rotor speeds; `None` when `commands`
/// lacks a rotor.
fn read_motor_commands(
    path: &std::path::Path,
    mapping: &Mapping,
    commands: &Mapping,
    log: &FlightLog,
) -> Result<Option<MotorCommands>, AnalysisError> {
    let rotors = log.rotor_count();
    let mut merged = mapping.clone();
    for i in 1..=rotors {
        let Some(column) = commands.columns.get(&format!("voltage_{i}")) else {
            return Ok(None);
        };
        merged.columns.insert(format!("omega_{i}"), column.clone());
    }
    let read = FlightLog::read(path, Some(&merged)).map_err(|e| {
        AnalysisError::Input(format!(
            "{}: a rotor-speed sensor is dead and the motor commands that would replace it cannot be read: {e}",
            log.source
        ))
    })?;
    if read.len() != log.len() || read.rotor_count() != rotors {
        return Ok(None);
    }
    Ok(Some(read.rotor_speeds_rad_s))
}

/// Reads the logs, analyses them and writes the report; nothing is written on failure.
pub fn run(args: &ResidualArgs) -> Result<Analysis, AnalysisError> {
    let inputs: Vec<&Path> = args
        .logs
        .iter()
        .chain(&args.heldout_logs)
        .chain(&args.mapping)
        .map(PathBuf::as_path)
        .collect();
    report::check_output_is_not_an_input(&args.out, &inputs)?;
    let mapping = match &args.mapping {
        Some(path) => Some(Mapping::from_file(path)?),
        None => None,
    };
    let read = |paths: &[PathBuf]| -> Result<Vec<FlightLog>, AnalysisError> {
        paths
            .iter()
            .map(|p| FlightLog::read(p, mapping.as_ref()).map_err(AnalysisError::from))
            .collect()
    };
    if args.logs.is_empty() {
        return Err(AnalysisError::Input("no --log given".into()));
    }
    let timing = std::env::var_os("MULTIROTOR_RESIDUAL_TIMING").is_some();
    let started = std::time::Instant::now();
    let fit_logs = read(&args.logs)?;
    let heldout_logs = read(&args.heldout_logs)?;
    if timing {
        eprintln!(
            "residual phase read logs: {:.3} s",
            started.elapsed().as_secs_f64()
        );
    }
    let preset = Preset::load(&args.airframe)?;
    let airframe = preset.build()?.airframe;
    let commands_mapping = match &args.mapping {
        Some(path) if commands_mapping_path(path).is_file() => {
            Some(Mapping::from_file(&commands_mapping_path(path))?)
        }
        _ => None,
    };
    // Motor commands, read only for a log with a dead rotor-speed sensor.
    let commands = |paths: &[PathBuf],
                    logs: &[FlightLog]|
     -> Result<Vec<Option<MotorCommands>>, AnalysisError> {
        paths
            .iter()
            .zip(logs)
            .map(|(path, log)| {
                let dead = dead_rotor::find_dead_rotors(log, &airframe, &airborne(log));
                match (&mapping, &commands_mapping, dead.is_empty()) {
                    (Some(m), Some(c), false) => read_motor_commands(path, m, c, log),
                    _ => Ok(None),
                }
            })
            .collect()
    };
    let fit_commands = commands(&args.logs, &fit_logs)?;
    let heldout_commands = commands(&args.heldout_logs, &heldout_logs)?;
    let analysis = analyse_with_commands(
        &preset,
        &fit_logs,
        &fit_commands,
        &heldout_logs,
        &heldout_commands,
        &args.options,
    )?;
    let written = std::time::Instant::now();
    report::write(&analysis, &args.out, &args.logs, &args.heldout_logs)?;
    if timing {
        eprintln!(
            "residual phase write report: {:.3} s",
            written.elapsed().as_secs_f64()
        );
    }
    Ok(analysis)
}

/// The regression of the first selection step (declared model, every static candidate
/// column, floor-normalised, fitting rows): columns, target and column names. The benchmark
/// hands the same regression to PySINDy's STLSQ.
#[allow(clippy::type_complexity)]
pub fn first_step_regression(
    preset: &Preset,
    log: &FlightLog,
    options: &Options,
) -> Result<(Vec<Vec<f64>>, Vec<f64>, Vec<String>), AnalysisError> {
    let base = preset.build()?.airframe;
    let (fit_segments, _) = split_segments(std::slice::from_ref(log), &[], options.fit_fraction)?;
    let zero = [0.0; model::PARAMETER_COUNT];
    let declared = corrected_model(&base, &zero);
    let rate = 1.0 / fit_segments[0].dt_s;
    let decimation = ((rate / (2.0 * options.cutoff_hz)).floor() as usize).max(1);
    let (fit, _) = Prepared::new(fit_segments, options, decimation, &declared);
    let floor = noise_floor(&fit);
    let coefficients: Vec<(Effect, usize)> = options
        .candidates
        .iter()
        .filter(|e| !matches!(e, Effect::MotorLag | Effect::BatterySag))
        .flat_map(|e| e.coefficients_for(base.rotor_count()).map(move |i| (*e, i)))
        .collect();
    let cols = columns(&fit, &base, &zero, &coefficients, &floor, options.threads);
    // Columns the airframe cannot excite (the imbalance of rotors it does not have) are
    // exactly zero: left out, as the analysis leaves them out.
    let (cols, names): (Vec<Vec<f64>>, Vec<String>) = cols
        .into_iter()
        .zip(&coefficients)
        .filter(|(c, _)| c.iter().any(|v| *v != 0.0))
        .map(|(c, (e, i))| {
            let name = format!(
                "{}.{}",
                e.name(),
                e.coefficient_names()[i - e.range().start]
            );
            (c, name)
        })
        .unzip();
    Ok((cols, fit.residual(&declared, &floor), names))
}
