//! Signal processing of the residual analysis: the zero-phase filter applied to measurements,
//! predictions and regressors alike, differentiation, the noise floor and whiteness tests.

use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Second-order Butterworth low-pass, run forward then backward (zero phase, fourth order in
/// magnitude). Both passes start from the steady state of the first (last) sample, which keeps
/// the end transients short; the analysis still drops [`edge_samples`] at each end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZeroPhaseLowPass {
    b: [f64; 3],
    a: [f64; 3],
}

impl ZeroPhaseLowPass {
    pub fn new(cutoff_hz: f64, sample_rate_hz: f64) -> Self {
        // Bilinear transform with pre-warping.
        let k = (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
        let norm = 1.0 / (1.0 + std::f64::consts::SQRT_2 * k + k * k);
        let b0 = k * k * norm;
        ZeroPhaseLowPass {
            b: [b0, 2.0 * b0, b0],
            a: [
                1.0,
                2.0 * (k * k - 1.0) * norm,
                (1.0 - std::f64::consts::SQRT_2 * k + k * k) * norm,
            ],
        }
    }

    fn pass(&self, x: &mut [f64]) {
        let Some(&x0) = x.first() else { return };
        // Direct form II transposed, initial state = steady state for a constant input x0.
        let (b, a) = (self.b, self.a);
        let mut z1 = x0 - b[0] * x0;
        let mut z2 = b[2] * x0 - a[2] * x0;
        for v in x.iter_mut() {
            let input = *v;
            let output = b[0] * input + z1;
            z1 = b[1] * input - a[1] * output + z2;
            z2 = b[2] * input - a[2] * output;
            *v = output;
        }
    }

    /// Filters in place, forward then backward.
    pub fn apply(&self, x: &mut [f64]) {
        self.pass(x);
        x.reverse();
        self.pass(x);
        x.reverse();
    }

    /// [`ZeroPhaseLowPass::apply`] on several series of one length at once: the same
    /// arithmetic per series (bit for bit), interleaved so that the recursions of the
    /// channels overlap in the pipeline instead of waiting on one another, and without the
    /// reversals.
    pub fn apply_many<const K: usize>(&self, x: &mut [Vec<f64>; K]) {
        let n = x[0].len();
        if n == 0 || x.iter().any(|c| c.len() != n) {
            x.iter_mut().for_each(|c| self.apply(c));
            return;
        }
        // Sample-major copy: iterators over it carry no index checks, and the K recursions
        // of a sample sit side by side.
        let mut buffer: Vec<[f64; K]> = (0..n).map(|k| std::array::from_fn(|c| x[c][k])).collect();
        fn pass<'a, const K: usize>(
            b: [f64; 3],
            a: [f64; 3],
            samples: impl Iterator<Item = &'a mut [f64; K]>,
            first: [f64; K],
        ) {
            let mut z1: [f64; K] = std::array::from_fn(|c| first[c] - b[0] * first[c]);
            let mut z2: [f64; K] = std::array::from_fn(|c| b[2] * first[c] - a[2] * first[c]);
            for v in samples {
                for c in 0..K {
                    let input = v[c];
                    let output = b[0] * input + z1[c];
                    z1[c] = b[1] * input - a[1] * output + z2[c];
                    z2[c] = b[2] * input - a[2] * output;
                    v[c] = output;
                }
            }
        }
        let first = buffer[0];
        pass(self.b, self.a, buffer.iter_mut(), first);
        let last = buffer[n - 1];
        pass(self.b, self.a, buffer.iter_mut().rev(), last);
        for (k, v) in buffer.iter().enumerate() {
            for c in 0..K {
                x[c][k] = v[c];
            }
        }
    }

    /// [`ZeroPhaseLowPass::apply`] on every series, four (and the rest together) at a time
    /// through [`ZeroPhaseLowPass::apply_many`] (the same numbers, bit for bit).
    pub fn apply_all(&self, xs: &mut [Vec<f64>]) {
        let mut chunks = xs.chunks_exact_mut(4);
        for chunk in &mut chunks {
            let four: &mut [Vec<f64>; 4] = chunk.try_into().expect("chunks of four");
            self.apply_many(four);
        }
        let rest = chunks.into_remainder();
        match rest.len() {
            3 => self.apply_many::<3>(rest.try_into().expect("three")),
            2 => self.apply_many::<2>(rest.try_into().expect("two")),
            _ => rest.iter_mut().for_each(|x| self.apply(x)),
        }
    }

    /// L2 norm of the filter's impulse response (noise gain for white noise).
    pub fn noise_gain(&self, with_derivative_dt: Option<f64>) -> f64 {
        let n = 2001;
        let mut x = vec![0.0; n];
        x[n / 2] = 1.0;
        if let Some(dt) = with_derivative_dt {
            x = central_difference(&x, dt);
        }
        // Steady-state init would leak the zero ends; they are zero anyway.
        self.apply(&mut x);
        x.iter().map(|v| v * v).sum::<f64>().sqrt()
    }
}

/// Samples dropped at each end of a segment after filtering (about 3 time constants).
pub fn edge_samples(cutoff_hz: f64, sample_rate_hz: f64) -> usize {
    ((1.5 * sample_rate_hz / cutoff_hz).ceil() as usize).max(3)
}

/// Centred difference (one-sided at the ends).
pub fn central_difference(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    (0..n)
        .map(|k| {
            if k == 0 {
                (x[1] - x[0]) / dt
            } else if k == n - 1 {
                (x[n - 1] - x[n - 2]) / dt
            } else {
                (x[k + 1] - x[k - 1]) / (2.0 * dt)
            }
        })
        .collect()
}

/// Standard deviation of the white part of a series, from the MAD of its second differences
/// (a smooth signal contributes almost nothing to them at the log's rate): `var(d2) = 6 s^2`.
pub fn white_noise_std(x: &[f64]) -> f64 {
    if x.len() < 5 {
        return 0.0;
    }
    let mut d2: Vec<f64> = x
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .collect();
    1.4826 * crate::flight_log::median(&mut d2) / 6f64.sqrt()
}

/// Ljung-Box statistic over `lags` lags and its p-value (chi^2 with `lags` degrees of freedom).
pub fn ljung_box(x: &[f64], lags: usize) -> (f64, f64) {
    let n = x.len();
    if n <= lags + 2 {
        return (0.0, 1.0);
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let c0: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
    if c0 <= 0.0 {
        return (0.0, 1.0);
    }
    let mut q = 0.0;
    for lag in 1..=lags {
        let ck: f64 = (lag..n).map(|k| (x[k] - mean) * (x[k - lag] - mean)).sum();
        let rho = ck / c0;
        q += rho * rho / (n - lag) as f64;
    }
    q *= n as f64 * (n as f64 + 2.0);
    let p = ChiSquared::new(lags as f64)
        .map(|d| 1.0 - d.cdf(q))
        .unwrap_or(f64::NAN);
    (q, p)
}

/// Pearson correlation (0 when either series is constant).
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return 0.0;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let (da, db) = (a[k] - ma, b[k] - mb);
        sab += da * db;
        saa += da * da;
        sbb += db * db;
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apply_many_equals_apply() {
        let filter = ZeroPhaseLowPass::new(20.0, 500.0);
        let mut many: [Vec<f64>; 3] = std::array::from_fn(|c| {
            (0..777)
                .map(|k| ((k * (c + 3)) as f64 * 0.01).sin() + c as f64)
                .collect()
        });
        let single: Vec<Vec<f64>> = many
            .iter()
            .map(|x| {
                let mut x = x.clone();
                filter.apply(&mut x);
                x
            })
            .collect();
        filter.apply_many(&mut many);
        for c in 0..3 {
            assert_eq!(many[c], single[c]);
        }
    }

    /// Any number of series at once gives each series' own `apply`, to the bit.
    #[test]
    fn apply_all_equals_apply_for_every_count() {
        let filter = ZeroPhaseLowPass::new(20.0, 500.0);
        for count in 0..=9 {
            let series: Vec<Vec<f64>> = (0..count)
                .map(|c| {
                    (0..301)
                        .map(|k| ((k * (c + 2)) as f64 * 0.013).cos())
                        .collect()
                })
                .collect();
            let mut all = series.clone();
            filter.apply_all(&mut all);
            for (one, got) in series.iter().zip(&all) {
                let mut one = one.clone();
                filter.apply(&mut one);
                assert_eq!(&one, got, "{count} series");
            }
        }
    }

    #[test]
    fn low_pass_keeps_dc_and_removes_high_frequency() {
        let filter = ZeroPhaseLowPass::new(20.0, 500.0);
        let mut dc = vec![3.0; 500];
        filter.apply(&mut dc);
        assert!(dc.iter().all(|v| (v - 3.0).abs() < 1e-9));
        let mut fast: Vec<f64> = (0..1000).map(|k| (k as f64 * 2.0).sin()).collect();
        filter.apply(&mut fast);
        assert!(fast[200..800].iter().all(|v| v.abs() < 0.01));
        // Zero phase: a slow sine comes out in phase.
        let slow: Vec<f64> = (0..1000).map(|k| (k as f64 * 0.02).sin()).collect();
        let mut filtered = slow.clone();
        filter.apply(&mut filtered);
        for k in 200..800 {
            assert!((filtered[k] - slow[k]).abs() < 2e-3);
        }
    }

    #[test]
    fn noise_std_from_second_differences() {
        let x: Vec<f64> = (0..20000)
            .map(|k| (k as f64 * 0.01).sin() + 0.1 * multirotor::imu::standard_normal(1, 0, k))
            .collect();
        let s = white_noise_std(&x);
        assert!((s - 0.1).abs() < 0.005, "{s}");
    }

    #[test]
    fn ljung_box_tells_white_from_correlated() {
        let white: Vec<f64> = (0..2000)
            .map(|k| multirotor::imu::standard_normal(2, 0, k))
            .collect();
        let (_, p_white) = ljung_box(&white, 20);
        let mut walk = white.clone();
        for k in 1..walk.len() {
            walk[k] += 0.9 * walk[k - 1];
        }
        let (_, p_walk) = ljung_box(&walk, 20);
        assert!(p_white > 0.01 && p_walk < 1e-6, "{p_white} {p_walk}");
    }
}
