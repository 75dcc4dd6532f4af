//! `fmu-build`: compiles the shared library of the FMU models and packages every FMU.
//!
//! ```text
//! cargo run --release -p fmu-build              # build and write target/fmu/*.fmu
//! cargo run --release -p fmu-build -- --host-only   # linux64 only, plain cargo build
//! cargo run --release -p fmu-build -- --all-platforms   # fail if a platform cannot be built
//! cargo run --release -p fmu-build -- --check   # fail if modelDescription/ is stale
//! cargo run --release -p fmu-build -- --keep-symbols   # the library unstripped (profiling)
//! cargo run --release -p fmu-build -- --preset crazyflie21-brushed   # its per-vehicle FMUs only
//! ```
//!
//! Besides the generic FMUs (any vehicle by their `preset` parameter), the library holds
//! per-vehicle FMUs (`Quadrotor_crazyflie21_brushed.fmu`, `Motor_crazyflie21_brushed.fmu`, ...:
//! `multirotor_fmus::PER_VEHICLE`) whose start values are one preset's numbers. By default
//! every one is packaged; `--preset NAME` (repeatable) packages the generic FMUs and NAME's
//! only. They all carry the same library: no vehicle needs a build of its own.
//!
//! Each FMU is a zip (FMI 2.0 section 2.3) with `modelDescription.xml`, the one library
//! (which picks the model by GUID) once per platform under its modelIdentifier,
//! `resources/presets/` (the preset files and aerodynamic tables the models read through
//! `fmuResourceLocation`) and `documentation/index.html`. The platforms:
//!
//! - `binaries/linux64/<id>.so`, linked by `cargo zigbuild` against glibc 2.28, so that it
//!   loads on every Linux with glibc 2.28 or newer (RHEL 8, Ubuntu 20.04), not only on one as
//!   new as the build machine's;
//! - `binaries/win64/<id>.dll`, built for `x86_64-pc-windows-gnu` with mingw-w64; it links
//!   only system DLLs (the GNU runtime is linked in statically);
//! - `binaries/darwin64/<id>.dylib`, cross-linked by `cargo zigbuild` as one universal
//!   library for x86_64 and arm64 Macs. rustc warns that it cannot run `xcrun` to find a
//!   macOS SDK: none is needed, zig brings the stubs of the system libraries it links.
//!
//! `tools/setup` installs the cross tools. Without them (a fresh machine), fmu-build says
//! which are missing and packages what it can: the host library as linux64, no win64 or
//! darwin64; `--all-platforms` fails instead. Every cross build has its own folder under
//! `target/<triple>/`, so a rerun with unchanged sources is a no-op per platform. The
//! host library is built too, as `--host-only` does (`target/release`, which the valgrind
//! checks and the robustness tests load). `--host-only` packages that library as linux64:
//! quick, but it needs a glibc as new as this machine's. The modelDescription is the same
//! for every platform (FMI 2.0 lists none in it).
//!
//! The packaged libraries of a release build have their symbol tables stripped (the exports
//! stay); the built ones keep them. The darwin64 library is packaged as linked: zig signs
//! the arm64 code ad hoc (macOS on arm64 runs only signed code), and stripping would break
//! that signature. The generated XML of every FMU is also written to `modelDescription/` at
//! the repository root, where it is committed.

mod documentation;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

fn repository_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("fmu-build lives in the repository")
        .to_path_buf()
}

struct Options {
    check_only: bool,
    out_dir: PathBuf,
    profile: String,
    keep_symbols: bool,
    host_only: bool,
    all_platforms: bool,
    /// `--preset`: the vehicles whose per-vehicle FMUs are packaged (empty: all).
    vehicles: Vec<String>,
}

/// A platform folder of FMI 2.0 (section 2.3 `binaries/`) and how its library is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Platform {
    Linux64,
    Win64,
    Darwin64,
}

const ALL_PLATFORMS: [Platform; 3] = [Platform::Linux64, Platform::Win64, Platform::Darwin64];

impl Platform {
    fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
            Platform::Darwin64 => "darwin64",
        }
    }

    fn extension(self) -> &'static str {
        match self {
            Platform::Linux64 => "so",
            Platform::Win64 => "dll",
            Platform::Darwin64 => "dylib",
        }
    }

    /// The `--target` of the cross build. `.2.28` is cargo-zigbuild's suffix for the glibc
    /// version to link against; `universal2` its fat x86_64 + arm64 macOS build.
    fn cargo_target(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86_64-unknown-linux-gnu.2.28",
            Platform::Win64 => "x86_64-pc-windows-gnu",
            Platform::Darwin64 => "universal2-apple-darwin",
        }
    }

    /// The folder under target/ where cargo puts the build (the triple without the glibc
    /// suffix).
    fn target_folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86_64-unknown-linux-gnu",
            other => other.cargo_target(),
        }
    }

    fn library_name(self) -> &'static str {
        match self {
            Platform::Linux64 => "libmultirotor_fmus.so",
            Platform::Win64 => "multirotor_fmus.dll",
            Platform::Darwin64 => "libmultirotor_fmus.dylib",
        }
    }

    /// linux64 and darwin64 are linked by zig through cargo-zigbuild; win64 by mingw-w64's
    /// gcc, rustc's default linker for the target.
    fn uses_zig(self) -> bool {
        self != Platform::Win64
    }

    /// The binutils that strips this platform's library, if any may (see the module notes).
    fn strip_tool(self) -> Option<&'static str> {
        match self {
            Platform::Linux64 => Some("strip"),
            Platform::Win64 => Some("x86_64-w64-mingw32-strip"),
            Platform::Darwin64 => None,
        }
    }

    /// What to install when this platform's tools are missing.
    fn setup_hint(self) -> &'static str {
        match self {
            Platform::Win64 => "run tools/setup (it adds the Rust target x86_64-pc-windows-gnu and Debian's gcc-mingw-w64-x86-64), or pass --host-only",
            _ => "run tools/setup (it installs zig and cargo-zigbuild from PyPI into .venv and adds the Rust targets), or pass --host-only",
        }
    }
}

fn parse_options() -> Result<Options, String> {
    let root = repository_root();
    let mut options = Options {
        check_only: false,
        out_dir: root.join("target").join("fmu"),
        profile: "release".to_string(),
        keep_symbols: false,
        host_only: false,
        all_platforms: false,
        vehicles: Vec::new(),
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--check" => options.check_only = true,
            "--out" => options.out_dir = PathBuf::from(args.next().ok_or("--out needs a folder")?),
            "--debug" => options.profile = "debug".to_string(),
            "--keep-symbols" => options.keep_symbols = true,
            "--host-only" => options.host_only = true,
            "--all-platforms" => options.all_platforms = true,
            "--preset" => {
                let name = args.next().ok_or("--preset needs a preset name")?;
                per_vehicle(&name)?;
                options.vehicles.push(name);
            }
            "-h" | "--help" => {
                println!("usage: fmu-build [--check] [--host-only | --all-platforms] [--preset NAME]... [--out DIR] [--debug] [--keep-symbols]\n  --preset NAME  package the generic FMUs and NAME's per-vehicle FMUs (default: every vehicle's; the vehicles: {})\n  --check  only compare modelDescription/ with the generated XML (exit 1 if stale)\n  --host-only  build and package linux64 only, with plain cargo (quick; needs this machine's glibc or newer); default: linux64 (glibc 2.28), win64 and darwin64, each whose cross tools are there (a notice names the missing ones)\n  --all-platforms  fail instead when a platform's cross tools are missing\n  --out    where the .fmu files go (default target/fmu)\n  --debug  package the debug build of the library\n  --keep-symbols  package the release libraries with their symbol tables (for profilers; stripped by default)", vehicle_names().join(", "));
                std::process::exit(0);
            }
            other => return Err(format!("unknown option `{other}` (try --help)")),
        }
    }
    if options.host_only && options.all_platforms {
        return Err("--host-only and --all-platforms exclude each other".to_string());
    }
    Ok(options)
}

fn vehicle_names() -> Vec<&'static str> {
    multirotor_fmus::PER_VEHICLE
        .iter()
        .map(|v| v.preset)
        .collect()
}

/// The per-vehicle FMUs of preset `name`, or an error naming the vehicles there are.
fn per_vehicle(name: &str) -> Result<&'static multirotor_fmus::PerVehicle, String> {
    multirotor_fmus::PER_VEHICLE
        .iter()
        .find(|v| v.preset == name)
        .ok_or_else(|| {
            format!(
                "--preset {name:?}: no per-vehicle FMUs for that preset; the library has them for {} (a vehicle is added in multirotor_fmus::PER_VEHICLE)",
                vehicle_names().join(", ")
            )
        })
}

/// Whether `identifier` is packaged: every generic FMU, and the per-vehicle FMUs of the
/// vehicles asked for (all when none is).
fn packaged(identifier: &str, vehicles: &[String]) -> bool {
    match multirotor_fmus::PER_VEHICLE
        .iter()
        .find(|v| v.model_identifiers.contains(&identifier))
    {
        None => true,
        Some(vehicle) => vehicles.is_empty() || vehicles.iter().any(|v| v == vehicle.preset),
    }
}

/// Compares or rewrites `modelDescription/<id>.xml`; returns the stale files.
fn sync_committed_descriptions(
    models: &[(String, String)],
    check_only: bool,
) -> Result<Vec<String>, String> {
    let folder = repository_root().join("modelDescription");
    std::fs::create_dir_all(&folder).map_err(|e| format!("{}: {e}", folder.display()))?;
    let mut stale = Vec::new();
    for (identifier, xml) in models {
        let path = folder.join(format!("{identifier}.xml"));
        let current = std::fs::read_to_string(&path).unwrap_or_default();
        // generationDateAndTime follows SOURCE_DATE_EPOCH: a build that sets it does not
        // make the committed files stale.
        use fmi_export::description::without_generation_date_and_time as undated;
        if undated(&current) != undated(xml) || !current.contains(" generationDateAndTime=\"") {
            stale.push(path.display().to_string());
            if !check_only {
                std::fs::write(&path, xml).map_err(|e| format!("{}: {e}", path.display()))?;
            }
        }
    }
    Ok(stale)
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string())
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| repository_root().join("target"))
}

/// Builds the library for this machine with plain `cargo build` (`target/<profile>/`).
///
/// fmu-build itself is named in the same build so that cargo resolves the dependencies'
/// features as for `cargo run -p fmu-build`: built alone, multirotor-fmus sees other
/// features (fmu-build's zip adds some), and each build would then invalidate the other's
/// multirotor-fmus, recompiling it twice on every run.
fn build_host_library(profile: &str) -> Result<PathBuf, String> {
    let mut command = Command::new(cargo());
    command.current_dir(repository_root()).args([
        "build",
        "-p",
        "fmu-build",
        "-p",
        "multirotor-fmus",
    ]);
    if profile == "release" {
        command.arg("--release");
    }
    let status = command
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!("cargo build of multirotor-fmus failed ({status})"));
    }
    let library = target_dir().join(profile).join("libmultirotor_fmus.so");
    if library.is_file() {
        Ok(library)
    } else {
        Err(format!("the built library is not at {}", library.display()))
    }
}

/// True when `program args...` runs and exits with success (output discarded).
fn runs(program: &str, args: &[&str], path: &std::ffi::OsStr) -> bool {
    Command::new(program)
        .args(args)
        .env("PATH", path)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// PATH for the cross builds: the project's `.venv/bin` first when it is there, because
/// `tools/setup` installs cargo-zigbuild and zig into it from PyPI (cargo finds
/// `cargo-zigbuild` on PATH; cargo-zigbuild runs `python3 -m ziglang` when no `zig` is).
fn cross_build_path() -> std::ffi::OsString {
    let venv = repository_root().join(".venv").join("bin");
    let inherited = std::env::var_os("PATH").unwrap_or_default();
    if !venv.is_dir() {
        return inherited;
    }
    let mut folders = vec![venv];
    folders.extend(std::env::split_paths(&inherited));
    std::env::join_paths(folders).unwrap_or(inherited)
}

/// The rustup targets a platform's build needs.
fn rust_targets(platform: Platform) -> &'static [&'static str] {
    match platform {
        Platform::Linux64 => &["x86_64-unknown-linux-gnu"],
        Platform::Win64 => &["x86_64-pc-windows-gnu"],
        Platform::Darwin64 => &["x86_64-apple-darwin", "aarch64-apple-darwin"],
    }
}

/// What is missing to build `platform`'s library: the Rust standard library of each target,
/// cargo-zigbuild and zig, or mingw-w64's gcc.
fn missing_cross_tools(platform: Platform, path: &std::ffi::OsStr) -> Vec<String> {
    let mut missing = Vec::new();
    let sysroot = Command::new("rustc")
        .args(["--print", "sysroot"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()));
    if let Some(sysroot) = sysroot {
        for target in rust_targets(platform) {
            if !sysroot.join("lib").join("rustlib").join(target).is_dir() {
                missing.push(format!(
                    "the Rust target {target} (`rustup target add {target}`)"
                ));
            }
        }
    }
    if platform.uses_zig() {
        if !runs(&cargo(), &["zigbuild", "--help"], path) {
            missing.push("cargo-zigbuild (PyPI `cargo-zigbuild` in .venv, or `cargo install cargo-zigbuild`)".to_string());
        }
        if !runs("zig", &["version"], path) && !runs("python3", &["-m", "ziglang", "version"], path)
        {
            missing.push("zig (PyPI `ziglang` in .venv, or `zig` on PATH)".to_string());
        }
    } else if !runs("x86_64-w64-mingw32-gcc", &["--version"], path) {
        missing.push("x86_64-w64-mingw32-gcc (Debian package gcc-mingw-w64-x86-64)".to_string());
    }
    missing
}

/// Builds the library for `platform` in `target/<triple>/<profile>/`.
/// What to package for a platform, given the tools missing for its cross build.
#[derive(Debug, PartialEq, Eq)]
enum Plan {
    CrossBuild,
    /// linux64 without zig: the host library, which needs this machine's glibc or newer.
    HostLibrary,
    Skip,
}

/// A machine without the cross tools (no `tools/setup` yet) still gets working linux64
/// FMUs, with a notice naming what is missing; `--all-platforms` makes that an error. The
/// tests of fmu-build/tests/platforms.rs fail on CI when a platform is absent.
fn plan(platform: Platform, missing: &[String], all_platforms: bool) -> Result<Plan, String> {
    if missing.is_empty() {
        return Ok(Plan::CrossBuild);
    }
    let what = format!(
        "cannot build the {} library: missing {}; {}",
        platform.folder(),
        missing.join(", "),
        platform.setup_hint()
    );
    if all_platforms {
        return Err(what);
    }
    let fallback = if platform == Platform::Linux64 {
        (
            Plan::HostLibrary,
            "packaging the host library as linux64 (it needs this machine's glibc or newer)",
        )
    } else {
        (Plan::Skip, "the FMUs go without it")
    };
    eprintln!("fmu-build: NOTICE: {what}; {}", fallback.1);
    Ok(fallback.0)
}

/// Builds the library for `platform` in `target/<triple>/<profile>/`.
fn build_cross_library(platform: Platform, profile: &str) -> Result<PathBuf, String> {
    let path = cross_build_path();
    let mut command = Command::new(cargo());
    command
        .current_dir(repository_root())
        .env("PATH", &path)
        .arg(if platform.uses_zig() {
            "zigbuild"
        } else {
            "build"
        })
        .args(["-p", "multirotor-fmus", "--lib", "--target"])
        .arg(platform.cargo_target());
    if profile == "release" {
        command.arg("--release");
    }
    let status = command
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!(
            "the {} build of multirotor-fmus (--target {}) failed ({status})",
            platform.folder(),
            platform.cargo_target()
        ));
    }
    let library = target_dir()
        .join(platform.target_folder())
        .join(profile)
        .join(platform.library_name());
    if library.is_file() {
        Ok(library)
    } else {
        Err(format!(
            "the built {} library is not at {}",
            platform.folder(),
            library.display()
        ))
    }
}

/// A copy of a release library without its symbol table (for ELF `.symtab`/`.strtab`, about
/// a fifth of the file), for the FMUs: a smaller archive and one shorter inflate when a
/// master loads them. The dynamic symbol table or export directory (the `fmi2*` functions)
/// stays, so hosts still find every function. The built library itself is left as it is:
/// `tools/robustness/run` runs valgrind on `target/release/libmultirotor_fmus.so` and wants
/// its function names. Without the strip tool the library is packaged as built (with a
/// notice).
fn stripped_copy(library: &Path, tool: &str) -> Result<PathBuf, String> {
    let name = library
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("{}: no file name", library.display()))?;
    let (stem, extension) = name.rsplit_once('.').unwrap_or((name, ""));
    let stripped = library.with_file_name(format!("{stem}.stripped.{extension}"));
    let status = Command::new(tool)
        .arg("--strip-all")
        .arg("-o")
        .arg(&stripped)
        .arg(library)
        .status();
    match status {
        Ok(status) if status.success() => Ok(stripped),
        Ok(status) => Err(format!(
            "{tool} --strip-all -o {} {} failed ({status})",
            stripped.display(),
            library.display()
        )),
        Err(e) => {
            eprintln!(
                "fmu-build: NOTICE: cannot run `{tool}` ({e}): the FMUs carry the library with its symbol table ({})",
                library.display()
            );
            Ok(library.to_path_buf())
        }
    }
}

/// The library to package for `platform`: stripped for a release build unless asked not to.
fn packaged_bytes(
    platform: Platform,
    built: &Path,
    options: &Options,
) -> Result<(Platform, Vec<u8>), String> {
    let path = match platform.strip_tool() {
        Some(tool) if options.profile == "release" && !options.keep_symbols => {
            stripped_copy(built, tool)?
        }
        _ => built.to_path_buf(),
    };
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((platform, bytes))
}

fn package(
    identifier: &str,
    xml: &str,
    libraries: &[(Platform, Vec<u8>)],
    documentation: &str,
    out_dir: &Path,
) -> Result<PathBuf, String> {
    let path = out_dir.join(format!("{identifier}.fmu"));
    let file = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let deflated = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let binary = deflated.unix_permissions(0o755);
    let mut add =
        |name: &str, bytes: &[u8], options: zip::write::SimpleFileOptions| -> Result<(), String> {
            zip.start_file(name, options)
                .map_err(|e| format!("{}: {name}: {e}", path.display()))?;
            zip.write_all(bytes)
                .map_err(|e| format!("{}: {name}: {e}", path.display()))
        };
    add("modelDescription.xml", xml.as_bytes(), deflated)?;
    for (platform, library) in libraries {
        add(
            &format!(
                "binaries/{}/{identifier}.{}",
                platform.folder(),
                platform.extension()
            ),
            library,
            binary,
        )?;
    }
    for (name, text) in multirotor::preset::SHIPPED_PRESETS {
        add(
            &format!("resources/presets/{name}.toml"),
            text.as_bytes(),
            deflated,
        )?;
    }
    for (name, text) in multirotor::aero::SHIPPED_TABLES {
        add(
            &format!("resources/presets/aero/{name}.csv"),
            text.as_bytes(),
            deflated,
        )?;
    }
    add(
        "documentation/index.html",
        documentation.as_bytes(),
        deflated,
    )?;
    zip.finish()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

fn run(options: Options) -> Result<(), String> {
    let registry = multirotor_fmus::registered_models();
    let errors = registry.errors();
    if !errors.is_empty() {
        return Err(format!(
            "invalid model statements:\n  {}",
            errors.join("\n  ")
        ));
    }
    let models: Vec<(String, String)> = registry
        .models()
        .map(|definition| {
            Ok((
                definition.info.model_identifier.clone(),
                definition.to_xml()?,
            ))
        })
        .collect::<Result<_, String>>()?;
    let stale = sync_committed_descriptions(&models, options.check_only)?;
    if options.check_only {
        if stale.is_empty() {
            println!("modelDescription/ is up to date ({} models)", models.len());
            return Ok(());
        }
        return Err(format!(
            "stale modelDescription files (run `cargo run --release -p fmu-build` and commit them):\n  {}",
            stale.join("\n  ")
        ));
    }
    for file in &stale {
        println!("updated {file}");
    }
    let host = build_host_library(&options.profile)?;
    let libraries = if options.host_only {
        println!(
            "fmu-build: --host-only: the FMUs carry linux64 only, linked against this machine's glibc"
        );
        vec![packaged_bytes(Platform::Linux64, &host, &options)?]
    } else {
        let path = cross_build_path();
        let mut libraries = Vec::new();
        for platform in ALL_PLATFORMS {
            let missing = missing_cross_tools(platform, &path);
            match plan(platform, &missing, options.all_platforms)? {
                Plan::CrossBuild => {
                    let built = build_cross_library(platform, &options.profile)?;
                    libraries.push(packaged_bytes(platform, &built, &options)?);
                }
                Plan::HostLibrary => libraries.push(packaged_bytes(platform, &host, &options)?),
                Plan::Skip => {}
            }
        }
        libraries
    };
    std::fs::create_dir_all(&options.out_dir)
        .map_err(|e| format!("{}: {e}", options.out_dir.display()))?;
    for definition in registry.models() {
        if !packaged(&definition.info.model_identifier, &options.vehicles) {
            continue;
        }
        let (identifier, xml) = models
            .iter()
            .find(|(id, _)| *id == definition.info.model_identifier)
            .expect("every model has its XML");
        let html = documentation::index_html(definition);
        let path = package(identifier, xml, &libraries, &html, &options.out_dir)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    match parse_options().and_then(run) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("fmu-build: {error}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_preset_option_selects_per_vehicle_fmus_and_keeps_the_generic_ones() {
        let all: Vec<String> = Vec::new();
        let crazyflie = vec!["crazyflie21-brushed".to_string()];
        assert!(packaged("Quadrotor", &crazyflie));
        assert!(packaged("Motor", &crazyflie));
        assert!(packaged("Quadrotor_crazyflie21_brushed", &crazyflie));
        assert!(packaged("Motor_crazyflie21_brushed", &crazyflie));
        assert!(!packaged("Quadrotor_syma_x5c", &crazyflie));
        assert!(packaged("Quadrotor_syma_x5c", &all));
        // The six-motor vehicle's own Motor and Battery; the thesis-law controllers are for
        // any vehicle of their airframe, packaged with the generic FMUs.
        let six = vec!["six-motor".to_string()];
        assert!(packaged("Motor_six_motor", &six) && packaged("Battery_six_motor", &six));
        assert!(!packaged("Battery_six_motor", &crazyflie));
        assert!(packaged("Battery_six_motor", &all));
        assert!(packaged("QuadController_thesis_law", &crazyflie));
        assert!(packaged("SixMotorController_thesis_law", &crazyflie));
        let error = per_vehicle("thesis-quad").unwrap_err();
        assert!(
            error.contains("thesis-quad")
                && error.contains("crazyflie21-brushed, syma-x5c, six-motor"),
            "{error}"
        );
    }

    #[test]
    fn missing_cross_tools_leave_platforms_out_unless_all_are_required() {
        let missing = vec!["zig".to_string()];
        assert_eq!(plan(Platform::Win64, &[], true), Ok(Plan::CrossBuild));
        assert_eq!(
            plan(Platform::Linux64, &missing, false),
            Ok(Plan::HostLibrary)
        );
        assert_eq!(plan(Platform::Darwin64, &missing, false), Ok(Plan::Skip));
        let error = plan(Platform::Darwin64, &missing, true).unwrap_err();
        assert!(
            error.contains("darwin64") && error.contains("zig") && error.contains("tools/setup"),
            "{error}"
        );
    }
}
