//! One FMU instance: the FMI 2.0 Co-Simulation state machine (which call is allowed in
//! which state, doStep checks, status queries). Get/set live in [`accessors`], FMU states
//! and their byte image in [`state_image`].
//!
//! Every method returns an FMI [`Status`]; every fmi2Error is logged (category
//! logStatusError, prefixed with the function name) and puts the instance into the
//! `Error` state, from which only fmi2Reset, fmi2SetFMUstate, fmi2FreeInstance, the
//! FMU-state functions and (debug-only) fmi2GetXXX are accepted.

mod accessors;
mod state_image;

use std::any::Any;
use std::ffi::CString;
use std::fmt::Display;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::Arc;

use crate::description::ModelDefinition;
use crate::logger::{Logger, Sink};
use crate::resource_uri::resource_uri_to_path;
use crate::status::Status;
use crate::values::Values;
use crate::variable::{Causality, VarType};
use crate::{Constructor, DynModel, FmuModel, InstantiateContext, ModelEntry, StepOutcome};

pub use state_image::FmuState;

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

/// Tolerance when comparing `currentCommunicationPoint` with the FMU's time.
pub fn time_tolerance(t: f64) -> f64 {
    1e-9 * t.abs().max(1.0)
}

/// One FMU instance. The C ABI wraps exactly these methods; they can also be called
/// directly from Rust (tests, tools).
/// The run state of an instance: its place in the FMI state machine, its clock and the
/// flags of its last step. An FMU state (fmi2GetFMUstate) holds a copy of it whole, and
/// fmi2SetFMUstate puts that copy back whole, so a field added here travels both ways.
/// The tolerance of fmi2SetupExperiment is not part of it (an FMU state has never carried
/// it), nor whether the outputs need evaluating (a restored state evaluates them again).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RunState {
    pub(crate) state: State,
    pub(crate) time: f64,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    pub(crate) last_successful_time: f64,
    pub(crate) terminate_requested: bool,
    pub(crate) last_step_status: Status,
    pub(crate) init_dirty: bool,
}

impl RunState {
    /// After fmi2Instantiate and fmi2Reset.
    pub(crate) const INSTANTIATED: RunState = RunState {
        state: State::Instantiated,
        time: 0.0,
        start_time: 0.0,
        stop_time: None,
        last_successful_time: 0.0,
        terminate_requested: false,
        last_step_status: Status::Ok,
        init_dirty: true,
    };
}

pub struct Instance {
    def: Arc<ModelDefinition>,
    construct: Constructor,
    model: Box<dyn DynModel>,
    values: Values,
    pub(crate) logger: Logger,
    /// The state machine and the clock: what an FMU state saves and restores besides the
    /// values and the model's own state (copied whole both ways).
    run: RunState,
    tolerance: Option<f64>,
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
    /// The storage slots of the last non-Real get or set, kept for its allocation.
    pub(crate) slot_buf: Vec<u32>,
    /// fmi2GetBoolean's values before they become `fmi2Boolean`s, kept for its allocation.
    pub(crate) bool_buf: Vec<bool>,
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
            run: RunState::INSTANTIATED,
            tolerance: None,
            outputs_dirty: false,
            instance_name: instance_name.to_string(),
            resource_location: resource_location.map(str::to_string),
            resource_dir,
            string_buf: Vec::new(),
            string_ptrs: Vec::new(),
            live_states: Vec::new(),
            scratch: Vec::new(),
            slot_buf: Vec::new(),
            bool_buf: Vec::new(),
        };
        inst.sync_time();
        if inst.logger.calls_enabled() {
            let (guid, name) = (inst.def.guid.clone(), inst.instance_name.clone());
            let resource_dir = match &inst.resource_dir {
                Some(dir) => format!("\"{}\"", dir.display()),
                None => "none".to_string(),
            };
            inst.log_call(format_args!(
                "fmi2Instantiate(instanceName=\"{name}\", GUID={guid}, resourceDir={resource_dir})"
            ));
        }
        Ok(inst)
    }

    pub fn definition(&self) -> &ModelDefinition {
        &self.def
    }
    pub fn state(&self) -> State {
        self.run.state
    }
    pub fn time(&self) -> f64 {
        self.run.time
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
            self.values.reals[vr as usize] = self.run.time;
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
        if self.run.state != State::Fatal {
            self.run.state = State::Error;
        }
        Status::Error
    }

    /// Whether every Real output is finite: a call that returns fmi2OK never hands the host a
    /// NaN or an infinity (a model's arithmetic can overflow for absurd but finite
    /// parameters or inputs, which the fuzz targets feed). A scan of contiguous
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
        let (output, t) = (variable(vr).name.clone(), self.run.time);
        self.fail(
            func,
            format_args!("output {output} = {value} is not finite at t = {t} s: the model's arithmetic overflowed for its present parameters and inputs ({parameters})"),
        )
    }

    /// Enters Fatal (after a panic or an unrecoverable model error).
    pub(crate) fn fatal(&mut self, func: &str, msg: impl Display) -> Status {
        self.logger
            .emit(Status::Fatal, "logStatusFatal", &format!("{func}: {msg}"));
        self.run.state = State::Fatal;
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
        if allowed & self.run.state.bit() != 0 {
            Ok(())
        } else if self.run.state == State::Fatal {
            // Nothing but fmi2FreeInstance is meaningful; don't flood the log.
            Err(Status::Fatal)
        } else {
            let s = self.run.state.name();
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
        let or_undefined =
            |x: Option<f64>| x.map_or_else(|| "undefined".to_string(), |x| x.to_string());
        self.log_call(format_args!(
            "{F}(tolerance={}, startTime={start_time}, stopTime={})",
            or_undefined(tolerance),
            or_undefined(stop_time)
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
        self.run.start_time = start_time;
        self.run.stop_time = stop_time;
        self.run.time = start_time;
        self.run.last_successful_time = start_time;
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
                self.run.state = State::InitializationMode;
                self.run.init_dirty = true;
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
                self.run.state = State::StepComplete;
                self.run.last_successful_time = self.run.time;
                self.run.init_dirty = false;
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
                self.run.state = State::Terminated;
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
                self.run = RunState::INSTANTIATED;
                self.tolerance = None;
                self.sync_time();
                Status::Ok
            }
        }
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
        let tol = time_tolerance(self.run.time);
        if (tc - self.run.time).abs() > tol {
            let t = self.run.time;
            return self.fail(
                F,
                format_args!("currentCommunicationPoint {tc} does not match the FMU time {t} (tolerance {tol:e}); use fmi2SetFMUstate to go back in time"),
            );
        }
        let end = tc + h;
        if let Some(stop) = self.run.stop_time {
            if end > stop + time_tolerance(stop) {
                return self.fail(
                    F,
                    format_args!("step would end at {end}, after stopTime {stop}"),
                );
            }
        }
        self.run.time = tc;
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
                self.run.time = end;
                self.run.state = State::StepComplete;
                Status::Ok
            }
            StepOutcome::Warning(w) => {
                self.logger.warning(format_args!("{F}: {w}"));
                self.run.time = end;
                self.run.state = State::StepComplete;
                Status::Warning
            }
            StepOutcome::Discard(msg) => {
                self.logger.log(
                    Status::Discard,
                    "logStatusDiscard",
                    format_args!("{F}: {msg}"),
                );
                self.run.state = State::StepFailed;
                Status::Discard
            }
            StepOutcome::Terminate(msg) => {
                self.logger.log(
                    Status::Discard,
                    "logStatusDiscard",
                    format_args!("{F}: model requests termination: {msg}"),
                );
                self.run.time = end;
                self.run.terminate_requested = true;
                self.run.state = State::StepFailed;
                Status::Discard
            }
            StepOutcome::Error(msg) => return self.fail(F, msg),
        };
        if matches!(status, Status::Ok | Status::Warning) || self.run.terminate_requested {
            self.run.last_successful_time = self.run.time;
        }
        self.run.last_step_status = status;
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
            StatusKind::DoStepStatus => StatusAnswer::Status(self.run.last_step_status),
            StatusKind::PendingStatus => StatusAnswer::String("no asynchronous step is running"),
            StatusKind::LastSuccessfulTime => StatusAnswer::Real(self.run.last_successful_time),
            StatusKind::Terminated => StatusAnswer::Boolean(self.run.terminate_requested),
        })
    }

    /// Functions the layer does not support: log, enter Error, return fmi2Error.
    pub fn unsupported(&mut self, func: &str, allowed: u16, why: &str) -> Status {
        if let Err(s) = self.check_state(func, allowed) {
            return s;
        }
        self.fail(func, why)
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

#[cfg(test)]
mod tests {
    #[test]
    fn time_tolerance_is_relative() {
        assert_eq!(super::time_tolerance(0.0), 1e-9);
        assert_eq!(super::time_tolerance(-1e4), 1e-5);
    }
}
