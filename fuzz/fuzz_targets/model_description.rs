//! Arbitrary bytes into the master's readers (master/tests/robust/readers.rs: model_description).
#![no_main]
#[path = "../../master/tests/robust/readers.rs"]
mod readers;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("fuzz-model_description-{}", std::process::id()));
    readers::model_description(data, &dir);
});
