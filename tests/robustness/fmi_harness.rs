//! A hostile FMI 2.0 host: loads the real FMU shared library with `dlopen`, and turns a byte
//! string into a sequence of fmi2 calls with arguments drawn from those bytes (states, value
//! references, NaN/inf/huge values, negative and zero step sizes, wrong communication points,
//! NULL pointers, foreign and stale FMU-state pointers, serialized states that are truncated,
//! flipped or rewritten with a valid checksum).
//!
//! Every call is checked against a shadow of the FMI 2.0 state machine (the table of
//! fmi-export/README.md, which is FMI 2.0 section 4.2.4):
//! - no crash and no fmi2Fatal (a fatal status means a panic was caught inside the FMU);
//! - a call that is illegal in the current state, or whose arguments are illegal, returns
//!   fmi2Error and logs a message with status fmi2Error;
//! - every fmi2Error is logged;
//! - after fmi2Error the instance refuses everything but what the standard allows there;
//! - a Real read with fmi2OK is finite.
//!
//! The same code runs as a seeded property test (`tests/robustness_fmi_fuzz.rs`, `cargo
//! test`) and as a libFuzzer target (`fuzz/fuzz_targets/fmi_calls.rs`). A violated check
//! panics with the call trace.
#![allow(dead_code)]

use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::ptr::{null, null_mut};

// ----- the library --------------------------------------------------------------------

extern "C" {
    fn dlopen(filename: *const c_char, flag: c_int) -> *mut c_void;
    fn dlsym(handle: *mut c_void, symbol: *const c_char) -> *mut c_void;
    fn dlerror() -> *const c_char;
}
const RTLD_NOW: c_int = 2;

pub type Comp = *mut c_void;
pub type St = c_int;
pub const OK: St = 0;
pub const WARNING: St = 1;
pub const DISCARD: St = 2;
pub const ERROR: St = 3;
pub const FATAL: St = 4;

/// The logger as the layer calls it: `(env, instance, status, category, "%s", message)`.
/// The real type is variadic; one variadic pointer argument is passed like a sixth fixed one
/// on x86_64 SysV and aarch64 Linux (the same assumption as fmi-export/tests/c_abi.rs).
pub type Logger6 = unsafe extern "C" fn(
    *mut c_void,
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const c_char,
);

#[repr(C)]
pub struct Callbacks {
    pub logger: Option<Logger6>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub env: *mut c_void,
}

type Vr = c_uint;

macro_rules! api {
    ($($field:ident : $sym:literal => fn($($a:ty),*) $(-> $r:ty)?;)*) => {
        /// Every fmi2 function the harness calls, from the library.
        pub struct Api { $(pub $field: unsafe extern "C" fn($($a),*) $(-> $r)?,)* }
        impl Api {
            /// # Safety
            /// `h` must be a handle from dlopen.
            unsafe fn load(h: *mut c_void) -> Result<Api, String> {
                Ok(Api { $($field: {
                    let p = dlsym(h, concat!($sym, "\0").as_ptr() as *const c_char);
                    if p.is_null() { return Err(format!("symbol {} missing", $sym)); }
                    std::mem::transmute::<*mut c_void, unsafe extern "C" fn($($a),*) $(-> $r)?>(p)
                },)* })
            }
        }
    };
}

api! {
    get_version: "fmi2GetVersion" => fn() -> *const c_char;
    get_types_platform: "fmi2GetTypesPlatform" => fn() -> *const c_char;
    instantiate: "fmi2Instantiate" => fn(*const c_char, c_int, *const c_char, *const c_char, *const Callbacks, c_int, c_int) -> Comp;
    free_instance: "fmi2FreeInstance" => fn(Comp);
    set_debug_logging: "fmi2SetDebugLogging" => fn(Comp, c_int, usize, *const *const c_char) -> St;
    setup_experiment: "fmi2SetupExperiment" => fn(Comp, c_int, f64, f64, c_int, f64) -> St;
    enter_init: "fmi2EnterInitializationMode" => fn(Comp) -> St;
    exit_init: "fmi2ExitInitializationMode" => fn(Comp) -> St;
    terminate: "fmi2Terminate" => fn(Comp) -> St;
    reset: "fmi2Reset" => fn(Comp) -> St;
    get_real: "fmi2GetReal" => fn(Comp, *const Vr, usize, *mut f64) -> St;
    get_integer: "fmi2GetInteger" => fn(Comp, *const Vr, usize, *mut c_int) -> St;
    get_boolean: "fmi2GetBoolean" => fn(Comp, *const Vr, usize, *mut c_int) -> St;
    get_string: "fmi2GetString" => fn(Comp, *const Vr, usize, *mut *const c_char) -> St;
    set_real: "fmi2SetReal" => fn(Comp, *const Vr, usize, *const f64) -> St;
    set_integer: "fmi2SetInteger" => fn(Comp, *const Vr, usize, *const c_int) -> St;
    set_boolean: "fmi2SetBoolean" => fn(Comp, *const Vr, usize, *const c_int) -> St;
    set_string: "fmi2SetString" => fn(Comp, *const Vr, usize, *const *const c_char) -> St;
    get_fmu_state: "fmi2GetFMUstate" => fn(Comp, *mut *mut c_void) -> St;
    set_fmu_state: "fmi2SetFMUstate" => fn(Comp, *mut c_void) -> St;
    free_fmu_state: "fmi2FreeFMUstate" => fn(Comp, *mut *mut c_void) -> St;
    serialized_size: "fmi2SerializedFMUstateSize" => fn(Comp, *mut c_void, *mut usize) -> St;
    serialize: "fmi2SerializeFMUstate" => fn(Comp, *mut c_void, *mut c_char, usize) -> St;
    deserialize: "fmi2DeSerializeFMUstate" => fn(Comp, *const c_char, usize, *mut *mut c_void) -> St;
    directional: "fmi2GetDirectionalDerivative" => fn(Comp, *const Vr, usize, *const Vr, usize, *const f64, *mut f64) -> St;
    set_input_derivatives: "fmi2SetRealInputDerivatives" => fn(Comp, *const Vr, usize, *const c_int, *const f64) -> St;
    get_output_derivatives: "fmi2GetRealOutputDerivatives" => fn(Comp, *const Vr, usize, *const c_int, *mut f64) -> St;
    do_step: "fmi2DoStep" => fn(Comp, f64, f64, c_int) -> St;
    cancel_step: "fmi2CancelStep" => fn(Comp) -> St;
    get_status: "fmi2GetStatus" => fn(Comp, c_int, *mut c_int) -> St;
    get_real_status: "fmi2GetRealStatus" => fn(Comp, c_int, *mut f64) -> St;
    get_integer_status: "fmi2GetIntegerStatus" => fn(Comp, c_int, *mut c_int) -> St;
    get_boolean_status: "fmi2GetBooleanStatus" => fn(Comp, c_int, *mut c_int) -> St;
    get_string_status: "fmi2GetStringStatus" => fn(Comp, c_int, *mut *const c_char) -> St;
}

/// The repository root (this file is tests/robustness/fmi_harness.rs).
pub fn repository_root() -> PathBuf {
    Path::new(file!())
        .ancestors()
        .nth(3)
        .filter(|p| p.join("Cargo.toml").is_file())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

/// The FMU library under test and the model descriptions that go with it: unpacked from
/// `target/fmu/*.fmu` (what `cargo run --release -p fmu-build` packaged: binary and
/// modelDescription.xml from the same build), or `$MULTIROTOR_FMU_LIB` with
/// `modelDescription/*.xml`. `None` when the FMUs are not built.
pub fn fmus_under_test() -> Option<(PathBuf, Vec<Model>)> {
    static ONCE: std::sync::OnceLock<Option<(PathBuf, Vec<Model>)>> = std::sync::OnceLock::new();
    ONCE.get_or_init(unpack_fmus).clone()
}

fn unpack_fmus() -> Option<(PathBuf, Vec<Model>)> {
    if let Ok(p) = std::env::var("MULTIROTOR_FMU_LIB") {
        return Some((PathBuf::from(p), Model::all()));
    }
    let dir = repository_root().join("target/fmu");
    let mut fmus: Vec<PathBuf> = std::fs::read_dir(&dir)
        .ok()?
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "fmu"))
        .collect();
    fmus.sort();
    if fmus.is_empty() {
        return None;
    }
    let out = std::env::temp_dir().join(format!("robust-fmus-{}", std::process::id()));
    let mut models = Vec::new();
    let mut lib = None;
    for fmu in &fmus {
        let name = fmu.file_stem().unwrap().to_string_lossy().to_string();
        let d = out.join(&name);
        std::fs::create_dir_all(&d).unwrap();
        let ok = std::process::Command::new("unzip")
            .args(["-o", "-q"])
            .arg(fmu)
            .arg("-d")
            .arg(&d)
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        assert!(ok, "cannot unpack {} (unzip)", fmu.display());
        models.push(Model::parse(
            &std::fs::read_to_string(d.join("modelDescription.xml")).unwrap(),
        ));
        let so = d.join(format!("binaries/linux64/{name}.so"));
        // One library holds every model: the first FMU's copy serves them all.
        lib.get_or_insert(so);
    }
    models.sort_by(|a, b| a.id.cmp(&b.id));
    Some((lib.unwrap(), models))
}

/// `target/release/libmultirotor_fmus.so` or `$MULTIROTOR_FMU_LIB`.
pub fn library_path() -> PathBuf {
    if let Ok(p) = std::env::var("MULTIROTOR_FMU_LIB") {
        return PathBuf::from(p);
    }
    repository_root().join("target/release/libmultirotor_fmus.so")
}

/// The library and its models, or `None` with a notice (a failure under CI=true).
pub fn open_fmus() -> Option<(Library, Vec<Model>)> {
    match fmus_under_test() {
        Some((lib, models)) => Some((Library::open(&lib).unwrap(), models)),
        None => {
            let msg = "target/fmu/*.fmu missing: run `cargo run --release -p fmu-build` (tools/test-all does)";
            // The values of the test crates' `common::on_ci` (this file is also built into the
            // fuzz crate, which has no `common`).
            if std::env::var("CI").is_ok_and(|v| v == "true" || v == "1") {
                panic!("{msg}");
            }
            eprintln!("notice: skipping: {msg}");
            None
        }
    }
}

pub struct Library {
    pub api: Api,
    pub path: PathBuf,
}

impl Library {
    pub fn open(path: &Path) -> Result<Library, String> {
        let c = CString::new(path.to_string_lossy().as_bytes()).unwrap();
        // SAFETY: dlopen/dlsym of a library that exports the fmi2 functions.
        unsafe {
            let h = dlopen(c.as_ptr(), RTLD_NOW);
            if h.is_null() {
                let e = dlerror();
                let why = if e.is_null() {
                    "unknown".into()
                } else {
                    CStr::from_ptr(e).to_string_lossy().into_owned()
                };
                return Err(format!("dlopen {}: {why}", path.display()));
            }
            Ok(Library {
                api: Api::load(h)?,
                path: path.to_path_buf(),
            })
        }
    }
}

// ----- the model descriptions ---------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ty {
    Real,
    Integer,
    Boolean,
    String,
}

#[derive(Clone, Debug)]
pub struct Var {
    pub name: String,
    pub vr: u32,
    pub ty: Ty,
    pub causality: String,
    pub variability: String,
    /// Effective `initial` (the spec's default when not written): exact, approx,
    /// calculated or "" (none).
    pub initial: String,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub start: Option<String>,
}

#[derive(Clone, Debug)]
pub struct Model {
    pub id: String,
    pub guid: String,
    pub vars: Vec<Var>,
    pub can_get_set: bool,
    pub can_serialize: bool,
    pub log_categories: Vec<String>,
}

fn attr(tag: &str, name: &str) -> Option<String> {
    let pat = format!(" {name}=\"");
    let i = tag.find(&pat)? + pat.len();
    let j = tag[i..].find('"')? + i;
    Some(
        tag[i..j]
            .replace("&quot;", "\"")
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&apos;", "'")
            .replace("&amp;", "&"),
    )
}

impl Model {
    /// Reads what the host needs from a modelDescription.xml.
    pub fn parse(xml: &str) -> Model {
        let head_end = xml.find("<ModelVariables").unwrap_or(xml.len());
        let head = &xml[..head_end];
        let root = &head[head
            .find("<fmiModelDescription")
            .expect("fmiModelDescription")..];
        let guid = attr(root, "guid").expect("guid");
        let cs = &head[head.find("<CoSimulation").expect("CoSimulation")..];
        let cs = &cs[..cs.find('>').unwrap()];
        let id = attr(cs, "modelIdentifier").expect("modelIdentifier");
        let flag = |n: &str| attr(cs, n).as_deref() == Some("true");
        let mut log_categories = Vec::new();
        for part in head.split("<Category ").skip(1) {
            if let Some(n) = attr(&format!(" {part}"), "name") {
                log_categories.push(n);
            }
        }
        let mut vars = Vec::new();
        for chunk in xml[head_end..].split("<ScalarVariable").skip(1) {
            let open = &chunk[..chunk.find('>').unwrap()];
            let body = &chunk[..chunk.find("</ScalarVariable>").unwrap_or(chunk.len())];
            let (ty, ttag) = [
                ("<Real", Ty::Real),
                ("<Integer", Ty::Integer),
                ("<Boolean", Ty::Boolean),
                ("<String", Ty::String),
            ]
            .iter()
            .find_map(|(t, ty)| {
                body.find(t).map(|i| {
                    let rest = &body[i..];
                    (*ty, rest[..rest.find('>').unwrap()].to_string())
                })
            })
            .expect("a type element");
            let causality = attr(open, "causality").unwrap_or_else(|| "local".into());
            let variability = attr(open, "variability").unwrap_or_else(|| "continuous".into());
            let initial = attr(open, "initial").unwrap_or_else(|| {
                match (causality.as_str(), variability.as_str()) {
                    ("parameter", _) => "exact",
                    ("calculatedParameter", _) => "calculated",
                    ("input", _) | ("independent", _) => "",
                    (_, "constant") => "exact",
                    _ => "calculated",
                }
                .into()
            });
            vars.push(Var {
                name: attr(open, "name").expect("name"),
                vr: attr(open, "valueReference").expect("vr").parse().unwrap(),
                ty,
                causality,
                variability,
                initial,
                min: attr(&ttag, "min").and_then(|s| s.parse().ok()),
                max: attr(&ttag, "max").and_then(|s| s.parse().ok()),
                start: attr(&ttag, "start"),
            });
        }
        Model {
            id,
            guid,
            vars,
            can_get_set: flag("canGetAndSetFMUstate"),
            can_serialize: flag("canSerializeFMUstate"),
            log_categories,
        }
    }

    /// Every modelDescription/*.xml of the repository, sorted by modelIdentifier.
    pub fn all() -> Vec<Model> {
        let dir = repository_root().join("modelDescription");
        let mut v: Vec<Model> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "xml"))
            .map(|p| Model::parse(&std::fs::read_to_string(p).unwrap()))
            .collect();
        v.sort_by(|a, b| a.id.cmp(&b.id));
        v
    }

    pub fn count(&self, ty: Ty) -> u32 {
        self.vars.iter().filter(|v| v.ty == ty).count() as u32
    }

    pub fn var(&self, ty: Ty, vr: u32) -> Option<&Var> {
        self.vars.iter().find(|v| v.ty == ty && v.vr == vr)
    }

    pub fn by_name(&self, name: &str) -> &Var {
        self.vars
            .iter()
            .find(|v| v.name == name)
            .unwrap_or_else(|| panic!("{}: no variable {name}", self.id))
    }
}

// ----- the logger ---------------------------------------------------------------------

/// Messages an instance sent: (status, category, message).
#[derive(Default)]
pub struct Sink {
    pub msgs: RefCell<Vec<(c_int, String, String)>>,
}

unsafe extern "C" fn capture(
    env: *mut c_void,
    name: *const c_char,
    status: c_int,
    category: *const c_char,
    fmt: *const c_char,
    msg: *const c_char,
) {
    assert!(!env.is_null(), "logger called without the environment");
    assert!(!name.is_null() && !category.is_null() && !fmt.is_null() && !msg.is_null());
    assert_eq!(CStr::from_ptr(fmt).to_bytes(), b"%s", "format must be %s");
    let sink = &*(env as *const Sink);
    sink.msgs.borrow_mut().push((
        status,
        CStr::from_ptr(category).to_string_lossy().into_owned(),
        CStr::from_ptr(msg).to_string_lossy().into_owned(),
    ));
}

// ----- the byte source ----------------------------------------------------------------

/// Draws decisions from the fuzzer's bytes; after the end every draw is 0 and `done` is set.
pub struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data, pos: 0 }
    }
    pub fn done(&self) -> bool {
        self.pos >= self.data.len()
    }
    pub fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }
    pub fn below(&mut self, n: usize) -> usize {
        if n <= 256 {
            self.u8() as usize % n.max(1)
        } else {
            (self.u32() as usize) % n
        }
    }
    pub fn chance(&mut self, num: u8, den: u8) -> bool {
        self.u8() % den < num
    }
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    pub fn u64(&mut self) -> u64 {
        self.u32() as u64 | (self.u32() as u64) << 32
    }
    pub fn take(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.u8()).collect()
    }
    /// A Real: plausible values, boundaries, NaN, infinities, huge and tiny values, raw bits.
    pub fn real(&mut self, start: f64) -> f64 {
        match self.u8() % 24 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => f64::MAX,
            4 => f64::MIN,
            5 => 1e300,
            6 => -1e300,
            7 => 5e-324,
            8 => -0.0,
            9 => 0.0,
            10 => f64::from_bits(self.u64()),
            11 => start * 1e6,
            12 => -start,
            13..=17 => start * (1.0 + (self.u8() as f64 - 128.0) / 256.0),
            _ => (self.u8() as f64 - 128.0) * 10f64.powi(self.below(9) as i32 - 4),
        }
    }
}

// ----- the shadow state machine -------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum S {
    Instantiated,
    Init,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    /// After restoring a state that the harness cannot know (bytes rewritten with a valid
    /// checksum): only the universal checks apply until a known state returns.
    Unknown,
}

impl S {
    fn bit(self) -> u16 {
        match self {
            S::Instantiated => 1,
            S::Init => 2,
            S::StepComplete => 4,
            S::StepFailed => 8,
            S::Terminated => 32,
            S::Error => 64,
            S::Unknown => 0,
        }
    }
}
const INST: u16 = 1;
const INIT: u16 = 2;
const COMPLETE: u16 = 4;
const FAILED: u16 = 8;
const TERMINATED: u16 = 32;
const ERR: u16 = 64;
const M_ALL: u16 = INST | INIT | COMPLETE | FAILED | TERMINATED | ERR;
const M_GET: u16 = INIT | COMPLETE | FAILED | TERMINATED | ERR;
const M_SET: u16 = INST | INIT | COMPLETE;
const M_STATUS: u16 = COMPLETE | FAILED | TERMINATED;
const M_OUTPUT_DERIV: u16 = COMPLETE | FAILED | TERMINATED | ERR;

#[derive(Clone, Copy, Debug)]
struct Shadow {
    s: S,
    time: f64,
    stop: Option<f64>,
}

struct StatePtr {
    ptr: *mut c_void,
    shadow: Shadow,
}

struct Inst {
    comp: Comp,
    model: usize,
    sink: Box<Sink>,
    _callbacks: Box<Callbacks>,
    sh: Shadow,
    states: Vec<StatePtr>,
    /// The host switched some log categories off (then a Discard may go unlogged).
    quiet: bool,
    /// Pointers this instance freed (never to be accepted again unless reused by malloc).
    stale: Vec<*mut c_void>,
}

/// Totals over runs, for the report.
#[derive(Default, Debug, Clone, Copy)]
pub struct Stats {
    pub runs: u64,
    pub calls: u64,
    pub errors: u64,
    pub illegal_refused: u64,
    pub steps_ok: u64,
    pub discards: u64,
    pub warnings: u64,
    pub restores: u64,
    pub deserialize_refused: u64,
}

pub struct Host<'l> {
    lib: &'l Library,
    models: &'l [Model],
    insts: Vec<Inst>,
    blobs: Vec<(usize, Vec<u8>, Shadow)>,
    trace: Vec<String>,
    pub stats: Stats,
    /// The model of the first instance of the next run (otherwise drawn from the bytes).
    pub force_model: Option<usize>,
    /// This call is drawn as a legal one with plausible arguments (most calls are, so that
    /// sequences get deep into Step Mode before something hostile happens).
    sane: bool,
    /// The instance of the call being made (for the trace).
    cur: usize,
}

fn mutate_serialized(b: &mut Bytes, blob: &[u8]) -> (Vec<u8>, bool) {
    let mut v = blob.to_vec();
    match b.u8() % 6 {
        0 => {
            let n = b.below(v.len() + 1);
            v.truncate(n);
            (v, false)
        }
        1 => {
            let n = 1 + b.below(8);
            for _ in 0..n {
                let i = b.below(v.len().max(1));
                if let Some(x) = v.get_mut(i) {
                    *x ^= 1 << (b.u8() % 8);
                }
            }
            (v, false)
        }
        2 => {
            let n = 1 + b.below(16);
            let extra = b.take(n);
            v.extend(extra);
            (v, false)
        }
        3 => {
            let n = b.below(300);
            (b.take(n), false)
        }
        _ => {
            // Rewrite bytes of the payload and repair the checksum, so that the payload
            // reader and the model's own state reader see arbitrary content.
            if v.len() < 40 {
                return (v, false);
            }
            let body_len = v.len() - 4;
            let payload_start = payload_offset(&v).unwrap_or(body_len).min(body_len);
            let n = 1 + b.below(6);
            for _ in 0..n {
                if payload_start >= body_len {
                    break;
                }
                let i = payload_start + b.below(body_len - payload_start);
                match b.u8() % 3 {
                    0 => v[i] ^= 1 << (b.u8() % 8),
                    1 => v[i] = b.u8(),
                    _ => {
                        // An f64 slot: NaN, inf or huge.
                        let x: f64 = [f64::NAN, f64::INFINITY, -1e300, 1e300][b.below(4)];
                        let end = (i + 8).min(body_len);
                        v[i..end].copy_from_slice(&x.to_le_bytes()[..end - i]);
                    }
                }
            }
            let crc = crc32(&v[..body_len]);
            v[body_len..].copy_from_slice(&crc.to_le_bytes());
            (v, true)
        }
    }
}

/// Where the payload starts in fmi-export's state image (magic, version, id, GUID, length).
fn payload_offset(v: &[u8]) -> Option<usize> {
    let mut p = 12;
    for _ in 0..2 {
        let n = u32::from_le_bytes(v.get(p..p + 4)?.try_into().ok()?) as usize;
        p += 4 + n;
    }
    Some(p + 8)
}

/// CRC-32 (IEEE), as fmi-export's state image uses.
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xedb8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

const SPECIAL_STRINGS: &[&str] = &[
    "",
    "syma-x5c",
    "thesis-quad",
    "six-motor",
    "crazyflie21-brushed",
    "cascaded",
    "thesis",
    "no-such-preset",
    "../../../../etc/passwd",
    "/etc/passwd",
    "/",
    "%s%n%s%n",
    "\u{1F681} ünïcödé",
    "/nonexistent/dir/x.toml",
];

impl<'l> Host<'l> {
    pub fn new(lib: &'l Library, models: &'l [Model]) -> Self {
        Host {
            lib,
            models,
            insts: Vec::new(),
            blobs: Vec::new(),
            trace: Vec::new(),
            stats: Stats::default(),
            force_model: None,
            sane: false,
            cur: 0,
        }
    }

    fn note(&mut self, s: String) {
        let s = format!("[{}] {s}", self.cur);
        if std::env::var_os("ROBUST_FUZZ_TRACE").is_some() {
            eprintln!("{s}");
        }
        if self.trace.len() > 60 {
            self.trace.drain(..20);
        }
        self.trace.push(s);
    }

    fn fail(&self, what: &str) -> ! {
        panic!(
            "robustness check failed: {what}\nlast calls:\n  {}",
            self.trace.join("\n  ")
        );
    }

    /// Checks the status of a call on instance `i`; `expect_error` when the call was
    /// illegal. Updates the shadow on fmi2Error.
    fn check(&mut self, i: usize, name: &str, st: St, before: usize, expect_error: bool) {
        self.stats.calls += 1;
        let new_msgs: Vec<(c_int, String, String)> =
            self.insts[i].sink.msgs.borrow()[before..].to_vec();
        let shadow_state = self.insts[i].sh.s;
        self.note(format!(
            "  -> {st} {:?}",
            new_msgs.iter().map(|m| &m.2).collect::<Vec<_>>()
        ));
        if !(0..=4).contains(&st) {
            self.fail(&format!("{name} returned status {st}, not an fmi2Status"));
        }
        if st == FATAL {
            self.fail(&format!(
                "{name} returned fmi2Fatal (a panic inside the FMU?): {new_msgs:?}"
            ));
        }
        if expect_error && st != ERROR && shadow_state != S::Unknown {
            self.fail(&format!(
                "{name} is illegal in state {shadow_state:?} but returned {st}"
            ));
        }
        if st == ERROR {
            self.stats.errors += 1;
            if expect_error {
                self.stats.illegal_refused += 1;
            }
            if !new_msgs.iter().any(|m| m.0 == ERROR && !m.2.is_empty()) {
                self.fail(&format!("{name} returned fmi2Error without a log message"));
            }
            if !new_msgs.iter().any(|m| m.2.starts_with("fmi2")) {
                self.fail(&format!(
                    "{name}: the error message does not name the function: {new_msgs:?}"
                ));
            }
            self.insts[i].sh.s = S::Error;
        }
    }

    fn allowed(&self, i: usize, mask: u16) -> bool {
        mask & self.insts[i].sh.s.bit() != 0
    }

    fn unknown(&self, i: usize) -> bool {
        self.insts[i].sh.s == S::Unknown
    }

    fn msgs_len(&self, i: usize) -> usize {
        self.insts[i].sink.msgs.borrow().len()
    }

    fn instantiate(&mut self, b: &mut Bytes) {
        let m = self
            .force_model
            .take()
            .unwrap_or_else(|| b.below(self.models.len()));
        let model = &self.models[m];
        let sink: Box<Sink> = Box::default();
        let callbacks = Box::new(Callbacks {
            logger: Some(capture),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            env: &*sink as *const Sink as *mut c_void,
        });
        let variant = b.u8() % 16;
        let guid = match variant {
            0 => "{00000000-0000-0000-0000-000000000000}".to_string(),
            1 => self.models[(m + 1) % self.models.len()].guid.clone() + "x",
            _ => model.guid.clone(),
        };
        let guid = CString::new(guid).unwrap();
        let name = CString::new(format!("fuzz{}", self.insts.len())).unwrap();
        let resource = match b.u8() % 5 {
            0 => None,
            1 => Some(CString::new("file:///nonexistent/resources").unwrap()),
            2 => Some(CString::new("not a uri %zz").unwrap()),
            _ => Some(
                CString::new(format!(
                    "file://{}",
                    repository_root().join("presets").display()
                ))
                .unwrap(),
            ),
        };
        let fmu_type = if variant == 2 { 0 } else { 1 };
        let logging_on = b.u8() % 2;
        let name_ptr = if variant == 3 { null() } else { name.as_ptr() };
        let guid_ptr = if variant == 4 { null() } else { guid.as_ptr() };
        let funcs: *const Callbacks = if variant == 5 { null() } else { &*callbacks };
        self.note(format!(
            "fmi2Instantiate({}, variant {variant}, resource {:?})",
            model.id, resource
        ));
        let comp = unsafe {
            (self.lib.api.instantiate)(
                name_ptr,
                fmu_type,
                guid_ptr,
                resource.as_ref().map_or(null(), |r| r.as_ptr()),
                funcs,
                0,
                logging_on as c_int,
            )
        };
        self.stats.calls += 1;
        let bad = variant <= 5;
        if bad {
            if !comp.is_null() {
                self.fail(&format!(
                    "fmi2Instantiate variant {variant} must be refused"
                ));
            }
            if variant != 5 && sink.msgs.borrow().iter().all(|m| m.0 != ERROR) {
                self.fail(&format!(
                    "fmi2Instantiate variant {variant} refused without a log message"
                ));
            }
            return;
        }
        if comp.is_null() {
            self.fail(&format!(
                "fmi2Instantiate({}, {}) failed: {:?} (is the library stale? run `cargo run --release -p fmu-build`)",
                model.id,
                model.guid,
                sink.msgs.borrow()
            ));
        }
        self.insts.push(Inst {
            comp,
            model: m,
            sink,
            _callbacks: callbacks,
            sh: Shadow {
                s: S::Instantiated,
                time: 0.0,
                stop: None,
            },
            states: Vec::new(),
            quiet: false,
            stale: Vec::new(),
        });
    }

    fn free(&mut self, i: usize) {
        let inst = self.insts.remove(i);
        self.note(format!("fmi2FreeInstance({})", self.models[inst.model].id));
        unsafe { (self.lib.api.free_instance)(inst.comp) };
        self.stats.calls += 1;
    }

    /// Value references: mostly real ones of the type, sometimes unknown.
    fn pick_vrs(&self, b: &mut Bytes, i: usize, ty: Ty, settable_bias: bool) -> Vec<u32> {
        let model = &self.models[self.insts[i].model];
        let n = model.count(ty);
        if self.sane {
            let cands: Vec<u32> = model
                .vars
                .iter()
                .filter(|v| v.ty == ty && (!settable_bias || self.settable(i, v)))
                .map(|v| v.vr)
                .collect();
            if !cands.is_empty() {
                let k = 1 + b.below(3);
                return (0..k).map(|_| cands[b.below(cands.len())]).collect();
            }
        }
        let k = match b.u8() % 8 {
            0 => 0,
            1..=5 => 1,
            6 => 2,
            _ => 1 + b.below(6),
        };
        (0..k)
            .map(|_| match b.u8() % 16 {
                0 => n,
                1 => u32::MAX,
                2 => n + b.u8() as u32,
                _ if n == 0 => b.u8() as u32,
                _ if settable_bias => {
                    let cands: Vec<u32> = model
                        .vars
                        .iter()
                        .filter(|v| v.ty == ty && self.settable(i, v))
                        .map(|v| v.vr)
                        .collect();
                    if cands.is_empty() || b.chance(1, 4) {
                        b.below(n as usize) as u32
                    } else {
                        cands[b.below(cands.len())]
                    }
                }
                _ => b.below(n as usize) as u32,
            })
            .collect()
    }

    fn settable(&self, i: usize, v: &Var) -> bool {
        let s = self.insts[i].sh.s;
        if v.variability == "constant"
            || (matches!(v.causality.as_str(), "independent" | "output")
                && !matches!(v.initial.as_str(), "exact" | "approx"))
        {
            return false;
        }
        match s {
            S::Instantiated => {
                v.causality == "input" || matches!(v.initial.as_str(), "exact" | "approx")
            }
            S::Init => v.causality == "input" || v.initial == "exact",
            _ => {
                v.causality == "input" || (v.causality == "parameter" && v.variability == "tunable")
            }
        }
    }

    /// Some instance index, or None when there is none.
    fn pick_inst(&self, b: &mut Bytes) -> Option<usize> {
        if self.insts.is_empty() {
            None
        } else {
            Some(b.below(self.insts.len()))
        }
    }

    /// Runs one call sequence from `data`.
    pub fn run(&mut self, data: &[u8]) {
        let mut b = Bytes::new(data);
        self.stats.runs += 1;
        self.instantiate(&mut b);
        let mut ops = 0;
        while !b.done() && ops < 400 {
            ops += 1;
            if self.insts.is_empty() {
                self.instantiate(&mut b);
                continue;
            }
            self.op(&mut b);
        }
        while !self.insts.is_empty() {
            // Leave some states alive to be freed with the instance.
            let i = self.insts.len() - 1;
            self.free(i);
        }
        self.blobs.clear();
        self.trace.clear();
    }

    fn op(&mut self, b: &mut Bytes) {
        let Some(i) = self.pick_inst(b) else { return };
        self.cur = i;
        let api = &self.lib.api;
        let c = self.insts[i].comp;
        let mid = self.insts[i].model;
        let model = &self.models[mid];
        let sh = self.insts[i].sh;
        let before = self.msgs_len(i);
        self.sane = b.chance(3, 4);
        let code = if self.sane {
            let legal: &[u8] = match sh.s {
                S::Instantiated => &[0, 2, 14, 14, 17, 21, 31],
                S::Init => &[4, 4, 14, 17, 18, 21, 26, 28],
                S::StepComplete => &[
                    6, 6, 6, 6, 6, 6, 6, 14, 14, 17, 18, 18, 21, 23, 26, 28, 34, 31, 32,
                ],
                S::StepFailed | S::Terminated => &[31, 31, 23, 18, 34],
                S::Error => &[31, 31, 23, 18, 25],
                S::Unknown => &[31, 6, 18, 14],
            };
            legal[b.below(legal.len())]
        } else {
            b.u8() % 40
        };
        match code {
            0 | 1 => {
                // fmi2SetupExperiment
                let tol_def = b.chance(1, 2);
                let tol = if b.chance(3, 4) { 1e-6 } else { b.real(1e-6) };
                let start = if b.chance(3, 4) { 0.0 } else { b.real(1.0) };
                let stop_def = b.chance(1, 3);
                let stop = if b.chance(1, 2) {
                    start + 1.0 + b.u8() as f64
                } else {
                    b.real(10.0)
                };
                self.note(format!("fmi2SetupExperiment(tol {tol_def} {tol}, start {start}, stop {stop_def} {stop})"));
                let st = unsafe {
                    (api.setup_experiment)(c, tol_def as c_int, tol, start, stop_def as c_int, stop)
                };
                let illegal = !self.allowed(i, INST)
                    || !start.is_finite()
                    || (tol_def && !(tol.is_finite() && tol > 0.0))
                    || (stop_def && (stop.is_nan() || stop < start));
                self.check(i, "fmi2SetupExperiment", st, before, illegal);
                if st == OK && !self.unknown(i) {
                    let s = &mut self.insts[i].sh;
                    s.time = start;
                    s.stop = stop_def.then_some(stop);
                }
            }
            2 | 3 => {
                self.note("fmi2EnterInitializationMode()".into());
                let st = unsafe { (api.enter_init)(c) };
                self.check(
                    i,
                    "fmi2EnterInitializationMode",
                    st,
                    before,
                    !self.allowed(i, INST),
                );
                if st == OK && !self.unknown(i) {
                    self.insts[i].sh.s = S::Init;
                }
            }
            4 | 5 => {
                self.note("fmi2ExitInitializationMode()".into());
                let st = unsafe { (api.exit_init)(c) };
                self.check(
                    i,
                    "fmi2ExitInitializationMode",
                    st,
                    before,
                    !self.allowed(i, INIT),
                );
                if st <= WARNING && !self.unknown(i) {
                    self.insts[i].sh.s = S::StepComplete;
                }
            }
            6..=13 => {
                // fmi2DoStep, mostly with good arguments.
                let good = self.sane || b.chance(1, 2);
                let tc = if good || b.chance(1, 2) {
                    sh.time
                } else if b.chance(1, 2) {
                    sh.time + [1e-3, -1e-3, 1.0, 1e-6 * sh.time.abs().max(1.0)][b.below(4)]
                } else {
                    b.real(sh.time)
                };
                let h = if good {
                    [1e-3, 0.01, 0.02, 0.05, 0.1, 1e-6, 1e-300, 0.5][b.below(8)]
                } else {
                    match b.u8() % 8 {
                        0 => 0.0,
                        1 => -0.01,
                        2 => f64::NAN,
                        3 => f64::INFINITY,
                        4 => 1e300,
                        5 => 1e9,
                        6 => f64::MAX,
                        _ => b.real(0.01),
                    }
                };
                let no_set = b.u8() as c_int % 3;
                self.note(format!(
                    "fmi2DoStep({tc}, {h}, {no_set}) at shadow {:?} t={}",
                    sh.s, sh.time
                ));
                let st = unsafe { (api.do_step)(c, tc, h, no_set) };
                let tol = 1e-9 * sh.time.abs().max(1.0);
                let end = tc + h;
                let illegal = !self.allowed(i, COMPLETE)
                    || !tc.is_finite()
                    || !h.is_finite()
                    || h <= 0.0
                    || (tc - sh.time).abs() > tol
                    || sh.stop.is_some_and(|s| end > s + 1e-9 * s.abs().max(1.0));
                // Near the tolerance edges the harness cannot be sure; skip the expectation.
                let edge = ((tc - sh.time).abs() - tol).abs() < 1e-12 * tol.max(1.0);
                self.check(i, "fmi2DoStep", st, before, illegal && !edge);
                if self.unknown(i) {
                    return;
                }
                match st {
                    OK | WARNING => {
                        if illegal && !edge {
                            unreachable!();
                        }
                        self.stats.steps_ok += 1;
                        if st == WARNING {
                            self.stats.warnings += 1;
                        }
                        self.insts[i].sh.time = end;
                    }
                    DISCARD => {
                        self.stats.discards += 1;
                        let new_msgs = self.insts[i].sink.msgs.borrow()[before..].to_vec();
                        if !new_msgs.iter().any(|m| m.0 == DISCARD) && !self.insts[i].quiet {
                            let m = new_msgs;
                            self.fail(&format!(
                                "fmi2DoStep returned fmi2Discard without a log message: {m:?}"
                            ));
                        }
                        self.insts[i].sh.s = S::StepFailed;
                        self.insts[i].sh.time = tc;
                    }
                    _ => {}
                }
            }
            14..=16 => self.set_op(b, i, Ty::Real, before),
            17 => {
                let ty = [Ty::Integer, Ty::Boolean, Ty::String][b.below(3)];
                self.set_op(b, i, ty, before)
            }
            18..=20 => {
                let ty = [Ty::Real, Ty::Real, Ty::Integer, Ty::Boolean, Ty::String][b.below(5)];
                self.get_op(b, i, ty, before)
            }
            21 | 22 => {
                // fmi2GetFMUstate, new or into an existing state.
                let reuse = !self.insts[i].states.is_empty() && b.chance(1, 3);
                let k = if reuse {
                    b.below(self.insts[i].states.len())
                } else {
                    0
                };
                let mut p: *mut c_void = if reuse {
                    self.insts[i].states[k].ptr
                } else {
                    null_mut()
                };
                let bogus = !self.sane && b.chance(1, 16);
                if bogus {
                    p = 0xdead_beef_usize as *mut c_void;
                }
                self.note(format!("fmi2GetFMUstate({p:?})"));
                let st = unsafe { (api.get_fmu_state)(c, &mut p) };
                let illegal = !model.can_get_set || bogus;
                self.check(i, "fmi2GetFMUstate", st, before, illegal);
                if st == OK {
                    let shadow = sh;
                    if reuse {
                        self.insts[i].states[k].shadow = shadow;
                    } else {
                        if p.is_null() {
                            self.fail("fmi2GetFMUstate returned OK and a NULL state");
                        }
                        self.insts[i].states.push(StatePtr { ptr: p, shadow });
                    }
                }
            }
            23 | 24 => {
                // fmi2SetFMUstate: own, foreign, stale, bogus or NULL.
                let (p, known) = self.pick_state_ptr(b, i);
                self.note(format!("fmi2SetFMUstate({p:?}) known={}", known.is_some()));
                let st = unsafe { (api.set_fmu_state)(c, p) };
                let illegal = known.is_none() || !self.allowed(i, M_ALL);
                self.check(i, "fmi2SetFMUstate", st, before, illegal);
                if st == OK {
                    self.stats.restores += 1;
                    self.insts[i].sh = known.unwrap_or(Shadow {
                        s: S::Unknown,
                        time: f64::NAN,
                        stop: None,
                    });
                }
            }
            25 => {
                let (mut p, known) = self.pick_state_ptr(b, i);
                let orig = p;
                let null_arg = b.chance(1, 16);
                self.note(format!("fmi2FreeFMUstate({p:?}) null_arg={null_arg}"));
                let st =
                    unsafe { (api.free_fmu_state)(c, if null_arg { null_mut() } else { &mut p }) };
                let illegal =
                    null_arg || (!p.is_null() && known.is_none()) || !self.allowed(i, M_ALL);
                self.check(i, "fmi2FreeFMUstate", st, before, illegal);
                if st == OK && !null_arg {
                    if !p.is_null() {
                        self.fail("fmi2FreeFMUstate returned OK but did not set *state to NULL");
                    }
                    let inst = &mut self.insts[i];
                    if let Some(k) = inst.states.iter().position(|s| s.ptr == orig) {
                        let gone = inst.states.remove(k);
                        inst.stale.push(gone.ptr);
                    }
                }
            }
            26 | 27 => self.serialize_op(b, i, before),
            28..=30 => self.deserialize_op(b, i, before),
            31 => {
                self.note("fmi2Reset()".into());
                let st = unsafe { (api.reset)(c) };
                self.check(
                    i,
                    "fmi2Reset",
                    st,
                    before,
                    !self.allowed(i, M_ALL) && !self.unknown(i),
                );
                if st == OK {
                    self.insts[i].sh = Shadow {
                        s: S::Instantiated,
                        time: 0.0,
                        stop: None,
                    };
                }
            }
            32 => {
                self.note("fmi2Terminate()".into());
                let st = unsafe { (api.terminate)(c) };
                self.check(
                    i,
                    "fmi2Terminate",
                    st,
                    before,
                    !self.allowed(i, COMPLETE | FAILED),
                );
                if st <= WARNING && !self.unknown(i) {
                    self.insts[i].sh.s = S::Terminated;
                }
            }
            33 => {
                // fmi2SetDebugLogging with known, unknown and NULL categories.
                let n = b.below(4);
                let mut names: Vec<CString> = Vec::new();
                let mut bad = false;
                for _ in 0..n {
                    if b.chance(1, 4) {
                        bad = true;
                        names.push(CString::new("noSuchCategory").unwrap());
                    } else if model.log_categories.is_empty() {
                        names.push(CString::new("logAll").unwrap());
                    } else {
                        let k = b.below(model.log_categories.len());
                        names.push(CString::new(model.log_categories[k].clone()).unwrap());
                    }
                }
                let ptrs: Vec<*const c_char> = names.iter().map(|s| s.as_ptr()).collect();
                let null_arr = n > 0 && b.chance(1, 8);
                let on = b.u8() as c_int % 2;
                self.note(format!(
                    "fmi2SetDebugLogging({on}, {names:?}, null={null_arr})"
                ));
                let st = unsafe {
                    (api.set_debug_logging)(c, on, n, if null_arr { null() } else { ptrs.as_ptr() })
                };
                self.check(
                    i,
                    "fmi2SetDebugLogging",
                    st,
                    before,
                    bad || null_arr || !self.allowed(i, M_ALL),
                );
                if on == 0 && st == OK {
                    self.insts[i].quiet = true;
                }
            }
            34 => self.status_op(b, i, before),
            35 => {
                // Functions this FMU does not support: always fmi2Error with a message.
                let vr = [0u32];
                let mut out = [0.0f64; 1];
                let order = [1 as c_int];
                let which = b.u8() % 4;
                self.note(format!("unsupported function {which}"));
                let st = unsafe {
                    match which {
                        0 => (api.cancel_step)(c),
                        1 => (api.directional)(
                            c,
                            vr.as_ptr(),
                            1,
                            vr.as_ptr(),
                            1,
                            out.as_ptr(),
                            out.as_mut_ptr(),
                        ),
                        2 => (api.set_input_derivatives)(
                            c,
                            vr.as_ptr(),
                            1,
                            order.as_ptr(),
                            out.as_ptr(),
                        ),
                        _ => (api.get_output_derivatives)(
                            c,
                            vr.as_ptr(),
                            1,
                            order.as_ptr(),
                            out.as_mut_ptr(),
                        ),
                    }
                };
                self.check(i, "unsupported fmi2 function", st, before, true);
            }
            36 => self.null_op(b, i, before),
            37 => {
                if self.insts.len() < 3 {
                    self.instantiate(b);
                }
            }
            38 => {
                if b.chance(1, 3) {
                    self.free(i);
                }
            }
            _ => {
                // Version and platform never fail.
                let v = unsafe { CStr::from_ptr((api.get_version)()) };
                let p = unsafe { CStr::from_ptr((api.get_types_platform)()) };
                if v.to_bytes() != b"2.0" || p.to_bytes() != b"default" {
                    self.fail("fmi2GetVersion/fmi2GetTypesPlatform");
                }
            }
        }
    }

    /// A state pointer for instance `i`: own (with its shadow), foreign, stale, bogus, NULL.
    fn pick_state_ptr(&self, b: &mut Bytes, i: usize) -> (*mut c_void, Option<Shadow>) {
        let inst = &self.insts[i];
        let lookup = |p: *mut c_void| inst.states.iter().find(|s| s.ptr == p).map(|s| s.shadow);
        match if self.sane { 7 } else { b.u8() % 8 } {
            0 => (null_mut(), None),
            1 => (0x10 as *mut c_void, None),
            2 if !inst.stale.is_empty() => {
                let p = inst.stale[b.below(inst.stale.len())];
                (p, lookup(p)) // malloc may have handed the address out again
            }
            3 => {
                let others: Vec<*mut c_void> = self
                    .insts
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != i)
                    .flat_map(|(_, x)| x.states.iter().map(|s| s.ptr))
                    .collect();
                if others.is_empty() {
                    (null_mut(), None)
                } else {
                    let p = others[b.below(others.len())];
                    (p, lookup(p))
                }
            }
            _ if !inst.states.is_empty() => {
                let s = &inst.states[b.below(inst.states.len())];
                (s.ptr, Some(s.shadow))
            }
            _ => (null_mut(), None),
        }
    }

    fn set_op(&mut self, b: &mut Bytes, i: usize, ty: Ty, before: usize) {
        let api = &self.lib.api;
        let c = self.insts[i].comp;
        let model = &self.models[self.insts[i].model];
        let vrs = self.pick_vrs(b, i, ty, true);
        let state_ok = self.allowed(i, M_SET);
        let mut illegal = !state_ok;
        let mut strings: Vec<CString> = Vec::new();
        let mut reals = Vec::new();
        let mut ints = Vec::new();
        for &vr in &vrs {
            let v = model.var(ty, vr);
            match v {
                None => illegal = true,
                Some(v) if !self.settable(i, v) => illegal = true,
                _ => {}
            }
            let start: f64 = v
                .and_then(|v| v.start.as_deref())
                .and_then(|s| s.parse().ok())
                .unwrap_or(1.0);
            match ty {
                Ty::Real => {
                    let x = if self.sane {
                        let lo = v.and_then(|v| v.min).unwrap_or(f64::MIN);
                        let hi = v.and_then(|v| v.max).unwrap_or(f64::MAX);
                        (start * (1.0 + (b.u8() as f64 - 128.0) / 1024.0)
                            + (b.u8() as f64 - 128.0) / 256.0)
                            .clamp(lo, hi)
                    } else {
                        b.real(start)
                    };
                    if !x.is_finite() {
                        illegal = true;
                    }
                    if let Some(v) = v {
                        let out = v.min.is_some_and(|m| x < m) || v.max.is_some_and(|m| x > m);
                        if out && v.causality == "parameter" {
                            illegal = true;
                        }
                    }
                    reals.push(x);
                }
                Ty::Integer | Ty::Boolean => {
                    let x = match if self.sane { 5 } else { b.u8() % 6 } {
                        0 => i32::MIN,
                        1 => i32::MAX,
                        2 => -1,
                        3 => b.u32() as i32,
                        _ => b.u8() as i32 % 8,
                    };
                    let x = match (self.sane, v) {
                        (true, Some(v)) => {
                            (x as f64).clamp(v.min.unwrap_or(-1e9), v.max.unwrap_or(1e9)) as i32
                        }
                        _ => x,
                    };
                    if let (Ty::Integer, Some(v)) = (ty, v) {
                        let out = v.min.is_some_and(|m| (x as f64) < m)
                            || v.max.is_some_and(|m| x as f64 > m);
                        if out && v.causality == "parameter" {
                            illegal = true;
                        }
                    }
                    ints.push(x);
                }
                Ty::String => {
                    let s = if self.sane {
                        v.and_then(|v| v.start.clone()).unwrap_or_default()
                    } else if b.chance(1, 8) {
                        {
                            let n = b.below(64);
                            String::from_utf8_lossy(&b.take(n)).replace('\0', "")
                        }
                    } else if b.chance(1, 16) {
                        "x".repeat(100_000)
                    } else {
                        SPECIAL_STRINGS[b.below(SPECIAL_STRINGS.len())].to_string()
                    };
                    strings.push(CString::new(s).unwrap());
                }
            }
        }
        let n = vrs.len();
        let null_vals = !self.sane && n > 0 && b.chance(1, 32);
        if null_vals {
            illegal = true;
        }
        self.note(format!(
            "fmi2Set{ty:?}(vr {vrs:?}, {reals:?} {ints:?} {:?}) null={null_vals}",
            strings
                .iter()
                .map(|s| s.to_string_lossy().chars().take(40).collect::<String>())
                .collect::<Vec<_>>()
        ));
        let st = unsafe {
            match ty {
                Ty::Real => (api.set_real)(
                    c,
                    vrs.as_ptr(),
                    n,
                    if null_vals { null() } else { reals.as_ptr() },
                ),
                Ty::Integer => (api.set_integer)(
                    c,
                    vrs.as_ptr(),
                    n,
                    if null_vals { null() } else { ints.as_ptr() },
                ),
                Ty::Boolean => (api.set_boolean)(
                    c,
                    vrs.as_ptr(),
                    n,
                    if null_vals { null() } else { ints.as_ptr() },
                ),
                Ty::String => {
                    let ptrs: Vec<*const c_char> = strings.iter().map(|s| s.as_ptr()).collect();
                    (api.set_string)(
                        c,
                        vrs.as_ptr(),
                        n,
                        if null_vals { null() } else { ptrs.as_ptr() },
                    )
                }
            }
        };
        self.check(i, "fmi2SetXXX", st, before, illegal);
        if !illegal && st == ERROR && !self.unknown(i) {
            let m = self.insts[i].sink.msgs.borrow()[before..].to_vec();
            self.fail(&format!("a legal fmi2Set{ty:?} was refused: {m:?}"));
        }
    }

    fn get_op(&mut self, b: &mut Bytes, i: usize, ty: Ty, before: usize) {
        let api = &self.lib.api;
        let c = self.insts[i].comp;
        let model = &self.models[self.insts[i].model];
        let vrs = self.pick_vrs(b, i, ty, false);
        let n = vrs.len();
        let in_init = self.insts[i].sh.s == S::Init;
        let mut illegal = !self.allowed(i, M_GET);
        for &vr in &vrs {
            match model.var(ty, vr) {
                None => illegal = true,
                Some(v) if in_init && v.causality == "local" && v.initial != "exact" => {
                    illegal = true
                }
                _ => {}
            }
        }
        let null_vals = !self.sane && n > 0 && b.chance(1, 32);
        illegal |= null_vals;
        self.note(format!("fmi2Get{ty:?}(vr {vrs:?}) null={null_vals}"));
        let mut reals = vec![0.0f64; n];
        let mut ints = vec![0 as c_int; n];
        let mut strs = vec![null::<c_char>(); n];
        let st = unsafe {
            match ty {
                Ty::Real => (api.get_real)(
                    c,
                    vrs.as_ptr(),
                    n,
                    if null_vals {
                        null_mut()
                    } else {
                        reals.as_mut_ptr()
                    },
                ),
                Ty::Integer => (api.get_integer)(
                    c,
                    vrs.as_ptr(),
                    n,
                    if null_vals {
                        null_mut()
                    } else {
                        ints.as_mut_ptr()
                    },
                ),
                Ty::Boolean => (api.get_boolean)(
                    c,
                    vrs.as_ptr(),
                    n,
                    if null_vals {
                        null_mut()
                    } else {
                        ints.as_mut_ptr()
                    },
                ),
                Ty::String => (api.get_string)(
                    c,
                    vrs.as_ptr(),
                    n,
                    if null_vals {
                        null_mut()
                    } else {
                        strs.as_mut_ptr()
                    },
                ),
            }
        };
        self.check(i, "fmi2GetXXX", st, before, illegal);
        if st == OK {
            match ty {
                Ty::Real => {
                    for (vr, x) in vrs.iter().zip(&reals) {
                        if !x.is_finite() && self.insts[i].sh.s != S::Unknown {
                            let name = &model.var(ty, *vr).unwrap().name;
                            self.fail(&format!("fmi2GetReal returned fmi2OK with {name} = {x}"));
                        }
                    }
                }
                Ty::Boolean => {
                    if ints.iter().any(|&x| x != 0 && x != 1) {
                        self.fail("fmi2GetBoolean returned a value other than fmi2True/fmi2False");
                    }
                }
                Ty::String => {
                    for p in strs {
                        if p.is_null() {
                            self.fail("fmi2GetString returned NULL");
                        }
                        let _ = unsafe { CStr::from_ptr(p) }
                            .to_str()
                            .unwrap_or_else(|_| self.fail("fmi2GetString: not UTF-8"));
                    }
                }
                Ty::Integer => {}
            }
        }
    }

    fn serialize_op(&mut self, b: &mut Bytes, i: usize, before: usize) {
        let api = &self.lib.api;
        let c = self.insts[i].comp;
        let model = &self.models[self.insts[i].model];
        let (p, known) = self.pick_state_ptr(b, i);
        let null_size = !self.sane && b.chance(1, 16);
        let mut size = 0usize;
        self.note(format!(
            "fmi2SerializedFMUstateSize({p:?}) null={null_size}"
        ));
        let st =
            unsafe { (api.serialized_size)(c, p, if null_size { null_mut() } else { &mut size }) };
        let illegal =
            known.is_none() || null_size || !model.can_serialize || !self.allowed(i, M_ALL);
        self.check(i, "fmi2SerializedFMUstateSize", st, before, illegal);
        if st != OK {
            return;
        }
        let before = self.msgs_len(i);
        let short = !self.sane && b.chance(1, 8);
        let cap = if short {
            size.saturating_sub(1 + b.below(size.max(1)))
        } else {
            size
        };
        let mut buf = vec![0u8; cap];
        let null_buf = !self.sane && !short && b.chance(1, 16);
        self.note(format!(
            "fmi2SerializeFMUstate({p:?}, {cap} of {size}) null={null_buf}"
        ));
        let st = unsafe {
            (api.serialize)(
                c,
                p,
                if null_buf {
                    null_mut()
                } else {
                    buf.as_mut_ptr() as *mut c_char
                },
                cap,
            )
        };
        let illegal = short || null_buf || !self.allowed(i, M_ALL);
        self.check(
            i,
            "fmi2SerializeFMUstate",
            st,
            before,
            illegal && !self.unknown(i),
        );
        if st == OK {
            if self.blobs.len() > 8 {
                self.blobs.remove(0);
            }
            self.blobs.push((self.insts[i].model, buf, known.unwrap()));
        }
    }

    fn deserialize_op(&mut self, b: &mut Bytes, i: usize, before: usize) {
        let api = &self.lib.api;
        let c = self.insts[i].comp;
        let mid = self.insts[i].model;
        let model = &self.models[mid];
        let own: Vec<usize> = (0..self.blobs.len()).collect();
        let (bytes, shadow, exact) = if !own.is_empty() && b.chance(7, 8) {
            let k = own[b.below(own.len())];
            let (bm, blob, sh) = &self.blobs[k];
            let same_model = *bm == mid;
            if self.sane || b.chance(1, 3) {
                (blob.clone(), *sh, same_model)
            } else {
                let (v, _fixed) = mutate_serialized(b, blob);
                let identical = v == *blob;
                (v, *sh, same_model && identical)
            }
        } else {
            let n = b.below(200);
            let mut v = b"FMI2RSST".to_vec();
            v.extend(b.take(n));
            (
                v,
                Shadow {
                    s: S::Unknown,
                    time: f64::NAN,
                    stop: None,
                },
                false,
            )
        };
        // Into a new state or over an existing one.
        let into_existing = !self.insts[i].states.is_empty() && b.chance(1, 4);
        let k = if into_existing {
            b.below(self.insts[i].states.len())
        } else {
            0
        };
        let mut p: *mut c_void = if into_existing {
            self.insts[i].states[k].ptr
        } else {
            null_mut()
        };
        let null_bytes = !self.sane && b.chance(1, 32) && !bytes.is_empty();
        self.note(format!(
            "fmi2DeSerializeFMUstate({} bytes, exact={exact}, into={p:?}, null={null_bytes})",
            bytes.len()
        ));
        let st = unsafe {
            (api.deserialize)(
                c,
                if null_bytes {
                    null()
                } else {
                    bytes.as_ptr() as *const c_char
                },
                bytes.len(),
                &mut p,
            )
        };
        let legal_state = self.allowed(i, M_ALL) || self.unknown(i);
        self.check(
            i,
            "fmi2DeSerializeFMUstate",
            st,
            before,
            null_bytes || !model.can_serialize || !legal_state,
        );
        if exact && legal_state && !null_bytes && st != OK {
            self.fail("fmi2DeSerializeFMUstate refused an unmodified image of its own state");
        }
        if st == OK {
            let sh = if exact {
                shadow
            } else {
                Shadow {
                    s: S::Unknown,
                    time: f64::NAN,
                    stop: None,
                }
            };
            if into_existing {
                self.insts[i].states[k].shadow = sh;
            } else {
                self.insts[i].states.push(StatePtr { ptr: p, shadow: sh });
            }
        } else {
            self.stats.deserialize_refused += 1;
        }
    }

    fn status_op(&mut self, b: &mut Bytes, i: usize, before: usize) {
        let api = &self.lib.api;
        let c = self.insts[i].comp;
        let kind = [0, 1, 2, 3, -1, 7][b.below(6)];
        let which = b.u8() % 5;
        let null_out = b.chance(1, 16);
        let mut si: c_int = 0;
        let mut sr = 0.0;
        let mut ss: *const c_char = null();
        self.note(format!(
            "fmi2Get*Status(which {which}, kind {kind}) null={null_out}"
        ));
        let st = unsafe {
            match which {
                0 => (api.get_status)(c, kind, if null_out { null_mut() } else { &mut si }),
                1 => (api.get_real_status)(c, kind, if null_out { null_mut() } else { &mut sr }),
                2 => (api.get_integer_status)(c, kind, if null_out { null_mut() } else { &mut si }),
                3 => (api.get_boolean_status)(c, kind, if null_out { null_mut() } else { &mut si }),
                _ => (api.get_string_status)(c, kind, if null_out { null_mut() } else { &mut ss }),
            }
        };
        let illegal = null_out || !self.allowed(i, M_STATUS) || !(0..=3).contains(&kind);
        self.check(i, "fmi2Get*Status", st, before, illegal);
        if !illegal && !self.unknown(i) {
            // The kind that belongs to the function answers fmi2OK, the others fmi2Discard.
            let own = matches!((which, kind), (0, 0) | (1, 2) | (3, 3) | (4, 1));
            let want = if own { OK } else { DISCARD };
            if st != want {
                self.fail(&format!(
                    "fmi2Get*Status(which {which}, kind {kind}) returned {st}, expected {want}"
                ));
            }
            if which == 4 && st == OK && ss.is_null() {
                self.fail("fmi2GetStringStatus returned NULL");
            }
        }
    }

    /// NULL where the standard does not allow it: refused with fmi2Error, never a crash.
    fn null_op(&mut self, b: &mut Bytes, i: usize, before: usize) {
        let api = &self.lib.api;
        let c = self.insts[i].comp;
        let which = b.u8() % 10;
        let vr = [0u32];
        self.note(format!("NULL argument case {which}"));
        unsafe {
            // A NULL component: fmi2Error (nothing can be logged without an instance).
            let st0 = match which {
                0 => (api.do_step)(null_mut(), 0.0, 0.1, 0),
                1 => (api.get_real)(null_mut(), vr.as_ptr(), 1, null_mut()),
                2 => (api.reset)(null_mut()),
                3 => (api.set_fmu_state)(null_mut(), null_mut()),
                4 => (api.enter_init)(null_mut()),
                _ => ERROR,
            };
            if st0 != ERROR {
                self.fail(&format!("NULL component case {which} returned {st0}"));
            }
            (api.free_instance)(null_mut());
            // NULL arrays with nvr > 0, NULL out-pointers.
            let st = match which {
                5 => (api.get_real)(c, null(), 1, null_mut()),
                6 => (api.set_integer)(c, vr.as_ptr(), 1, null()),
                7 => (api.get_fmu_state)(c, null_mut()),
                8 => (api.deserialize)(c, null(), 10, null_mut()),
                9 => (api.get_string)(c, vr.as_ptr(), 1, null_mut()),
                _ => return,
            };
            self.check(i, "NULL argument", st, before, true);
        }
    }
}

/// A deterministic byte stream (SplitMix64) for seeded runs.
pub fn seeded_bytes(seed: u64, len: usize) -> Vec<u8> {
    let mut x = seed;
    let mut out = Vec::with_capacity(len + 8);
    while out.len() < len {
        x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = x;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        out.extend_from_slice(&(z ^ (z >> 31)).to_le_bytes());
    }
    out.truncate(len);
    out
}

// ----- a plain host for the physical and thread tests ---------------------------------

/// One instance driven by name, through the C ABI.
pub struct Plain<'l> {
    pub api: &'l Api,
    pub model: &'l Model,
    pub comp: Comp,
    pub sink: Box<Sink>,
    _cb: Box<Callbacks>,
    pub time: f64,
}

impl<'l> Plain<'l> {
    pub fn new(lib: &'l Library, model: &'l Model) -> Plain<'l> {
        let sink: Box<Sink> = Box::default();
        let cb = Box::new(Callbacks {
            logger: Some(capture),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            env: &*sink as *const Sink as *mut c_void,
        });
        let guid = CString::new(model.guid.clone()).unwrap();
        let name = CString::new(model.id.clone()).unwrap();
        let comp =
            unsafe { (lib.api.instantiate)(name.as_ptr(), 1, guid.as_ptr(), null(), &*cb, 0, 0) };
        assert!(!comp.is_null(), "{}: {:?}", model.id, sink.msgs.borrow());
        Plain {
            api: &lib.api,
            model,
            comp,
            sink,
            _cb: cb,
            time: 0.0,
        }
    }
    pub fn set(&mut self, name: &str, x: f64) -> St {
        let v = self.model.by_name(name);
        unsafe { (self.api.set_real)(self.comp, &v.vr, 1, &x) }
    }
    pub fn get(&mut self, name: &str) -> f64 {
        let v = self.model.by_name(name);
        let mut x = f64::NAN;
        let st = unsafe { (self.api.get_real)(self.comp, &v.vr, 1, &mut x) };
        assert_eq!(st, OK, "get {name}: {:?}", self.sink.msgs.borrow());
        x
    }
    pub fn get_bool(&mut self, name: &str) -> bool {
        let v = self.model.by_name(name);
        let mut x = 0;
        let st = unsafe { (self.api.get_boolean)(self.comp, &v.vr, 1, &mut x) };
        assert_eq!(st, OK, "get {name}");
        x != 0
    }
    pub fn init(&mut self) {
        unsafe {
            assert_eq!(
                (self.api.setup_experiment)(self.comp, 0, 0.0, 0.0, 0, 0.0),
                OK
            );
            assert_eq!((self.api.enter_init)(self.comp), OK);
            let st = (self.api.exit_init)(self.comp);
            assert!(
                st <= WARNING,
                "{}: exit init {st}: {:?}",
                self.model.id,
                self.sink.msgs.borrow()
            );
        }
    }
    pub fn step(&mut self, h: f64) -> St {
        let st = unsafe { (self.api.do_step)(self.comp, self.time, h, 1) };
        if st <= WARNING {
            self.time += h;
        }
        st
    }
    /// Every Real's bits (the model's whole visible state).
    pub fn all_reals(&mut self) -> Vec<u64> {
        let vrs: Vec<u32> = self
            .model
            .vars
            .iter()
            .filter(|v| v.ty == Ty::Real)
            .map(|v| v.vr)
            .collect();
        let mut out = vec![0.0; vrs.len()];
        let st =
            unsafe { (self.api.get_real)(self.comp, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        assert_eq!(st, OK);
        out.iter().map(|x| x.to_bits()).collect()
    }
    /// Messages with this status logged since `from`.
    pub fn messages(&self, status: c_int, from: usize) -> Vec<String> {
        self.sink.msgs.borrow()[from..]
            .iter()
            .filter(|m| m.0 == status)
            .map(|m| m.2.clone())
            .collect()
    }
    pub fn log_len(&self) -> usize {
        self.sink.msgs.borrow().len()
    }
}

impl Drop for Plain<'_> {
    fn drop(&mut self) {
        unsafe { (self.api.free_instance)(self.comp) };
    }
}

/// The serialized state of `model` after `steps` steps (a seed for the deserializer).
pub fn serialized_state(lib: &Library, model: &Model, steps: usize) -> Vec<u8> {
    let mut p = Plain::new(lib, model);
    p.init();
    for _ in 0..steps {
        assert!(p.step(0.01) <= WARNING);
    }
    unsafe {
        let mut s = null_mut();
        assert_eq!((p.api.get_fmu_state)(p.comp, &mut s), OK);
        let mut n = 0;
        assert_eq!((p.api.serialized_size)(p.comp, s, &mut n), OK);
        let mut buf = vec![0u8; n];
        assert_eq!(
            (p.api.serialize)(p.comp, s, buf.as_mut_ptr() as *mut c_char, n),
            OK
        );
        buf
    }
}

/// `bytes` into fmi2DeSerializeFMUstate of a stepped instance of `model`; when accepted,
/// the state is applied and stepped. Refusals must be fmi2Error with a message; nothing may
/// panic (fmi2Fatal) or crash. Returns whether the bytes were accepted.
pub fn deserialize_bytes(lib: &Library, model: &Model, bytes: &[u8]) -> bool {
    let mut p = Plain::new(lib, model);
    p.init();
    assert!(p.step(0.01) <= WARNING);
    let from = p.log_len();
    let mut s = null_mut();
    let st = unsafe {
        (p.api.deserialize)(p.comp, bytes.as_ptr() as *const c_char, bytes.len(), &mut s)
    };
    assert!(
        st == OK || st == ERROR,
        "{}: deserialize returned {st}",
        model.id
    );
    if st == ERROR {
        assert!(
            !p.messages(ERROR, from).is_empty(),
            "{}: refused without a message",
            model.id
        );
        return false;
    }
    let st = unsafe { (p.api.set_fmu_state)(p.comp, s) };
    assert!(
        st == OK || st == ERROR,
        "{}: set state returned {st}: {:?}",
        model.id,
        p.messages(FATAL, from)
    );
    if st == ERROR {
        assert!(!p.messages(ERROR, from).is_empty());
        return true;
    }
    // Whatever state the image claims: step at its time and read everything.
    let mut t = f64::NAN;
    unsafe {
        let _ = (p.api.get_real_status)(p.comp, 2, &mut t);
        for h in [0.01, 1e9] {
            let st = (p.api.do_step)(p.comp, t, h, 1);
            assert!(
                st != FATAL && (0..=4).contains(&st),
                "{}: doStep after a restored image returned {st}: {:?}",
                model.id,
                p.messages(FATAL, from)
            );
        }
        let vrs: Vec<u32> = (0..model.count(Ty::Real)).collect();
        let mut out = vec![0.0; vrs.len()];
        let st = (p.api.get_real)(p.comp, vrs.as_ptr(), vrs.len(), out.as_mut_ptr());
        assert!(st != FATAL, "{}: {:?}", model.id, p.messages(FATAL, from));
    }
    true
}

/// Mutations of a serialized state for the seeded deserializer test (truncation, flips,
/// appended bytes, random bytes, payload rewritten with a repaired checksum).
pub fn mutate_state(seed: u64, blob: &[u8]) -> Vec<u8> {
    let r = seeded_bytes(seed, 64);
    let mut b = Bytes::new(&r);
    mutate_serialized(&mut b, blob).0
}
