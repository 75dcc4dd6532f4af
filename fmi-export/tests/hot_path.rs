//! The hot path (fmi2SetReal + fmi2DoStep + fmi2GetReal through the C ABI) many times on one
//! instance: every call returns fmi2OK and the output is exact at the end, so nothing in
//! the per-call checks (live-instance registry, state machine, value checks) drifts or
//! leaks state over a long run. Its speed is measured by the benchmark `cargo bench --bench
//! fmi_step` (`tools/bench fmi`), not here: a timed unit test measures the machine's load.

mod common;

use fmi_export::ffi::*;

fmi_export::export_fmus!(common::Gain);

#[test]
fn set_do_step_get_many_times_stays_exact() {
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
    let n = 200_000;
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
        let mut out = 0.0;
        for k in 0..n {
            let t = k as f64 * h;
            let v = k as f64;
            assert_eq!(fmi2SetReal(c, &u, 1, &v), 0);
            assert_eq!(fmi2DoStep(c, t, h, 1), 0);
            assert_eq!(fmi2GetReal(c, &y, 1, &mut out), 0);
        }
        assert_eq!(out, 2.0 * (n - 1) as f64);
        // fmi2LastSuccessfulTime: the end of the last step, tc + h as the host passed them.
        let mut last = 0.0;
        assert_eq!(fmi2GetRealStatus(c, 2, &mut last), 0);
        assert_eq!(last, (n - 1) as f64 * h + h);
        fmi2FreeInstance(c);
    }
}
