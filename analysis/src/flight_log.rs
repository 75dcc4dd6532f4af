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

use multirotor::error::number;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// Fewest samples a log must have to be analysed.
pub const MIN_SAMPLES: usize = 100;

/// Largest flight log read (bytes): 2.5 times the 415 MB of 10^6 samples at 22 columns. A
/// larger file, or one that is not a regular file, is refused before it is read. Reading
/// takes memory proportional to the log: at most [`READ_MEMORY_PER_LOG_BYTE`] bytes per byte
/// of the file, the text included.
pub const FLIGHT_LOG_LIMIT_BYTES: u64 = 1 << 30;

/// Bound on the memory of [`FlightLog::read`] per byte of the log, the text included (tested
/// on the densest rows a log can have, one-character cells, where each byte of text becomes
/// the most numbers; logs with longer numbers need a fraction of it).
pub const READ_MEMORY_PER_LOG_BYTE: usize = 12;

/// Largest mapping file read (bytes).
pub const MAPPING_LIMIT_BYTES: u64 = 1 << 20;

/// Where a canonical column comes from: (source column index, scale, offset, source name).
type SourceColumn = (usize, f64, f64, String);

/// Reads a regular file of at most `limit` bytes with the physics core's bounded reader.
fn read_bounded(path: &Path, limit: u64, what: &str) -> Result<String, LogError> {
    multirotor::error::read_text_file(path, limit, what).map_err(|e| LogError {
        file: path.display().to_string(),
        line: 0,
        column: String::new(),
        message: match e {
            multirotor::ModelError::File { reason, .. } => reason,
            other => other.to_string(),
        },
    })
}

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
            // A column name comes from the file: quoted as a token.
            write!(f, ": column '{}'", multirotor::error::quote(&self.column))?;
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
        let text = read_bounded(path, MAPPING_LIMIT_BYTES, "mapping")?;
        let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
        let mapping: Mapping = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| {
                multirotor::error::line_and_column(text, s.start)
            });
            LogError {
                file: path.display().to_string(),
                line,
                column: String::new(),
                message: format!(
                    "bad mapping{}: {}",
                    if line > 0 {
                        format!(" at column {column}")
                    } else {
                        String::new()
                    },
                    multirotor::error::sanitize_message(e.message())
                ),
            }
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
        let text = read_bounded(path, FLIGHT_LOG_LIMIT_BYTES, "flight log")?;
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
        // A UTF-8 byte order mark (written by some spreadsheet programs) is not part of the
        // first column's name.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut metadata = BTreeMap::new();
        // Lines are numbered as `str::lines` numbers them (split at '\n', a '\r' before it
        // dropped); `body` is the byte offset of the first line after the header.
        let mut header: Option<(usize, Vec<String>)> = None;
        let mut body = text.len();
        let mut offset = 0;
        for (index, raw) in text.split_inclusive('\n').enumerate() {
            offset += raw.len();
            let trimmed = raw.trim();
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
            body = offset;
            break;
        }
        let (header_line, header) =
            header.ok_or_else(|| error(0, "", "no header row (the file is empty)".into()))?;
        // Canonical name -> its source column.
        let mut columns: BTreeMap<String, SourceColumn> = BTreeMap::new();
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
                        // The first of two equal names: the second is refused below.
                        columns
                            .entry(name.clone())
                            .or_insert((index, 1.0, 0.0, name.clone()));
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
        // A column read twice in the header leaves it open which cell is meant: refused at
        // the header, naming both cells.
        for (index, _, _, source) in columns.values() {
            if let Some(second) = header
                .iter()
                .enumerate()
                .skip(index + 1)
                .find(|(_, h)| *h == source)
                .map(|(i, _)| i)
            {
                return Err(error(
                    header_line,
                    source,
                    format!(
                        "the header has this column twice (cells {} and {})",
                        index + 1,
                        second + 1
                    ),
                ));
            }
        }
        let has_position = ["x", "y", "z"].iter().all(|c| columns.contains_key(*c));
        let has_vbat = columns.contains_key("vbat");

        let wanted: Vec<(&str, &SourceColumn)> =
            columns.iter().map(|(k, v)| (k.as_str(), v)).collect();
        let slot = |name: &str| wanted.iter().position(|(k, _)| *k == name).unwrap();
        let time_slot = slot("t");
        let width = wanted.len();
        let targets: Vec<(usize, f64, f64)> = wanted
            .iter()
            .map(|(_, (column, scale, offset, _))| (*column, *scale, *offset))
            .collect();
        // The exact error of a line the fast path could not read: the cells in the order of
        // `wanted` (canonical names), the first missing, non-numeric or non-finite one.
        let line_error = |line_number: usize, line: &str| -> LogError {
            let cells: Vec<&str> = line.trim().split(',').collect();
            for (_, (column, _, _, source)) in &wanted {
                let Some(cell) = cells.get(*column).map(|c| c.trim()) else {
                    return error(
                        line_number,
                        source,
                        format!("row has {} cells, the header {}", cells.len(), header.len()),
                    );
                };
                match cell.parse::<f64>() {
                    Err(_) => {
                        return error(
                            line_number,
                            source,
                            format!("not a number: '{}'", multirotor::error::quote(cell)),
                        )
                    }
                    Ok(v) if !v.is_finite() => {
                        return error(
                            line_number,
                            source,
                            format!("value is not finite: '{}'", multirotor::error::quote(cell)),
                        )
                    }
                    Ok(_) => {}
                }
            }
            // Every column read is there and numeric: the row is longer or shorter than the
            // header in the columns nobody reads.
            match cells.len().cmp(&header.len()) {
                std::cmp::Ordering::Greater => error(
                    line_number,
                    "",
                    format!(
                        "row has {} cells, the header {}: cell {} has no column",
                        cells.len(),
                        header.len(),
                        header.len() + 1
                    ),
                ),
                std::cmp::Ordering::Less => error(
                    line_number,
                    &header[cells.len()],
                    format!(
                        "row has {} cells, the header {}: this column is missing",
                        cells.len(),
                        header.len()
                    ),
                ),
                std::cmp::Ordering::Equal => error(line_number, "", "unreadable row".into()),
            }
        };
        // The attitude quaternion is checked where its line is known: a log is refused at the
        // file line of its first far-from-unit quaternion (flight-log-format.md, "Bad input").
        let quaternion_slots = [slot("qw"), slot("qx"), slot("qy"), slot("qz")];
        let quaternion_error = |line_number: usize, time: f64, norm: f64| {
            error(
                line_number,
                &columns["qw"].3,
                format!(
                    "quaternion norm {} is not near 1 (t = {} s)",
                    number(norm),
                    number(time)
                ),
            )
        };
        let time_error = |line_number: usize, now: f64, before: f64| {
            error(
                line_number,
                &columns["t"].3,
                format!(
                    "time not increasing: {} s after {} s",
                    number(now),
                    number(before)
                ),
            )
        };
        let last_column = targets.iter().map(|t| t.0).max().unwrap_or(0);
        // Every row has as many cells as the header: a longer or shorter row is refused even
        // where the columns read are all present (a cell too many or too few shifts the
        // meaning of every cell after it).
        let header_cells = header.len();
        // One part of the body: rows (flat, `width` values each) up to its first bad line, the
        // line number of its first row, and that error. Cells are found by one scan for ','
        // and only the mapped ones are parsed (std's correctly rounded `f64::from_str`).
        let parse_part = |part: &str, first_line: usize| {
            // One row per line at most: allocated once, never grown (memory bounded by the
            // log, FLIGHT_LOG_LIMIT_BYTES).
            let line_count = memchr::memchr_iter(b'\n', part.as_bytes()).count() + 1;
            let mut rows: Vec<f64> = Vec::with_capacity(width * line_count);
            let mut first_row_line = None;
            let mut values = vec![f64::NAN; last_column + 1];
            let mut previous_time: Option<f64> = None;
            let bytes = part.as_bytes();
            let (mut position, mut i) = (0, 0);
            // Lines as `str::lines` cuts them (the '\r' of "\r\n" goes with the trim).
            while position < bytes.len() {
                let end =
                    memchr::memchr(b'\n', &bytes[position..]).map_or(bytes.len(), |e| position + e);
                let line = &part[position..end];
                let line_number = first_line + i;
                position = end + 1;
                i += 1;
                let trimmed = trim_ascii_fast(line);
                if trimmed.is_empty() || trimmed.starts_with('#') {
                    continue;
                }
                let mut ok = true;
                let mut cells = 0;
                let (mut column, mut cell_start) = (0, 0);
                let line_bytes = trimmed.as_bytes();
                let ends = memchr::memchr_iter(b',', line_bytes).chain([line_bytes.len()]);
                for j in ends {
                    cells = column + 1;
                    if column > last_column {
                        // The cells after the last one read are counted, not parsed.
                        cells += memchr::memchr_iter(b',', &line_bytes[j..]).count();
                        break;
                    }
                    match trim_ascii_fast(&trimmed[cell_start..j]).parse::<f64>() {
                        Ok(v) if v.is_finite() => values[column] = v,
                        // Not needed: a bad value in a column nobody reads is no error.
                        _ if !targets.iter().any(|t| t.0 == column) => {}
                        _ => {
                            ok = false;
                            break;
                        }
                    }
                    column += 1;
                    cell_start = j + 1;
                }
                if !ok || cells != header_cells {
                    return (rows, first_row_line, Some(line_error(line_number, line)));
                }
                let start = rows.len();
                rows.extend(
                    targets
                        .iter()
                        .map(|(c, scale, offset)| scale * values[*c] + offset),
                );
                let time = rows[start + time_slot];
                let norm = quaternion_slots
                    .iter()
                    .map(|&q| rows[start + q] * rows[start + q])
                    .sum::<f64>()
                    .sqrt();
                if !(0.5..=1.5).contains(&norm) {
                    return (
                        rows,
                        first_row_line,
                        Some(quaternion_error(line_number, time, norm)),
                    );
                }
                if let Some(before) = previous_time {
                    if time <= before {
                        return (
                            rows,
                            first_row_line,
                            Some(time_error(line_number, time, before)),
                        );
                    }
                }
                previous_time = Some(time);
                first_row_line.get_or_insert(line_number);
            }
            (rows, first_row_line, None)
        };
        // The body in one part per core, cut at line ends (parsing is most of reading a
        // long log); errors are reported in file order, as a sequential read would.
        let text_body = &text[body..];
        let parts_wanted = if text_body.len() > 1 << 20 {
            std::thread::available_parallelism().map_or(1, |n| n.get().min(4))
        } else {
            1
        };
        let mut parts: Vec<(&str, usize)> = Vec::with_capacity(parts_wanted);
        let mut start = 0;
        let mut line = header_line + 1;
        for p in 1..=parts_wanted {
            let mut end = if p == parts_wanted {
                text_body.len()
            } else {
                (text_body.len() * p / parts_wanted).max(start)
            };
            while end < text_body.len() && text_body.as_bytes()[end - 1] != b'\n' {
                end += 1;
            }
            let piece = &text_body[start..end];
            parts.push((piece, line));
            line += memchr::memchr_iter(b'\n', piece.as_bytes()).count();
            start = end;
        }
        let results: Vec<(Vec<f64>, Option<usize>, Option<LogError>)> = if parts.len() == 1 {
            vec![parse_part(parts[0].0, parts[0].1)]
        } else {
            std::thread::scope(|scope| {
                let handles: Vec<_> = parts
                    .iter()
                    .map(|(piece, first)| scope.spawn(|| parse_part(piece, *first)))
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().expect("a log reader thread panicked"))
                    .collect()
            })
        };
        // The parts' rows stay where they were parsed (not copied into one buffer).
        let mut pieces: Vec<Vec<f64>> = Vec::with_capacity(results.len());
        let mut last_time: Option<f64> = None;
        for (rows, first_row_line, failure) in results {
            // The first row of a part against the last row of the parts before it.
            if let (Some(line_number), Some(before)) = (first_row_line, last_time) {
                let now = rows[time_slot];
                if now <= before {
                    return Err(time_error(line_number, now, before));
                }
            }
            if let Some(start) = rows.len().checked_sub(width) {
                last_time = Some(rows[start + time_slot]);
            }
            pieces.push(rows);
            if let Some(e) = failure {
                return Err(e);
            }
        }
        let rows: Vec<&[f64]> = pieces
            .iter()
            .flat_map(|piece| piece.chunks_exact(width))
            .collect();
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
            move |row: &&[f64]| row[s]
        };
        let (t, qw, qx, qy, qz) = (get("t"), get("qw"), get("qx"), get("qy"), get("qz"));
        let series3 = |a: &str, b: &str, c: &str| {
            let (a, b, c) = (slot(a), slot(b), slot(c));
            rows.iter()
                .map(|r| [r[a], r[b], r[c]])
                .collect::<Vec<[f64; 3]>>()
        };
        let mut attitude = Vec::with_capacity(rows.len());
        for row in &rows {
            // Near 1 on every row: checked with its line while parsing.
            let q = [qw(row), qx(row), qy(row), qz(row)];
            let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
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
        out.push('t');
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

/// `str::trim`, with a check of the two end bytes first (cells and lines are rarely padded).
fn trim_ascii_fast(s: &str) -> &str {
    match (s.as_bytes().first(), s.as_bytes().last()) {
        (Some(a), Some(b)) if a.is_ascii_graphic() && b.is_ascii_graphic() => s,
        _ => s.trim(),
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
///
/// A run of such samples that reaches the first or the last sample is left as it is: with
/// neighbours on one side only, a step of the speed there (the first command of a flight,
/// say) reads exactly as an outlier, and replacing a true first speed would start a
/// motor-lag model from the wrong state, whose transient a lag fit absorbs.
pub fn replace_rotor_outliers(speeds: &mut [Vec<f64>]) -> usize {
    let n = speeds.len();
    let rotors = speeds.first().map_or(0, |w| w.len());
    // Per rotor (independent of the others, so the rotors are shared out between threads):
    // the samples to replace and their medians.
    let find = |i: usize| -> Vec<(usize, f64)> {
        let series: Vec<f64> = speeds.iter().map(|w| w[i]).collect();
        let medians = running_median(&series, OUTLIER_HALF_WINDOW);
        let mut deviations: Vec<f64> = series
            .iter()
            .zip(&medians)
            .map(|(x, m)| (x - m).abs())
            .collect();
        let scale = 1.4826 * median(&mut deviations);
        let far: Vec<bool> = (0..n)
            .map(|k| {
                let deviation = (series[k] - medians[k]).abs();
                deviation > 8.0 * scale && deviation > 0.15 * medians[k].abs()
            })
            .collect();
        let leading = far.iter().take_while(|f| **f).count();
        let trailing = far.iter().rev().take_while(|f| **f).count();
        (leading..n.saturating_sub(trailing))
            .filter(|&k| far[k])
            .map(|k| (k, medians[k]))
            .collect()
    };
    let threads = if n * rotors > 1 << 16 {
        std::thread::available_parallelism().map_or(1, |t| t.get().min(rotors))
    } else {
        1
    };
    let replacements: Vec<Vec<(usize, f64)>> = if threads <= 1 {
        (0..rotors).map(find).collect()
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..threads)
                .map(|t| {
                    let find = &find;
                    scope.spawn(move || {
                        (t..rotors)
                            .step_by(threads)
                            .map(|i| (i, find(i)))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            let mut all: Vec<(usize, Vec<(usize, f64)>)> = handles
                .into_iter()
                .flat_map(|h| h.join().expect("an outlier worker panicked"))
                .collect();
            all.sort_by_key(|(i, _)| *i);
            all.into_iter().map(|(_, r)| r).collect()
        })
    };
    let mut count = 0;
    for (i, list) in replacements.into_iter().enumerate() {
        for (k, value) in list {
            speeds[k][i] = value;
            count += 1;
        }
    }
    count
}

/// Centred running median with half window `h` (shrinking at the ends).
pub fn running_median(series: &[f64], h: usize) -> Vec<f64> {
    if h > RANKED_MEDIAN_FROM {
        return running_median_ranked(series, h);
    }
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

/// Half window above which [`running_median`] counts ranks instead of keeping the window
/// sorted (whose insertions move `h` values a step).
const RANKED_MEDIAN_FROM: usize = 32;

/// [`running_median`] for long windows: every sample's rank in the whole series (ordered by
/// `total_cmp`, ties by position) once, then a Fenwick tree of the ranks in the window, whose
/// middle rank is found by descending the tree: `O(n log n)` whatever `h`. The element of
/// middle rank is the one a sorted window holds at its middle (equal under `total_cmp` means
/// the same bits), so both give the same values.
fn running_median_ranked(series: &[f64], h: usize) -> Vec<f64> {
    let n = series.len();
    // The integer key whose order is `total_cmp`'s (as `f64::total_cmp` makes it), then the
    // position.
    let key = |v: f64| {
        let bits = v.to_bits() as i64;
        bits ^ ((((bits >> 63) as u64) >> 1) as i64)
    };
    let mut keyed: Vec<(i64, usize)> = series.iter().map(|&v| key(v)).zip(0..).collect();
    keyed.sort_unstable();
    let order: Vec<usize> = keyed.iter().map(|&(_, k)| k).collect();
    let mut rank = vec![0usize; n];
    for (r, &k) in order.iter().enumerate() {
        rank[k] = r;
    }
    let mut tree = vec![0usize; n + 1];
    let change = |tree: &mut Vec<usize>, r: usize, add: bool| {
        let mut i = r + 1;
        while i <= n {
            if add {
                tree[i] += 1;
            } else {
                tree[i] -= 1;
            }
            i += i & i.wrapping_neg();
        }
    };
    let top = if n == 0 {
        0
    } else {
        1usize << (usize::BITS - 1 - n.leading_zeros())
    };
    let (mut lo, mut hi) = (0, 0);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let (new_lo, new_hi) = (k.saturating_sub(h), (k + h + 1).min(n));
        while hi < new_hi {
            change(&mut tree, rank[hi], true);
            hi += 1;
        }
        while lo < new_lo {
            change(&mut tree, rank[lo], false);
            lo += 1;
        }
        // The rank with (hi - lo) / 2 window members below it.
        let mut wanted = (hi - lo) / 2;
        let (mut position, mut step) = (0, top);
        while step > 0 {
            if position + step <= n && tree[position + step] <= wanted {
                position += step;
                wanted -= tree[position];
            }
            step >>= 1;
        }
        out.push(series[order[position]]);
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
        for h in [0, 1, 5, 40, 120, 400] {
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
