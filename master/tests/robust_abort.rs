//! A hostile FMU that calls abort() inside fmi2DoStep (a tiny C FMU built with gcc).
//!
//! The master loads FMUs in process (as fmpy and libcosim do), so an abort() kills the
//! master with SIGABRT: nothing can report it by name from inside. This test pins down what
//! is true then: the process ends by the signal, not by a hang; nothing was written outside
//! the working folder; the rows computed before the abort are in the CSV (each row is flushed
//! before the next step) and `<csv>.error.txt` marks them as partial. Running untrusted FMUs
//! in a child process, so that the master survives an abort and names the FMU, is future
//! work (fuzz/README.md).

mod common;
use common::scratch;
use std::io::Write;
use std::os::unix::process::ExitStatusExt;
use std::process::Command;

const MD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Aborter" guid="{abort}">
  <CoSimulation modelIdentifier="Aborter"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1" dependencies=""/></Outputs></ModelStructure>
</fmiModelDescription>"#;

#[test]
fn an_fmu_that_aborts_kills_the_in_process_master_by_signal_and_nothing_escapes() {
    if Command::new("gcc").arg("--version").output().is_err() {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "gcc missing");
        eprintln!("notice: skipping: gcc missing");
        return;
    }
    let dir = scratch("abort");
    let so = dir.join("Aborter.so");
    let src = common::manifest().join("tests/robust/abort_fmu.c");
    let o = Command::new("gcc")
        .args(["-shared", "-fPIC", "-O1", "-o"])
        .arg(&so)
        .arg(&src)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fmu = dir.join("Aborter.fmu");
    {
        let mut z = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
        let opts = zip::write::SimpleFileOptions::default();
        z.start_file("modelDescription.xml", opts).unwrap();
        z.write_all(MD.as_bytes()).unwrap();
        z.start_file("binaries/linux64/Aborter.so", opts).unwrap();
        z.write_all(&std::fs::read(&so).unwrap()).unwrap();
        z.finish().unwrap();
    }
    let ssd = dir.join("s.ssd");
    std::fs::write(&ssd, r#"<ssd:SystemStructureDescription version="1.0" name="s" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"><ssd:System name="s"><ssd:Elements><ssd:Component name="aborter" source="Aborter.fmu"/></ssd:Elements></ssd:System><ssd:DefaultExperiment startTime="0" stopTime="1"/></ssd:SystemStructureDescription>"#).unwrap();
    let work = dir.join("work");
    std::fs::create_dir_all(&work).unwrap();
    let out = work.join("r.csv");
    let before: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let started = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_cosim"))
        .current_dir(&work)
        .args(["run", ssd.to_str().unwrap(), "--step", "0.1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    eprintln!(
        "status {:?}, stderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(started.elapsed().as_secs() < 60, "no hang");
    assert_eq!(
        o.status.signal(),
        Some(6),
        "killed by SIGABRT: {:?}",
        o.status
    );
    // Nothing new beside the inputs: whatever the run left is inside the working folder.
    let after: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(before, after);
    assert!(!dir.parent().unwrap().join("r.csv").exists());
    // The rows before the abort (t = 0 .. 0.5) are on disk, and the marker says the run
    // did not finish.
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    eprintln!("CSV after the abort:\n{text}");
    assert_eq!(rows.len(), 6, "{text}");
    assert!(rows[5].starts_with("0.5"), "{text}");
    let marker = std::fs::read_to_string(cosim::results::error_file_for(&out)).unwrap();
    assert!(
        marker.contains("not finished") && marker.contains("partial"),
        "{marker}"
    );
}
