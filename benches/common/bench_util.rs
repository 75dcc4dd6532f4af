//! Timing helpers shared by the `harness = false` benchmarks (no timing assertions anywhere:
//! these print numbers, they do not pass or fail).
//!
//! The machine is noisy (2 cores, other jobs), so every comparison is made *inside one
//! process*: the two sides are sampled alternately (A B A B ...), each sample timing a batch
//! of calls, and the ratio is taken per pair of adjacent samples. The median of those ratios
//! is robust to a burst of noise that hits one pair; the spread printed is the interquartile
//! range (p25-p75) of the samples.

#![allow(dead_code)]

use std::hint::black_box;
use std::time::Instant;

/// Median and quartiles of a set of samples.
#[derive(Debug, Clone, Copy)]
pub struct Stats {
    pub median: f64,
    pub p25: f64,
    pub p75: f64,
    pub min: f64,
    pub max: f64,
    pub n: usize,
}

pub fn stats(samples: &[f64]) -> Stats {
    let mut s: Vec<f64> = samples.to_vec();
    s.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let x = p * (s.len() - 1) as f64;
        let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
        s[lo] + (s[hi] - s[lo]) * (x - lo as f64)
    };
    Stats {
        median: q(0.5),
        p25: q(0.25),
        p75: q(0.75),
        min: s[0],
        max: s[s.len() - 1],
        n: s.len(),
    }
}

/// Nanoseconds per call of `f`, one batch of `iters` calls.
pub fn time_batch(iters: u64, f: &mut impl FnMut()) -> f64 {
    let start = Instant::now();
    for _ in 0..iters {
        f();
    }
    start.elapsed().as_nanos() as f64 / iters as f64
}

/// Picks a batch size so that one batch takes about `target_ms`.
pub fn calibrate(target_ms: f64, f: &mut impl FnMut()) -> u64 {
    let mut iters = 1u64;
    loop {
        let ns = time_batch(iters, f) * iters as f64;
        if ns > 1e6 * target_ms / 4.0 || iters > 1 << 30 {
            let per = ns / iters as f64;
            return ((target_ms * 1e6 / per) as u64).max(1);
        }
        iters *= 4;
    }
}

/// Formats nanoseconds with a sensible unit.
pub fn ns(x: f64) -> String {
    if x < 1e3 {
        format!("{x:.1} ns")
    } else if x < 1e6 {
        format!("{:.2} us", x / 1e3)
    } else if x < 1e9 {
        format!("{:.2} ms", x / 1e6)
    } else {
        format!("{:.3} s", x / 1e9)
    }
}

/// One line: `name: median (p25-p75, n samples), calls/s`.
pub fn report(name: &str, s: &Stats) {
    println!(
        "{name:<48} {:>10}  [p25 {} .. p75 {}, n={}]  {:.3e} /s",
        ns(s.median),
        ns(s.p25),
        ns(s.p75),
        s.n,
        1e9 / s.median
    );
    // Machine-readable, for tools/bench.
    println!(
        "BENCH {name} median_ns={:.3} p25_ns={:.3} p75_ns={:.3}",
        s.median, s.p25, s.p75
    );
}

/// Ratio line: `a / b = median (p25-p75)`.
pub fn report_ratio(name: &str, ratios: &[f64]) {
    let s = stats(ratios);
    println!(
        "{name:<48} {:>10.3}x [p25 {:.3} .. p75 {:.3}]",
        s.median, s.p25, s.p75
    );
    println!(
        "RATIO {name} median={:.4} p25={:.4} p75={:.4}",
        s.median, s.p25, s.p75
    );
}

/// Samples several functions alternately (round robin), `samples` rounds of one batch each
/// (batches sized to about `batch_ms`). Returns ns/call per function, per round.
pub fn interleaved(samples: usize, batch_ms: f64, fs: &mut [&mut dyn FnMut()]) -> Vec<Vec<f64>> {
    let iters: Vec<u64> = fs
        .iter_mut()
        .map(|f| {
            let mut g = || f();
            // Warm up, then size the batch.
            time_batch(100, &mut g);
            calibrate(batch_ms, &mut g)
        })
        .collect();
    let mut out = vec![Vec::with_capacity(samples); fs.len()];
    for _ in 0..samples {
        for (k, f) in fs.iter_mut().enumerate() {
            let mut g = || f();
            out[k].push(time_batch(iters[k], &mut g));
        }
    }
    out
}

/// Per-round ratios `a[i] / b[i]`.
pub fn ratios(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x / y).collect()
}

/// Least-squares line `y = a + b x` and its coefficient of determination.
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss_res: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - intercept - slope * a).powi(2))
        .sum();
    let ss_tot: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    (intercept, slope, 1.0 - ss_res / ss_tot)
}

pub fn keep<T>(x: T) -> T {
    black_box(x)
}

/// The machine, for the results table.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cpu}, {cores} cores available")
}
