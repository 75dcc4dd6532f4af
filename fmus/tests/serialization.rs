//! Serialized FMU states restore in a fresh process: tests/python/serialize_save.py runs each
//! FMU in fmpy, serializes its state after some steps and records how it continues;
//! tests/python/serialize_restore.py, a new process, feeds a fresh instance truncated and
//! garbage images (which must be refused with a logged message), then restores the real
//! bytes and continues with the same inputs: the outputs must match bit for bit. The
//! restoring instance is initialized with the same start values first (what hosts do), and
//! also an instance that was only instantiated: every model carries its configuration in its
//! state and the layer carries the parameters.

mod common;

use common::{
    fmu_path, input_schedule, json_f64, json_str, model_ids, parse_tables, real_outputs,
    require_fmus_and_venv, run_python, scratch_dir, Table,
};

const DT: f64 = 1e-3;
const BEFORE: usize = 150;
const AFTER: usize = 200;

fn case_json(id: &str) -> String {
    let def = multirotor_fmus::registered_models()
        .by_identifier(id)
        .unwrap();
    let mut start = Vec::new();
    if def.variable("z_start").is_some() {
        start.push("\"z_start\": 1.0".to_string());
    }
    // After the save (steps 150..350).
    for (name, x) in common::active_parameters(id, 0.25) {
        start.push(format!("{}: {}", json_str(name), json_f64(x)));
    }
    if def.variable("imu_bias_enabled").is_some() {
        // The IMU noise is part of the state that must survive the trip.
        start.push("\"imu_bias_enabled\": true".to_string());
    }
    let schedule: Vec<String> = input_schedule(id)
        .iter()
        .map(|(k, values)| {
            let values: Vec<String> = values
                .iter()
                .map(|(n, x)| format!("{}: {}", json_str(n), json_f64(*x)))
                .collect();
            format!("[{k}, {{{}}}]", values.join(", "))
        })
        .collect();
    let outputs: Vec<String> = real_outputs(def).iter().map(|o| json_str(o)).collect();
    format!(
        "{{\"name\": {}, \"fmu\": {}, \"dt\": {}, \"steps_before\": {BEFORE}, \"steps_after\": {AFTER}, \"cold\": true, \"start_values\": {{{}}}, \"schedule\": [{}], \"outputs\": [{}]}}",
        json_str(id),
        json_str(&fmu_path(id).display().to_string()),
        json_f64(DT),
        start.join(", "),
        schedule.join(", "),
        outputs.join(", ")
    )
}

fn read_table(path: &std::path::Path) -> Table {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    parse_tables(&text).remove(0).1
}

#[test]
fn serialized_state_restores_in_a_fresh_process_bit_for_bit() {
    let ids = model_ids();
    if !require_fmus_and_venv(&ids, &[]) {
        return;
    }
    let dir = scratch_dir("serialization");
    let spec = dir.join("spec.json");
    let cases: Vec<String> = ids.iter().map(|id| case_json(id)).collect();
    std::fs::write(&spec, format!("{{\"cases\": [{}]}}", cases.join(",\n"))).unwrap();
    run_python("serialize_save.py", &[&spec, &dir]);
    let restore_log = run_python("serialize_restore.py", &[&spec, &dir]);

    for id in &ids {
        let continued = read_table(&dir.join(format!("{id}.continued.txt")));
        for (how, file) in [
            ("an initialized", "restored"),
            ("a never-initialized", "cold"),
        ] {
            let restored = read_table(&dir.join(format!("{id}.{file}.txt")));
            assert_eq!(continued.columns, restored.columns, "{id}");
            assert_eq!(continued.rows.len(), AFTER, "{id}");
            assert_eq!(restored.rows.len(), AFTER, "{id}");
            for (k, (a, b)) in continued.rows.iter().zip(&restored.rows).enumerate() {
                for (c, (x, y)) in a.iter().zip(b).enumerate() {
                    assert!(
                        x.to_bits() == y.to_bits(),
                        "{id}: step {} after restoring into {how} instance of a second process: {} = {y}, the first process had {x}",
                        BEFORE + k,
                        continued.columns[c]
                    );
                }
            }
        }
        // Not a comparison of constants: the outputs move after the save.
        assert!(
            continued.rows[0][1..] != continued.rows[AFTER - 1][1..]
                || input_schedule(id).is_empty(),
            "{id}: nothing changed after the save"
        );
        for what in ["truncated", "garbage"] {
            assert!(
                restore_log.contains(&format!("{id} REFUSED {what}")),
                "{id}: {what} state image not refused:\n{restore_log}"
            );
        }
    }
    // Each refusal came with the FMU's own message through the host's logger.
    let messages = restore_log
        .lines()
        .filter(|l| l.contains("fmi2DeSerializeFMUstate: "))
        .count();
    assert!(
        messages >= 2 * ids.len(),
        "expected a logged fmi2DeSerializeFMUstate message per refusal:\n{restore_log}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
