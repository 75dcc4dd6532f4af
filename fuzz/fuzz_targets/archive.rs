//! Arbitrary bytes into the master's readers (the test kit's `readers`: archive).
#![no_main]
use multirotor_test_kit::readers;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("fuzz-archive-{}", std::process::id()));
    readers::archive(data, &dir);
});
