//! The sensor delay: the time by which the IMU channels (gyro, accelerometer) lag the
//! rotor-speed channels of a log.
//!
//! A gyro behind its own low-pass, or a logger that stamps the two sensor streams at
//! different instants, shifts the measured angular acceleration against the torque the
//! logged rotor speeds predict. Unremoved, the shift reads as a motor lag, an inertia error
//! or noise. It is estimated before any effect is fitted, on the fitting segments, from the
//! angular channels alone: the declared model's predicted angular acceleration is shifted by
//! `d` (linear interpolation of the filtered series) and the measured one regressed on it
//! with a gain and an offset per axis. Both series are first high-passed (a zero-phase
//! low-pass at [`HIGH_PASS_HZ`] subtracted): a slow moment the model lacks would otherwise
//! weigh on the fit, while a delay shows in the fast part. The estimate minimises the
//! pooled, noise-floor-weighted residual sum of squares `S(d)` over a bounded range; its
//! 95 % interval is the profile-likelihood one, `n_eff ln(S(d) / S(d*)) <= 3.84`, with
//! `n_eff` the rows over the residual's autocorrelation inflation.
//!
//! The delay is removed by moving the IMU channels earlier ([`advance_imu`], interpolated):
//! interpolating the rotor speeds instead would mix neighbouring speed samples, and the
//! instrumented fit needs the noise of alternate samples independent.

use super::signal::ZeroPhaseLowPass;
use super::Prepared;
use crate::flight_log::FlightLog;

/// Corner of the high-pass applied before the delay is estimated (Hz).
pub const HIGH_PASS_HZ: f64 = 2.0;

/// Upper corner of the band the delay is estimated in (Hz): low enough that the smoothing
/// a first-order lag adds to the rotor speeds' noise does not pay for itself in the fit.
pub const LOW_PASS_HZ: f64 = 8.0;

/// Chi-squared quantile (1 degree of freedom, 95 %).
const CHI2_1_95: f64 = 3.841_458_820_694_124;

/// The estimated delay of the IMU channels behind the rotor speeds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorDelay {
    /// Best estimate (s); positive: the IMU lags the rotor speeds.
    pub estimate_s: f64,
    /// 95 % interval (s).
    pub ci95_s: (f64, f64),
    /// Range searched (s).
    pub range_s: (f64, f64),
    /// The delay removed before the fit (s): the estimate when it is applied, else 0.
    pub applied_s: f64,
    /// Whether the estimate lies on a bound of the range (the true delay may lie beyond).
    pub at_bound: bool,
    /// RMS of the high-passed predicted roll and pitch acceleration over their noise floors
    /// (the larger of the two): how much the flight excites the band the delay shows in.
    pub excitation: f64,
    /// Whether the flight excites that band enough ([`MIN_EXCITATION`]) for the estimate to
    /// be applied; when not, nothing is applied: in a flight whose fast attitude motion is
    /// only the attitude loop answering the gyro's noise, that feedback, not the sensors'
    /// timing, decides the best shift.
    pub identifiable: bool,
    /// Whether no delay is rejected at the analysis's level alpha (the profile-likelihood
    /// ratio test; else nothing is applied).
    pub significant: bool,
    /// The first-order lag of the rotor speeds estimated with it (s; not applied).
    pub lag_s: f64,
}

/// Smallest [`SensorDelay::excitation`] at which the delay is applied. Gentle flights, whose
/// fast attitude motion is the stiff attitude loop answering the gyro's noise, reach 1.5-4
/// (and there the feedback moves the best shift by several milliseconds); flights with
/// attitude excitation reach 8-21, the Crazyflie figure-8 flights about 17.
pub const MIN_EXCITATION: f64 = 6.0;

/// Least-squares RSS of each of the last `targets` columns of `m` on its other columns (which
/// hold a constant column), by the normal equations of the one design they share, all cross
/// products from one blocked matrix product; and, when `keep_residual`, the residuals, one
/// after the other (else empty).
fn rss_on(m: &nalgebra::DMatrix<f64>, targets: usize, keep_residual: bool) -> (f64, Vec<f64>) {
    let (n, total) = m.shape();
    let p = total - targets;
    let products = super::select::transpose_product(m);
    if !keep_residual {
        return (rss_of_products(&products, p), Vec::new());
    }
    let gram = products.view((0, 0), (p, p)).into_owned();
    let Some(cholesky) = gram.cholesky() else {
        return (f64::INFINITY, Vec::new());
    };
    let mut rss = 0.0;
    let mut residual = Vec::with_capacity(targets * n);
    for t in p..total {
        let xty = products.view((0, t), (p, 1)).into_owned();
        let theta = cholesky.solve(&xty);
        let r = m.column(t) - m.columns(0, p) * &theta;
        rss += r.norm_squared();
        residual.extend(r.iter());
    }
    (rss, residual)
}

/// The summed RSS of [`rss_on`] from the cross products `[X Y]^T [X Y]` of the design `X` (the
/// first `p` columns) and the targets `Y` (the rest): `y^T y - b^T G^-1 b` per target.
fn rss_of_products(products: &nalgebra::DMatrix<f64>, p: usize) -> f64 {
    let total = products.ncols();
    let gram = products.view((0, 0), (p, p)).into_owned();
    let Some(cholesky) = gram.cholesky() else {
        return f64::INFINITY;
    };
    (p..total)
        .map(|t| {
            let xty = products.view((0, t), (p, 1)).into_owned();
            let theta = cholesky.solve(&xty);
            (products[(t, t)] - theta.dot(&xty)).max(0.0)
        })
        .sum()
}

/// The columns of the delay regression that no shift moves, at every row (the body rates and
/// velocity, the constant, the two measured channels: `[F 1 Y]`), and their cross products:
/// the shifts share them.
struct Unshifted {
    block: nalgebra::DMatrix<f64>,
    products: nalgebra::DMatrix<f64>,
}

impl Unshifted {
    fn new(series: &[Series], rows: &[Vec<usize>], floor: &[f64; 2]) -> Unshifted {
        let n: usize = rows.iter().map(|r| r.len()).sum();
        let fixed = series.first().map_or(0, |s| s.fixed.len());
        let mut block = nalgebra::DMatrix::from_element(n, fixed + 3, 1.0);
        for (column, out) in block.as_mut_slice().chunks_exact_mut(n.max(1)).enumerate() {
            if column == fixed {
                continue; // the constant
            }
            let values = series.iter().zip(rows).flat_map(|(s, rows)| {
                rows.iter().map(move |&k| {
                    if column < fixed {
                        s.fixed[column][k]
                    } else {
                        let c = column - fixed - 1;
                        s.measured[c][k] / floor[c]
                    }
                })
            });
            for (o, v) in out.iter_mut().zip(values) {
                *o = v;
            }
        }
        let products = super::select::transpose_product(&block);
        Unshifted { block, products }
    }
}

/// The chi-squared quantile with one degree of freedom at `1 - alpha`.
fn chi2_1(alpha: f64) -> f64 {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    ChiSquared::new(1.0)
        .map(|d| d.inverse_cdf(1.0 - alpha))
        .unwrap_or(CHI2_1_95)
}

/// Per segment, the regressors that do not depend on the lag (body rates and velocity) and
/// the measured roll and pitch acceleration, through one band.
type Unlagged = (Vec<Vec<f64>>, [Vec<f64>; 2]);

/// What the delay regression of one axis sees, per segment: the high-passed series at full
/// rate.
struct Series<'a> {
    /// Measured roll and pitch acceleration.
    measured: &'a [Vec<f64>; 2],
    /// The regressors that are not shifted: body rates and body velocity.
    fixed: &'a [Vec<f64>],
    /// Every rotor's squared speed (the shifted regressors), for the lag tried.
    squares: Vec<Vec<f64>>,
}

/// `S(d)` of the module doc at the shift `shift` (samples, fractional): the pooled weighted
/// RSS of the roll and pitch channels and, when `keep_residual`, the residual at the rows
/// (channel-major). Each axis is regressed on every rotor's high-passed squared speed,
/// shifted, on the body rates and velocity, and a constant: free gains per rotor absorb what
/// the declared model gets wrong in the rotors' moments (an inertia error, a centre-of-mass
/// offset, an imbalance), the rates and velocities absorb the moments that grow with them
/// (inflow damping, rotor drag, flapping); none of them can make up for a shift in time.
fn profile(
    series: &[Series],
    rows: &[Vec<usize>],
    floor: &[f64; 2],
    shift: f64,
    keep_residual: bool,
    unshifted: Option<&Unshifted>,
) -> (f64, Vec<f64>) {
    let whole = shift.floor();
    let frac = shift - whole;
    let whole = whole as i64;
    let columns = series
        .first()
        .map_or(0, |s| s.squares.len() + s.fixed.len());
    // The rows whose shifted sample and its predecessor lie inside the segment, as
    // (segment, row, shifted index).
    let mut used: Vec<(usize, usize, usize)> = Vec::new();
    for (i, (s, rows)) in series.iter().zip(rows).enumerate() {
        let n = s.measured[0].len() as i64;
        for &k in rows {
            let j = k as i64 - whole;
            if j - 1 < 0 || j >= n {
                continue;
            }
            used.push((i, k, j as usize));
        }
    }
    let n = used.len();
    if n < 3 * (columns + 1) {
        return (f64::INFINITY, Vec::new());
    }
    let squares = series.first().map_or(0, |s| s.squares.len());
    if let Some(u) = unshifted.filter(|u| u.block.nrows() == n && !keep_residual) {
        // Every row in use: only the shifted columns' cross products are new.
        let mut shifted = nalgebra::DMatrix::zeros(n, squares);
        for (column, out) in shifted.as_mut_slice().chunks_exact_mut(n).enumerate() {
            for (o, &(i, _, j)) in out.iter_mut().zip(&used) {
                let w = &series[i].squares[column];
                let (a, b) = (w[j], w[j - 1]);
                *o = a + frac * (b - a);
            }
        }
        let own = shifted.tr_mul(&shifted);
        let cross = shifted.tr_mul(&u.block);
        let total = squares + u.block.ncols();
        let products =
            nalgebra::DMatrix::from_fn(total, total, |a, b| match (a < squares, b < squares) {
                (true, true) => own[(a, b)],
                (true, false) => cross[(a, b - squares)],
                (false, true) => cross[(b, a - squares)],
                (false, false) => u.products[(a - squares, b - squares)],
            });
        return (rss_of_products(&products, columns + 1), Vec::new());
    }
    // Filled column by column in place (the matrix is column-major): the regressors, the
    // constant, then the two measured channels.
    let mut design = nalgebra::DMatrix::from_element(n, columns + 3, 1.0);
    for (column, out) in design.as_mut_slice().chunks_exact_mut(n).enumerate() {
        if column == columns {
            continue; // the constant
        }
        for (o, &(i, k, j)) in out.iter_mut().zip(&used) {
            let s = &series[i];
            *o = if column < squares {
                let w = &s.squares[column];
                let (a, b) = (w[j], w[j - 1]);
                a + frac * (b - a)
            } else if column < columns {
                s.fixed[column - squares][k]
            } else {
                let c = column - columns - 1;
                s.measured[c][k] / floor[c]
            };
        }
    }
    rss_on(&design, 2, keep_residual)
}

/// `x` minus its zero-phase low-pass through `low`.
fn high_pass(mut x: Vec<f64>, low: &ZeroPhaseLowPass) -> Vec<f64> {
    let mut slow = x.clone();
    low.apply(&mut slow);
    x.iter_mut().zip(&slow).for_each(|(a, b)| *a -= b);
    x
}

/// Estimates the delay on `fit` over `range_s`, jointly with a first-order lag of the rotor
/// speeds (one of `lag_grid_s`, or none): a motor lag also delays the torque, and a delay
/// estimated without it would take the lag's place. The lag found is not applied (the
/// motor-lag candidate fits it); the delay is.
pub(super) fn estimate(
    fit: &Prepared,
    floor: &[f64; 6],
    range_s: (f64, f64),
    lag_grid_s: &[f64],
    alpha: f64,
    threads: usize,
) -> SensorDelay {
    let dt = fit.segments.first().map_or(0.002, |s| s.dt_s);
    let low = ZeroPhaseLowPass::new(HIGH_PASS_HZ, 1.0 / dt);
    let floor2 = [floor[3], floor[4]];
    let band = ZeroPhaseLowPass::new(LOW_PASS_HZ, 1.0 / dt);
    // `narrow`: the band up to LOW_PASS_HZ (to choose the lag), else up to the analysis's
    // cut-off (to place the delay).
    let filtered = |mut x: Vec<f64>, narrow: bool| {
        if narrow {
            band.apply(&mut x);
        } else {
            fit.filter.apply(&mut x);
        }
        high_pass(x, &low)
    };
    // `filtered` on several series at once (the same numbers).
    let filtered_all = |mut xs: Vec<Vec<f64>>, narrow: bool| -> Vec<Vec<f64>> {
        if narrow {
            band.apply_all(&mut xs);
        } else {
            fit.filter.apply_all(&mut xs);
        }
        let mut slow = xs.clone();
        low.apply_all(&mut slow);
        for (x, s) in xs.iter_mut().zip(&slow) {
            x.iter_mut().zip(s).for_each(|(a, b)| *a -= b);
        }
        xs
    };
    // The regressors that do not depend on the lag and the measurements, per band.
    let unlagged = |narrow: bool| -> Vec<Unlagged> {
        fit.segments
            .iter()
            .zip(&fit.measured)
            .map(|(segment, measured)| {
                let mut fixed: Vec<Vec<f64>> = segment
                    .gyro_raw
                    .iter()
                    .map(|g| filtered(g.clone(), narrow))
                    .collect();
                for axis in 0..3 {
                    fixed.push(filtered(
                        segment
                            .states
                            .iter()
                            .map(|s| s.velocity_body_m_s[axis])
                            .collect(),
                        narrow,
                    ));
                }
                let mut measured = [measured[3].clone(), measured[4].clone()];
                if narrow {
                    for m in &mut measured {
                        band.apply(m);
                    }
                }
                let [m0, m1] = measured;
                (fixed, [high_pass(m0, &low), high_pass(m1, &low)])
            })
            .collect()
    };
    let (narrow_parts, full_parts) = (unlagged(true), unlagged(false));
    let series_for = |tau: f64, narrow: bool| -> Vec<Series> {
        let parts = if narrow { &narrow_parts } else { &full_parts };
        let a = if tau > 0.0 { (-dt / tau).exp() } else { 0.0 };
        fit.segments
            .iter()
            .zip(parts)
            .map(|(segment, (fixed, measured))| {
                let rotors = segment.speeds.first().map_or(0, |w| w.len());
                let squares = filtered_all(
                    (0..rotors)
                        .map(|r| {
                            let mut state = segment.speeds.first().map_or(0.0, |w| w[r]);
                            segment
                                .speeds
                                .iter()
                                .map(|w| {
                                    state = a * state + (1.0 - a) * w[r];
                                    state * state
                                })
                                .collect()
                        })
                        .collect(),
                    narrow,
                );
                Series {
                    measured,
                    fixed,
                    squares,
                }
            })
            .collect()
    };
    let (lo, hi) = (range_s.0 / dt, range_s.1 / dt);
    let whole: Vec<f64> = (lo.ceil() as i64..=hi.floor() as i64)
        .map(|s| s as f64)
        .collect();
    // The lag: the one whose best whole-sample shift fits best, on the grid and then
    // between the grid's neighbours of the best (a lag between grid points would otherwise
    // leave its rest to the delay).
    let unshifted_for = |narrow: bool| {
        let parts = if narrow { &narrow_parts } else { &full_parts };
        let series: Vec<Series> = parts
            .iter()
            .map(|(fixed, measured)| Series {
                measured,
                fixed,
                squares: Vec::new(),
            })
            .collect();
        Unshifted::new(&series, &fit.rows, &floor2)
    };
    let (unshifted_narrow, unshifted_full) = (unshifted_for(true), unshifted_for(false));
    let fit_of = |tau: f64| -> (f64, Vec<Series>) {
        let series = series_for(tau, true);
        let min = whole
            .iter()
            .map(|&s| {
                profile(
                    &series,
                    &fit.rows,
                    &floor2,
                    s,
                    false,
                    Some(&unshifted_narrow),
                )
                .0
            })
            .fold(f64::INFINITY, f64::min);
        (min, series)
    };
    let mut grid: Vec<f64> = std::iter::once(0.0)
        .chain(lag_grid_s.iter().copied())
        .collect();
    grid.sort_by(f64::total_cmp);
    let mut best_lag = (f64::INFINITY, 0.0);
    let mut best_index = 0;
    // Coarse to fine: every other grid point, then the neighbours of the best (the same
    // choice as the whole grid when the fit is unimodal along it).
    let coarse: Vec<usize> = (0..grid.len()).step_by(2).collect();
    let mut fits: Vec<(usize, f64)> =
        super::parallel_map(&coarse, threads, |&i| (i, fit_of(grid[i]).0));
    let best_coarse = fits
        .iter()
        .fold(
            (0, f64::INFINITY),
            |b, &(i, v)| if v < b.1 { (i, v) } else { b },
        )
        .0;
    let fine: Vec<usize> = [best_coarse.wrapping_sub(1), best_coarse + 1]
        .into_iter()
        .filter(|i| *i < grid.len())
        .collect();
    fits.extend(super::parallel_map(&fine, threads, |&i| {
        (i, fit_of(grid[i]).0)
    }));
    fits.sort_by_key(|&(i, _)| i);
    for &(i, min) in &fits {
        if min < best_lag.0 {
            best_lag = (min, grid[i]);
            best_index = i;
        }
    }
    let neighbours = [
        grid[best_index.saturating_sub(1)],
        grid[(best_index + 1).min(grid.len() - 1)],
    ];
    let centre = best_lag.1;
    let between: Vec<f64> = neighbours
        .iter()
        .flat_map(|side| [0.25, 0.5, 0.75].map(|u| centre + u * (side - centre)))
        .filter(|tau| *tau != centre)
        .collect();
    let between_fits = super::parallel_map(&between, threads, |&tau| fit_of(tau).0);
    for (&tau, &min) in between.iter().zip(&between_fits) {
        if min < best_lag.0 {
            best_lag = (min, tau);
        }
    }
    // A lag shorter than one sample is not resolved (the motor-lag candidate refuses one
    // too): it is what a step of the speeds between two samples looks like, the plant
    // ramping through it, and taken as a lag it would take a share of the delay.
    if best_lag.1 < dt {
        best_lag.1 = 0.0;
    }
    let series = series_for(best_lag.1, false);
    // Quarter-sample shifts over the range at that lag.
    let steps = ((hi - lo) * 4.0).ceil().max(1.0) as usize;
    let shifts: Vec<f64> = (0..=steps)
        .map(|i| lo + (hi - lo) * i as f64 / steps as f64)
        .collect();
    let values: Vec<f64> = super::parallel_map(&shifts, threads, |&s| {
        profile(&series, &fit.rows, &floor2, s, false, Some(&unshifted_full)).0
    });
    let best = (0..values.len())
        .min_by(|&a, &b| values[a].total_cmp(&values[b]))
        .unwrap_or(0);
    // Parabolic refinement between the neighbours of the best grid point.
    let mut at = shifts[best];
    if best > 0 && best + 1 < values.len() {
        let (a, b, c) = (values[best - 1], values[best], values[best + 1]);
        let curvature = a - 2.0 * b + c;
        if curvature > 0.0 {
            let step = shifts[1] - shifts[0];
            at += (0.5 * (a - c) / curvature).clamp(-0.5, 0.5) * step;
        }
    }
    let (s_min, residual) = profile(&series, &fit.rows, &floor2, at, true, None);
    let s_min = s_min.min(values[best]);
    let inflation = super::autocorrelation_inflation(&nalgebra::DVector::from_vec(residual), 2);
    let n_eff = fit.row_count() as f64 * 2.0 / inflation;
    let inside = |v: f64| n_eff * (v / s_min).ln() <= CHI2_1_95;
    // The interval: the contiguous run of grid shifts around the best one inside the
    // threshold, widened to the crossing by linear interpolation.
    let crossing = |from: usize, to: usize| -> f64 {
        let target = s_min * (CHI2_1_95 / n_eff).exp();
        let (v0, v1) = (values[from], values[to]);
        let u = if v1 != v0 {
            ((target - v0) / (v1 - v0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        shifts[from] + u * (shifts[to] - shifts[from])
    };
    let mut left = best;
    while left > 0 && inside(values[left - 1]) {
        left -= 1;
    }
    let lower = if left > 0 {
        crossing(left, left - 1)
    } else {
        shifts[0]
    };
    let mut right = best;
    while right + 1 < values.len() && inside(values[right + 1]) {
        right += 1;
    }
    let upper = if right + 1 < values.len() {
        crossing(right, right + 1)
    } else {
        shifts[values.len() - 1]
    };
    let lower = lower.min(at);
    let upper = upper.max(at);
    // How much the flight excites the band: the declared model's high-passed roll and pitch
    // prediction against the noise floor.
    let excitation = (0..2)
        .map(|c| {
            let (mut sum, mut count) = (0.0, 0.0_f64);
            for (p, rows) in fit.declared_filtered.iter().zip(&fit.rows) {
                let p = high_pass(p[3 + c].clone(), &low);
                for &k in rows {
                    sum += p[k] * p[k];
                    count += 1.0;
                }
            }
            (sum / count.max(1.0)).sqrt() / floor2[c]
        })
        .fold(0.0, f64::max);
    let identifiable = excitation >= MIN_EXCITATION;
    // Applied only when the flight excites the band and the interval excludes no delay: a
    // shift the data do not demand would take a share of whatever else moves the fast
    // moments (a motor lag above all, with which a delay is nearly collinear).
    // Tested at the analysis's level (the profile-likelihood ratio of no delay), as every
    // effect is: a 5 % test would shift one flight in twenty that has no delay.
    let significant = if (lo..=hi).contains(&0.0) {
        let s_zero = profile(
            &series,
            &fit.rows,
            &floor2,
            0.0,
            false,
            Some(&unshifted_full),
        )
        .0;
        n_eff * (s_zero / s_min).ln() > chi2_1(alpha)
    } else {
        lower > 0.0 || upper < 0.0
    };
    // With a motor lag in the data as well, the two trade against each other (the delay
    // at the best lag moves by milliseconds with the lag's grid): then the delay is reported
    // and left unapplied, and the motor-lag candidate takes what the data show.
    let separated = best_lag.1 == 0.0;
    let applied = if identifiable && significant && separated {
        at * dt
    } else {
        0.0
    };
    SensorDelay {
        estimate_s: at * dt,
        ci95_s: (lower * dt, upper * dt),
        range_s,
        applied_s: applied,
        at_bound: best == 0 || best + 1 == values.len(),
        excitation,
        identifiable,
        significant,
        lag_s: best_lag.1,
    }
}

/// The log with its IMU channels (gyro, accelerometer) moved earlier by `delay_s`: sample
/// `k` of the result carries the gyro and accelerometer of the input at `t_k + delay_s`
/// (linear interpolation between samples), so that they meet the rotor speeds of `t_k`;
/// the samples at the end without a reading that late are dropped. The rotor speeds are left
/// as logged, so the noise of their alternate samples stays independent for the
/// instrumented fit.
pub fn advance_imu(log: &FlightLog, delay_s: f64) -> FlightLog {
    let n = log.len();
    if delay_s == 0.0 || n < 2 {
        return log.clone();
    }
    let dt = log.sample_interval_s();
    let shift = delay_s / dt;
    let whole = shift.floor() as i64;
    let frac = shift - shift.floor();
    // Samples k whose partner k + shift lies inside the log.
    let first = (-whole).max(0) as usize;
    let last = (n as i64 - whole - (frac > 0.0) as i64).min(n as i64);
    if last <= first as i64 {
        return log.clone();
    }
    let keep = first..last as usize;
    let mut out = log.slice(keep.clone());
    let at = |x: &[[f64; 3]], k: usize| -> [f64; 3] {
        let j = (k as i64 + whole) as usize;
        let (a, b) = (x[j], x[(j + 1).min(n - 1)]);
        std::array::from_fn(|c| a[c] + frac * (b[c] - a[c]))
    };
    out.gyro_rad_s = keep.clone().map(|k| at(&log.gyro_rad_s, k)).collect();
    out.accel_m_s2 = keep.map(|k| at(&log.accel_m_s2, k)).collect();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shared unshifted cross products give the RSS the full design gives, at whole and
    /// fractional shifts; a shift that drops rows takes the full design.
    #[test]
    fn shared_unshifted_products_give_the_full_rss() {
        let n = 400;
        let wave = |f: f64, k: usize| (k as f64 * f).sin() + 0.3 * (k as f64 * 2.7 * f).cos();
        let fixed: Vec<Vec<f64>> = (0..6)
            .map(|c| (0..n).map(|k| wave(0.05 + 0.01 * c as f64, k)).collect())
            .collect();
        let squares: Vec<Vec<f64>> = (0..4)
            .map(|r| (0..n).map(|k| wave(0.031 * (r + 1) as f64, k)).collect())
            .collect();
        let measured = [0, 1].map(|c| {
            (0..n)
                .map(|k| {
                    0.5 * squares[c][k.saturating_sub(3)] + 0.2 * fixed[c][k] + 0.01 * wave(1.3, k)
                })
                .collect::<Vec<f64>>()
        });
        let series = [Series {
            measured: &measured,
            fixed: &fixed,
            squares,
        }];
        let floor = [0.7, 1.1];
        let rows = vec![(20..n - 20).step_by(3).collect::<Vec<usize>>()];
        let no_squares = [Series {
            measured: &measured,
            fixed: &fixed,
            squares: Vec::new(),
        }];
        let shared = Unshifted::new(&no_squares, &rows, &floor);
        for shift in [0.0, 1.0, 2.25, 3.0, 7.5, 30.0] {
            let full = profile(&series, &rows, &floor, shift, false, None).0;
            let fast = profile(&series, &rows, &floor, shift, false, Some(&shared)).0;
            assert!(
                (full - fast).abs() <= 1e-9 * full,
                "shift {shift}: {full} vs {fast}"
            );
            let (kept, residual) = profile(&series, &rows, &floor, shift, true, None);
            let used = rows[0]
                .iter()
                .filter(|&&k| k as f64 - shift.floor() >= 1.0)
                .count();
            assert!((kept - full).abs() <= 1e-9 * full && residual.len() == 2 * used);
        }
    }

    /// A gyro reading `t` (a ramp) advanced by 1.5 samples reads `t + 1.5 dt` at every kept
    /// sample (linear interpolation is exact on a ramp), the rotor speeds are untouched and
    /// the two samples at the end without a reading that late are dropped.
    #[test]
    fn advance_imu_moves_only_the_imu_channels() {
        let dt = 0.002;
        let n = 10;
        let log = FlightLog {
            source: "ramp".into(),
            metadata: Default::default(),
            time_s: (0..n).map(|k| k as f64 * dt).collect(),
            position_m: None,
            attitude: vec![[1.0, 0.0, 0.0, 0.0]; n],
            velocity_world_m_s: vec![[0.0; 3]; n],
            gyro_rad_s: (0..n).map(|k| [k as f64 * dt, 0.0, 0.0]).collect(),
            accel_m_s2: (0..n).map(|k| [0.0, 0.0, k as f64]).collect(),
            rotor_speeds_rad_s: (0..n).map(|k| vec![k as f64; 4]).collect(),
            vbat_v: None,
            rotor_outliers: 0,
        };
        let out = advance_imu(&log, 1.5 * dt);
        assert_eq!(out.len(), n - 2);
        for k in 0..out.len() {
            assert!((out.gyro_rad_s[k][0] - (k as f64 + 1.5) * dt).abs() < 1e-12);
            assert!((out.accel_m_s2[k][2] - (k as f64 + 1.5)).abs() < 1e-12);
            assert_eq!(out.rotor_speeds_rad_s[k][0], k as f64);
        }
    }
}
