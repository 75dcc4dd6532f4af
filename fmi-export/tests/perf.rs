//! Throughput of the hot path (fmi2SetReal + fmi2DoStep + fmi2GetReal through the C ABI)
//! for a trivial model. Prints the rate; asserts a floor that even a debug build meets.
//! `cargo test --release -p fmi-export --test perf -- --nocapture` shows the real number.

mod common;

use std::time::Instant;

use fmi_export::ffi::*;

fmi_export::export_fmus!(common::Gain);

#[test]
fn do_step_throughput() {
    let d = fmi_export::definition::<common::Gain>().unwrap();
    let guid = std::ffi::CString::new(d.guid.clone()).unwrap();
    let (u, y) = (d.variable("u").unwrap().vr, d.variable("y").unwrap().vr);
    let funcs = Fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let n = if cfg!(debug_assertions) {
        200_000
    } else {
        5_000_000
    };
    unsafe {
        let c = fmi2Instantiate(
            c"p".as_ptr(),
            1,
            guid.as_ptr(),
            std::ptr::null(),
            &funcs,
            0,
            0,
        );
        assert!(!c.is_null());
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        let h = 1e-3;
        let start = Instant::now();
        let mut out = 0.0;
        for k in 0..n {
            let t = k as f64 * h;
            let v = k as f64;
            assert_eq!(fmi2SetReal(c, &u, 1, &v), 0);
            assert_eq!(fmi2DoStep(c, t, h, 1), 0);
            assert_eq!(fmi2GetReal(c, &y, 1, &mut out), 0);
        }
        let dt = start.elapsed().as_secs_f64();
        assert_eq!(out, 2.0 * (n - 1) as f64);
        fmi2FreeInstance(c);
        let rate = n as f64 / dt;
        println!(
            "set+doStep+get: {rate:.3e} steps/s ({:.1} ns/step)",
            1e9 / rate
        );
        assert!(rate > 1e5, "only {rate:.0} steps/s");
    }
}
