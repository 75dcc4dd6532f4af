//! Calls on a freed instance or a pointer that was never an instance return fmi2Error
//! without reading the memory behind it: the layer keeps the set of live instances and
//! checks it before every dereference. One test in its own binary, so that no other test
//! thread can be handed the freed address by the allocator meanwhile.

mod common;

use common::Oscillator;
use fmi_export::ffi::*;
use std::ffi::{c_char, c_int, c_void, CString};
use std::ptr::null;

fmi_export::export_fmus!(Oscillator);

const OK: c_int = 0;
const ERROR: c_int = 3;

unsafe extern "C" fn quiet(
    _env: *mut c_void,
    _name: *const c_char,
    _status: c_int,
    _category: *const c_char,
    _fmt: *const c_char,
    _message: *const c_char,
) {
}

#[test]
fn calls_on_a_freed_or_wild_instance_return_error() {
    let logger: Fmi2CallbackLogger = host_logger(quiet);
    let functions = Fmi2CallbackFunctions {
        logger,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let guid = CString::new(
        registered_models()
            .by_identifier("Oscillator")
            .unwrap()
            .guid
            .clone(),
    )
    .unwrap();
    let instantiate = |name: &std::ffi::CStr| unsafe {
        let c = fmi2Instantiate(
            name.as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            null(),
            &functions,
            FMI2_FALSE,
            FMI2_FALSE,
        );
        assert!(!c.is_null(), "fmi2Instantiate({name:?}) failed");
        c
    };
    unsafe {
        let c = instantiate(c"freed");
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2ExitInitializationMode(c), OK);
        assert_eq!(fmi2DoStep(c, 0.0, 0.01, FMI2_TRUE), OK);
        // A byte copy of a live instance would pass any check of its bytes, but it is not an
        // instance the library returned: refused, and not written.
        let words = std::mem::size_of::<fmi_export::Instance>().div_ceil(8);
        let mut copy = vec![0u64; words];
        std::ptr::copy_nonoverlapping(c as *const u64, copy.as_mut_ptr(), words);
        let before = copy.clone();
        let forged = copy.as_mut_ptr() as fmi2Component;
        assert_eq!(fmi2DoStep(forged, 0.01, 0.01, FMI2_TRUE), ERROR);
        assert_eq!(copy, before, "the forged instance was stepped");
        fmi2FreeInstance(forged);
        assert_eq!(copy, before, "the forged instance was freed");
        fmi2FreeInstance(c);
        // The freed instance: refused, not dereferenced (valgrind/ASan would report any read
        // of its freed memory; tools/robustness/run runs this test under memcheck).
        assert_eq!(fmi2DoStep(c, 0.01, 0.01, FMI2_TRUE), ERROR);
        let mut x = 0.0;
        assert_eq!(fmi2GetReal(c, &0, 1, &mut x), ERROR);
        assert_eq!(fmi2Reset(c), ERROR);
        // Freeing twice does nothing.
        fmi2FreeInstance(c);
        // A pointer that was never an instance, to memory that would pass for one if only
        // its bytes were checked (here: zeros, and an arbitrary address never touched).
        let mut fake = vec![0u64; 4096];
        let wild = fake.as_mut_ptr() as fmi2Component;
        assert_eq!(fmi2DoStep(wild, 0.0, 0.01, FMI2_TRUE), ERROR);
        assert_eq!(fmi2Terminate(0x10 as fmi2Component), ERROR);
        fmi2FreeInstance(0x10 as fmi2Component);
        assert!(fake.iter().all(|&w| w == 0), "the wild memory was written");
        // A new instance still works after all that.
        let d = instantiate(c"after");
        assert_eq!(fmi2SetupExperiment(d, 0, 0.0, 0.0, 0, 0.0), OK);
        fmi2FreeInstance(d);
        // More instances than the layer's cache of recently checked addresses (8), used in
        // turn so that the cache fills and cycles, then every third freed: the freed ones are
        // refused (whether or not their address was cached), the others still work.
        let many: Vec<fmi2Component> = (0..12)
            .map(|_| {
                let c = instantiate(c"many");
                assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
                assert_eq!(fmi2EnterInitializationMode(c), OK);
                assert_eq!(fmi2ExitInitializationMode(c), OK);
                c
            })
            .collect();
        for round in 0..3 {
            for &c in &many {
                assert_eq!(fmi2DoStep(c, 0.01 * round as f64, 0.01, FMI2_TRUE), OK);
            }
        }
        for (k, &c) in many.iter().enumerate().rev() {
            if k % 3 == 0 {
                fmi2FreeInstance(c);
            }
        }
        for round in 3..5 {
            for (k, &c) in many.iter().enumerate() {
                let expected = if k % 3 == 0 { ERROR } else { OK };
                assert_eq!(
                    fmi2DoStep(c, 0.01 * round as f64, 0.01, FMI2_TRUE),
                    expected,
                    "instance {k} in round {round}"
                );
            }
        }
        for (k, &c) in many.iter().enumerate() {
            if k % 3 != 0 {
                fmi2FreeInstance(c);
            }
            assert_eq!(fmi2Reset(c), ERROR, "instance {k} after all are freed");
        }
    }
}
