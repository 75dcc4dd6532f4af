//! The independent validators accept every FMU: `fmpy validate` reports no problems and
//! `fmutool -input X.fmu -check` finds the FMU compliant with no semantic error. The FMUs
//! tested are the ones the library registers, and each must carry the GUID of the library
//! the tests were built from (else the FMU is stale and the result would mean nothing).

mod common;

use common::{fmu_path, model_ids, require_fmus_and_venv, venv_bin};
use std::process::Command;

fn run(tool: &str, args: &[&str]) -> (bool, String) {
    let output = Command::new(venv_bin(tool))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("run {tool}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    (output.status.success(), text)
}

/// A stale FMU is a hard failure here (the other tests skip on it outside CI), so that a
/// forgotten `fmu-build` is reported once and clearly.
#[test]
fn built_fmus_match_this_library() {
    let ids = model_ids();
    if !(common::require_venv(&[]) && common::require_fmus(&ids)) {
        return;
    }
    let stale = common::stale_fmus(&ids);
    assert!(
        stale.is_empty(),
        "stale FMUs: expected {}. Run `cargo run --release -p fmu-build`",
        stale.join(", ")
    );
}

#[test]
fn fmpy_validate_reports_no_problems() {
    let ids = model_ids();
    if !require_fmus_and_venv(&ids, &["fmpy"]) {
        return;
    }
    let mut failures = Vec::new();
    for id in &ids {
        let path = fmu_path(id).display().to_string();
        let (ok, text) = run("fmpy", &["validate", &path]);
        // fmpy prints "No problems found." or "Found N problems:" followed by the list.
        let clean = text.trim() == "No problems found.";
        if !ok || !clean {
            failures.push(format!("{id}: fmpy validate (exit ok: {ok}):\n{text}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn fmutool_check_passes() {
    let ids = model_ids();
    if !require_fmus_and_venv(&ids, &["fmutool"]) {
        return;
    }
    let mut failures = Vec::new();
    for id in &ids {
        let path = fmu_path(id).display().to_string();
        let (ok, text) = run("fmutool", &["-input", &path, "-check"]);
        let compliant = text.contains("This FMU seems to be compliant with FMI-2.0.");
        let semantic = text.contains("No semantic error against the FMI-2");
        let complaints: Vec<&str> = text
            .lines()
            .filter(|l| {
                l.starts_with("ERROR") || l.starts_with("WARNING") || l.starts_with("CRITICAL")
            })
            .collect();
        if !ok || !compliant || !semantic || !complaints.is_empty() {
            failures.push(format!(
                "{id}: fmutool -check (exit ok: {ok}, compliant: {compliant}, no semantic error: {semantic}, complaints: {complaints:?}):\n{text}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
