//! `fmu-build`: compiles the shared library of the FMU models and packages every FMU.
//!
//! ```text
//! cargo run --release -p fmu-build              # build and write target/fmu/*.fmu
//! cargo run --release -p fmu-build -- --check   # fail if modelDescription/ is stale
//! cargo run --release -p fmu-build -- --keep-symbols   # the library unstripped (profiling)
//! ```
//!
//! Each FMU is a zip (FMI 2.0 section 2.3) with `modelDescription.xml`,
//! `binaries/linux64/<modelIdentifier>.so` (the one library, which picks the model by GUID),
//! `resources/presets/` (the preset files and aerodynamic tables the models read through
//! `fmuResourceLocation`) and `documentation/index.html`. The packaged library of a release
//! build has its symbol table stripped (the exports stay); `target/release` keeps it. The
//! generated XML of every FMU is also written to `modelDescription/` at the repository root,
//! where it is committed.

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
}

fn parse_options() -> Result<Options, String> {
    let root = repository_root();
    let mut options = Options {
        check_only: false,
        out_dir: root.join("target").join("fmu"),
        profile: "release".to_string(),
        keep_symbols: false,
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--check" => options.check_only = true,
            "--out" => options.out_dir = PathBuf::from(args.next().ok_or("--out needs a folder")?),
            "--debug" => options.profile = "debug".to_string(),
            "--keep-symbols" => options.keep_symbols = true,
            "-h" | "--help" => {
                println!("usage: fmu-build [--check] [--out DIR] [--debug] [--keep-symbols]\n  --check  only compare modelDescription/ with the generated XML (exit 1 if stale)\n  --out    where the .fmu files go (default target/fmu)\n  --debug  package the debug build of the library\n  --keep-symbols  package the release library with its symbol table (for profilers; stripped by default)");
                std::process::exit(0);
            }
            other => return Err(format!("unknown option `{other}` (try --help)")),
        }
    }
    Ok(options)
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
        if current != *xml {
            stale.push(path.display().to_string());
            if !check_only {
                std::fs::write(&path, xml).map_err(|e| format!("{}: {e}", path.display()))?;
            }
        }
    }
    Ok(stale)
}

fn build_library(profile: &str) -> Result<PathBuf, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let mut command = Command::new(cargo);
    command
        .current_dir(repository_root())
        .args(["build", "-p", "multirotor-fmus", "--lib"]);
    if profile == "release" {
        command.arg("--release");
    }
    let status = command
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!("cargo build of multirotor-fmus failed ({status})"));
    }
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| repository_root().join("target"));
    let library = target.join(profile).join("libmultirotor_fmus.so");
    if library.is_file() {
        Ok(library)
    } else {
        Err(format!("the built library is not at {}", library.display()))
    }
}

/// A copy of the release library without its symbol table (`.symtab`/`.strtab`, about a
/// fifth of the file), for the FMUs: a smaller archive and one shorter inflate when a master
/// loads them. The dynamic symbol table (the `fmi2*` exports) stays, so hosts still find
/// every function. The built library itself is left as it is: `tools/robustness/run` runs
/// valgrind on `target/release/libmultirotor_fmus.so` and wants its function names. Without
/// binutils' `strip` the library is packaged as built (with a notice).
fn stripped_copy(library: &Path) -> Result<PathBuf, String> {
    let stripped = library.with_file_name("libmultirotor_fmus.stripped.so");
    let status = Command::new("strip")
        .arg("--strip-all")
        .arg("-o")
        .arg(&stripped)
        .arg(library)
        .status();
    match status {
        Ok(status) if status.success() => Ok(stripped),
        Ok(status) => Err(format!(
            "strip --strip-all -o {} {} failed ({status})",
            stripped.display(),
            library.display()
        )),
        Err(e) => {
            eprintln!(
                "fmu-build: NOTICE: cannot run `strip` ({e}): the FMUs carry the library with its symbol table ({})",
                library.display()
            );
            Ok(library.to_path_buf())
        }
    }
}

fn package(
    identifier: &str,
    xml: &str,
    library: &[u8],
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
    add(
        &format!("binaries/linux64/{identifier}.so"),
        library,
        binary,
    )?;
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
    let built = build_library(&options.profile)?;
    let library_path = if options.profile == "release" && !options.keep_symbols {
        stripped_copy(&built)?
    } else {
        built
    };
    let library =
        std::fs::read(&library_path).map_err(|e| format!("{}: {e}", library_path.display()))?;
    std::fs::create_dir_all(&options.out_dir)
        .map_err(|e| format!("{}: {e}", options.out_dir.display()))?;
    for definition in registry.models() {
        let (identifier, xml) = models
            .iter()
            .find(|(id, _)| *id == definition.info.model_identifier)
            .expect("every model has its XML");
        let html = documentation::index_html(definition);
        let path = package(identifier, xml, &library, &html, &options.out_dir)?;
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
