//! Seeded fuzzing of the master's readers with mutated real inputs (the shipped `.ssd`
//! systems, `master/tests/data`, `modelDescription/*.xml`, real `.fmu`/`.ssp` archives) and
//! random bytes: every input gives Ok or a named error, no panic, nothing written outside
//! the scratch folder. The cases are the test kit's `readers` module, shared with the
//! libFuzzer targets of `fuzz/`. `ROBUST_FUZZ_RUNS=N` sets the mutations per seed file
//! (default 40).

use multirotor_test_kit::master::scratch;
use multirotor_test_kit::readers::{self, Mutator};
use std::path::PathBuf;

fn runs() -> usize {
    std::env::var("ROBUST_FUZZ_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(40)
}

fn files(dir: &str, ext: &str) -> Vec<PathBuf> {
    let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&d)
        .map(|r| r.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    v.retain(|p| p.extension().is_some_and(|e| e == ext));
    v.sort();
    v
}

#[test]
fn mutated_ssd_and_ssv_files_are_refused_by_name_or_read() {
    let dir = scratch("robust-ssd");
    let mut seeds = files("../systems", "ssd");
    seeds.extend(files("tests/data", "ssd"));
    seeds.extend(files("tests/data", "ssv"));
    assert!(seeds.len() >= 5, "{seeds:?}");
    let mut m = Mutator(7);
    let mut n = 0;
    for s in &seeds {
        let bytes = std::fs::read(s).unwrap();
        for _ in 0..runs() {
            readers::ssd(&m.mutate(&bytes), &dir.join("case"));
            n += 1;
        }
    }
    for _ in 0..runs() {
        let len = m.below(400);
        let junk: Vec<u8> = (0..len).map(|_| m.next_u64() as u8).collect();
        readers::ssd(&junk, &dir.join("case"));
        n += 1;
    }
    eprintln!("ssd/ssv reader: {n} inputs, no panic");
}

#[test]
fn mutated_model_descriptions_are_refused_by_name() {
    let dir = scratch("robust-md");
    let seeds = files("../modelDescription", "xml");
    // The seeds are the project's committed model descriptions, whatever their number.
    assert!(!seeds.is_empty(), "no modelDescription/*.xml to mutate");
    let mut m = Mutator(11);
    let mut n = 0;
    for s in &seeds {
        let bytes = std::fs::read(s).unwrap();
        readers::model_description(&bytes, &dir.join("case"));
        for _ in 0..runs() / 2 {
            readers::model_description(&m.mutate(&bytes), &dir.join("case"));
            n += 1;
        }
    }
    eprintln!("modelDescription reader: {n} inputs, no panic");
}

#[test]
fn mutated_archives_are_refused_and_nothing_escapes() {
    let dir = scratch("robust-zip");
    let mut seeds: Vec<Vec<u8>> = Vec::new();
    // A small real archive: an SSP with one .ssd and a tiny FMU inside.
    {
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut z = zip::ZipWriter::new(&mut buf);
        let o = zip::write::SimpleFileOptions::default();
        use std::io::Write;
        z.start_file("SystemStructure.ssd", o).unwrap();
        z.write_all(&std::fs::read(multirotor_test_kit::master::data("pd_sampled.ssd")).unwrap())
            .unwrap();
        z.start_file("resources/a.txt", o).unwrap();
        z.write_all(b"hello").unwrap();
        z.add_directory("resources/sub", o).unwrap();
        z.finish().unwrap();
        seeds.push(buf.into_inner());
    }
    let mut m = Mutator(13);
    let mut n = 0;
    for s in &seeds {
        for _ in 0..runs() * 3 {
            readers::archive(&m.mutate(s), &dir.join("case"));
            n += 1;
        }
    }
    eprintln!("archive reader: {n} inputs, no panic, nothing outside the folder");
}
