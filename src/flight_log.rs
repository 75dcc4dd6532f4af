//! Flight logs for the residual analysis: the canonical CSV of
//! `docs/flight-log-format.md` and foreign logs through a mapping file.
//!
//! Canonical columns (SI; world z up, body x forward / y left / z up; quaternion body to
//! world, scalar first): `t`, `x y z` (optional), `qw qx qy qz`, `vx vy vz` (world),
//! `p q r` (body rate), `ax ay az` (body specific force), `omega_1..omega_N` (rad/s),
//! `vbat` (optional). Lines starting with `#` before the header are `# key = value` metadata.
//!
//! A mapping (TOML) names, for every canonical column, the source column and an affine
//! conversion `canonical = scale * source + offset`; a negative scale flips a sign, the
//! quaternion order and the rotor order follow from which source column each canonical
//! column takes:
//!
//! ```toml
//! [columns]
//! t = { source = "timestamp", scale = 0.001 }
//! qw = { source = "stateEstimate.qw" }
//! omega_1 = { source = "rpm.m1", scale = 0.10471975511965977 }
//! ```
//!
//! Bad input is refused with the file, line and column ([`LogError`]); outlier rotor
//! samples (one rotor far from its own neighbours in time for a few samples) are counted
//! and replaced by the local median, not refused.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// Fewest samples a log must have to be analysed.
pub const MIN_SAMPLES: usize = 100;

/// A log that cannot be read: where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct LogError {
    pub file: String,
    /// 1-based line of the file (0 when the problem is not tied to one line).
    pub line: usize,
    /// The column concerned (source column name), empty when none.
    pub column: String,
    pub message: String,
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
        }
        if !self.column.is_empty() {
            write!(f, ": column '{}'", self.column)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for LogError {}

/// One canonical column taken from a source column.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnMap {
    pub source: String,
    #[serde(default = "one")]
    pub scale: f64,
    #[serde(default)]
    pub offset: f64,
}

fn one() -> f64 {
    1.0
}

/// A mapping file: canonical column name -> source column and conversion.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mapping {
    #[serde(default)]
    pub description: String,
    pub columns: BTreeMap<String, ColumnMap>,
}

impl Mapping {
    pub fn from_file(path: &Path) -> Result<Mapping, LogError> {
        let text = std::fs::read_to_string(path).map_err(|e| LogError {
            file: path.display().to_string(),
            line: 0,
            column: String::new(),
            message: format!("cannot read the mapping: {e}"),
        })?;
        let mapping: Mapping = toml::from_str(&text).map_err(|e| LogError {
            file: path.display().to_string(),
            line: e
                .span()
                .map(|s| text[..s.start].matches('\n').count() + 1)
                .unwrap_or(0),
            column: String::new(),
            message: format!("bad mapping: {}", e.message()),
        })?;
        for (name, column) in &mapping.columns {
            if !canonical_name_known(name) {
                return Err(LogError {
                    file: path.display().to_string(),
                    line: 0,
                    column: name.clone(),
                    message: "not a canonical column name (docs/flight-log-format.md)".into(),
                });
            }
            if !column.scale.is_finite() || !column.offset.is_finite() || column.scale == 0.0 {
                return Err(LogError {
                    file: path.display().to_string(),
                    line: 0,
                    column: name.clone(),
                    message: "scale must be finite and non-zero, offset finite".into(),
                });
            }
        }
        Ok(mapping)
    }
}

fn canonical_name_known(name: &str) -> bool {
    const FIXED: [&str; 20] = [
        "t", "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "p", "q", "r", "ax", "ay",
        "az", "vbat", "current", "time",
    ];
    FIXED.contains(&name)
        || ["omega_", "voltage_"].iter().any(|prefix| {
            name.strip_prefix(prefix)
                .is_some_and(|n| n.parse::<usize>().is_ok_and(|n| n >= 1))
        })
}

/// A flight log in canonical units, one entry per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightLog {
    /// The file it was read from (for reports and messages).
    pub source: String,
    pub metadata: BTreeMap<String, String>,
    pub time_s: Vec<f64>,
    /// Position, world (m); `None` when the log has no `x y z`.
    pub position_m: Option<Vec<[f64; 3]>>,
    /// Attitude quaternion, body to world, `[w, x, y, z]` (normalised on read).
    pub attitude: Vec<[f64; 4]>,
    /// Velocity, world frame (m/s).
    pub velocity_world_m_s: Vec<[f64; 3]>,
    /// Body angular rate (rad/s).
    pub gyro_rad_s: Vec<[f64; 3]>,
    /// Body specific force (m/s^2).
    pub accel_m_s2: Vec<[f64; 3]>,
    /// Rotor speeds in the airframe's rotor order (rad/s), `rotor_speeds[k][i]`.
    pub rotor_speeds_rad_s: Vec<Vec<f64>>,
    /// Battery voltage (V) where logged.
    pub vbat_v: Option<Vec<f64>>,
    /// Rotor samples found to be outliers and replaced by the local median.
    pub rotor_outliers: usize,
}

impl FlightLog {
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    pub fn rotor_count(&self) -> usize {
        self.rotor_speeds_rad_s.first().map_or(0, |w| w.len())
    }

    /// Median sample interval (s).
    pub fn sample_interval_s(&self) -> f64 {
        let mut dt: Vec<f64> = self.time_s.windows(2).map(|w| w[1] - w[0]).collect();
        median(&mut dt)
    }

    /// Reads a canonical log, or a foreign one through `mapping`.
    pub fn read(path: &Path, mapping: Option<&Mapping>) -> Result<FlightLog, LogError> {
        let text = std::fs::read_to_string(path).map_err(|e| LogError {
            file: path.display().to_string(),
            line: 0,
            column: String::new(),
            message: format!("cannot read the log: {e}"),
        })?;
        FlightLog::parse(&text, &path.display().to_string(), mapping)
    }

    /// Parses log text; `origin` names the file in messages.
    pub fn parse(
        text: &str,
        origin: &str,
        mapping: Option<&Mapping>,
    ) -> Result<FlightLog, LogError> {
        let error = |line: usize, column: &str, message: String| LogError {
            file: origin.to_string(),
            line,
            column: column.to_string(),
            message,
        };
        let mut metadata = BTreeMap::new();
        let mut lines = text.lines().enumerate();
        let mut header: Option<(usize, Vec<String>)> = None;
        for (index, line) in lines.by_ref() {
            let trimmed = line.trim();
            if trimmed.is_empty() {
                continue;
            }
            if let Some(meta) = trimmed.strip_prefix('#') {
                if let Some((key, value)) = meta.split_once('=') {
                    metadata.insert(key.trim().to_string(), value.trim().to_string());
                }
                continue;
            }
            header = Some((
                index + 1,
                trimmed.split(',').map(|c| c.trim().to_string()).collect(),
            ));
            break;
        }
        let (header_line, header) =
            header.ok_or_else(|| error(0, "", "no header row (the file is empty)".into()))?;
        // Canonical name -> (source column index, scale, offset, source name).
        let mut columns: BTreeMap<String, (usize, f64, f64, String)> = BTreeMap::new();
        let find = |name: &str| header.iter().position(|h| h == name);
        match mapping {
            Some(mapping) => {
                for (canonical, map) in &mapping.columns {
                    let index = find(&map.source).ok_or_else(|| {
                        error(
                            header_line,
                            &map.source,
                            format!("missing column (the mapping takes '{canonical}' from it)"),
                        )
                    })?;
                    columns.insert(
                        canonical.clone(),
                        (index, map.scale, map.offset, map.source.clone()),
                    );
                }
            }
            None => {
                for (index, name) in header.iter().enumerate() {
                    if canonical_name_known(name) {
                        columns.insert(name.clone(), (index, 1.0, 0.0, name.clone()));
                    }
                }
            }
        }
        let required = [
            "t", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "p", "q", "r", "ax", "ay", "az",
        ];
        for name in required {
            if !columns.contains_key(name) {
                let source = mapping
                    .and_then(|m| m.columns.get(name))
                    .map_or(name.to_string(), |c| c.source.clone());
                return Err(error(
                    header_line,
                    &source,
                    format!("missing required column '{name}'"),
                ));
            }
        }
        let mut rotor_count = 0;
        while columns.contains_key(&format!("omega_{}", rotor_count + 1)) {
            rotor_count += 1;
        }
        if rotor_count == 0 {
            return Err(error(
                header_line,
                "omega_1",
                "missing required column: rotor speeds omega_1..omega_N (rad/s)".into(),
            ));
        }
        let has_position = ["x", "y", "z"].iter().all(|c| columns.contains_key(*c));
        let has_vbat = columns.contains_key("vbat");

        let wanted: Vec<(&str, &(usize, f64, f64, String))> =
            columns.iter().map(|(k, v)| (k.as_str(), v)).collect();
        let slot = |name: &str| wanted.iter().position(|(k, _)| *k == name).unwrap();
        let time_slot = slot("t");
        let mut rows: Vec<Vec<f64>> = Vec::new();
        let mut cells: Vec<&str> = Vec::new();
        for (index, line) in lines {
            let line_number = index + 1;
            let trimmed = line.trim();
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            cells.clear();
            cells.extend(trimmed.split(','));
            let mut row = Vec::with_capacity(wanted.len());
            for (_, (column, scale, offset, source)) in &wanted {
                let cell = cells.get(*column).map(|c| c.trim()).ok_or_else(|| {
                    error(
                        line_number,
                        source,
                        format!("row has {} cells, the header {}", cells.len(), header.len()),
                    )
                })?;
                let value: f64 = cell
                    .parse()
                    .map_err(|_| error(line_number, source, format!("not a number: '{cell}'")))?;
                if !value.is_finite() {
                    return Err(error(
                        line_number,
                        source,
                        format!("value is not finite: '{cell}'"),
                    ));
                }
                row.push(scale * value + offset);
            }
            if let Some(previous) = rows.last() {
                if row[time_slot] <= previous[time_slot] {
                    return Err(error(
                        line_number,
                        &columns["t"].3,
                        format!(
                            "time not increasing: {} s after {} s",
                            row[time_slot], previous[time_slot]
                        ),
                    ));
                }
            }
            rows.push(row);
        }
        if rows.len() < MIN_SAMPLES {
            return Err(error(
                0,
                "",
                format!(
                    "too few samples: {} (the analysis needs at least {MIN_SAMPLES})",
                    rows.len()
                ),
            ));
        }
        let get = |name: &str| {
            let s = slot(name);
            move |row: &Vec<f64>| row[s]
        };
        let (t, qw, qx, qy, qz) = (get("t"), get("qw"), get("qx"), get("qy"), get("qz"));
        let series3 = |a: &str, b: &str, c: &str| {
            let (a, b, c) = (slot(a), slot(b), slot(c));
            rows.iter()
                .map(|r| [r[a], r[b], r[c]])
                .collect::<Vec<[f64; 3]>>()
        };
        let mut attitude = Vec::with_capacity(rows.len());
        for (k, row) in rows.iter().enumerate() {
            let q = [qw(row), qx(row), qy(row), qz(row)];
            let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm < 0.5 || norm > 1.5 {
                return Err(error(
                    0,
                    &columns["qw"].3,
                    format!(
                        "sample {} (t = {} s): quaternion norm {norm} is not near 1",
                        k + 1,
                        t(row)
                    ),
                ));
            }
            attitude.push(q.map(|x| x / norm));
        }
        let mut log = FlightLog {
            source: origin.to_string(),
            metadata,
            time_s: rows.iter().map(&t).collect(),
            position_m: has_position.then(|| series3("x", "y", "z")),
            attitude,
            velocity_world_m_s: series3("vx", "vy", "vz"),
            gyro_rad_s: series3("p", "q", "r"),
            accel_m_s2: series3("ax", "ay", "az"),
            rotor_speeds_rad_s: {
                let slots: Vec<usize> = (1..=rotor_count)
                    .map(|i| slot(&format!("omega_{i}")))
                    .collect();
                rows.iter()
                    .map(|r| slots.iter().map(|&s| r[s]).collect())
                    .collect()
            },
            vbat_v: has_vbat.then(|| rows.iter().map(get("vbat")).collect()),
            rotor_outliers: 0,
        };
        log.rotor_outliers = replace_rotor_outliers(&mut log.rotor_speeds_rad_s);
        Ok(log)
    }

    /// The samples `range` of this log as a new log (same source name).
    pub fn slice(&self, range: std::ops::Range<usize>) -> FlightLog {
        FlightLog {
            source: self.source.clone(),
            metadata: self.metadata.clone(),
            time_s: self.time_s[range.clone()].to_vec(),
            position_m: self.position_m.as_ref().map(|p| p[range.clone()].to_vec()),
            attitude: self.attitude[range.clone()].to_vec(),
            velocity_world_m_s: self.velocity_world_m_s[range.clone()].to_vec(),
            gyro_rad_s: self.gyro_rad_s[range.clone()].to_vec(),
            accel_m_s2: self.accel_m_s2[range.clone()].to_vec(),
            rotor_speeds_rad_s: self.rotor_speeds_rad_s[range.clone()].to_vec(),
            vbat_v: self.vbat_v.as_ref().map(|v| v[range.clone()].to_vec()),
            rotor_outliers: self.rotor_outliers,
        }
    }

    /// Writes the log as canonical CSV (used by the synthetic tests and the benchmark).
    pub fn to_canonical_csv(&self) -> String {
        use std::fmt::Write;
        let n = self.rotor_count();
        let mut out = String::new();
        for (key, value) in &self.metadata {
            let _ = writeln!(out, "# {key} = {value}");
        }
        out.push_str("t");
        if self.position_m.is_some() {
            out.push_str(",x,y,z");
        }
        out.push_str(",qw,qx,qy,qz,vx,vy,vz,p,q,r,ax,ay,az");
        for i in 1..=n {
            let _ = write!(out, ",omega_{i}");
        }
        if self.vbat_v.is_some() {
            out.push_str(",vbat");
        }
        out.push('\n');
        for k in 0..self.len() {
            let _ = write!(out, "{}", self.time_s[k]);
            if let Some(p) = &self.position_m {
                let _ = write!(out, ",{},{},{}", p[k][0], p[k][1], p[k][2]);
            }
            let values = self.attitude[k]
                .iter()
                .chain(&self.velocity_world_m_s[k])
                .chain(&self.gyro_rad_s[k])
                .chain(&self.accel_m_s2[k])
                .chain(&self.rotor_speeds_rad_s[k]);
            for v in values {
                let _ = write!(out, ",{v}");
            }
            if let Some(v) = &self.vbat_v {
                let _ = write!(out, ",{}", v[k]);
            }
            out.push('\n');
        }
        out
    }
}

/// Median of a slice (reorders it); 0 for an empty slice.
pub fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mid = values.len() / 2;
    values.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    values[mid]
}

/// Half width of the running-median window used to find outlier rotor samples.
const OUTLIER_HALF_WINDOW: usize = 5;

/// Finds rotor samples far from their own running median (more than 8 robust standard
/// deviations of that rotor's deviations, and more than 15 % of the local median), replaces
/// each by the median and returns how many there were.
pub fn replace_rotor_outliers(speeds: &mut [Vec<f64>]) -> usize {
    let n = speeds.len();
    let rotors = speeds.first().map_or(0, |w| w.len());
    let mut count = 0;
    for i in 0..rotors {
        let series: Vec<f64> = speeds.iter().map(|w| w[i]).collect();
        let medians = running_median(&series, OUTLIER_HALF_WINDOW);
        let mut deviations: Vec<f64> = series
            .iter()
            .zip(&medians)
            .map(|(x, m)| (x - m).abs())
            .collect();
        let scale = 1.4826 * median(&mut deviations);
        for k in 0..n {
            let deviation = (series[k] - medians[k]).abs();
            if deviation > 8.0 * scale && deviation > 0.15 * medians[k].abs() {
                speeds[k][i] = medians[k];
                count += 1;
            }
        }
    }
    count
}

/// Centred running median with half window `h` (shrinking at the ends).
pub fn running_median(series: &[f64], h: usize) -> Vec<f64> {
    // The window (shortened at the ends) kept sorted: one removal and one insertion a step.
    let n = series.len();
    let mut window: Vec<f64> = Vec::with_capacity(2 * h + 2);
    let (mut lo, mut hi) = (0, 0); // window = series[lo..hi]
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let (new_lo, new_hi) = (k.saturating_sub(h), (k + h + 1).min(n));
        while hi < new_hi {
            let v = series[hi];
            let at = window.partition_point(|x| x.total_cmp(&v).is_lt());
            window.insert(at, v);
            hi += 1;
        }
        while lo < new_lo {
            let v = series[lo];
            let at = window.partition_point(|x| x.total_cmp(&v).is_lt());
            window.remove(at);
            lo += 1;
        }
        out.push(window[window.len() / 2]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_median_equals_the_median_of_each_window() {
        let series: Vec<f64> = (0..300)
            .map(|k| ((k * 37 % 101) as f64 * 0.3).sin() + if k % 50 == 7 { 9.0 } else { 0.0 })
            .collect();
        for h in [0, 1, 5] {
            let fast = running_median(&series, h);
            for k in 0..series.len() {
                let mut window =
                    series[k.saturating_sub(h)..(k + h + 1).min(series.len())].to_vec();
                assert_eq!(fast[k], median(&mut window), "h {h} k {k}");
            }
        }
        assert!(running_median(&[], 3).is_empty());
    }
}
