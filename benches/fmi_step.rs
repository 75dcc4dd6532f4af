//! One plant fmi2DoStep of 1 ms through the C ABI, beside the in-process step it wraps.
//! `cargo bench --bench fmi_step` (or `tools/bench fmi`); needs the FMUs
//! (`cargo run --release -p fmu-build`).
//!
//! The FMU is the real archive `target/fmu/SixMotor.fmu` (and `Quadrotor.fmu`): unpacked into
//! a temporary folder, its `binaries/linux64/*.so` opened with dlopen, instantiated with the
//! GUID of its own modelDescription.xml and its `resources/` folder. One measured call is
//! what a master does per communication step: `fmi2SetReal` of the rotor speed inputs (one
//! call, all rotors), `fmi2DoStep(t, 1 ms)`, `fmi2GetReal` of every Real output (one call).
//! With the default `max_integration_step` (1 ms) a doStep is exactly one internal RK4 step,
//! so the peer is `Multirotor::advance(inputs, 1 ms, 1 ms)` on the same vehicle and state,
//! sampled alternately in this process.

#[path = "common/bench_util.rs"]
mod bench_util;

use bench_util::*;
use multirotor::dynamics::{Multirotor, PlantInputs, RigidBodyState};
use multirotor::{trim, Preset};
use nalgebra::Vector3;
use std::ffi::{c_char, c_int, c_void, CString};
use std::path::{Path, PathBuf};

type Component = *mut c_void;

#[repr(C)]
struct Callbacks {
    logger: *const c_void,
    allocate: *const c_void,
    free: *const c_void,
    step_finished: *const c_void,
    env: *const c_void,
}

extern "C" {
    fn dlopen(file: *const c_char, mode: c_int) -> *mut c_void;
    fn dlsym(handle: *mut c_void, name: *const c_char) -> *mut c_void;
    fn dlerror() -> *const c_char;
}
const RTLD_NOW: c_int = 2;
const RTLD_LOCAL: c_int = 0;

type Instantiate = unsafe extern "C" fn(
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const Callbacks,
    c_int,
    c_int,
) -> Component;
type Setup = unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> c_int;
type Mode = unsafe extern "C" fn(Component) -> c_int;
type SetReal = unsafe extern "C" fn(Component, *const u32, usize, *const f64) -> c_int;
type GetReal = unsafe extern "C" fn(Component, *const u32, usize, *mut f64) -> c_int;
type DoStep = unsafe extern "C" fn(Component, f64, f64, c_int) -> c_int;
type Free = unsafe extern "C" fn(Component);

struct Api {
    instantiate: Instantiate,
    setup: Setup,
    enter: Mode,
    exit: Mode,
    set_real: SetReal,
    get_real: GetReal,
    do_step: DoStep,
    free: Free,
}

unsafe fn symbol<T: Copy>(lib: *mut c_void, name: &str) -> T {
    let c = CString::new(name).unwrap();
    let p = dlsym(lib, c.as_ptr());
    assert!(!p.is_null(), "{name} not exported");
    std::mem::transmute_copy(&p)
}

/// What the benchmark needs of a modelDescription.xml.
struct Description {
    guid: String,
    model_identifier: String,
    /// (name, value reference, causality) of the Real variables.
    reals: Vec<(String, u32, String)>,
}

fn attribute(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let end = tag[start..].find('"')? + start;
    Some(tag[start..end].to_string())
}

fn read_description(text: &str) -> Description {
    let root = &text[text
        .find("<fmiModelDescription")
        .expect("fmiModelDescription")..];
    let guid = attribute(root, "guid").expect("guid");
    let cs = &text[text.find("<CoSimulation").expect("CoSimulation")..];
    let model_identifier = attribute(cs, "modelIdentifier").expect("modelIdentifier");
    let mut reals = Vec::new();
    for chunk in text.split("<ScalarVariable").skip(1) {
        let tag = &chunk[..chunk.find('>').unwrap()];
        let body = &chunk[..chunk.find("</ScalarVariable>").unwrap_or(chunk.len())];
        if !body.contains("<Real") {
            continue;
        }
        reals.push((
            attribute(tag, "name").unwrap(),
            attribute(tag, "valueReference").unwrap().parse().unwrap(),
            attribute(tag, "causality").unwrap_or_else(|| "local".into()),
        ));
    }
    Description {
        guid,
        model_identifier,
        reals,
    }
}

/// An unpacked FMU with its library open.
struct Unpacked {
    dir: PathBuf,
    api: Api,
    desc: Description,
}

impl Drop for Unpacked {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn unpack(fmu: &Path) -> Unpacked {
    let dir = std::env::temp_dir().join(format!(
        "multirotor-bench-{}-{}",
        std::process::id(),
        fmu.file_stem().unwrap().to_string_lossy()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let ok = std::process::Command::new("unzip")
        .args(["-q", "-o"])
        .arg(fmu)
        .arg("-d")
        .arg(&dir)
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
        || std::process::Command::new("python3")
            .args(["-m", "zipfile", "-e"])
            .arg(fmu)
            .arg(&dir)
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
    assert!(
        ok,
        "cannot unpack {} (needs unzip or python3)",
        fmu.display()
    );
    let desc =
        read_description(&std::fs::read_to_string(dir.join("modelDescription.xml")).unwrap());
    let so = dir
        .join("binaries/linux64")
        .join(format!("{}.so", desc.model_identifier));
    let path = CString::new(so.to_str().unwrap()).unwrap();
    let api = unsafe {
        let lib = dlopen(path.as_ptr(), RTLD_NOW | RTLD_LOCAL);
        if lib.is_null() {
            panic!(
                "dlopen {}: {}",
                so.display(),
                std::ffi::CStr::from_ptr(dlerror()).to_string_lossy()
            );
        }
        Api {
            instantiate: symbol(lib, "fmi2Instantiate"),
            setup: symbol(lib, "fmi2SetupExperiment"),
            enter: symbol(lib, "fmi2EnterInitializationMode"),
            exit: symbol(lib, "fmi2ExitInitializationMode"),
            set_real: symbol(lib, "fmi2SetReal"),
            get_real: symbol(lib, "fmi2GetReal"),
            do_step: symbol(lib, "fmi2DoStep"),
            free: symbol(lib, "fmi2FreeInstance"),
        }
    };
    Unpacked { dir, api, desc }
}

/// One initialised plant instance hovering at 5 m at the hover trim of `preset`.
struct PlantFmu<'a> {
    fmu: &'a Unpacked,
    c: Component,
    t: f64,
    input_vrs: Vec<u32>,
    inputs: Vec<f64>,
    output_vrs: Vec<u32>,
    outputs: Vec<f64>,
}

impl<'a> PlantFmu<'a> {
    fn new(fmu: &'a Unpacked, speeds: &[f64]) -> Self {
        let vr = |n: &str| {
            fmu.desc
                .reals
                .iter()
                .find(|(name, _, _)| name == n)
                .unwrap_or_else(|| panic!("no variable {n}"))
                .1
        };
        let callbacks = Callbacks {
            logger: std::ptr::null(),
            allocate: std::ptr::null(),
            free: std::ptr::null(),
            step_finished: std::ptr::null(),
            env: std::ptr::null(),
        };
        let name = CString::new("plant").unwrap();
        let guid = CString::new(fmu.desc.guid.clone()).unwrap();
        let resources = CString::new(format!("file://{}/resources", fmu.dir.display())).unwrap();
        let api = &fmu.api;
        unsafe {
            let c = (api.instantiate)(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                resources.as_ptr(),
                &callbacks,
                0,
                0,
            );
            assert!(!c.is_null(), "fmi2Instantiate failed");
            assert_eq!((api.setup)(c, 0, 0.0, 0.0, 0, 0.0), 0);
            assert_eq!((api.enter)(c), 0);
            let z = [vr("z_start")];
            assert_eq!((api.set_real)(c, z.as_ptr(), 1, [5.0].as_ptr()), 0);
            let input_vrs: Vec<u32> = (1..=speeds.len())
                .map(|i| vr(&format!("rotor_speed_{i}")))
                .collect();
            assert_eq!(
                (api.set_real)(c, input_vrs.as_ptr(), speeds.len(), speeds.as_ptr()),
                0
            );
            assert_eq!((api.exit)(c), 0);
            let output_vrs: Vec<u32> = fmu
                .desc
                .reals
                .iter()
                .filter(|(_, _, causality)| causality == "output")
                .map(|(_, vr, _)| *vr)
                .collect();
            PlantFmu {
                fmu,
                c,
                t: 0.0,
                inputs: speeds.to_vec(),
                input_vrs,
                outputs: vec![0.0; output_vrs.len()],
                output_vrs,
            }
        }
    }

    /// Set the rotor speeds, one doStep of `h`, get every Real output.
    #[inline(never)]
    fn step(&mut self, h: f64) {
        let api = &self.fmu.api;
        unsafe {
            let s = (api.set_real)(
                self.c,
                self.input_vrs.as_ptr(),
                self.inputs.len(),
                self.inputs.as_ptr(),
            );
            let d = (api.do_step)(self.c, self.t, h, 1);
            let g = (api.get_real)(
                self.c,
                self.output_vrs.as_ptr(),
                self.output_vrs.len(),
                self.outputs.as_mut_ptr(),
            );
            debug_assert!(s == 0 && d == 0 && g == 0);
            if s | d | g != 0 {
                panic!("fmi2 status {s} {d} {g} at t = {}", self.t);
            }
        }
        self.t += h;
        keep(&self.outputs);
    }
}

impl Drop for PlantFmu<'_> {
    fn drop(&mut self) {
        unsafe { (self.fmu.api.free)(self.c) }
    }
}

fn main() {
    let samples: usize = std::env::var("BENCH_SAMPLES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(21);
    println!("machine: {}", machine());
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (fmu_name, preset) in [("SixMotor", "six-motor"), ("Quadrotor", "syma-x5c")] {
        let path = root.join("target/fmu").join(format!("{fmu_name}.fmu"));
        if !path.is_file() {
            println!(
                "SKIP {fmu_name}: {} missing (cargo run --release -p fmu-build)",
                path.display()
            );
            continue;
        }
        let fmu = unpack(&path);
        let vehicle = Preset::shipped(preset).unwrap().build().unwrap();
        let speeds = trim::hover(&vehicle).unwrap().rotor_speeds_rad_s;
        let rotors = speeds.len();
        let mut plant = PlantFmu::new(&fmu, &speeds);
        let initial = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 5.0), 0.0, 0.0, 0.0);
        let mut in_process = Multirotor::new(vehicle.airframe.clone(), initial);
        let mut in_process_outputs = Multirotor::new(vehicle.airframe.clone(), initial);
        let inputs = PlantInputs::hovering(speeds.clone());
        println!(
            "\n== {fmu_name} ({rotors} rotors, preset {preset}): {} Real outputs per step ==",
            plant.output_vrs.len()
        );
        let h = 1e-3;
        let mut fmi = || plant.step(h);
        let mut rk4 = || in_process.advance(keep(&inputs), h, h);
        // What the plant FMU computes per step: the step and one more right-hand side at the
        // new state for the outputs (specific force, angular acceleration), with the rotor
        // terms of the held speeds computed once for both.
        let mut rk4_and_outputs = || {
            keep(in_process_outputs.advance_and_evaluate(keep(&inputs), h, h));
        };
        let r = interleaved(
            samples,
            20.0,
            &mut [&mut fmi, &mut rk4, &mut rk4_and_outputs],
        );
        let tag = fmu_name.to_lowercase();
        report(
            &format!("{tag}: set+fmi2DoStep(1 ms)+get via C ABI"),
            &stats(&r[0]),
        );
        report(
            &format!("{tag}: in-process rk4 step (advance)"),
            &stats(&r[1]),
        );
        report(
            &format!("{tag}: in-process rk4 step + outputs' evaluation"),
            &stats(&r[2]),
        );
        report_ratio(
            &format!("{tag}: fmi doStep / in-process rk4 step"),
            &ratios(&r[0], &r[1]),
        );
        report_ratio(
            &format!("{tag}: fmi doStep / rk4 step + outputs' evaluation"),
            &ratios(&r[0], &r[2]),
        );
        drop(plant);
        // Same answer as in process (a sanity check of what was timed, not a test).
        let mut check = PlantFmu::new(&fmu, &speeds);
        let mut reference = Multirotor::new(vehicle.airframe.clone(), initial);
        for _ in 0..1000 {
            check.step(h);
            reference.advance(&inputs, h, h);
        }
        let z_vr = fmu.desc.reals.iter().find(|v| v.0 == "z").unwrap().1;
        let z_index = check.output_vrs.iter().position(|&v| v == z_vr).unwrap();
        println!(
            "check: after 1 s, FMU z = {:.15}, in-process z = {:.15} (difference {:e})",
            check.outputs[z_index],
            reference.state.position_m.z,
            check.outputs[z_index] - reference.state.position_m.z
        );
    }
}
