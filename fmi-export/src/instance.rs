//! One FMU instance: the FMI 2.0 Co-Simulation state machine, get/set with the per-state
//! rules of the spec, doStep checks, FMU states and their serialization.
//!
//! Every method returns an FMI [`Status`]; every fmi2Error is logged (category
//! logStatusError, prefixed with the function name) and puts the instance into the
//! `Error` state, from which only fmi2Reset, fmi2SetFMUstate, fmi2FreeInstance, the
//! FMU-state functions and (debug-only) fmi2GetXXX are accepted.

use std::any::Any;
use std::ffi::CString;
use std::fmt::Display;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::Arc;

use crate::description::{ModelDefinition, ResolvedVariable, SetPhase};
use crate::logger::{Logger, Sink};
use crate::values::{StateReader, StateWriter, Values};
use crate::variable::{Causality, VarType};
use crate::{Constructor, DynModel, FmuModel, InstantiateContext, ModelEntry, Status, StepOutcome};

/// States of the FMI 2.0 Co-Simulation state machine (section 4.2.4). `StepInProgress`
/// does not exist here: fmi2DoStep is synchronous.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum State {
    Instantiated = 1,
    InitializationMode = 2,
    StepComplete = 3,
    StepFailed = 4,
    StepCanceled = 5,
    Terminated = 6,
    Error = 7,
    Fatal = 8,
}

impl State {
    fn bit(self) -> u16 {
        1 << (self as u8)
    }
    fn from_u8(b: u8) -> Option<State> {
        Some(match b {
            1 => State::Instantiated,
            2 => State::InitializationMode,
            3 => State::StepComplete,
            4 => State::StepFailed,
            5 => State::StepCanceled,
            6 => State::Terminated,
            7 => State::Error,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "Instantiated",
            State::InitializationMode => "InitializationMode",
            State::StepComplete => "StepComplete",
            State::StepFailed => "StepFailed",
            State::StepCanceled => "StepCanceled",
            State::Terminated => "Terminated",
            State::Error => "Error",
            State::Fatal => "Fatal",
        }
    }
}

const INST: u16 = 1 << 1;
const INIT: u16 = 1 << 2;
const COMPLETE: u16 = 1 << 3;
const FAILED: u16 = 1 << 4;
const CANCELED: u16 = 1 << 5;
const TERMINATED: u16 = 1 << 6;
const ERROR: u16 = 1 << 7;
const FATAL: u16 = 1 << 8;

/// Allowed states per function, from the table in 4.2.4.
pub(crate) mod mask {
    use super::*;
    pub const SET_DEBUG_LOGGING: u16 =
        INST | INIT | COMPLETE | FAILED | CANCELED | TERMINATED | ERROR;
    pub const SETUP_EXPERIMENT: u16 = INST;
    pub const ENTER_INIT: u16 = INST;
    pub const EXIT_INIT: u16 = INIT;
    pub const TERMINATE: u16 = COMPLETE | FAILED;
    pub const RESET: u16 = INST | INIT | COMPLETE | FAILED | CANCELED | TERMINATED | ERROR;
    pub const GET: u16 = INIT | COMPLETE | FAILED | CANCELED | TERMINATED | ERROR;
    pub const SET: u16 = INST | INIT | COMPLETE;
    pub const GET_FMU_STATE: u16 = INST | INIT | COMPLETE | FAILED | CANCELED | TERMINATED | ERROR;
    pub const FMU_STATE: u16 = INST | INIT | COMPLETE | FAILED | CANCELED | TERMINATED | ERROR;
    pub const DIRECTIONAL: u16 = INIT | COMPLETE | FAILED | CANCELED | TERMINATED | ERROR;
    pub const INPUT_DERIVATIVES: u16 = INST | INIT | COMPLETE;
    pub const OUTPUT_DERIVATIVES: u16 = COMPLETE | FAILED | CANCELED | TERMINATED | ERROR;
    pub const DO_STEP: u16 = COMPLETE;
    pub const STATUS: u16 = COMPLETE | FAILED | TERMINATED;
    pub const NEVER: u16 = 0;
    #[allow(dead_code)]
    pub const ANY: u16 = INST | INIT | COMPLETE | FAILED | CANCELED | TERMINATED | ERROR | FATAL;
}

/// `fmi2StatusKind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatusKind {
    DoStepStatus = 0,
    PendingStatus = 1,
    LastSuccessfulTime = 2,
    Terminated = 3,
}

impl StatusKind {
    pub fn from_i32(k: i32) -> Option<Self> {
        Some(match k {
            0 => StatusKind::DoStepStatus,
            1 => StatusKind::PendingStatus,
            2 => StatusKind::LastSuccessfulTime,
            3 => StatusKind::Terminated,
            _ => return None,
        })
    }
}

/// A snapshot of an instance (fmi2FMUstate): everything needed to repeat from here.
#[derive(Clone, Debug, PartialEq)]
pub struct FmuState {
    pub(crate) guid: String,
    pub(crate) state: State,
    pub(crate) time: f64,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    pub(crate) last_successful_time: f64,
    pub(crate) terminate_requested: bool,
    pub(crate) last_step_status: Status,
    pub(crate) init_dirty: bool,
    pub(crate) values: Values,
    pub(crate) model: Vec<u8>,
}

/// Magic bytes at the start of a serialized FMU state.
pub const STATE_MAGIC: &[u8; 8] = b"FMI2RSST";
/// Version of the serialized FMU-state format.
pub const STATE_FORMAT_VERSION: u32 = 1;

/// Tolerance when comparing `currentCommunicationPoint` with the FMU's time.
pub fn time_tolerance(t: f64) -> f64 {
    1e-9 * t.abs().max(1.0)
}

/// One FMU instance. The C ABI wraps exactly these methods; they can also be called
/// directly from Rust (tests, tools).
pub struct Instance {
    def: Arc<ModelDefinition>,
    construct: Constructor,
    model: Box<dyn DynModel>,
    values: Values,
    pub(crate) logger: Logger,
    state: State,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    tolerance: Option<f64>,
    last_successful_time: f64,
    terminate_requested: bool,
    last_step_status: Status,
    init_dirty: bool,
    /// Inputs were set in Step Mode since the outputs were last computed.
    outputs_dirty: bool,
    instance_name: String,
    resource_location: Option<String>,
    resource_dir: Option<PathBuf>,
    /// Keeps strings returned by fmi2GetString alive until the next call.
    pub(crate) string_buf: Vec<CString>,
    pub(crate) string_ptrs: Vec<*const std::ffi::c_char>,
    /// FMU states handed out through the C ABI and not yet freed (addresses).
    pub(crate) live_states: Vec<usize>,
    /// Scratch buffer for model state bytes.
    scratch: Vec<u8>,
}

fn panic_text(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

/// Decodes an `fmuResourceLocation` URI ("file:///C:/x%20y/resources", "file:/tmp/r",
/// "file://localhost/tmp/r") to a path. Other schemes or malformed escapes give an error.
pub fn resource_uri_to_path(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file:")
        .ok_or_else(|| format!("fmuResourceLocation \"{uri}\" is not a file: URI"))?;
    let path_part = if let Some(r) = rest.strip_prefix("//") {
        // Authority: empty or localhost.
        let slash = r.find('/').unwrap_or(r.len());
        let (auth, p) = r.split_at(slash);
        if !(auth.is_empty() || auth.eq_ignore_ascii_case("localhost")) {
            return Err(format!(
                "fmuResourceLocation \"{uri}\": remote host \"{auth}\" not supported"
            ));
        }
        p
    } else {
        rest
    };
    let bytes = path_part.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("fmuResourceLocation \"{uri}\": bad percent escape"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    let mut s = String::from_utf8(out)
        .map_err(|_| format!("fmuResourceLocation \"{uri}\" decodes to invalid UTF-8"))?;
    // Windows drive letters: "/C:/dir" -> "C:/dir".
    if cfg!(windows) {
        let b = s.as_bytes();
        if b.len() >= 3 && b[0] == b'/' && b[1].is_ascii_alphabetic() && b[2] == b':' {
            s.remove(0);
        }
    }
    if s.is_empty() {
        return Err(format!("fmuResourceLocation \"{uri}\" has an empty path"));
    }
    Ok(PathBuf::from(s))
}

impl Instance {
    /// Instantiates model `M` in-process (Rust API). `log`: optional Rust log sink.
    pub fn new<M: FmuModel>(
        instance_name: &str,
        resource_location: Option<&str>,
        logging_on: bool,
        log: Option<crate::RustLogSink>,
    ) -> Result<Instance, String> {
        let entry = ModelEntry::of::<M>();
        let def = Arc::new((entry.definition)()?);
        let sink = match log {
            Some(f) => Sink::Rust(f),
            None => Sink::None,
        };
        Self::create(
            def,
            entry.construct,
            instance_name,
            resource_location,
            sink,
            logging_on,
        )
    }

    pub(crate) fn create(
        def: Arc<ModelDefinition>,
        construct: Constructor,
        instance_name: &str,
        resource_location: Option<&str>,
        sink: Sink,
        logging_on: bool,
    ) -> Result<Instance, String> {
        let logger = Logger::new(sink, instance_name, def.clone(), logging_on);
        let resource_dir = match resource_location {
            None | Some("") => None,
            Some(uri) => match resource_uri_to_path(uri) {
                Ok(p) => Some(p),
                Err(e) => {
                    // Not fatal: models that need resources fail in new() with a clear error.
                    logger.warning(format_args!("fmi2Instantiate: {e}"));
                    None
                }
            },
        };
        let model = {
            let ctx = InstantiateContext {
                instance_name,
                resource_location,
                resource_dir: resource_dir.as_deref(),
                logger: &logger,
                def: &def,
            };
            match catch_unwind(AssertUnwindSafe(|| construct(&ctx))) {
                Ok(Ok(m)) => m,
                Ok(Err(e)) => {
                    let msg = format!(
                        "fmi2Instantiate: model {} could not be created: {e}",
                        def.info.model_identifier
                    );
                    logger.error(&msg);
                    return Err(msg);
                }
                Err(p) => {
                    let msg = format!(
                        "fmi2Instantiate: model constructor panicked: {}",
                        panic_text(&*p)
                    );
                    logger.error(&msg);
                    return Err(msg);
                }
            }
        };
        let values = Values::from_start(def.clone());
        let mut inst = Instance {
            def,
            construct,
            model,
            values,
            logger,
            state: State::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            tolerance: None,
            last_successful_time: 0.0,
            terminate_requested: false,
            last_step_status: Status::Ok,
            init_dirty: true,
            outputs_dirty: false,
            instance_name: instance_name.to_string(),
            resource_location: resource_location.map(str::to_string),
            resource_dir,
            string_buf: Vec::new(),
            string_ptrs: Vec::new(),
            live_states: Vec::new(),
            scratch: Vec::new(),
        };
        inst.sync_time();
        if inst.logger.calls_enabled() {
            let (guid, name) = (inst.def.guid.clone(), inst.instance_name.clone());
            inst.log_call(format_args!(
                "fmi2Instantiate(instanceName=\"{name}\", GUID={guid}, resourceDir={:?})",
                inst.resource_dir
            ));
        }
        Ok(inst)
    }

    pub fn definition(&self) -> &ModelDefinition {
        &self.def
    }
    pub fn state(&self) -> State {
        self.state
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Current values (read-only; use the set functions to change them).
    pub fn values(&self) -> &Values {
        &self.values
    }
    pub fn logger(&self) -> &Logger {
        &self.logger
    }
    pub fn tolerance(&self) -> Option<f64> {
        self.tolerance
    }

    // ----- helpers ---------------------------------------------------------------

    fn sync_time(&mut self) {
        if let Some(vr) = self.def.independent_vr {
            self.values.reals[vr as usize] = self.time;
        }
    }

    #[inline]
    pub(crate) fn log_call(&self, args: std::fmt::Arguments) {
        if self.logger.calls_enabled() {
            self.logger.emit(Status::Ok, "logCalls", &args.to_string());
        }
    }

    /// Logs an error for `func`, enters the Error state (unless Fatal), returns fmi2Error.
    pub(crate) fn fail(&mut self, func: &str, msg: impl Display) -> Status {
        self.logger
            .emit(Status::Error, "logStatusError", &format!("{func}: {msg}"));
        if self.state != State::Fatal {
            self.state = State::Error;
        }
        Status::Error
    }

    /// Whether every Real output is finite: a call that returns fmi2OK never hands the host a
    /// NaN or an infinity (a model's arithmetic can overflow for absurd but finite
    /// parameters or inputs; the long fuzz runs found such cases). A scan of contiguous
    /// slices, cheap beside any model step.
    #[inline]
    fn outputs_finite(&self) -> bool {
        let reals = &self.values.reals;
        self.def
            .real_output_runs
            .iter()
            .all(|run| reals[run.clone()].iter().all(|x| x.is_finite()))
    }

    /// fmi2Error for a model call that left a non-finite Real output: names the output and
    /// the Real parameters the host set (largest magnitude first), the usual cause.
    #[cold]
    #[inline(never)]
    fn non_finite_output(&mut self, func: &str) -> Status {
        let reals = &self.values.reals;
        let variable = |vr: usize| {
            &self
                .def
                .lookup(VarType::Real, vr as u32)
                .expect("a Real value reference")
                .var
        };
        let (vr, value) = self
            .def
            .real_output_runs
            .iter()
            .flat_map(|run| run.clone())
            .map(|vr| (vr, reals[vr]))
            .find(|(_, x)| !x.is_finite())
            .expect("called when an output is not finite");
        let mut set: Vec<(usize, f64)> = (0..reals.len())
            .filter(|&vr| {
                self.values.host_set[crate::description::type_slot(VarType::Real)][vr]
                    && matches!(variable(vr).causality, Causality::Parameter)
            })
            .map(|vr| (vr, reals[vr]))
            .collect();
        set.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        let parameters = if set.is_empty() {
            "no parameter was set by the host".to_string()
        } else {
            let listed: Vec<String> = set
                .iter()
                .take(4)
                .map(|&(vr, x)| format!("{} = {x:e}", variable(vr).name))
                .collect();
            format!(
                "parameters set by the host, largest first: {}",
                listed.join(", ")
            )
        };
        let (output, t) = (variable(vr).name.clone(), self.time);
        self.fail(
            func,
            format_args!("output {output} = {value} is not finite at t = {t} s: the model's arithmetic overflowed for its present parameters and inputs ({parameters})"),
        )
    }

    /// Enters Fatal (after a panic or an unrecoverable model error).
    pub(crate) fn fatal(&mut self, func: &str, msg: impl Display) -> Status {
        self.logger
            .emit(Status::Fatal, "logStatusFatal", &format!("{func}: {msg}"));
        self.state = State::Fatal;
        Status::Fatal
    }

    pub(crate) fn on_panic(&mut self, func: &str, p: &(dyn Any + Send)) -> Status {
        self.fatal(
            func,
            format_args!("panic inside the FMU: {}", panic_text(p)),
        )
    }

    #[inline]
    pub(crate) fn check_state(&mut self, func: &str, allowed: u16) -> Result<(), Status> {
        if allowed & self.state.bit() != 0 {
            Ok(())
        } else if self.state == State::Fatal {
            // Nothing but fmi2FreeInstance is meaningful; don't flood the log.
            Err(Status::Fatal)
        } else {
            let s = self.state.name();
            Err(self.fail(func, format_args!("call not allowed in state {s}")))
        }
    }

    /// Runs a model callback, turning a panic into fmi2Fatal.
    fn call_model<R>(
        &mut self,
        func: &str,
        f: impl FnOnce(&mut dyn DynModel, &mut Values, &Logger) -> R,
    ) -> Result<R, Status> {
        let model = &mut *self.model;
        let values = &mut self.values;
        let logger = &self.logger;
        match catch_unwind(AssertUnwindSafe(|| f(model, values, logger))) {
            Ok(r) => Ok(r),
            Err(p) => Err(self.on_panic(func, &*p)),
        }
    }

    /// Index of the variable with value reference `vr` of type `t` (fmi2Get/Set call this for
    /// every value reference: the lookup is inlined, the refusal is out of line).
    #[inline]
    fn var_for(&mut self, func: &str, t: VarType, vr: u32) -> Result<usize, Status> {
        match self.def.by_type[crate::description::type_slot(t)].get(vr as usize) {
            Some(&p) => Ok(p),
            None => Err(self.unknown_vr(func, t, vr)),
        }
    }

    #[cold]
    #[inline(never)]
    fn unknown_vr(&mut self, func: &str, t: VarType, vr: u32) -> Status {
        let n = self.def.count(t);
        let range = if n == 0 {
            format!("the model has no {} variables", t.xml_name())
        } else {
            format!("valid {} value references: 0..={}", t.xml_name(), n - 1)
        };
        self.fail(
            func,
            format_args!("unknown {} value reference {vr} ({range})", t.xml_name()),
        )
    }

    fn set_phase(&self) -> SetPhase {
        match self.state {
            State::Instantiated => SetPhase::Instantiated,
            State::InitializationMode => SetPhase::Initialization,
            _ => SetPhase::Step,
        }
    }

    #[inline]
    fn check_settable(&mut self, func: &str, p: usize) -> Result<(), Status> {
        if self.def.variables[p].settable(self.set_phase()) {
            Ok(())
        } else {
            Err(self.not_settable(func, p))
        }
    }

    #[cold]
    #[inline(never)]
    fn not_settable(&mut self, func: &str, p: usize) -> Status {
        let r = &self.def.variables[p];
        let why = describe(r);
        let s = self.state.name();
        let name = r.var.name.clone();
        self.fail(
            func,
            format_args!("variable \"{name}\" ({why}) cannot be set in state {s}"),
        )
    }

    /// Common checks of fmi2GetXXX; evaluates initial unknowns lazily in Initialization Mode.
    #[inline]
    fn prepare_get(&mut self, func: &str, t: VarType, vrs: &[u32]) -> Result<(), Status> {
        self.check_state(func, mask::GET)?;
        let in_init = self.state == State::InitializationMode;
        // Outside Initialization Mode only the value references need checking: one pass
        // over the indices; the per-variable loop (which names the bad one) when it fails.
        // A model with more than u32::MAX variables of a type only takes the loop below.
        let known = self.def.count(t);
        let known = u32::try_from(known).unwrap_or(u32::MAX);
        if in_init || any_at_least(vrs, known) {
            for &vr in vrs {
                let p = self.var_for(func, t, vr)?;
                if in_init && !self.def.variables[p].gettable_in_init() {
                    let name = self.def.variables[p].var.name.clone();
                    return Err(self.fail(
                        func,
                        format_args!(
                            "local variable \"{name}\" is not available in Initialization Mode"
                        ),
                    ));
                }
            }
        }
        if in_init && self.init_dirty {
            match self.call_model(func, |m, v, l| m.evaluate_initial(v, l))? {
                Ok(()) if !self.outputs_finite() => return Err(self.non_finite_output(func)),
                Ok(()) => self.init_dirty = false,
                Err(e) => return Err(self.fail(func, e)),
            }
        }
        if self.outputs_dirty && self.state == State::StepComplete {
            match self.call_model(func, |m, v, l| m.evaluate_outputs(v, l))? {
                Ok(()) if !self.outputs_finite() => return Err(self.non_finite_output(func)),
                Ok(()) => self.outputs_dirty = false,
                Err(e) => return Err(self.fail(func, e)),
            }
        }
        Ok(())
    }

    // ----- general functions -------------------------------------------------------

    /// fmi2SetDebugLogging. Empty `categories`: switch everything on/off. Otherwise only
    /// the named categories ("logAll" means all). Unknown names are refused.
    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> Status {
        const F: &str = "fmi2SetDebugLogging";
        if let Err(s) = self.check_state(F, mask::SET_DEBUG_LOGGING) {
            return s;
        }
        let mut idx = Vec::with_capacity(categories.len());
        for c in categories {
            match self.logger.category_index(c) {
                Some(i) => idx.push(i),
                None => {
                    let known: Vec<&str> = self
                        .def
                        .log_categories
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect();
                    return self.fail(
                        F,
                        format_args!("unknown log category \"{c}\" (known: {})", known.join(", ")),
                    );
                }
            }
        }
        if idx.is_empty() {
            self.logger.set_all(logging_on);
        } else {
            for i in idx {
                self.logger.set_category(i, logging_on);
            }
        }
        self.log_call(format_args!(
            "{F}(loggingOn={logging_on}, categories={categories:?})"
        ));
        Status::Ok
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Status {
        const F: &str = "fmi2SetupExperiment";
        self.log_call(format_args!(
            "{F}(tolerance={tolerance:?}, startTime={start_time}, stopTime={stop_time:?})"
        ));
        if let Err(s) = self.check_state(F, mask::SETUP_EXPERIMENT) {
            return s;
        }
        if !start_time.is_finite() {
            return self.fail(F, format_args!("startTime {start_time} is not finite"));
        }
        if let Some(t) = tolerance {
            if !(t.is_finite() && t > 0.0) {
                return self.fail(F, format_args!("tolerance {t} must be finite and > 0"));
            }
        }
        if let Some(s) = stop_time {
            if s.is_nan() || s < start_time {
                return self.fail(
                    F,
                    format_args!("stopTime {s} must not be before startTime {start_time}"),
                );
            }
        }
        self.tolerance = tolerance;
        self.start_time = start_time;
        self.stop_time = stop_time;
        self.time = start_time;
        self.last_successful_time = start_time;
        self.sync_time();
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        const F: &str = "fmi2EnterInitializationMode";
        self.log_call(format_args!("{F}()"));
        if let Err(s) = self.check_state(F, mask::ENTER_INIT) {
            return s;
        }
        match self.call_model(F, |m, v, l| m.enter_initialization(v, l)) {
            Err(s) => s,
            Ok(Err(e)) => self.fail(F, e),
            Ok(Ok(())) => {
                self.state = State::InitializationMode;
                self.init_dirty = true;
                Status::Ok
            }
        }
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        const F: &str = "fmi2ExitInitializationMode";
        self.log_call(format_args!("{F}()"));
        if let Err(s) = self.check_state(F, mask::EXIT_INIT) {
            return s;
        }
        match self.call_model(F, |m, v, l| m.exit_initialization(v, l)) {
            Err(s) => s,
            Ok(Err(e)) => self.fail(F, e),
            Ok(Ok(())) if !self.outputs_finite() => self.non_finite_output(F),
            Ok(Ok(())) => {
                self.state = State::StepComplete;
                self.last_successful_time = self.time;
                self.init_dirty = false;
                self.outputs_dirty = false;
                Status::Ok
            }
        }
    }

    pub fn terminate(&mut self) -> Status {
        const F: &str = "fmi2Terminate";
        self.log_call(format_args!("{F}()"));
        if let Err(s) = self.check_state(F, mask::TERMINATE) {
            return s;
        }
        match self.call_model(F, |m, v, l| m.terminate(v, l)) {
            Err(s) => s,
            Ok(Err(e)) => self.fail(F, e),
            Ok(Ok(())) => {
                self.state = State::Terminated;
                Status::Ok
            }
        }
    }

    /// fmi2Reset: a fresh model (constructed again), start values, time 0, state
    /// Instantiated. Logging settings are kept.
    pub fn reset(&mut self) -> Status {
        const F: &str = "fmi2Reset";
        self.log_call(format_args!("{F}()"));
        if let Err(s) = self.check_state(F, mask::RESET) {
            return s;
        }
        let construct = self.construct;
        let res = {
            let ctx = InstantiateContext {
                instance_name: &self.instance_name,
                resource_location: self.resource_location.as_deref(),
                resource_dir: self.resource_dir.as_deref(),
                logger: &self.logger,
                def: &self.def,
            };
            catch_unwind(AssertUnwindSafe(|| construct(&ctx)))
        };
        match res {
            Err(p) => self.on_panic(F, &*p),
            Ok(Err(e)) => self.fail(F, format_args!("model could not be re-created: {e}")),
            Ok(Ok(m)) => {
                self.model = m;
                self.values = Values::from_start(self.def.clone());
                self.outputs_dirty = false;
                self.state = State::Instantiated;
                self.time = 0.0;
                self.start_time = 0.0;
                self.stop_time = None;
                self.tolerance = None;
                self.last_successful_time = 0.0;
                self.terminate_requested = false;
                self.last_step_status = Status::Ok;
                self.init_dirty = true;
                self.sync_time();
                Status::Ok
            }
        }
    }

    // ----- get / set ---------------------------------------------------------------

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        const F: &str = "fmi2GetReal";
        if out.len() < vrs.len() {
            return self.fail(F, "value array shorter than vr array");
        }
        if let Err(s) = self.prepare_get(F, VarType::Real, vrs) {
            return s;
        }
        copy_from(&self.values.reals, vrs, out);
        if self.logger.calls_enabled() {
            self.log_call(format_args!("{F}(vr={vrs:?}) -> {:?}", &out[..vrs.len()]));
        }
        // Model calls that leave a non-finite output fail (see `outputs_finite`), so only a
        // read after such a failure (Error state, allowed for debugging) can meet one here.
        if !out[..vrs.len()].iter().all(|x| x.is_finite()) {
            return self.non_finite_read(F, vrs, out);
        }
        Status::Ok
    }

    /// fmi2Warning for a read that returns a non-finite value, naming it; the values are
    /// returned as they are (the state does not change).
    #[cold]
    #[inline(never)]
    fn non_finite_read(&mut self, func: &str, vrs: &[u32], out: &[f64]) -> Status {
        let (vr, x) = vrs
            .iter()
            .zip(out)
            .find(|(_, x)| !x.is_finite())
            .expect("called when a value is not finite");
        let name = self
            .def
            .lookup(VarType::Real, *vr)
            .expect("a Real value reference")
            .var
            .name
            .clone();
        let state = self.state.name();
        self.logger.warning(format_args!(
            "{func}: variable \"{name}\" = {x} is not finite (state {state}: the values of a call that failed)"
        ));
        Status::Warning
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        const F: &str = "fmi2GetInteger";
        if out.len() < vrs.len() {
            return self.fail(F, "value array shorter than vr array");
        }
        if let Err(s) = self.prepare_get(F, VarType::Integer, vrs) {
            return s;
        }
        copy_from(&self.values.ints, vrs, out);
        Status::Ok
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        const F: &str = "fmi2GetBoolean";
        if out.len() < vrs.len() {
            return self.fail(F, "value array shorter than vr array");
        }
        if let Err(s) = self.prepare_get(F, VarType::Boolean, vrs) {
            return s;
        }
        copy_from(&self.values.bools, vrs, out);
        Status::Ok
    }

    pub fn get_string(&mut self, vrs: &[u32], out: &mut Vec<String>) -> Status {
        const F: &str = "fmi2GetString";
        if let Err(s) = self.prepare_get(F, VarType::String, vrs) {
            return s;
        }
        out.clear();
        out.extend(
            vrs.iter()
                .map(|&vr| self.values.strings[vr as usize].clone()),
        );
        Status::Ok
    }

    /// For the C ABI: fills `string_ptrs` with pointers valid until the next call.
    pub(crate) fn get_string_c(&mut self, vrs: &[u32]) -> Status {
        const F: &str = "fmi2GetString";
        if let Err(s) = self.prepare_get(F, VarType::String, vrs) {
            return s;
        }
        self.string_buf.clear();
        self.string_ptrs.clear();
        for &vr in vrs {
            let s = &self.values.strings[vr as usize];
            self.string_buf
                .push(CString::new(s.replace('\0', "")).unwrap_or_default());
        }
        self.string_ptrs
            .extend(self.string_buf.iter().map(|c| c.as_ptr()));
        Status::Ok
    }

    /// Validates all (vr, value) pairs, then applies them (all or nothing).
    ///
    /// `check` is the full test of a value, with its messages. A quick pass over the
    /// precomputed [`crate::description::SetCheck`]s (and [`SetValue::in_bounds`]) decides
    /// whether every pair is accepted without a word (the usual case); only if not does
    /// the per-pair loop run, which refuses or warns exactly as it always did, in pair
    /// order. `apply` stores all values.
    fn set_generic<T: SetValue>(
        &mut self,
        func: &str,
        t: VarType,
        vrs: &[u32],
        vals: &[T],
        check: impl Fn(&ResolvedVariable, T) -> Result<Option<String>, String>,
        apply: impl FnOnce(&mut Values, &[u32], &[T]),
    ) -> Status {
        if vals.len() < vrs.len() {
            return self.fail(func, "value array shorter than vr array");
        }
        if let Err(s) = self.check_state(func, mask::SET) {
            return s;
        }
        let vals = &vals[..vrs.len()];
        let slot = crate::description::type_slot(t);
        let phase = self.set_phase().bit();
        let checks = &self.def.set_checks[slot];
        let clean = vrs
            .iter()
            .zip(vals)
            .all(|(&vr, &x)| match checks.get(vr as usize) {
                Some(c) => c.phases & phase != 0 && x.in_bounds(c.lo, c.hi),
                None => false,
            });
        let warning = if clean {
            false
        } else {
            match self.check_pairs(func, t, vrs, vals, check) {
                Ok(w) => w,
                Err(s) => return s,
            }
        };
        apply(&mut self.values, vrs, vals);
        // A slice in registers, not `self.values.host_set[slot]` again per value (the
        // stores could alias the Vec's own fields, so those were reloaded every time).
        let host_set = &mut self.values.host_set[slot][..];
        for &vr in vrs {
            host_set[vr as usize] = true;
        }
        if self.state == State::InitializationMode {
            self.init_dirty = true;
        }
        if self.state == State::StepComplete {
            self.outputs_dirty = true;
        }
        if self.logger.calls_enabled() {
            let list: Vec<String> = vals.iter().map(|v| v.to_string()).collect();
            self.log_call(format_args!(
                "{func}(vr={vrs:?}, value=[{}])",
                list.join(", ")
            ));
        }
        if warning {
            Status::Warning
        } else {
            Status::Ok
        }
    }

    /// The full per-pair checks of [`Self::set_generic`], for a call the quick pass did not
    /// accept: the first unknown value reference, variable not settable now, or refused
    /// value fails the call with its message; values accepted with a warning log it.
    /// Ok(whether a warning was logged).
    #[cold]
    #[inline(never)]
    fn check_pairs<T: Copy>(
        &mut self,
        func: &str,
        t: VarType,
        vrs: &[u32],
        vals: &[T],
        check: impl Fn(&ResolvedVariable, T) -> Result<Option<String>, String>,
    ) -> Result<bool, Status> {
        let mut warning = false;
        for (&vr, &x) in vrs.iter().zip(vals) {
            let p = self.var_for(func, t, vr)?;
            self.check_settable(func, p)?;
            match check(&self.def.variables[p], x) {
                Ok(None) => {}
                Ok(Some(w)) => {
                    warning = true;
                    self.logger.warning(format_args!("{func}: {w}"));
                }
                Err(e) => return Err(self.fail(func, e)),
            }
        }
        Ok(warning)
    }

    /// fmi2SetReal. Refuses NaN/inf, variables not settable in the current state, and
    /// parameters outside [min, max]; inputs outside [min, max] are accepted with a warning.
    pub fn set_real(&mut self, vrs: &[u32], vals: &[f64]) -> Status {
        self.set_generic(
            "fmi2SetReal",
            VarType::Real,
            vrs,
            vals,
            |r, x| {
                if !x.is_finite() {
                    return Err(format!(
                        "variable \"{}\": value {x} is not finite",
                        r.var.name
                    ));
                }
                range_check(r, x)
            },
            |v, vrs, xs| copy_to(&mut v.reals, vrs, xs),
        )
    }

    pub fn set_integer(&mut self, vrs: &[u32], vals: &[i32]) -> Status {
        self.set_generic(
            "fmi2SetInteger",
            VarType::Integer,
            vrs,
            vals,
            |r, x| range_check(r, x as f64),
            |v, vrs, xs| copy_to(&mut v.ints, vrs, xs),
        )
    }

    pub fn set_boolean(&mut self, vrs: &[u32], vals: &[bool]) -> Status {
        self.set_generic(
            "fmi2SetBoolean",
            VarType::Boolean,
            vrs,
            vals,
            |_, _| Ok(None),
            |v, vrs, xs| copy_to(&mut v.bools, vrs, xs),
        )
    }

    pub fn set_string(&mut self, vrs: &[u32], vals: &[&str]) -> Status {
        const F: &str = "fmi2SetString";
        let idx: Vec<usize> = (0..vals.len()).collect();
        let owned: Vec<String> = vals.iter().map(|s| s.to_string()).collect();
        self.set_generic(
            F,
            VarType::String,
            vrs,
            &idx,
            |_, _| Ok(None),
            |v, vrs, idx| {
                for (&vr, &i) in vrs.iter().zip(idx) {
                    v.strings[vr as usize] = owned[i].clone();
                }
            },
        )
    }

    // ----- co-simulation ---------------------------------------------------------

    /// fmi2DoStep. Checks: state StepComplete; finite arguments; h > 0;
    /// |currentCommunicationPoint - time| <= 1e-9 * max(1, |time|); the step does not end
    /// after stopTime (same tolerance). On success time := tc + h (the master's value).
    pub fn do_step(&mut self, tc: f64, h: f64, _no_set_prior: bool) -> Status {
        const F: &str = "fmi2DoStep";
        if let Err(s) = self.check_state(F, mask::DO_STEP) {
            return s;
        }
        if self.logger.calls_enabled() {
            self.log_call(format_args!(
                "{F}(currentCommunicationPoint={tc}, communicationStepSize={h})"
            ));
        }
        if !tc.is_finite() || !h.is_finite() {
            return self.fail(F, format_args!("non-finite arguments: currentCommunicationPoint={tc}, communicationStepSize={h}"));
        }
        if h <= 0.0 {
            return self.fail(F, format_args!("communicationStepSize {h} must be > 0"));
        }
        let tol = time_tolerance(self.time);
        if (tc - self.time).abs() > tol {
            let t = self.time;
            return self.fail(
                F,
                format_args!("currentCommunicationPoint {tc} does not match the FMU time {t} (tolerance {tol:e}); use fmi2SetFMUstate to go back in time"),
            );
        }
        let end = tc + h;
        if let Some(stop) = self.stop_time {
            if end > stop + time_tolerance(stop) {
                return self.fail(
                    F,
                    format_args!("step would end at {end}, after stopTime {stop}"),
                );
            }
        }
        self.time = tc;
        self.sync_time();
        self.outputs_dirty = false;
        let out = match self.call_model(F, |m, v, l| m.do_step(tc, h, v, l)) {
            Ok(o) => o,
            Err(s) => return s,
        };
        let out = match out {
            StepOutcome::Ok | StepOutcome::Warning(_) if !self.outputs_finite() => {
                return self.non_finite_output(F)
            }
            out => out,
        };
        let status = match out {
            StepOutcome::Ok => {
                self.time = end;
                self.state = State::StepComplete;
                Status::Ok
            }
            StepOutcome::Warning(w) => {
                self.logger.warning(format_args!("{F}: {w}"));
                self.time = end;
                self.state = State::StepComplete;
                Status::Warning
            }
            StepOutcome::Discard(msg) => {
                self.logger.log(
                    Status::Discard,
                    "logStatusDiscard",
                    format_args!("{F}: {msg}"),
                );
                self.state = State::StepFailed;
                Status::Discard
            }
            StepOutcome::Terminate(msg) => {
                self.logger.log(
                    Status::Discard,
                    "logStatusDiscard",
                    format_args!("{F}: model requests termination: {msg}"),
                );
                self.time = end;
                self.terminate_requested = true;
                self.state = State::StepFailed;
                Status::Discard
            }
            StepOutcome::Error(msg) => return self.fail(F, msg),
        };
        if matches!(status, Status::Ok | Status::Warning) || self.terminate_requested {
            self.last_successful_time = self.time;
        }
        self.last_step_status = status;
        self.sync_time();
        status
    }

    pub fn cancel_step(&mut self) -> Status {
        let _ = self.check_state("fmi2CancelStep", mask::NEVER);
        self.fail(
            "fmi2CancelStep",
            "fmi2DoStep is synchronous here (canRunAsynchronuously=false); there is nothing to cancel",
        )
    }

    /// fmi2GetStatus / fmi2Get{Real,Integer,Boolean,String}Status. Returns fmi2Discard
    /// when the kind is not available for that type (as the spec requires).
    pub fn status_query(&mut self, func: &str, kind: i32) -> Result<StatusAnswer, Status> {
        self.check_state(func, mask::STATUS)?;
        let Some(k) = StatusKind::from_i32(kind) else {
            return Err(self.fail(func, format_args!("unknown fmi2StatusKind {kind}")));
        };
        Ok(match k {
            StatusKind::DoStepStatus => StatusAnswer::Status(self.last_step_status),
            StatusKind::PendingStatus => StatusAnswer::String("no asynchronous step is running"),
            StatusKind::LastSuccessfulTime => StatusAnswer::Real(self.last_successful_time),
            StatusKind::Terminated => StatusAnswer::Boolean(self.terminate_requested),
        })
    }

    /// Functions the layer does not support: log, enter Error, return fmi2Error.
    pub fn unsupported(&mut self, func: &str, allowed: u16, why: &str) -> Status {
        if let Err(s) = self.check_state(func, allowed) {
            return s;
        }
        self.fail(func, why)
    }

    // ----- FMU state -------------------------------------------------------------

    fn check_state_capability(&mut self, func: &str, serialize: bool) -> Result<(), Status> {
        let c = &self.def.info.capabilities;
        let ok = if serialize {
            c.can_serialize_fmu_state
        } else {
            c.can_get_and_set_fmu_state
        };
        if ok {
            Ok(())
        } else {
            let flag = if serialize {
                "canSerializeFMUstate"
            } else {
                "canGetAndSetFMUstate"
            };
            Err(self.fail(
                func,
                format_args!("not supported by this model ({flag}=false)"),
            ))
        }
    }

    /// fmi2GetFMUstate (into `into` if given, reusing its allocation).
    pub fn get_fmu_state(
        &mut self,
        into: Option<&mut FmuState>,
    ) -> Result<Option<FmuState>, Status> {
        const F: &str = "fmi2GetFMUstate";
        self.log_call(format_args!("{F}()"));
        self.check_state(F, mask::GET_FMU_STATE)?;
        self.check_state_capability(F, false)?;
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.clear();
        let r = self.call_model(F, |m, _, _| m.serialize_state(&mut scratch));
        if let Err(s) = r {
            self.scratch = scratch;
            return Err(s);
        }
        let fill = |s: &mut FmuState, me: &Self| {
            s.guid.clone_from(&me.def.guid);
            s.state = me.state;
            s.time = me.time;
            s.start_time = me.start_time;
            s.stop_time = me.stop_time;
            s.last_successful_time = me.last_successful_time;
            s.terminate_requested = me.terminate_requested;
            s.last_step_status = me.last_step_status;
            s.init_dirty = me.init_dirty;
            s.values.clone_from(&me.values);
            s.model.clear();
            s.model.extend_from_slice(&scratch);
        };
        let result = match into {
            Some(s) => {
                fill(s, self);
                None
            }
            None => {
                let mut s = FmuState {
                    guid: String::new(),
                    state: self.state,
                    time: 0.0,
                    start_time: 0.0,
                    stop_time: None,
                    last_successful_time: 0.0,
                    terminate_requested: false,
                    last_step_status: Status::Ok,
                    init_dirty: false,
                    values: self.values.clone(),
                    model: Vec::new(),
                };
                fill(&mut s, self);
                Some(s)
            }
        };
        self.scratch = scratch;
        Ok(result)
    }

    /// fmi2SetFMUstate: restores time, state-machine state, all values and the model's
    /// internal state.
    pub fn set_fmu_state(&mut self, s: &FmuState) -> Status {
        const F: &str = "fmi2SetFMUstate";
        self.log_call(format_args!("{F}(time={})", s.time));
        if let Err(st) = self.check_state(F, mask::FMU_STATE) {
            return st;
        }
        if let Err(st) = self.check_state_capability(F, false) {
            return st;
        }
        if s.guid != self.def.guid {
            return self.fail(
                F,
                format_args!("FMU state belongs to another model (GUID {})", s.guid),
            );
        }
        match self.call_model(F, |m, _, _| m.deserialize_state(&s.model)) {
            Err(st) => return st,
            Ok(Err(e)) => return self.fail(F, format_args!("model state rejected: {e}")),
            Ok(Ok(())) => {}
        }
        self.values.clone_from(&s.values);
        self.state = s.state;
        self.time = s.time;
        self.start_time = s.start_time;
        self.stop_time = s.stop_time;
        self.last_successful_time = s.last_successful_time;
        self.terminate_requested = s.terminate_requested;
        self.last_step_status = s.last_step_status;
        self.init_dirty = s.init_dirty;
        // The restored outputs belong to the restored inputs; re-evaluating them on the next
        // get is harmless (the evaluation is a pure function of state and inputs).
        self.outputs_dirty = true;
        Status::Ok
    }

    /// Byte image of an FMU state (see README for the format).
    pub fn serialize_fmu_state(&mut self, s: &FmuState) -> Result<Vec<u8>, Status> {
        const F: &str = "fmi2SerializeFMUstate";
        self.check_state(F, mask::FMU_STATE)?;
        self.check_state_capability(F, true)?;
        Ok(serialize_state(&self.def, s))
    }

    /// Parses bytes produced by [`Instance::serialize_fmu_state`] of the same model.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<FmuState, Status> {
        const F: &str = "fmi2DeSerializeFMUstate";
        self.log_call(format_args!("{F}(size={})", bytes.len()));
        self.check_state(F, mask::FMU_STATE)?;
        self.check_state_capability(F, true)?;
        let template = self.values.clone();
        match deserialize_state(&self.def, bytes, template) {
            Ok(s) => Ok(s),
            Err(e) => Err(self.fail(F, e)),
        }
    }
}

/// Answer of a status query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StatusAnswer {
    Status(Status),
    Real(f64),
    Boolean(bool),
    String(&'static str),
}

fn describe(r: &ResolvedVariable) -> String {
    format!(
        "causality={}, variability={}{}",
        r.var.causality.xml_name(),
        r.var.variability.xml_name(),
        r.initial
            .map(|i| format!(", initial={}", i.xml_name()))
            .unwrap_or_default()
    )
}

fn range_check(r: &ResolvedVariable, x: f64) -> Result<Option<String>, String> {
    let lo = r.var.min.unwrap_or(f64::NEG_INFINITY);
    let hi = r.var.max.unwrap_or(f64::INFINITY);
    if x >= lo && x <= hi {
        return Ok(None);
    }
    let msg = format!(
        "variable \"{}\": value {x} is outside [{lo}, {hi}]",
        r.var.name
    );
    if matches!(r.var.causality, Causality::Parameter) {
        Err(msg)
    } else {
        Ok(Some(format!("{msg} (accepted)")))
    }
}

/// A value fmi2SetXXX stores, with the quick form of its test against a variable's
/// [`crate::description::SetCheck`] bounds: true when the full check passes without a
/// warning (false sends the call through the full checks).
trait SetValue: Copy + Display {
    fn in_bounds(self, lo: f64, hi: f64) -> bool;
}

impl SetValue for f64 {
    /// The bounds are finite, so NaN and +-inf fail too (refused as not finite).
    #[inline]
    fn in_bounds(self, lo: f64, hi: f64) -> bool {
        lo <= self && self <= hi
    }
}

impl SetValue for i32 {
    #[inline]
    fn in_bounds(self, lo: f64, hi: f64) -> bool {
        lo <= f64::from(self) && f64::from(self) <= hi
    }
}

impl SetValue for bool {
    /// Booleans have no range.
    #[inline]
    fn in_bounds(self, _: f64, _: f64) -> bool {
        true
    }
}

impl SetValue for usize {
    /// fmi2SetString passes indices into its own strings, which have no range.
    #[inline]
    fn in_bounds(self, _: f64, _: f64) -> bool {
        true
    }
}

/// Whether any of `vrs` is `>= known`, i.e. not a value reference of the model (the test
/// fmi2GetReal makes on every call). Without an early exit and in u32 the compares are
/// vectorized; from 8 value references on, whole blocks of 8 and then the last 8 (which
/// overlap blocks already tested, harmless for "any") leave no value-by-value tail.
#[inline]
fn any_at_least(vrs: &[u32], known: u32) -> bool {
    let over = |c: &[u32]| c.iter().fold(false, |u, &vr| u | (vr >= known));
    let n = vrs.len();
    if n < 8 {
        return over(vrs);
    }
    vrs.chunks_exact(8).fold(false, |u, c| u | over(c)) | over(&vrs[n - 8..])
}

/// `out[i] = from[vrs[i]]` for value references [`Instance::prepare_get`] has checked
/// (fmi2GetReal of all outputs runs every communication step). The index is clamped to
/// the last element instead of bounds-checked: for a checked value reference the clamp
/// changes nothing, and without a panic branch per value the loop is unrolled.
#[inline]
fn copy_from<T: Copy>(from: &[T], vrs: &[u32], out: &mut [T]) {
    debug_assert!(vrs.iter().all(|&vr| (vr as usize) < from.len()));
    let Some(last) = from.len().checked_sub(1) else {
        return;
    };
    for (o, &vr) in out.iter_mut().zip(vrs) {
        *o = from[(vr as usize).min(last)];
    }
}

/// `to[vr] = x` for each pair: fmi2SetXXX's stores, through one slice.
#[inline]
fn copy_to<T: Copy>(to: &mut [T], vrs: &[u32], xs: &[T]) {
    for (&vr, &x) in vrs.iter().zip(xs) {
        to[vr as usize] = x;
    }
}

fn status_from_i32(x: i32) -> Option<Status> {
    Some(match x {
        0 => Status::Ok,
        1 => Status::Warning,
        2 => Status::Discard,
        3 => Status::Error,
        4 => Status::Fatal,
        5 => Status::Pending,
        _ => return None,
    })
}

pub(crate) fn serialize_state(def: &ModelDefinition, s: &FmuState) -> Vec<u8> {
    let mut payload = Vec::with_capacity(64 + 8 * s.values.reals.len() + s.model.len());
    {
        let mut w = StateWriter::new(&mut payload);
        w.u8(s.state as u8);
        w.f64(s.time);
        w.f64(s.start_time);
        w.bool(s.stop_time.is_some());
        w.f64(s.stop_time.unwrap_or(0.0));
        w.f64(s.last_successful_time);
        w.bool(s.terminate_requested);
        w.i32(s.last_step_status as i32);
        w.bool(s.init_dirty);
        s.values.write(&mut w);
        w.u32(s.model.len() as u32);
        w.bytes(&s.model);
    }
    let mut out = Vec::with_capacity(payload.len() + 128);
    {
        let mut w = StateWriter::new(&mut out);
        w.bytes(STATE_MAGIC);
        w.u32(STATE_FORMAT_VERSION);
        w.str(&def.info.model_identifier);
        w.str(&def.guid);
        w.u64(payload.len() as u64);
        w.bytes(&payload);
    }
    let crc = crate::hash::crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

pub(crate) fn deserialize_state(
    def: &ModelDefinition,
    bytes: &[u8],
    mut values: Values,
) -> Result<FmuState, String> {
    if bytes.len() < STATE_MAGIC.len() + 4 + 4 {
        return Err(format!(
            "serialized state too short ({} bytes)",
            bytes.len()
        ));
    }
    if &bytes[..8] != STATE_MAGIC {
        return Err("not a serialized FMU state of fmi-export (bad magic)".into());
    }
    let (body, crc_bytes) = bytes.split_at(bytes.len() - 4);
    let mut r = StateReader::new(body);
    r.bytes(8)?;
    let version = r.u32()?;
    if version != STATE_FORMAT_VERSION {
        return Err(format!(
            "serialized state has format version {version}, this FMU reads version {STATE_FORMAT_VERSION}"
        ));
    }
    let id = r.string()?;
    if id != def.info.model_identifier {
        return Err(format!(
            "serialized state is of model \"{id}\", this is \"{}\"",
            def.info.model_identifier
        ));
    }
    let guid = r.string()?;
    if guid != def.guid {
        return Err(format!(
            "serialized state has GUID {guid}, this FMU has {} (different model version)",
            def.guid
        ));
    }
    let len = r.u64()?;
    if len != r.remaining() as u64 {
        return Err(format!(
            "serialized state is truncated or has extra bytes: payload length {len}, {} present",
            r.remaining()
        ));
    }
    let crc = u32::from_le_bytes(crc_bytes.try_into().expect("4 bytes"));
    if crate::hash::crc32(body) != crc {
        return Err("serialized state is corrupt (checksum mismatch)".into());
    }
    let state_b = r.u8()?;
    let state = State::from_u8(state_b)
        .ok_or_else(|| format!("serialized state has invalid machine state {state_b}"))?;
    let time = r.f64()?;
    let start_time = r.f64()?;
    let has_stop = r.bool()?;
    let stop = r.f64()?;
    let last_successful_time = r.f64()?;
    let terminate_requested = r.bool()?;
    let st = r.i32()?;
    let last_step_status =
        status_from_i32(st).ok_or_else(|| format!("serialized state has invalid status {st}"))?;
    let init_dirty = r.bool()?;
    values.read(&mut r)?;
    let n = r.u32()? as usize;
    let model = r.bytes(n)?.to_vec();
    r.finish()?;
    Ok(FmuState {
        guid,
        state,
        time,
        start_time,
        stop_time: has_stop.then_some(stop),
        last_successful_time,
        terminate_requested,
        last_step_status,
        init_dirty,
        values,
        model,
    })
}

impl FmuState {
    /// Simulation time of the snapshot.
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn state(&self) -> State {
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::resource_uri_to_path;
    use std::path::PathBuf;

    #[test]
    fn resource_uris() {
        let p = |s: &str| resource_uri_to_path(s);
        assert_eq!(
            p("file:///tmp/a%20b/res%25x").unwrap(),
            PathBuf::from("/tmp/a b/res%x")
        );
        assert_eq!(p("file:/tmp/r").unwrap(), PathBuf::from("/tmp/r"));
        assert_eq!(
            p("file://localhost/tmp/r").unwrap(),
            PathBuf::from("/tmp/r")
        );
        assert_eq!(p("file:///t/%C3%A4").unwrap(), PathBuf::from("/t/\u{e4}"));
        assert!(p("http://x/y").is_err());
        assert!(p("file://server/share").is_err());
        assert!(p("file:///bad%2").is_err());
        assert!(p("file:///bad%zz").is_err());
        assert!(p("file:///%FF").is_err());
    }

    #[test]
    fn time_tolerance_is_relative() {
        assert_eq!(super::time_tolerance(0.0), 1e-9);
        assert_eq!(super::time_tolerance(-1e4), 1e-5);
    }
}
