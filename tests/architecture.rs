//! The workspace's layering rules (ARCHITECTURE.md), checked on `cargo metadata`: which
//! crate of the workspace may depend on which, and which crates the FMU library may never
//! link. A rule broken by a manifest edit fails here with the crate, the dependency and the
//! rule it breaks.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// The workspace crates each crate may depend on (normal, build and dev dependencies alike,
/// except a dev-dependency on a crate of [`DEV_ONLY`]): the layering of ARCHITECTURE.md. A
/// crate missing here is itself a violation, so a new crate has to be placed in the layering
/// before it builds green.
const ALLOWED_WORKSPACE_DEPENDENCIES: &[(&str, &[&str])] = &[
    ("multirotor", &[]),
    ("fmi-export", &[]),
    ("cosim", &[]),
    ("multirotor-fmus", &["multirotor", "fmi-export"]),
    ("multirotor-analysis", &["multirotor"]),
    (
        "multirotor-experiments",
        &["multirotor", "multirotor-analysis", "cosim"],
    ),
    // The Python package of the sweep's Ray engine: the experiments' batch run for Python.
    ("multirotor-sweep-py", &["multirotor-experiments"]),
    (
        "fmu-build",
        &["multirotor", "multirotor-fmus", "fmi-export"],
    ),
    (
        "multirotor-cli",
        &[
            "multirotor",
            "multirotor-analysis",
            "multirotor-experiments",
            "multirotor-fmus",
            "fmi-export",
            "cosim",
        ],
    ),
    // The master only through the kit's `readers` feature, which the master's tests and the
    // fuzz targets enable: every other crate's tests build the kit without it.
    ("multirotor-test-kit", &["cosim"]),
];

/// Crates for tests only: every workspace crate may take them as a dev-dependency, and no
/// normal or build dependency may reach them, so that no library, binary or FMU ever links
/// test code.
const DEV_ONLY: &[&str] = &["multirotor-test-kit"];

/// Crates that must not be in the FMU library's dependency tree (normal dependencies,
/// transitively): the command line, plotting, statistics, JSON, and the crates above the
/// physics core. Every FMU carries the library, so these would be dead weight in each, and
/// an analysis crate in an FMU means a layering mistake.
const FORBIDDEN_IN_FMU_LIBRARY: &[&str] = &[
    "clap",
    "plotters",
    "statrs",
    "serde_json",
    "multirotor-analysis",
    "multirotor-experiments",
    "cosim",
    "multirotor-cli",
];

/// The external crates the physics core may use: the maths and preset reading.
const CORE_EXTERNAL_DEPENDENCIES: &[&str] = &["nalgebra", "serde", "toml"];

/// What the rules need of `cargo metadata`: per workspace crate its declared dependencies
/// (name, kind), and the resolved normal-dependency graph by crate name.
struct Workspace {
    declared: BTreeMap<String, Vec<(String, String)>>,
    resolved_normal: BTreeMap<String, BTreeSet<String>>,
}

fn metadata() -> serde_json::Value {
    let host = host_triple();
    let output = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--filter-platform",
            &host,
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("running cargo metadata");
    assert!(
        output.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("cargo metadata prints JSON")
}

fn host_triple() -> String {
    let output = Command::new("rustc")
        .arg("-vV")
        .output()
        .expect("running rustc -vV");
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: ").map(str::to_string))
        .expect("rustc -vV names the host")
}

fn workspace(metadata: &serde_json::Value) -> Workspace {
    let members: BTreeSet<&str> = metadata["workspace_members"]
        .as_array()
        .expect("workspace_members")
        .iter()
        .filter_map(|m| m.as_str())
        .collect();
    let mut names = BTreeMap::new();
    let mut declared = BTreeMap::new();
    for package in metadata["packages"].as_array().expect("packages") {
        let id = package["id"].as_str().unwrap_or_default();
        let name = package["name"].as_str().unwrap_or_default().to_string();
        names.insert(id.to_string(), name.clone());
        if members.contains(id) {
            let dependencies = package["dependencies"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|d| {
                    (
                        d["name"].as_str().unwrap_or_default().to_string(),
                        d["kind"].as_str().unwrap_or("normal").to_string(),
                    )
                })
                .collect();
            declared.insert(name, dependencies);
        }
    }
    let mut resolved_normal = BTreeMap::new();
    for node in metadata["resolve"]["nodes"].as_array().expect("resolve") {
        let name = names[node["id"].as_str().unwrap_or_default()].clone();
        let normal = node["deps"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|d| {
                d["dep_kinds"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .any(|k| k["kind"].is_null())
            })
            .filter_map(|d| names.get(d["pkg"].as_str().unwrap_or_default()).cloned())
            .collect();
        resolved_normal.insert(name, normal);
    }
    Workspace {
        declared,
        resolved_normal,
    }
}

/// `name` and every crate its normal dependencies reach, transitively.
fn normal_closure(ws: &Workspace, name: &str) -> BTreeSet<String> {
    let mut reached = BTreeSet::new();
    let mut pending = vec![name.to_string()];
    while let Some(name) = pending.pop() {
        if reached.insert(name.clone()) {
            pending.extend(ws.resolved_normal.get(&name).into_iter().flatten().cloned());
        }
    }
    reached
}

/// Every rule broken, one line each; empty when the layering holds.
fn violations(ws: &Workspace) -> Vec<String> {
    let allowed: BTreeMap<&str, &[&str]> = ALLOWED_WORKSPACE_DEPENDENCIES.iter().copied().collect();
    let mut broken = Vec::new();
    for (name, dependencies) in &ws.declared {
        let Some(allowed_here) = allowed.get(name.as_str()) else {
            broken.push(format!(
                "crate `{name}` is not placed in the layering (ARCHITECTURE.md, tests/architecture.rs)"
            ));
            continue;
        };
        for (dependency, kind) in dependencies {
            if DEV_ONLY.contains(&dependency.as_str()) {
                if kind != "dev" {
                    broken.push(format!(
                        "`{name}` depends on the dev-only `{dependency}` ({kind}): only a dev-dependency may"
                    ));
                }
                continue;
            }
            if ws.declared.contains_key(dependency) && !allowed_here.contains(&dependency.as_str())
            {
                broken.push(format!(
                    "`{name}` depends on `{dependency}` ({kind}): allowed are {allowed_here:?}"
                ));
            }
        }
    }
    if let Some(core) = ws.declared.get("multirotor") {
        for (dependency, kind) in core {
            if kind == "normal" && !CORE_EXTERNAL_DEPENDENCIES.contains(&dependency.as_str()) {
                broken.push(format!(
                    "the physics core depends on `{dependency}`: allowed are {CORE_EXTERNAL_DEPENDENCIES:?}"
                ));
            }
        }
    }
    for name in ws.declared.keys() {
        if DEV_ONLY.contains(&name.as_str()) {
            continue;
        }
        let reached = normal_closure(ws, name);
        for dev_only in DEV_ONLY {
            if reached.contains(*dev_only) {
                broken.push(format!(
                    "the normal dependencies of `{name}` reach the dev-only `{dev_only}`"
                ));
            }
        }
    }
    let reached = normal_closure(ws, "multirotor-fmus");
    for forbidden in FORBIDDEN_IN_FMU_LIBRARY {
        if reached.contains(*forbidden) {
            broken.push(format!(
                "the FMU library (multirotor-fmus) links `{forbidden}`"
            ));
        }
    }
    broken
}

#[test]
fn the_workspace_keeps_its_layering() {
    let ws = workspace(&metadata());
    for crate_name in ALLOWED_WORKSPACE_DEPENDENCIES.iter().map(|(n, _)| n) {
        assert!(
            ws.declared.contains_key(*crate_name),
            "the layering names `{crate_name}`, which is not a workspace crate"
        );
    }
    let broken = violations(&ws);
    assert!(broken.is_empty(), "layering broken:\n{}", broken.join("\n"));
}

/// The checker itself: a manifest that breaks each rule is reported.
#[test]
fn a_broken_layering_is_reported() {
    let mut ws = workspace(&metadata());
    ws.declared
        .get_mut("cosim")
        .unwrap()
        .push(("multirotor".into(), "normal".into()));
    ws.declared
        .get_mut("multirotor")
        .unwrap()
        .push(("serde_json".into(), "normal".into()));
    ws.declared.insert("new-crate".into(), vec![]);
    ws.resolved_normal
        .get_mut("multirotor")
        .unwrap()
        .insert("clap".into());
    let broken = violations(&ws).join("\n");
    assert!(
        broken.contains("`cosim` depends on `multirotor`"),
        "{broken}"
    );
    assert!(
        broken.contains("physics core depends on `serde_json`"),
        "{broken}"
    );
    assert!(broken.contains("`new-crate` is not placed"), "{broken}");
    assert!(broken.contains("links `clap`"), "{broken}");
}

/// The test kit stays dev-only: a normal dependency on it, declared or reached through
/// another crate, is reported; the dev-dependencies the workspace has on it are not.
#[test]
fn a_normal_dependency_on_the_test_kit_is_reported() {
    let clean = workspace(&metadata());
    let dev_users: Vec<&String> = clean
        .declared
        .iter()
        .filter(|(_, deps)| {
            deps.iter()
                .any(|(d, kind)| d == "multirotor-test-kit" && kind == "dev")
        })
        .map(|(name, _)| name)
        .collect();
    assert!(
        dev_users.len() >= 2,
        "the master's and the experiments' tests use the kit: {dev_users:?}"
    );
    assert!(violations(&clean).is_empty(), "{:?}", violations(&clean));

    let mut ws = workspace(&metadata());
    ws.declared
        .get_mut("multirotor-experiments")
        .unwrap()
        .push(("multirotor-test-kit".into(), "normal".into()));
    ws.declared
        .get_mut("fmu-build")
        .unwrap()
        .push(("multirotor-test-kit".into(), "build".into()));
    ws.resolved_normal
        .get_mut("multirotor")
        .unwrap()
        .insert("multirotor-test-kit".into());
    let broken = violations(&ws).join("\n");
    assert!(
        broken.contains(
            "`multirotor-experiments` depends on the dev-only `multirotor-test-kit` (normal)"
        ),
        "{broken}"
    );
    assert!(
        broken.contains("`fmu-build` depends on the dev-only `multirotor-test-kit` (build)"),
        "{broken}"
    );
    // Through the core, every crate above it reaches the kit, the FMU library among them.
    for above in ["multirotor", "multirotor-fmus", "multirotor-cli"] {
        assert!(
            broken.contains(&format!(
                "the normal dependencies of `{above}` reach the dev-only `multirotor-test-kit`"
            )),
            "{above}: {broken}"
        );
    }
}
