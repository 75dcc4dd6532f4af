//! The flight-log reader: canonical CSV, mappings, and bad logs refused with file, line and
//! column (docs/flight-log-format.md); outlier rotor samples counted and replaced.

use multirotor_analysis::flight_log::{FlightLog, LogError, Mapping, MIN_SAMPLES};
use multirotor_analysis::residual::{run, Options, ResidualArgs};
use std::path::PathBuf;

const HEADER: &str = "t,x,y,z,qw,qx,qy,qz,vx,vy,vz,p,q,r,ax,ay,az,omega_1,omega_2,omega_3,omega_4";

fn row(k: usize) -> String {
    let t = k as f64 * 0.002;
    format!("{t},0,0,1,1,0,0,0,0.1,0,0,0,0,0,0,0,9.81,2100,2100,2100,2100")
}

fn log_text(rows: usize) -> String {
    let mut text = format!("# airframe = crazyflie21-brushed\n{HEADER}\n");
    for k in 0..rows {
        text.push_str(&row(k));
        text.push('\n');
    }
    text
}

fn refuse(text: &str) -> LogError {
    FlightLog::parse(text, "bad.csv", None).expect_err("the log should be refused")
}

#[test]
fn a_canonical_log_reads() {
    let log = FlightLog::parse(&log_text(200), "good.csv", None).unwrap();
    assert_eq!(log.len(), 200);
    assert_eq!(log.rotor_count(), 4);
    assert_eq!(log.metadata["airframe"], "crazyflie21-brushed");
    assert!((log.sample_interval_s() - 0.002).abs() < 1e-12);
    assert_eq!(log.rotor_outliers, 0);
}

#[test]
fn missing_required_column_names_it() {
    let text = log_text(200).replace(",az,", ",zz,");
    let e = refuse(&text);
    assert_eq!(e.line, 2, "{e}");
    assert_eq!(e.column, "az", "{e}");
    assert!(
        e.to_string().contains("bad.csv:2") && e.to_string().contains("missing"),
        "{e}"
    );
}

#[test]
fn non_numeric_cell_names_line_and_column() {
    let mut lines: Vec<String> = log_text(200).lines().map(String::from).collect();
    lines[50] = lines[50].replacen("9.81", "nine", 1);
    let e = refuse(&lines.join("\n"));
    assert_eq!((e.line, e.column.as_str()), (51, "az"), "{e}");
    assert!(e.message.contains("not a number"), "{e}");
}

#[test]
fn nan_and_infinite_values_are_refused() {
    for bad in ["NaN", "inf", "-inf"] {
        let mut lines: Vec<String> = log_text(200).lines().map(String::from).collect();
        lines[70] = lines[70].replacen(",2100,", &format!(",{bad},"), 1);
        let e = refuse(&lines.join("\n"));
        assert_eq!((e.line, e.column.as_str()), (71, "omega_1"), "{bad}: {e}");
        assert!(e.message.contains("not finite"), "{e}");
    }
}

#[test]
fn time_not_increasing_is_refused() {
    let mut lines: Vec<String> = log_text(200).lines().map(String::from).collect();
    lines[100] = row(10); // jumps back in time
    let e = refuse(&lines.join("\n"));
    assert_eq!((e.line, e.column.as_str()), (101, "t"), "{e}");
    assert!(e.message.contains("time not increasing"), "{e}");
}

#[test]
fn a_quaternion_far_from_unit_is_refused_at_its_line() {
    let mut lines: Vec<String> = log_text(200).lines().map(String::from).collect();
    // Line 91 of the file (a comment, the header, then row 88): qw = 2.
    lines[90] = lines[90].replacen(",1,1,0,0,0,", ",1,2,0,0,0,", 1);
    let e = refuse(&lines.join("\n"));
    assert_eq!((e.line, e.column.as_str()), (91, "qw"), "{e}");
    assert!(e.to_string().contains("quaternion norm 2"), "{e}");
    // In the parts of a long log too, and not one line earlier or later.
    let mut lines: Vec<String> = log_text(25_000).lines().map(String::from).collect();
    lines[20_001] = lines[20_001].replacen(",1,1,0,0,0,", ",1,0.1,0,0,0,", 1);
    let e = refuse(&lines.join("\n"));
    assert_eq!((e.line, e.column.as_str()), (20_002, "qw"), "{e}");
}

#[test]
fn too_few_samples_are_refused() {
    let e = refuse(&log_text(MIN_SAMPLES - 1));
    assert!(e.message.contains("too few samples"), "{e}");
    assert!(FlightLog::parse(&log_text(MIN_SAMPLES), "ok.csv", None).is_ok());
}

/// A rotor speed that differs from every later one at the log's first samples (the first
/// command of a flight, answered from the second sample on), or from every earlier one at the
/// last: with neighbours on one side only it cannot be told from an outlier, so it is kept as
/// logged; the same values inside the log are replaced.
#[test]
fn rotor_speed_steps_at_the_log_ends_are_kept() {
    let mut lines: Vec<String> = log_text(300).lines().map(String::from).collect();
    for k in [0, 1, 298, 299, 150] {
        lines[k + 2] = lines[k + 2].replacen(",2100,2100,2100,2100", ",2100,1050,2100,2100", 1);
    }
    let log = FlightLog::parse(&lines.join("\n"), "ends.csv", None).unwrap();
    assert_eq!(log.rotor_outliers, 1);
    let omega_2: Vec<f64> = log.rotor_speeds_rad_s.iter().map(|w| w[1]).collect();
    for k in [0, 1, 298, 299] {
        assert_eq!(omega_2[k], 1050.0, "sample {k}");
    }
    assert_eq!(omega_2[150], 2100.0);
}

#[test]
fn outlier_rotor_samples_are_counted_and_replaced() {
    let mut lines: Vec<String> = log_text(300).lines().map(String::from).collect();
    for k in [80, 81, 82, 200] {
        lines[k + 2] = lines[k + 2].replacen(",2100,2100,2100,2100", ",2100,1050,2100,2100", 1);
    }
    let log = FlightLog::parse(&lines.join("\n"), "o.csv", None).unwrap();
    assert_eq!(log.rotor_outliers, 4);
    assert!(log
        .rotor_speeds_rad_s
        .iter()
        .all(|w| (w[1] - 2100.0).abs() < 1e-9));
}

#[test]
fn mapping_converts_units_and_order_and_reports_missing_source_columns() {
    let dir = std::env::temp_dir().join(format!("flight_log_mapping_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mapping_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../mappings/crazyflie.toml");
    let mapping = Mapping::from_file(&mapping_path).unwrap();
    let header = "timestamp,stateEstimate.x,stateEstimate.y,stateEstimate.z,stateEstimate.qx,stateEstimate.qy,stateEstimate.qz,stateEstimate.qw,stateEstimate.vx,stateEstimate.vy,stateEstimate.vz,gyro.x,gyro.y,gyro.z,acc.x,acc.y,acc.z,rpm.m1,rpm.m2,rpm.m3,rpm.m4,pm.vbatMV";
    let mut text = format!("{header}\n");
    for k in 0..150 {
        text.push_str(&format!("{},0,0,0.5,0,0,0.0998,0.995,0,0,0,57.29577951308232,0,0,0,0,1,20000,20100,20200,20300,3900\n", 1000.0 + 2.0 * k as f64));
    }
    let log = FlightLog::parse(&text, "cf.csv", Some(&mapping)).unwrap();
    assert!((log.time_s[1] - log.time_s[0] - 0.002).abs() < 1e-12);
    assert!((log.gyro_rad_s[0][0] - 1.0).abs() < 1e-9, "deg/s -> rad/s");
    assert!((log.accel_m_s2[0][2] - 9.81).abs() < 1e-9, "g -> m/s^2");
    assert!((log.rotor_speeds_rad_s[0][3] - 20300.0 * std::f64::consts::PI / 30.0).abs() < 1e-6);
    assert!(
        (log.attitude[0][0] - 0.995 / (0.995f64.powi(2) + 0.0998f64.powi(2)).sqrt()).abs() < 1e-9,
        "scalar first"
    );
    assert!((log.vbat_v.as_ref().unwrap()[0] - 3.9).abs() < 1e-9);
    let e =
        FlightLog::parse(&text.replace("acc.z", "acc.w"), "cf.csv", Some(&mapping)).unwrap_err();
    assert_eq!((e.line, e.column.as_str()), (1, "acc.z"), "{e}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn nothing_is_written_when_the_log_is_bad() {
    let dir = std::env::temp_dir().join(format!("residual_bad_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, log_text(200).replace(",az,", ",zz,")).unwrap();
    let out = dir.join("out");
    let args = ResidualArgs {
        logs: vec![bad.clone()],
        heldout_logs: vec![],
        mapping: None,
        airframe: "crazyflie21-brushed".into(),
        out: out.clone(),
        options: Options::default(),
    };
    let e = run(&args).unwrap_err().to_string();
    assert!(e.contains("bad.csv:2") && e.contains("'az'"), "{e}");
    assert!(
        !out.exists(),
        "the output directory must not be created on failure"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// A log longer than 1 MB is read in parts on several threads: the values are those of a
/// sequential read, and an error is reported at its own line in whichever part it falls,
/// including a time step backwards right at the cut between two parts.
#[test]
fn a_long_log_read_in_parts_reads_and_refuses_like_a_short_one() {
    let rows = 25_000; // about 1.5 MB
    let text = log_text(rows);
    assert!(text.len() > 1 << 20);
    let log = FlightLog::parse(&text, "long.csv", None).unwrap();
    assert_eq!(log.len(), rows);
    for k in [0, 1, rows / 2 - 1, rows / 2, rows / 2 + 1, rows - 1] {
        assert_eq!(log.time_s[k], k as f64 * 0.002, "sample {k}");
    }
    // Rows are of similar length, so every cut between parts lies within a few rows of a
    // multiple of rows / parts: a time step backwards at each row around them.
    let lines: Vec<String> = text.lines().map(String::from).collect();
    let header_lines = 2;
    for parts in [2usize, 3, 4] {
        for k in (rows / parts - 30..rows / parts + 30).step_by(3) {
            let mut bad = lines.clone();
            bad[header_lines + k] = row(k - 1);
            let e = refuse(&bad.join("\n"));
            assert_eq!(
                (e.line, e.column.as_str()),
                (header_lines + k + 1, "t"),
                "row {k}: {e}"
            );
        }
    }
    let mut bad = lines.clone();
    bad[header_lines + rows - 7] = bad[header_lines + rows - 7].replacen("9.81", "x", 1);
    let e = refuse(&bad.join("\n"));
    assert_eq!(
        (e.line, e.column.as_str()),
        (header_lines + rows - 6, "az"),
        "{e}"
    );
}

/// A row longer than the header is refused at its line, naming the cell that has no column;
/// a row shorter than the header is refused even where only unread columns are missing.
#[test]
fn a_row_with_a_cell_too_many_or_too_few_is_refused_at_its_line() {
    let mut lines: Vec<String> = log_text(200).lines().map(String::from).collect();
    lines[40].push_str(",7");
    let e = refuse(&lines.join("\n"));
    assert_eq!(e.line, 41, "{e}");
    assert!(
        e.message.contains("row has 22 cells, the header 21")
            && e.message.contains("cell 22 has no column"),
        "{e}"
    );
    // An empty cell at the end is a cell too.
    let mut lines: Vec<String> = log_text(200).lines().map(String::from).collect();
    lines[150].push(',');
    assert_eq!(refuse(&lines.join("\n")).line, 151);
    // In a long log read in parts as well.
    let mut lines: Vec<String> = log_text(25_000).lines().map(String::from).collect();
    lines[20_001].push_str(",0");
    assert_eq!(refuse(&lines.join("\n")).line, 20_002);
    // A header column nobody reads (`extra`), missing from one row.
    let text = log_text(200)
        .replacen(HEADER, &format!("{HEADER},extra"), 1)
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i >= 2 && i != 60 {
                format!("{l},5\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect::<String>();
    let e = refuse(&text);
    assert_eq!((e.line, e.column.as_str()), (61, "extra"), "{e}");
    assert!(e.message.contains("row has 21 cells, the header 22"), "{e}");
}

#[test]
fn a_utf8_byte_order_mark_is_skipped() {
    let text = format!("\u{feff}{}", log_text(200));
    let log = FlightLog::parse(&text, "bom.csv", None).unwrap();
    assert_eq!(log.len(), 200);
    assert_eq!(log.time_s[1], 0.002);
    assert_eq!(log.metadata["airframe"], "crazyflie21-brushed");
    // Without metadata: the BOM is right before the `t` of the header.
    let bare = format!("\u{feff}{}", log_text(200).split_once('\n').unwrap().1);
    assert_eq!(FlightLog::parse(&bare, "bom.csv", None).unwrap().len(), 200);
}

#[test]
fn a_column_twice_in_the_header_is_refused_at_the_header() {
    let text = log_text(200)
        .replacen(HEADER, &format!("{HEADER},t"), 1)
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i >= 2 {
                format!("{l},0\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect::<String>();
    let e = refuse(&text);
    assert_eq!((e.line, e.column.as_str()), (2, "t"), "{e}");
    assert!(e.message.contains("twice (cells 1 and 22)"), "{e}");
    // The source column of a mapping likewise.
    let mapping: Mapping = toml::from_str(
        "[columns]\nt = { source = \"time\" }\nqw = { source = \"qw\" }\nqx = { source = \"qx\" }\nqy = { source = \"qy\" }\nqz = { source = \"qz\" }\nvx = { source = \"vx\" }\nvy = { source = \"vy\" }\nvz = { source = \"vz\" }\np = { source = \"p\" }\nq = { source = \"q\" }\nr = { source = \"r\" }\nax = { source = \"ax\" }\nay = { source = \"ay\" }\naz = { source = \"az\" }\nomega_1 = { source = \"omega_1\" }\n",
    )
    .unwrap();
    let renamed = text.replace(",t\n", ",time\n").replacen("t,", "time,", 1);
    let e = FlightLog::parse(&renamed, "m.csv", Some(&mapping)).unwrap_err();
    assert_eq!((e.line, e.column.as_str()), (2, "time"), "{e}");
}

/// A cell that is not a number is quoted as a short token (escaped, cut), never the line.
#[test]
fn a_bad_cell_is_quoted_as_a_short_token() {
    let mut lines: Vec<String> = log_text(200).lines().map(String::from).collect();
    let secret = format!("secret\u{1b}[2J{}", "z".repeat(5000));
    lines[30] = lines[30].replacen("9.81", &secret, 1);
    let e = refuse(&lines.join("\n"));
    assert_eq!((e.line, e.column.as_str()), (31, "az"), "{e}");
    assert_eq!(
        e.message,
        format!("not a number: 'secret\\u{{1b}}[2J{}...'", "z".repeat(25))
    );
    // A column name of a mapping is quoted the same way when the error is shown.
    let long_name = format!("c{}", "n".repeat(300));
    let mapping: Mapping =
        toml::from_str(&format!("[columns]\nt = {{ source = \"{long_name}\" }}\n")).unwrap();
    let e = FlightLog::parse(&log_text(200), "m.csv", Some(&mapping)).unwrap_err();
    assert_eq!(e.column, long_name);
    let shown = e.to_string();
    assert!(
        shown.starts_with(&format!(
            "m.csv:2: column 'c{}...': missing column",
            "n".repeat(39)
        )),
        "{shown}"
    );
}
