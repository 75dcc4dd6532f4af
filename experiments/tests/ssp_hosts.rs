//! The shipped `.ssp` archives (`multirotor write-ssp`, `shipped::write_ssp_archives`) run,
//! unmodified, in fmpy's `simulate_ssp` and in libcosim, and agree with our master.
//!
//! - fmpy 0.3's `simulate_ssp` applies no parameter binding of the `.ssd` and sets no String
//!   variable; it applies a caller's `parameter_set` (Real and Integer). No shipped system
//!   binds a String (the per-vehicle and thesis-law FMUs start at the preset and law), and
//!   every archive carries its bindings again in `resources/<name>.ssv`: run with that file,
//!   fmpy applies every binding (checked with fmpy's own reader) and flies each system as
//!   designed.
//! - libcosim reads the inline bindings (not those on the system) and the
//!   `osp:FixedStepAlgorithm` base step: it runs the archives with no step from the caller.
//! - Our master reads both the inline bindings and the `.ssv` bound on the system.
//!
//! Both other hosts take the controller's feedthrough one step late (Jacobi), ours within the
//! point (Gauss-Seidel), and fmpy steps once from all-zero connections: the differences are
//! O(h) and printed; each bound is 25-50 % above the value measured on this model.
//! fmpy runs about 2x slower than libcosim and some 20x slower than our master, so each
//! archive runs once per host, 2 s for the step tests (the step is at 1 s), 6 s (take-off and
//! the start of the cruise) for the missions but one, the six-motor mission, which fmpy flies
//! to 27.8 s, into the landing flare just before touch-down (a host that steps on after the
//! planner ends the run at touch-down gets fmi2Discard).

use multirotor_experiments::shipped;
use multirotor_test_kit::master::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The crate's folder (experiments/), where the test's Python script lives.
fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The FMUs of `cargo run --release -p fmu-build` (through the kit's skip-or-fail rule).
fn fmus() -> Option<PathBuf> {
    multirotor_test_kit::prerequisite::packaged_fmus(&[
        "Quadrotor",
        "QuadController",
        "QuadController_thesis_law",
        "SixMotorController_thesis_law",
        "Motor_six_motor",
        "Battery_six_motor",
    ])
}

fn system(name: &str) -> shipped::SystemSpec {
    shipped::all_systems()
        .unwrap()
        .into_iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("no shipped system {name}"))
}

/// The archive of the shipped system `name`, as `multirotor write-ssp` writes it
/// ([`shipped::write_ssp_archives`] calls the same [`shipped::ssp_archive`] per system).
fn archive(fmu_dir: &Path, dir: &Path, name: &str) -> PathBuf {
    let path = dir.join(format!("{name}.ssp"));
    shipped::ssp_archive(&system(name), fmu_dir, &path).unwrap();
    path
}

fn script() -> PathBuf {
    manifest().join("tests/python/ssp_hosts.py")
}

fn run_script(py: &Py, args: &[String]) -> String {
    let o = std::process::Command::new(&py.python)
        .arg(script())
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "ssp_hosts.py {args:?} failed:\n{}",
        stderr(&o)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn run_ours(system: &Path, out: &Path, stop: Option<f64>) {
    let mut args = vec![
        "run".to_string(),
        system.display().to_string(),
        "--out".into(),
        out.display().to_string(),
    ];
    if let Some(stop) = stop {
        args.extend(["--stop".into(), stop.to_string()]);
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = cosim(None, &args);
    assert!(o.status.success(), "cosim: {}", stderr(&o));
}

/// The results of one archive in the three hosts.
struct Runs {
    name: String,
    ours: Csv,
    fmpy: Csv,
    libcosim: Csv,
}

/// Runs each `(system, fmpy stop, libcosim stop)` in our master (to the larger stop, or to
/// its end with `None`), then fmpy and libcosim in one Python process; every host ran every
/// step asked for and libcosim took the archive's 1 ms base step.
fn run_all(tag: &str, systems: &[(&str, f64, f64)], ours_to_end: bool) -> Option<Vec<Runs>> {
    let fmu_dir = fmus()?;
    let py = python()?;
    let dir = scratch(tag);
    let mut ssps = Vec::new();
    for (name, fmpy_stop, libcosim_stop) in systems {
        let ssp = archive(&fmu_dir, &dir, name);
        let stop = (!ours_to_end).then_some(fmpy_stop.max(*libcosim_stop));
        run_ours(&ssp, &dir.join(format!("{name}-ours.csv")), stop);
        ssps.push(ssp);
    }
    // fmpy and libcosim in two processes at once (a stop of 0 skips a host).
    let spawn = |stops: &dyn Fn(f64, f64) -> (f64, f64)| {
        let mut args = vec!["hosts".to_string(), dir.display().to_string()];
        for (ssp, (_, fmpy_stop, libcosim_stop)) in ssps.iter().zip(systems) {
            let (f, l) = stops(*fmpy_stop, *libcosim_stop);
            args.push(format!("{}:{f}:{l}", ssp.display()));
        }
        std::process::Command::new(&py.python)
            .arg(script())
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (fmpy, libcosim) = (spawn(&|f, _| (f, 0.0)), spawn(&|_, l| (0.0, l)));
    let mut printed = String::new();
    for child in [fmpy, libcosim] {
        let o = child.wait_with_output().unwrap();
        assert!(
            o.status.success(),
            "ssp_hosts.py hosts failed:\n{}",
            stderr(&o)
        );
        printed.push_str(&String::from_utf8_lossy(&o.stdout));
    }
    eprint!("{printed}");
    Some(
        systems
            .iter()
            .map(|(name, fmpy_stop, libcosim_stop)| {
                assert!(
                    printed.contains(&format!("{name} libcosim step_ns 1000000 ")),
                    "{name}: libcosim took the base step 1 ms from the annotation: {printed}"
                );
                let read = |host: &str| read_csv(&dir.join(format!("{name}-{host}.csv")));
                let runs = Runs {
                    name: name.to_string(),
                    ours: read("ours"),
                    fmpy: read("fmpy"),
                    libcosim: read("libcosim"),
                };
                let steps = |stop: f64| (stop * 1000.0).round() as usize;
                // fmpy steps while its time, a sum of steps, is below the stop: the sum's
                // round-off may add one step.
                let n = runs.fmpy.1.len();
                assert!(
                    n == steps(*fmpy_stop) || n == steps(*fmpy_stop) + 1,
                    "{name}: fmpy ran {n} steps"
                );
                assert_eq!(
                    runs.libcosim.1.len(),
                    steps(*libcosim_stop),
                    "{name}: libcosim steps"
                );
                runs
            })
            .collect(),
    )
}

/// A series keyed by its step on the 1 ms grid.
fn on_grid(series: &[(f64, f64)]) -> HashMap<i64, f64> {
    series
        .iter()
        .map(|(t, v)| ((t * 1000.0).round() as i64, *v))
        .collect()
}

/// Largest |a - b| over the grid times both have, and how many they share.
fn max_gap(a: &[(f64, f64)], b: &[(f64, f64)]) -> (f64, usize) {
    let b = on_grid(b);
    a.iter()
        .filter_map(|(t, va)| b.get(&((t * 1000.0).round() as i64)).map(|vb| va - vb))
        .fold((0.0f64, 0), |(worst, n), d| (worst.max(d.abs()), n + 1))
}

/// The value at time `t` (on the 1 ms grid).
fn at(series: &[(f64, f64)], t: f64) -> f64 {
    *on_grid(series)
        .get(&((t * 1000.0).round() as i64))
        .unwrap_or_else(|| panic!("no sample at t = {t} s"))
}

/// The first time after `after` at which `series` crosses `level` (upwards, or downwards).
fn crossing(series: &[(f64, f64)], level: f64, after: f64, down: bool) -> Option<f64> {
    series
        .iter()
        .find(|(t, v)| *t > after && if down { *v <= level } else { *v >= level })
        .map(|p| p.0)
}

/// `variable` of `runs` in each other host against ours (largest difference, bound), and
/// fmpy against libcosim over the times both ran.
fn agree(runs: &Runs, variable: &str, ours_bound: f64, hosts_bound: f64) {
    let ours = column(&runs.ours, variable);
    for (host, csv) in [("fmpy", &runs.fmpy), ("libcosim", &runs.libcosim)] {
        let (d, n) = max_gap(&column(csv, variable), &ours);
        eprintln!(
            "{}: {variable}: {host} vs ours: max |diff| {d:.3e} over {n} points (bound {ours_bound:e})",
            runs.name
        );
        assert!(
            n + 1 >= csv.1.len() && d < ours_bound,
            "{}: {variable}: {host} vs ours {d:e} over {n}",
            runs.name
        );
    }
    let (d, n) = max_gap(
        &column(&runs.fmpy, variable),
        &column(&runs.libcosim, variable),
    );
    eprintln!(
        "{}: {variable}: fmpy vs libcosim: max |diff| {d:.3e} over {n} points (bound {hosts_bound:e})",
        runs.name
    );
    assert!(d < hosts_bound, "{}: {variable}: {d:e}", runs.name);
}

/// The step response of a step-test archive in all three hosts: hovering at the bound 10 m
/// with the bound initial value until the bound step time, then most of the way to the
/// bound target by 2 s, and alike in every host over the run.
fn step_responses(tag: &str, vehicle: shipped::VehicleKind) {
    let specs: Vec<shipped::StepSpec> = shipped::step_tests()
        .into_iter()
        .filter(|s| s.vehicle == vehicle)
        .collect();
    let names: Vec<String> = specs.iter().map(|s| s.name()).collect();
    let systems: Vec<(&str, f64, f64)> = names.iter().map(|n| (n.as_str(), 2.0, 2.0)).collect();
    let Some(all) = run_all(tag, &systems, false) else {
        return;
    };
    for (spec, runs) in specs.iter().zip(&all) {
        for (host, csv) in [
            ("ours", &runs.ours),
            ("fmpy", &runs.fmpy),
            ("libcosim", &runs.libcosim),
        ] {
            let response = column(csv, spec.response);
            let z = column(csv, "plant.z");
            let before = at(&response, 0.999);
            let end = at(&response, 2.0);
            let progress = (end - spec.initial) / (spec.target - spec.initial);
            eprintln!(
                "{}: {host}: z(0.999 s) = {:.5} m, {} = {before:.3e} before the step, {end:.4} at 2 s ({:.0} % of the step)",
                runs.name,
                at(&z, 0.999),
                spec.response,
                progress * 100.0
            );
            assert!(
                (at(&z, 0.999) - 10.0).abs() < 1e-3,
                "{}: {host}: z_start",
                runs.name
            );
            assert!(
                (before - spec.initial).abs() < 1e-3,
                "{}: {host}: before the step",
                runs.name
            );
            assert!(
                (0.6..1.1).contains(&progress),
                "{}: {host}: {progress}",
                runs.name
            );
        }
        let ours = column(&runs.ours, spec.response);
        for t in [1.5, 2.0] {
            for (host, csv) in [("fmpy", &runs.fmpy), ("libcosim", &runs.libcosim)] {
                let d = at(&column(csv, spec.response), t) - at(&ours, t);
                eprintln!(
                    "{}: {} at {t} s: {host} - ours = {d:.3e}",
                    runs.name, spec.response
                );
            }
        }
        // Measured (both vehicles): attitude steps 1.2e-3 rad from ours, 2.1e-6 rad between
        // the other two; x 1.8e-2 m and 3.7e-4 m; altitude 1.8e-2 m and 5.1e-3 m (fmpy's
        // first step from all-zero connections drops the hover by 0.27 mm, which the thesis's
        // altitude law then works off).
        let (ours_bound, hosts_bound) = match spec.axis {
            "x" => (2.5e-2, 5e-4),
            "altitude" => (2.5e-2, 7e-3),
            _ => (1.6e-3, 3e-6),
        };
        agree(runs, spec.response, ours_bound, hosts_bound);
    }
}

#[test]
fn quadrotor_step_test_archives_step_alike_in_fmpy_libcosim_and_ours() {
    step_responses("ssp-steps-quad", shipped::VehicleKind::Quadrotor);
}

#[test]
fn six_motor_step_test_archives_step_alike_in_fmpy_libcosim_and_ours() {
    step_responses("ssp-steps-six", shipped::VehicleKind::SixMotor);
}

/// The missions to 6 s in every host: the take-off to the bound 5 m cruise altitude and the
/// start of the cruise towards the bound B (0, 100).
#[test]
fn mission_archives_take_off_and_cruise_alike_in_fmpy_libcosim_and_ours() {
    let Some(all) = run_all(
        "ssp-missions",
        &[
            ("quadrotor-mission", 6.0, 6.0),
            ("quadrotor-mission-wind", 6.0, 6.0),
            ("six-motor-mission-wind", 6.0, 6.0),
        ],
        false,
    ) else {
        return;
    };
    for runs in &all {
        let mut times = Vec::new();
        for (host, csv) in [
            ("ours", &runs.ours),
            ("fmpy", &runs.fmpy),
            ("libcosim", &runs.libcosim),
        ] {
            let climb = crossing(&column(csv, "plant.z"), 4.9, 0.0, false);
            let cruise = crossing(&column(csv, "plant.y"), 1.0, 0.0, false);
            eprintln!(
                "{}: {host}: z = 4.9 m at {climb:?} s, y = 1 m at {cruise:?} s",
                runs.name
            );
            times.push((climb.unwrap(), cruise.unwrap()));
        }
        for (climb, cruise) in &times[1..] {
            assert!((climb - times[0].0).abs() < 0.02, "{}: climb", runs.name);
            assert!((cruise - times[0].1).abs() < 0.02, "{}: cruise", runs.name);
        }
        assert!(times[0].0 < 5.0 && times[0].1 < 6.0, "{}", runs.name);
        // Measured: z 1.2e-2 m from ours and 2.4e-3 m between the other two, y 3.6e-2 m and
        // 1.1e-2 m, psi 1.1e-2 rad and 3.1e-3 rad.
        agree(runs, "plant.z", 1.5e-2, 3.3e-3);
        agree(runs, "plant.y", 4.5e-2, 1.4e-2);
        agree(runs, "plant.psi", 1.5e-2, 4.2e-3);
    }
}

/// The six-motor mission (the system whose Motor and Battery were bound to preset
/// "six-motor" by a String) flown nearly to the end in fmpy: cruise to B, the descent and the
/// flare, as in our master, which lands it at B; libcosim (which always read that binding)
/// flies its take-off, as in the other missions.
#[test]
fn the_six_motor_mission_archive_flies_to_b_in_fmpy_as_in_ours() {
    let stop = 27.8;
    let Some(all) = run_all("ssp-six-mission", &[("six-motor-mission", stop, 6.0)], true) else {
        return;
    };
    let runs = &all[0];
    let landed = runs.ours.1.last().unwrap()[0];
    eprintln!("six-motor-mission: ours landed at t = {landed} s");
    assert!((27.9..28.4).contains(&landed), "{landed}");
    let climb = |csv: &Csv| crossing(&column(csv, "plant.z"), 4.9, 0.0, false).unwrap();
    let (ours_climb, libcosim_climb) = (climb(&runs.ours), climb(&runs.libcosim));
    eprintln!(
        "six-motor-mission: z = 4.9 m at {ours_climb} s (ours), {libcosim_climb} s (libcosim)"
    );
    assert!((ours_climb - libcosim_climb).abs() < 0.02);
    let mut descent = Vec::new();
    for (host, csv) in [("ours", &runs.ours), ("fmpy", &runs.fmpy)] {
        let (y, z) = (column(csv, "plant.y"), column(csv, "plant.z"));
        let arrival = crossing(&y, 99.0, 0.0, false).unwrap();
        let flare = crossing(&z, 0.25, 20.0, true).unwrap();
        eprintln!(
            "six-motor-mission: {host}: y = 99 m at {arrival} s; descent through 0.25 m at {flare} s; at {stop} s: x {:.4} y {:.4} z {:.4} m",
            at(&column(csv, "plant.x"), stop),
            at(&y, stop),
            at(&z, stop)
        );
        assert!((at(&y, stop) - 100.0).abs() < 0.05, "{host}: at B");
        descent.push((arrival, flare));
    }
    let (arrival, flare) = descent[1];
    assert!((arrival - descent[0].0).abs() < 0.02, "arrival {arrival}");
    assert!((flare - descent[0].1).abs() < 0.02, "flare {flare}");
    // Measured over the whole flight (fmpy, and libcosim when run to 27.8 s): x 5.9e-3 m from
    // ours and 8.2e-5 m between the other two, y 5.9e-2 m and 1.5e-2 m, z 1.8e-2 m and
    // 3.0e-3 m, psi 1.9e-2 rad and 3.1e-3 rad.
    agree(runs, "plant.x", 8e-3, 1.1e-4);
    agree(runs, "plant.y", 8e-2, 2e-2);
    agree(runs, "plant.z", 2.5e-2, 4e-3);
    agree(runs, "plant.psi", 2.6e-2, 4.2e-3);
}

/// What fmpy cannot apply from an archive: nothing. Read with fmpy's own reader (which
/// validates the `.ssd` and the `.ssv` against the SSP 1.0 schemas), every archive binds no
/// String, binds its `.ssv` on the system, and that file holds exactly its inline bindings by
/// the names `simulate_ssp` matches (`component.variable`), each naming a parameter of its
/// component's FMU of the bound type.
#[test]
fn fmpy_drops_no_binding_of_any_shipped_archive() {
    let Some(py) = python() else {
        return;
    };
    let dir = scratch("ssp-bindings");
    let fmu_dir = dir.join("fmu");
    std::fs::create_dir_all(&fmu_dir).unwrap();
    let systems = shipped::all_systems().unwrap();
    let mut args = vec!["bindings".to_string()];
    for system in &systems {
        for c in &system.components {
            std::fs::write(fmu_dir.join(format!("{}.fmu", c.model)), "stand-in").unwrap();
        }
        let path = dir.join(format!("{}.ssp", system.name));
        shipped::ssp_archive(system, &fmu_dir, &path).unwrap();
        args.push(path.display().to_string());
    }
    let printed = run_script(py, &args);
    let found: Vec<serde_json::Value> = printed
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(found.len(), systems.len());
    let triples = |v: &serde_json::Value| -> Vec<(String, String, String)> {
        let mut t: Vec<(String, String, String)> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let s = |i: usize| p[i].as_str().unwrap().to_string();
                (s(0), s(1), s(2))
            })
            .collect();
        t.sort();
        t
    };
    for (system, entry) in systems.iter().zip(&found) {
        let name = &system.name;
        assert_eq!(entry["name"], name.as_str());
        assert_eq!(
            entry["system_sources"],
            serde_json::json!([format!("resources/{name}.ssv")]),
            "{name}"
        );
        let (inline, ssv) = (triples(&entry["inline"]), triples(&entry["ssv"]));
        assert!(!inline.is_empty(), "{name}");
        assert_eq!(inline, ssv, "{name}: the .ssv holds the inline bindings");
        for (parameter, ty, value) in &ssv {
            assert!(
                ty == "Real" || ty == "Integer",
                "{name}: {parameter} is {ty}"
            );
            let (component, variable) = parameter.split_once('.').unwrap();
            let model = &system
                .components
                .iter()
                .find(|c| c.name == component)
                .unwrap_or_else(|| panic!("{name}: no component {component}"))
                .model;
            let (causality, declared) = declared(model, variable)
                .unwrap_or_else(|| panic!("{name}: {model} has no variable {variable}"));
            assert_eq!(causality, "parameter", "{name}: {parameter}");
            assert_eq!(&declared, ty, "{name}: {parameter} = {value}");
        }
        let ssd = shipped::archive_ssd_text(system);
        assert!(
            !ssd.contains("String"),
            "{name}: a String connector or binding"
        );
    }
    for (file, text) in shipped::shipped_files().unwrap() {
        assert!(!text.contains("String"), "systems/{file}");
    }
}

/// The committed modelDescription of `model`.
fn model_description(model: &str) -> String {
    let path = manifest().join(format!("../modelDescription/{model}.xml"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The causality and type of `variable` in the committed modelDescription of `model`.
fn declared(model: &str, variable: &str) -> Option<(String, String)> {
    let text = model_description(model);
    let at = text.find(&format!("name=\"{variable}\""))?;
    let rest = &text[at..];
    let element = &rest[..rest.find("</ScalarVariable>")?];
    let causality = element.split("causality=\"").nth(1)?.split('"').next()?;
    let ty = ["Real", "Integer", "Boolean", "String"]
        .into_iter()
        .find(|t| element.contains(&format!("<{t} ")) || element.contains(&format!("<{t}/>")))?;
    Some((causality.to_string(), ty.to_string()))
}

/// The start value of `variable` in the committed modelDescription of `model`.
fn start_value(model: &str, variable: &str) -> Option<String> {
    let text = model_description(model);
    let at = text.find(&format!("name=\"{variable}\""))?;
    let rest = &text[at..];
    let element = &rest[..rest.find("</ScalarVariable>")?];
    let start = element.find("start=\"")? + 7;
    let len = element[start..].find('"')?;
    Some(element[start..start + len].to_string())
}

/// Why no String needs binding: every component's FMU starts at its system's vehicle preset
/// and the controller at its system's law (the thesis's for the step tests).
#[test]
fn every_component_starts_at_its_systems_preset_and_law() {
    for system in shipped::all_systems().unwrap() {
        let vehicle = shipped::VehicleKind::ALL
            .into_iter()
            .find(|v| system.name.starts_with(&format!("{}-", v.stem())))
            .unwrap();
        let law = if system.name.ends_with("-step") {
            "thesis"
        } else {
            "cascaded"
        };
        let mut presets = 0;
        for c in &system.components {
            if let Some(preset) = start_value(&c.model, "preset") {
                assert_eq!(preset, vehicle.preset(), "{}: {}", system.name, c.name);
                presets += 1;
            }
            if c.name == "controller" {
                assert_eq!(
                    start_value(&c.model, "law").as_deref(),
                    Some(law),
                    "{}: {}",
                    system.name,
                    c.model
                );
            }
        }
        // The controller, every motor, the battery and the plant.
        let motors = system
            .components
            .iter()
            .filter(|c| c.name.starts_with("motor_"))
            .count();
        assert_eq!(presets, motors + 3, "{}", system.name);
    }
}

/// Our master reads the `.ssv` bound on the system, after the inline bindings: an archive
/// whose `.ssv` starts the plant at 12.5 m starts it there.
#[test]
fn our_master_reads_the_ssv_an_archive_binds_on_its_system() {
    use std::io::{Read, Write};
    let Some(fmu_dir) = fmus() else {
        return;
    };
    let dir = scratch("ssp-ssv-ours");
    let name = "quadrotor-altitude-step";
    let ssp = archive(&fmu_dir, &dir, name);
    let edited = dir.join("edited.ssp");
    {
        let mut z = zip::ZipArchive::new(std::fs::File::open(&ssp).unwrap()).unwrap();
        let mut out = zip::ZipWriter::new(std::fs::File::create(&edited).unwrap());
        for i in 0..z.len() {
            let mut entry = z.by_index(i).unwrap();
            let entry_name = entry.name().to_string();
            let mut bytes = Vec::new();
            entry.read_to_end(&mut bytes).unwrap();
            if entry_name == format!("resources/{name}.ssv") {
                let text = String::from_utf8(bytes).unwrap();
                let bound = r#"name="plant.z_start"><ssv:Real value="10.0"/>"#;
                assert!(text.contains(bound), "{text}");
                bytes = text
                    .replace(bound, r#"name="plant.z_start"><ssv:Real value="12.5"/>"#)
                    .into_bytes();
            }
            out.start_file(entry_name, zip::write::SimpleFileOptions::default())
                .unwrap();
            out.write_all(&bytes).unwrap();
        }
        out.finish().unwrap();
    }
    for (path, z) in [(&ssp, 10.0), (&edited, 12.5)] {
        let out = dir.join("z.csv");
        run_ours(path, &out, Some(0.002));
        let start = column(&read_csv(&out), "plant.z")[0];
        assert_eq!(start, (0.0, z), "{}", path.display());
    }
}

/// `write_ssp_archives` (what `multirotor write-ssp` runs) writes one self-contained archive
/// per shipped system: the `.ssd` with sources under `resources/` and its base step, its
/// `.ssv`, and every FMU it names; a missing FMU is named with the command that builds it.
#[test]
fn every_shipped_system_is_written_as_an_archive_with_its_fmus() {
    use std::io::Read;
    let dir = scratch("ssp-write-all");
    let fmu_dir = dir.join("fmu");
    std::fs::create_dir_all(&fmu_dir).unwrap();
    let systems = shipped::all_systems().unwrap();
    let mut models: Vec<&str> = systems
        .iter()
        .flat_map(|s| s.components.iter().map(|c| c.model.as_str()))
        .collect();
    models.sort();
    models.dedup();
    // Stand-ins: the archive copies the files byte for byte.
    for m in &models {
        std::fs::write(fmu_dir.join(format!("{m}.fmu")), format!("fmu {m}")).unwrap();
    }
    let out = dir.join("ssp");
    let written = shipped::write_ssp_archives(&fmu_dir, &out).unwrap();
    assert_eq!(written.len(), systems.len());
    let text = |z: &mut zip::ZipArchive<std::fs::File>, entry: &str| {
        let mut s = String::new();
        z.by_name(entry)
            .unwrap_or_else(|e| panic!("{entry}: {e}"))
            .read_to_string(&mut s)
            .unwrap();
        s
    };
    for (path, system) in written.iter().zip(&systems) {
        assert_eq!(path, &out.join(format!("{}.ssp", system.name)));
        let mut z = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
        let ssd = text(&mut z, "SystemStructure.ssd");
        assert_eq!(ssd, shipped::archive_ssd_text(system));
        assert!(
            ssd.contains(r#"<osp:FixedStepAlgorithm baseStepSize="0.001"/>"#),
            "{}",
            system.name
        );
        let ssv = format!("resources/{}.ssv", system.name);
        assert!(
            ssd.contains(&format!(r#"<ssd:ParameterBinding source="{ssv}"/>"#)),
            "{}",
            system.name
        );
        assert_eq!(text(&mut z, &ssv), shipped::ssv_text(system));
        for c in &system.components {
            assert_eq!(
                text(&mut z, &format!("resources/{}.fmu", c.model)),
                format!("fmu {}", c.model)
            );
        }
    }
    std::fs::remove_file(fmu_dir.join("Battery.fmu")).unwrap();
    let e = shipped::write_ssp_archives(&fmu_dir, &out).unwrap_err();
    assert!(
        e.message.contains("Battery.fmu") && e.message.contains("cargo run --release -p fmu-build"),
        "{e}"
    );
}

/// libcosim runs the committed `.ssd` files (FMUs from ../target/fmu) as it runs their
/// archives: the same inline bindings, the same base step.
#[test]
fn libcosim_runs_the_committed_ssd_as_its_archive() {
    let Some(fmu_dir) = fmus() else {
        return;
    };
    let Some(py) = python() else {
        return;
    };
    let dir = scratch("ssp-libcosim-ssd");
    let name = "six-motor-x-step";
    let ssp = archive(&fmu_dir, &dir, name);
    let ssd = manifest().join(format!("../systems/{name}.ssd"));
    let mut results = Vec::new();
    for (label, path) in [("ssp", &ssp), ("ssd", &ssd)] {
        let out = dir.join(format!("{label}.csv"));
        let printed = run_script(
            py,
            &[
                "libcosim".into(),
                path.display().to_string(),
                "0.5".into(),
                out.display().to_string(),
            ],
        );
        assert!(printed.contains("step_ns 1000000"), "{label}: {printed}");
        results.push(read_csv(&out));
    }
    for v in ["plant.z", "plant.x", "motor_1.rotor_speed"] {
        let (d, n) = max_gap(&column(&results[0], v), &column(&results[1], v));
        assert!(
            n == 500 && d == 0.0,
            "{v}: .ssd vs .ssp in libcosim: {d:e} over {n}"
        );
    }
    // Hovering at the bound 10 m at the bound trim speed.
    let z = column(&results[1], "plant.z");
    assert!((at(&z, 0.5) - 10.0).abs() < 1e-3, "{z:?}");
}
