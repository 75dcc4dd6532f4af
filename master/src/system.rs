//! A system of FMU instances, wired and stepped with a fixed communication step.
//!
//! # The algorithm
//!
//! Communication points are `t_k = start + k h` for `k = 0..n`, with
//! `n = round((stop - start) / h)` when that ratio is an integer to 1e-9 relative, else its
//! ceiling, and the last point moved onto `stop` exactly (a shorter last step). Times are
//! computed by multiplication, never by accumulating `h`.
//!
//! **Evaluation graph.** Nodes are every output variable of every component and every
//! connected input. Edges: a connection `A.y -> B.u` is an edge `A.y -> B.u`; inside a
//! component, an edge `B.u -> B.z` wherever output `z` depends directly on input `u` according
//! to `ModelStructure/Outputs/Unknown/@dependencies` (an absent attribute means "depends on
//! every input", FMI 2.0 section 2.2.8; an empty one means none). The graph is sorted
//! topologically (Kahn); among the nodes that are ready, the one of the earliest component (in
//! the order of the `.ssd`) and then the lowest ModelVariables index goes first, so the order is
//! unique. A cycle is an algebraic loop: it is reported with every variable on it and the
//! system is refused.
//!
//! **Propagation at a communication point** walks that order: for an output node, `fmi2Get*`
//! it (and check that a Real is finite); for an input node, `fmi2Set*` the value of the output
//! it is connected to, which was read before in the same walk. Outputs with direct feedthrough
//! are so computed from inputs at the same time point (Gauss-Seidel over the feedthrough
//! graph); outputs without it only depend on the state the last `fmi2DoStep` left.
//! The walk is executed in batches (one `fmi2GetReal`/`fmi2SetReal`... call with every value
//! reference of a component that the order allows to go together, see `batches`): the same
//! values with a fraction of the calls. With `--log-fmi-calls`, or to name the variable of a
//! failing call, the calls are made one variable at a time in exactly the order above.
//!
//! **Initialization**: instantiate every component (SSD order), `fmi2SetupExperiment(no
//! tolerance, start, stop)`, set the start values (ParameterBindings in document order, then
//! `--param`s), `fmi2EnterInitializationMode` on all, one propagation, then
//! `fmi2ExitInitializationMode` on all and one more propagation, which gives the values
//! recorded at `t_0`.
//!
//! **Step** `k`: `fmi2DoStep(t_k, h, noSetFMUStatePriorToCurrentPoint = true)` (the last step
//! `stop - t_{n-1}` instead of `h`) on
//! every component in SSD order (all inputs were set by the last propagation, so the order
//! does not matter: Jacobi), then a propagation at `t_{k+1}`, whose values are recorded.
//!
//! # How this compares with other masters
//!
//! - libcosim's fixed-step algorithm: `do_step` on every simulator, then reads their outputs
//!   and transfers them to the connected inputs, which are set before the next `do_step`;
//!   initialization iterates the transfers in initialization mode. Where no connected path
//!   passes through a direct feedthrough, that is exactly our algorithm (same calls, same
//!   values, same recorded points). Through a feedthrough output libcosim uses the value read
//!   right after `do_step`, computed from the inputs of the previous point (one step later
//!   than ours): results differ by O(h).
//! - fmpy's `simulate_ssp`: per step, for each component in order, set its inputs from the
//!   connector values, `doStep`, read its outputs; the connections are applied after all
//!   components stepped: Jacobi, like libcosim, with two differences: connector values start
//!   at 0.0 (not at the outputs after initialization) and the row it labels `t` holds the
//!   values at `t + h`. With outputs that are 0 after initialization and no feedthrough path
//!   our results equal fmpy's shifted by one row.

use crate::archive::Limits;
use crate::error::{Error, Result};
use crate::fmu::{Fmu, FmuCache, VarType, Variable};
use crate::fmulog;
use crate::ssp::{self, SystemDescription, Value};
use crate::supervise::{self, Call};
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::schema::Causality;
use fmi::fmi2::{Fmi2Error, Fmi2Res};
use fmi::traits::FmiImport;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How to load and run a system.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Communication step (s); default: the `stepSize` of the first FMU's DefaultExperiment,
    /// else 1e-3.
    pub step: Option<f64>,
    /// Start and stop time (s); default: the `.ssd`'s DefaultExperiment, else 0 and 1.
    pub start: Option<f64>,
    pub stop: Option<f64>,
    /// `comp.var=value` overrides, applied after the `.ssd`'s parameter bindings.
    pub params: Vec<(String, String)>,
    /// Log every fmi2 call the master makes, and every FMU message, to stderr.
    pub log_fmi_calls: bool,
    /// Where FMUs and SSP archives are unpacked (a fresh folder is made inside it and removed
    /// afterwards); default: the system's temporary folder.
    pub workdir: Option<PathBuf>,
    /// Unpacking limits.
    pub limits: Limits,
}

/// A scalar value as it travels over a connection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scalar {
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

impl Scalar {
    pub fn as_f64(self) -> f64 {
        match self {
            Scalar::Real(v) => v,
            Scalar::Integer(v) => v as f64,
            Scalar::Boolean(v) => v as i32 as f64,
        }
    }
}

struct Component {
    name: String,
    // Declared before `fmu`: the instance is freed before its library and folder go.
    instance: Option<InstanceCS>,
    /// Shared with the other components of the same source (see [`FmuCache`]).
    fmu: Arc<Fmu>,
}

struct OutSlot {
    comp: usize,
    var: Variable,
    value: Scalar,
}

struct InSlot {
    comp: usize,
    var: Variable,
    source: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Action {
    Get(usize),
    Set(usize),
}

/// The base type a batch passes (Enumeration travels as Integer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Kind {
    Real,
    Integer,
    Boolean,
}

fn kind_of(ty: VarType) -> Kind {
    match ty {
        VarType::Real => Kind::Real,
        VarType::Boolean => Kind::Boolean,
        // Strings never travel (no slots are made for them).
        VarType::Integer | VarType::Enumeration | VarType::String => Kind::Integer,
    }
}

/// Several plan actions of one component, one direction and one type that no action
/// between them depends on: executed as one fmi2GetXXX/fmi2SetXXX call with every value
/// reference, instead of one call per variable.
#[derive(Debug, Clone)]
struct Batch {
    comp: usize,
    get: bool,
    kind: Kind,
    /// Output slots (get) or input slots (set), in plan order.
    slots: Vec<usize>,
    vrs: Vec<u32>,
}

/// A loaded, initialized system.
pub struct System {
    components: Vec<Component>,
    outputs: Vec<OutSlot>,
    inputs: Vec<InSlot>,
    plan: Vec<Action>,
    /// The plan as one fmi2Get/fmi2Set call per run of same-component, same-type actions
    /// (see [`batches`]); scratch buffers for their values.
    batches: Vec<Batch>,
    real_buf: Vec<f64>,
    int_buf: Vec<i32>,
    start: f64,
    stop: f64,
    step: f64,
    n_steps: u64,
    k: u64,
    log_calls: bool,
    failed: bool,
    description: SystemDescription,
    // Last: removed after every FMU is gone.
    _workdir: tempfile::TempDir,
}

fn fmi_status(
    r: std::result::Result<Fmi2Res, Fmi2Error>,
) -> std::result::Result<&'static str, &'static str> {
    match r {
        Ok(Fmi2Res::OK) => Ok("OK"),
        Ok(Fmi2Res::Warning) => Ok("Warning"),
        Ok(Fmi2Res::Pending) => Err("fmi2Pending (asynchronous steps are not supported)"),
        Err(Fmi2Error::Discard) => Err("fmi2Discard"),
        Err(Fmi2Error::Error) => Err("fmi2Error"),
        Err(Fmi2Error::Fatal) => Err("fmi2Fatal"),
        Err(Fmi2Error::TypesPlatformMismatch(_)) => Err("a types-platform mismatch"),
    }
}

fn parse_value(text: &str, ty: VarType) -> Option<Value> {
    let t = text.trim();
    Some(match ty {
        VarType::Real => Value::Real(t.parse().ok()?),
        VarType::Integer | VarType::Enumeration => Value::Integer(t.parse().ok()?),
        VarType::Boolean => Value::Boolean(match t {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return None,
        }),
        VarType::String => Value::String(text.to_string()),
    })
}

/// Number of communication steps from `start` to `stop` with step `h`.
pub fn step_count(start: f64, stop: f64, h: f64) -> u64 {
    let q = (stop - start) / h;
    if (q - q.round()).abs() <= 1e-9 * q.abs().max(1.0) {
        q.round().max(0.0) as u64
    } else {
        q.ceil().max(0.0) as u64
    }
}

impl System {
    /// Loads a `.ssd` file or an `.ssp` archive and initializes the system.
    pub fn load(path: &Path, options: &Options) -> Result<System> {
        let workdir = make_workdir(options)?;
        let is_ssp = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("ssp"));
        let desc = if is_ssp {
            if !path.is_file() {
                return Err(Error::new(format!("missing SSP file {}", path.display())).file(path));
            }
            let root = workdir.path().join("ssp");
            std::fs::create_dir(&root).map_err(|e| Error::io("create", &root, e))?;
            crate::archive::extract(path, &root, &options.limits)?;
            let ssd = root.join("SystemStructure.ssd");
            if !ssd.is_file() {
                return Err(Error::new(format!(
                    "SSP archive {} has no SystemStructure.ssd",
                    path.display()
                ))
                .file(path));
            }
            let inside = |mut e: Error| {
                e.message
                    .push_str(&format!(" (in SSP archive {})", path.display()));
                e
            };
            let desc = ssp::read_ssd(&ssd, &root, true).map_err(inside)?;
            return Self::with_workdir(desc, options, workdir).map_err(inside);
        } else {
            let root = path.parent().unwrap_or(Path::new("."));
            ssp::read_ssd(path, root, false)?
        };
        Self::with_workdir(desc, options, workdir)
    }

    /// Builds and initializes a system from a description made in code.
    pub fn new(description: SystemDescription, options: &Options) -> Result<System> {
        let workdir = make_workdir(options)?;
        Self::with_workdir(description, options, workdir)
    }

    fn with_workdir(
        mut desc: SystemDescription,
        options: &Options,
        workdir: tempfile::TempDir,
    ) -> Result<System> {
        fmulog::install(options.log_fmi_calls);
        supervise::components(
            desc.components
                .iter()
                .map(|c| (c.name.as_str(), c.source.as_path())),
        );
        let mut components = Vec::new();
        let mut fmus = FmuCache::default();
        for (ci, c) in desc.components.iter().enumerate() {
            supervise::enter(ci, Call::Load, f64::NAN, f64::NAN);
            let fmu = fmus
                .load(&c.source, workdir.path(), &options.limits)
                .map_err(|e| e.or_instance(&c.name));
            supervise::leave();
            let fmu = fmu?;
            components.push(Component {
                name: c.name.clone(),
                instance: None,
                fmu,
            });
        }
        let find = |name: &str| components.iter().position(|c| c.name == name);
        // Command-line parameters, typed by the variable they set.
        for (key, text) in &options.params {
            let (comp, var) = key.split_once('.').ok_or_else(|| {
                Error::new(format!(
                    "--param {key}={text}: expected component.variable=value"
                ))
            })?;
            let ci = find(comp).ok_or_else(|| {
                Error::new(format!(
                    "--param {key}: no component '{comp}' in the system"
                ))
                .instance(comp)
            })?;
            let v = components[ci].fmu.variable(var).ok_or_else(|| {
                Error::new(format!(
                    "--param {key}: component '{comp}' has no variable '{var}'"
                ))
                .instance(comp)
                .variable(var)
            })?;
            let value = parse_value(text, v.ty).ok_or_else(|| {
                Error::new(format!(
                    "--param {key}={text}: not a valid {} value",
                    v.ty.name()
                ))
                .instance(comp)
                .variable(var)
            })?;
            desc.parameters.push(ssp::ParameterValue {
                component: comp.into(),
                variable: var.into(),
                value,
                origin: "--param".into(),
            });
        }
        // Every output is recorded and can be a connection's start.
        let mut outputs = Vec::new();
        for (ci, c) in components.iter().enumerate() {
            for v in &c.fmu.variables {
                if v.causality == Causality::Output {
                    if v.ty == VarType::String {
                        continue;
                    }
                    outputs.push(OutSlot {
                        comp: ci,
                        var: v.clone(),
                        value: Scalar::Real(f64::NAN),
                    });
                }
            }
        }
        let mut inputs: Vec<InSlot> = Vec::new();
        for conn in &desc.connections {
            let what = format!(
                "connection {}.{} -> {}.{}",
                conn.start_element, conn.start_connector, conn.end_element, conn.end_connector
            );
            let sc = find(&conn.start_element).ok_or_else(|| {
                Error::new(format!("{what}: no component '{}'", conn.start_element))
                    .instance(&conn.start_element)
            })?;
            let ec = find(&conn.end_element).ok_or_else(|| {
                Error::new(format!("{what}: no component '{}'", conn.end_element))
                    .instance(&conn.end_element)
            })?;
            let unknown = |ci: usize, var: &str| {
                Error::new(format!(
                    "{what}: unknown variable '{var}' (not in the modelDescription.xml of {})",
                    components[ci].fmu.path.display()
                ))
                .instance(&components[ci].name)
                .variable(var)
            };
            let sv = components[sc]
                .fmu
                .variable(&conn.start_connector)
                .ok_or_else(|| unknown(sc, &conn.start_connector))?
                .clone();
            let ev = components[ec]
                .fmu
                .variable(&conn.end_connector)
                .ok_or_else(|| unknown(ec, &conn.end_connector))?
                .clone();
            if sv.causality != Causality::Output {
                return Err(Error::new(format!(
                    "{what}: causality mismatch: the start must be an output, '{}' is {}",
                    sv.name, sv.causality
                ))
                .instance(&conn.start_element)
                .variable(&sv.name));
            }
            if ev.causality != Causality::Input {
                return Err(Error::new(format!(
                    "{what}: causality mismatch: the end must be an input, '{}' is {}",
                    ev.name, ev.causality
                ))
                .instance(&conn.end_element)
                .variable(&ev.name));
            }
            let same = matches!(
                (sv.ty, ev.ty),
                (VarType::Real, VarType::Real)
                    | (VarType::Boolean, VarType::Boolean)
                    | (
                        VarType::Integer | VarType::Enumeration,
                        VarType::Integer | VarType::Enumeration
                    )
            );
            if !same {
                return Err(Error::new(format!(
                    "{what}: type mismatch: {} output to {} input",
                    sv.ty.name(),
                    ev.ty.name()
                ))
                .instance(&conn.end_element)
                .variable(&ev.name));
            }
            if let Some(prev) = inputs
                .iter()
                .find(|i| i.comp == ec && i.var.value_reference == ev.value_reference)
            {
                return Err(Error::new(format!(
                    "{what}: input '{}' is already connected to {}.{}",
                    ev.name,
                    components[outputs[prev.source].comp].name,
                    outputs[prev.source].var.name
                ))
                .instance(&conn.end_element)
                .variable(&ev.name));
            }
            let source = outputs
                .iter()
                .position(|o| o.comp == sc && o.var.value_reference == sv.value_reference)
                .expect("every non-string output has a slot");
            inputs.push(InSlot {
                comp: ec,
                var: ev,
                source,
            });
        }
        let plan = plan(&components, &outputs, &inputs)?;
        let batches = batches(&components, &outputs, &inputs, &plan);
        let widest = batches.iter().map(|b| b.slots.len()).max().unwrap_or(0);

        // Times and step.
        let start = options.start.or(desc.start_time).unwrap_or(0.0);
        let stop = options.stop.or(desc.stop_time).unwrap_or(1.0);
        let step = options
            .step
            .or_else(|| {
                components.iter().find_map(|c| {
                    c.fmu
                        .import
                        .model_description()
                        .default_experiment
                        .as_ref()
                        .and_then(|d| d.step_size)
                })
            })
            .unwrap_or(1e-3);
        if !(step.is_finite() && step > 0.0) {
            return Err(Error::new(format!(
                "communication step {step} s is not positive"
            )));
        }
        if !(start.is_finite() && stop.is_finite() && stop >= start) {
            return Err(Error::new(format!(
                "stop time {stop} s is not at or after the start time {start} s"
            )));
        }
        let mut sys = System {
            n_steps: step_count(start, stop, step),
            components,
            outputs,
            inputs,
            plan,
            batches,
            real_buf: vec![0.0; widest],
            int_buf: vec![0; widest],
            start,
            stop,
            step,
            k: 0,
            log_calls: options.log_fmi_calls,
            failed: false,
            description: desc,
            _workdir: workdir,
        };
        sys.initialize().inspect_err(|_| sys.failed = true)?;
        Ok(sys)
    }

    fn log(&self, ci: usize, call: impl FnOnce() -> String, status: &str) {
        if self.log_calls {
            eprintln!(
                "[t={}] {}: {} -> {status}",
                self.time(),
                self.components[ci].name,
                call()
            );
        }
    }

    /// Checks a status, logging the call; an error names the instance, the variable (if any)
    /// and the time, and quotes what the FMU logged.
    fn check(
        &self,
        ci: usize,
        call: impl Fn() -> String,
        variable: Option<&str>,
        r: std::result::Result<Fmi2Res, Fmi2Error>,
    ) -> Result<()> {
        // Every fmi2 call but the batched ones is checked right after it returns.
        supervise::leave();
        let status = fmi_status(r);
        self.log(ci, &call, status.unwrap_or_else(|e| e));
        match status {
            Ok(_) => Ok(()),
            Err(what) => {
                let name = &self.components[ci].name;
                let mut e = Error::new(format!("{} returned {what}", call()))
                    .instance(name)
                    .at(self.time());
                if let Some(v) = variable {
                    e = e.variable(v);
                }
                e.fmu_log = fmulog::take(name);
                Err(e)
            }
        }
    }

    /// The breadcrumb of a supervised run (see [`crate::supervise`]): component `ci` is about
    /// to be called with `call` at the current time.
    fn crumb(&self, ci: usize, call: Call) {
        supervise::enter(ci, call, self.time(), f64::NAN);
    }

    fn instance(&mut self, ci: usize) -> &mut InstanceCS {
        self.components[ci]
            .instance
            .as_mut()
            .expect("instantiated in initialize")
    }

    fn set_value(&mut self, ci: usize, var: &Variable, value: &Value) -> Result<()> {
        let vr = [var.value_reference];
        let name = var.name.clone();
        let mismatch = |what: &str| {
            Error::new(format!(
                "type mismatch: cannot set {} variable '{}' to {what}",
                var.ty.name(),
                var.name
            ))
            .variable(&var.name)
        };
        let r = match (var.ty, value) {
            (VarType::Real, Value::Real(v)) => {
                self.crumb(ci, Call::SetReal);
                self.instance(ci).set_real(&vr, &[*v])
            }
            (VarType::Real, Value::Integer(v)) => {
                self.crumb(ci, Call::SetReal);
                self.instance(ci).set_real(&vr, &[*v as f64])
            }
            (VarType::Integer | VarType::Enumeration, Value::Integer(v)) => {
                let v = i32::try_from(*v).map_err(|_| mismatch(&format!("{v} (out of range)")))?;
                self.crumb(ci, Call::SetInteger);
                self.instance(ci).set_integer(&vr, &[v])
            }
            (VarType::Boolean, Value::Boolean(v)) => {
                self.crumb(ci, Call::SetBoolean);
                self.instance(ci).set_boolean(&vr, &[*v as i32])
            }
            (VarType::String, Value::String(s)) => {
                let c = std::ffi::CString::new(s.as_str())
                    .map_err(|_| mismatch("a string with a NUL byte"))?;
                self.crumb(ci, Call::SetString);
                self.instance(ci).set_string(&vr, &[c]).map(|_| Fmi2Res::OK)
            }
            (_, other) => return Err(mismatch(&format!("{other:?}"))),
        };
        self.check(
            ci,
            || format!("fmi2Set{}({name} vr={}, {value:?})", var.ty.name(), vr[0]),
            Some(&var.name),
            r,
        )
    }

    fn get_scalar(&mut self, ci: usize, var: &Variable) -> Result<Scalar> {
        let vr = [var.value_reference];
        let (r, value) = match var.ty {
            VarType::Real => {
                let mut v = [0.0];
                self.crumb(ci, Call::GetReal);
                let r = self.instance(ci).get_real(&vr, &mut v);
                (r, Scalar::Real(v[0]))
            }
            VarType::Integer | VarType::Enumeration => {
                let mut v = [0];
                self.crumb(ci, Call::GetInteger);
                let r = self.instance(ci).get_integer(&vr, &mut v);
                (r, Scalar::Integer(v[0]))
            }
            VarType::Boolean => {
                let mut v = [0];
                self.crumb(ci, Call::GetBoolean);
                let r = self.instance(ci).get_boolean(&vr, &mut v);
                (r, Scalar::Boolean(v[0] != 0))
            }
            VarType::String => {
                return Err(Error::new("String variables cannot be read as numbers")
                    .instance(&self.components[ci].name)
                    .variable(&var.name))
            }
        };
        self.check(
            ci,
            || {
                format!(
                    "fmi2Get{}({} vr={}) = {value:?}",
                    var.ty.name(),
                    var.name,
                    vr[0]
                )
            },
            Some(&var.name),
            r,
        )?;
        if let Scalar::Real(v) = value {
            if !v.is_finite() {
                return Err(Error::new(format!("non-finite output value {v}"))
                    .instance(&self.components[ci].name)
                    .variable(&var.name)
                    .at(self.time()));
            }
        }
        Ok(value)
    }

    fn set_scalar(&mut self, ci: usize, var: &Variable, value: Scalar) -> Result<()> {
        let vr = [var.value_reference];
        self.crumb(
            ci,
            match value {
                Scalar::Real(_) => Call::SetReal,
                Scalar::Integer(_) => Call::SetInteger,
                Scalar::Boolean(_) => Call::SetBoolean,
            },
        );
        let r = match value {
            Scalar::Real(v) => self.instance(ci).set_real(&vr, &[v]),
            Scalar::Integer(v) => self.instance(ci).set_integer(&vr, &[v]),
            Scalar::Boolean(v) => self.instance(ci).set_boolean(&vr, &[v as i32]),
        };
        self.check(
            ci,
            || {
                format!(
                    "fmi2Set{}({} vr={}, {value:?})",
                    var.ty.name(),
                    var.name,
                    vr[0]
                )
            },
            Some(&var.name),
            r,
        )
    }

    /// One walk of the evaluation order at the current communication point.
    ///
    /// Executed batch by batch (one fmi2Get/fmi2Set call per [`Batch`]): the same values
    /// as walking the plan one variable at a time, since a batch only groups actions that
    /// do not depend on one another. With `--log-fmi-calls`, or when a batched call fails
    /// or reads a non-finite value, the calls are made one variable at a time as the plan
    /// lists them, so that the log and the error name each variable.
    fn propagate(&mut self) -> Result<()> {
        if self.log_calls {
            return self.propagate_each();
        }
        let batches = std::mem::take(&mut self.batches);
        let mut result = Ok(());
        for batch in &batches {
            if !self.run_batch(batch) {
                result = self.replay(batch);
                if result.is_err() {
                    break;
                }
            }
        }
        self.batches = batches;
        result
    }

    /// One batched call; false when it failed (or read a non-finite Real) and must be
    /// replayed one variable at a time for the error.
    fn run_batch(&mut self, b: &Batch) -> bool {
        let call = match (b.get, b.kind) {
            (true, Kind::Real) => Call::GetReal,
            (true, Kind::Integer) => Call::GetInteger,
            (true, Kind::Boolean) => Call::GetBoolean,
            (false, Kind::Real) => Call::SetReal,
            (false, Kind::Integer) => Call::SetInteger,
            (false, Kind::Boolean) => Call::SetBoolean,
        };
        let ok = self.run_batch_inner(b, call);
        supervise::leave();
        ok
    }

    fn run_batch_inner(&mut self, b: &Batch, call: Call) -> bool {
        let n = b.slots.len();
        supervise::enter(b.comp, call, self.time(), f64::NAN);
        let inst = self.components[b.comp]
            .instance
            .as_mut()
            .expect("instantiated in initialize");
        if b.get {
            match b.kind {
                Kind::Real => {
                    let buf = &mut self.real_buf[..n];
                    if fmi_status(inst.get_real(&b.vrs, buf)).is_err() {
                        return false;
                    }
                    for (&o, &v) in b.slots.iter().zip(buf.iter()) {
                        if !v.is_finite() {
                            return false;
                        }
                        self.outputs[o].value = Scalar::Real(v);
                    }
                }
                Kind::Integer | Kind::Boolean => {
                    let buf = &mut self.int_buf[..n];
                    let r = if b.kind == Kind::Integer {
                        inst.get_integer(&b.vrs, buf)
                    } else {
                        inst.get_boolean(&b.vrs, buf)
                    };
                    if fmi_status(r).is_err() {
                        return false;
                    }
                    for (&o, &v) in b.slots.iter().zip(buf.iter()) {
                        self.outputs[o].value = if b.kind == Kind::Integer {
                            Scalar::Integer(v)
                        } else {
                            Scalar::Boolean(v != 0)
                        };
                    }
                }
            }
        } else {
            let outputs = &self.outputs;
            let source = |i: usize| outputs[self.inputs[i].source].value;
            let r = match b.kind {
                Kind::Real => {
                    let buf = &mut self.real_buf[..n];
                    for (x, &i) in buf.iter_mut().zip(&b.slots) {
                        match source(i) {
                            Scalar::Real(v) => *x = v,
                            _ => return false,
                        }
                    }
                    inst.set_real(&b.vrs, buf)
                }
                Kind::Integer | Kind::Boolean => {
                    let buf = &mut self.int_buf[..n];
                    for (x, &i) in buf.iter_mut().zip(&b.slots) {
                        match (b.kind, source(i)) {
                            (Kind::Integer, Scalar::Integer(v)) => *x = v,
                            (Kind::Boolean, Scalar::Boolean(v)) => *x = v as i32,
                            _ => return false,
                        }
                    }
                    if b.kind == Kind::Integer {
                        inst.set_integer(&b.vrs, buf)
                    } else {
                        inst.set_boolean(&b.vrs, buf)
                    }
                }
            };
            if fmi_status(r).is_err() {
                return false;
            }
        }
        true
    }

    /// A failed batch again, one variable at a time (the error names the variable).
    fn replay(&mut self, b: &Batch) -> Result<()> {
        for &slot in &b.slots {
            if b.get {
                let (ci, var) = (self.outputs[slot].comp, self.outputs[slot].var.clone());
                self.outputs[slot].value = self.get_scalar(ci, &var)?;
            } else {
                let (ci, var) = (self.inputs[slot].comp, self.inputs[slot].var.clone());
                let value = self.outputs[self.inputs[slot].source].value;
                self.set_scalar(ci, &var, value)?;
            }
        }
        Ok(())
    }

    /// The plan walked one variable at a time (one fmi2 call per action).
    fn propagate_each(&mut self) -> Result<()> {
        for i in 0..self.plan.len() {
            match self.plan[i] {
                Action::Get(o) => {
                    let (ci, var) = (self.outputs[o].comp, self.outputs[o].var.clone());
                    self.outputs[o].value = self.get_scalar(ci, &var)?;
                }
                Action::Set(n) => {
                    let (ci, var) = (self.inputs[n].comp, self.inputs[n].var.clone());
                    let value = self.outputs[self.inputs[n].source].value;
                    self.set_scalar(ci, &var, value)?;
                }
            }
        }
        Ok(())
    }

    fn initialize(&mut self) -> Result<()> {
        let (start, stop) = (self.start, self.stop);
        for ci in 0..self.components.len() {
            let name = self.components[ci].name.clone();
            self.crumb(ci, Call::Instantiate);
            let inst = self.components[ci]
                .fmu
                .import
                .instantiate_cs(&name, false, self.log_calls);
            supervise::leave();
            let inst = inst.map_err(|e| {
                let mut err = Error::new(format!("fmi2Instantiate failed: {e}"))
                    .instance(&name)
                    .at(start);
                err.fmu_log = fmulog::take(&name);
                err
            })?;
            self.log(ci, || "fmi2Instantiate".into(), "OK");
            self.components[ci].instance = Some(inst);
            if self.log_calls {
                self.crumb(ci, Call::SetDebugLogging);
                let r = Common::set_debug_logging(self.instance(ci), true, &[]);
                self.check(ci, || "fmi2SetDebugLogging(on)".into(), None, r)?;
            }
            self.crumb(ci, Call::SetupExperiment);
            let r = Common::setup_experiment(self.instance(ci), None, start, Some(stop));
            self.check(
                ci,
                || format!("fmi2SetupExperiment(start={start}, stop={stop})"),
                None,
                r,
            )?;
        }
        let params = self.description.parameters.clone();
        for p in &params {
            let ci = self
                .components
                .iter()
                .position(|c| c.name == p.component)
                .ok_or_else(|| {
                    Error::new(format!(
                        "parameter {}.{} from {}: no component '{}'",
                        p.component, p.variable, p.origin, p.component
                    ))
                    .instance(&p.component)
                    .variable(&p.variable)
                })?;
            let var = self.components[ci]
                .fmu
                .variable(&p.variable)
                .cloned()
                .ok_or_else(|| {
                    Error::new(format!(
                        "parameter {}.{} from {}: unknown variable",
                        p.component, p.variable, p.origin
                    ))
                    .instance(&p.component)
                    .variable(&p.variable)
                })?;
            if !matches!(var.causality, Causality::Parameter | Causality::Input) {
                return Err(Error::new(format!(
                    "parameter {}.{} from {}: causality mismatch: '{}' is {}, only parameters and inputs take start values",
                    p.component, p.variable, p.origin, var.name, var.causality
                ))
                .instance(&p.component)
                .variable(&p.variable));
            }
            self.set_value(ci, &var, &p.value)
                .map_err(|e| e.or_instance(&p.component).or_at(start))?;
        }
        for ci in 0..self.components.len() {
            self.crumb(ci, Call::EnterInitializationMode);
            let r = Common::enter_initialization_mode(self.instance(ci));
            self.check(ci, || "fmi2EnterInitializationMode".into(), None, r)?;
        }
        self.propagate()?;
        for ci in 0..self.components.len() {
            self.crumb(ci, Call::ExitInitializationMode);
            let r = Common::exit_initialization_mode(self.instance(ci));
            self.check(ci, || "fmi2ExitInitializationMode".into(), None, r)?;
        }
        self.propagate()
    }

    /// Time of the current communication point (s).
    pub fn time(&self) -> f64 {
        self.time_at(self.k)
    }

    fn time_at(&self, k: u64) -> f64 {
        if k >= self.n_steps {
            self.stop
        } else {
            self.start + k as f64 * self.step
        }
    }

    pub fn start_time(&self) -> f64 {
        self.start
    }
    pub fn stop_time(&self) -> f64 {
        self.stop
    }
    pub fn step_size(&self) -> f64 {
        self.step
    }
    /// Number of communication steps from start to stop.
    pub fn step_count(&self) -> u64 {
        self.n_steps
    }
    /// Whether the stop time is reached.
    pub fn done(&self) -> bool {
        self.k >= self.n_steps
    }
    pub fn description(&self) -> &SystemDescription {
        &self.description
    }
    /// The component names, in SSD order.
    pub fn components(&self) -> Vec<&str> {
        self.components.iter().map(|c| c.name.as_str()).collect()
    }

    /// The recorded variables, `component.variable`: every non-string output.
    pub fn columns(&self) -> Vec<String> {
        self.outputs
            .iter()
            .map(|o| format!("{}.{}", self.components[o.comp].name, o.var.name))
            .collect()
    }

    /// The recorded values at the current communication point, in [`Self::columns`] order.
    pub fn values(&self) -> Vec<f64> {
        self.outputs.iter().map(|o| o.value.as_f64()).collect()
    }

    /// The evaluation order at a communication point, as `get comp.var` / `set comp.var`.
    pub fn evaluation_order(&self) -> Vec<String> {
        self.plan
            .iter()
            .map(|a| match *a {
                Action::Get(o) => format!(
                    "get {}.{}",
                    self.components[self.outputs[o].comp].name, self.outputs[o].var.name
                ),
                Action::Set(i) => format!(
                    "set {}.{}",
                    self.components[self.inputs[i].comp].name, self.inputs[i].var.name
                ),
            })
            .collect()
    }

    fn locate(&self, name: &str) -> Result<(usize, Variable)> {
        let (comp, var) = name
            .split_once('.')
            .ok_or_else(|| Error::new(format!("'{name}' is not component.variable")))?;
        let ci = self
            .components
            .iter()
            .position(|c| c.name == comp)
            .ok_or_else(|| Error::new(format!("no component '{comp}'")).instance(comp))?;
        let v = self.components[ci]
            .fmu
            .variable(var)
            .cloned()
            .ok_or_else(|| {
                Error::new("unknown variable".to_string())
                    .instance(comp)
                    .variable(var)
            })?;
        Ok((ci, v))
    }

    /// Reads any numeric variable `component.variable` from its FMU now.
    pub fn get(&mut self, name: &str) -> Result<f64> {
        let (ci, v) = self.locate(name)?;
        Ok(self.get_scalar(ci, &v)?.as_f64())
    }

    /// Sets an input that no connection drives (for example a reference from a mission
    /// runner). It takes effect in the next step; outputs that depend on it directly are
    /// re-read at the next communication point.
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let (ci, v) = self.locate(name)?;
        if v.causality != Causality::Input && v.causality != Causality::Parameter {
            return Err(Error::new(format!(
                "causality mismatch: '{}' is {}, not an input",
                v.name, v.causality
            ))
            .instance(&self.components[ci].name)
            .variable(&v.name)
            .at(self.time()));
        }
        if self
            .inputs
            .iter()
            .any(|i| i.comp == ci && i.var.value_reference == v.value_reference)
        {
            return Err(Error::new("this input is driven by a connection")
                .instance(&self.components[ci].name)
                .variable(&v.name)
                .at(self.time()));
        }
        let value = match v.ty {
            VarType::Real => Scalar::Real(value),
            VarType::Integer | VarType::Enumeration => Scalar::Integer(value as i32),
            VarType::Boolean => Scalar::Boolean(value != 0.0),
            VarType::String => {
                return Err(Error::new("type mismatch: a String input")
                    .instance(&self.components[ci].name)
                    .variable(&v.name))
            }
        };
        self.set_scalar(ci, &v, value)
    }

    /// Advances one communication step. After an error the system refuses further steps.
    pub fn step(&mut self) -> Result<()> {
        if self.failed {
            return Err(Error::new("the system failed before; it cannot step on").at(self.time()));
        }
        if self.done() {
            return Err(Error::new("the stop time is reached").at(self.time()));
        }
        let r = self.step_inner();
        if r.is_err() {
            self.failed = true;
        }
        r
    }

    fn step_inner(&mut self) -> Result<()> {
        let t = self.time();
        // The nominal step exactly (not t_{k+1} - t_k, which wanders by an ulp); only the last
        // step is shortened to land on the stop time.
        let h = if self.k + 1 >= self.n_steps {
            self.stop - t
        } else {
            self.step
        };
        for ci in 0..self.components.len() {
            supervise::enter(ci, Call::DoStep, t, h);
            let r = self.instance(ci).do_step(t, h, true);
            self.check(ci, || format!("fmi2DoStep(t={t}, h={h})"), None, r)?;
        }
        self.k += 1;
        self.propagate()
    }

    /// Runs to the stop time, calling `sample` at every communication point from the current
    /// one on (the start point included when called right after loading).
    pub fn run(&mut self, mut sample: impl FnMut(f64, &[f64]) -> Result<()>) -> Result<()> {
        supervise::running(self.time());
        sample(self.time(), &self.values())?;
        while !self.done() {
            self.step()?;
            sample(self.time(), &self.values())?;
        }
        Ok(())
    }

    /// Calls fmi2Terminate on every instance (they are freed on drop).
    pub fn terminate(&mut self) -> Result<()> {
        if self.failed {
            return Ok(());
        }
        for ci in 0..self.components.len() {
            self.crumb(ci, Call::Terminate);
            let r = Common::terminate(self.instance(ci));
            self.check(ci, || "fmi2Terminate".into(), None, r)?;
        }
        Ok(())
    }

    /// The folder everything was unpacked into (removed when the system is dropped).
    pub fn workdir(&self) -> &Path {
        self._workdir.path()
    }
}

impl Drop for System {
    /// Frees the instances one by one, each behind its breadcrumb: fmi2FreeInstance and the
    /// unloading of the binary run FMU code too.
    fn drop(&mut self) {
        let t = self.time();
        for ci in 0..self.components.len() {
            supervise::enter(ci, Call::FreeInstance, t, f64::NAN);
            drop(self.components[ci].instance.take());
            supervise::leave();
        }
    }
}

fn make_workdir(options: &Options) -> Result<tempfile::TempDir> {
    let base = options.workdir.clone().unwrap_or_else(std::env::temp_dir);
    let dir = tempfile::Builder::new()
        .prefix("cosim-")
        .tempdir_in(&base)
        .map_err(|e| {
            Error::new(format!(
                "cannot create a working folder in {}: {e}",
                base.display()
            ))
            .file(&base)
        })?;
    // A supervised child cannot remove it when an FMU crashes it; its parent then does.
    supervise::workdir(dir.path());
    Ok(dir)
}

/// Groups the plan into batches. Every action gets a level: a set is one above the get of
/// its source, a get one above the highest set of an input it depends on directly (0 for an
/// output without direct feedthrough), then as late as [`delay_gets`] can move it. Actions of
/// one level do not depend on one another, so
/// those of one component, direction and type form one batch; batches run level by level
/// (within a level in the order the plan first reaches them), which respects every edge of
/// the evaluation graph.
fn batches(
    components: &[Component],
    outputs: &[OutSlot],
    inputs: &[InSlot],
    plan: &[Action],
) -> Vec<Batch> {
    let no = outputs.len();
    let mut level = vec![0usize; no + inputs.len()];
    for action in plan {
        match *action {
            Action::Get(o) => {
                let out = &outputs[o];
                level[o] = inputs
                    .iter()
                    .enumerate()
                    .filter(|(_, inp)| {
                        inp.comp == out.comp
                            && components[out.comp].fmu.feeds_through(&out.var, &inp.var)
                    })
                    .map(|(i, _)| level[no + i] + 1)
                    .max()
                    .unwrap_or(0);
            }
            Action::Set(i) => level[no + i] = level[inputs[i].source] + 1,
        }
    }
    let output_comps: Vec<usize> = outputs.iter().map(|o| o.comp).collect();
    let sources: Vec<usize> = inputs.iter().map(|i| i.source).collect();
    delay_gets(&output_comps, &sources, plan, &mut level);
    let mut out: Vec<(usize, Batch)> = Vec::new();
    let mut index = std::collections::HashMap::new();
    for action in plan {
        let (l, comp, get, kind, slot, vr) = match *action {
            Action::Get(o) => {
                let v = &outputs[o];
                (
                    level[o],
                    v.comp,
                    true,
                    kind_of(v.var.ty),
                    o,
                    v.var.value_reference,
                )
            }
            Action::Set(i) => {
                let v = &inputs[i];
                (
                    level[no + i],
                    v.comp,
                    false,
                    kind_of(v.var.ty),
                    i,
                    v.var.value_reference,
                )
            }
        };
        let k = *index.entry((l, comp, get, kind)).or_insert_with(|| {
            out.push((
                l,
                Batch {
                    comp,
                    get,
                    kind,
                    slots: Vec::new(),
                    vrs: Vec::new(),
                },
            ));
            out.len() - 1
        });
        out[k].1.slots.push(slot);
        out[k].1.vrs.push(vr);
    }
    // Stable: within a level, the order of first appearance in the plan.
    out.sort_by_key(|(l, _)| *l);
    out.into_iter().map(|(_, b)| b).collect()
}

/// Moves each get, where its consumers allow, to the level of a later get of the same
/// component. A set makes a component's outputs stale, so a get between two sets of its
/// component costs the FMU an evaluation of its outputs that the later get makes anyway (the
/// six-motor mission read each motor's thrust after the axial airspeed was set and its
/// current after the voltage was: two evaluations per motor and step instead of one). The
/// values are the same: every input the output depends on is set below its own level, so
/// the sets it moves past are of inputs it does not depend on; it stays below every set it
/// feeds. Gets are placed from the highest level down, so each joins a get that is final.
///
/// `output_comps[o]`: the component of output `o`; `sources[i]`: the output input `i` is
/// connected to; `level`: outputs' levels, then inputs'.
fn delay_gets(output_comps: &[usize], sources: &[usize], plan: &[Action], level: &mut [usize]) {
    let no = output_comps.len();
    let mut latest = vec![usize::MAX; no];
    for (i, &source) in sources.iter().enumerate() {
        // A set is one above its source, so its level is at least 1.
        latest[source] = latest[source].min(level[no + i] - 1);
    }
    let mut gets: Vec<usize> = plan
        .iter()
        .filter_map(|action| match *action {
            Action::Get(o) => Some(o),
            Action::Set(_) => None,
        })
        .collect();
    gets.sort_by_key(|&o| std::cmp::Reverse(level[o]));
    for k in 0..gets.len() {
        let o = gets[k];
        let later = gets
            .iter()
            .filter(|&&p| {
                output_comps[p] == output_comps[o] && level[p] > level[o] && level[p] <= latest[o]
            })
            .map(|&p| level[p])
            .max();
        if let Some(target) = later {
            level[o] = target;
        }
    }
}

/// Orders the gets and sets of a communication point; refuses algebraic loops.
fn plan(components: &[Component], outputs: &[OutSlot], inputs: &[InSlot]) -> Result<Vec<Action>> {
    // Node ids: outputs 0..no, inputs no..no+ni.
    let no = outputs.len();
    let n = no + inputs.len();
    let mut succ: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, inp) in inputs.iter().enumerate() {
        succ[inp.source].push(no + i);
        for (o, out) in outputs.iter().enumerate() {
            if out.comp == inp.comp && components[inp.comp].fmu.feeds_through(&out.var, &inp.var) {
                succ[no + i].push(o);
            }
        }
    }
    let key = |id: usize| -> (usize, u32, usize) {
        if id < no {
            (outputs[id].comp, outputs[id].var.index, id)
        } else {
            (inputs[id - no].comp, inputs[id - no].var.index, id)
        }
    };
    let mut indegree = vec![0usize; n];
    for s in &succ {
        for &t in s {
            indegree[t] += 1;
        }
    }
    let mut ready: BTreeSet<(usize, u32, usize)> =
        (0..n).filter(|&i| indegree[i] == 0).map(key).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(first) = ready.pop_first() {
        let id = first.2;
        order.push(if id < no {
            Action::Get(id)
        } else {
            Action::Set(id - no)
        });
        for &t in &succ[id] {
            indegree[t] -= 1;
            if indegree[t] == 0 {
                ready.insert(key(t));
            }
        }
    }
    if order.len() == n {
        return Ok(order);
    }
    // A cycle remains: walk it from any node left, following edges among the nodes left.
    let name = |id: usize| {
        if id < no {
            format!(
                "{}.{}",
                components[outputs[id].comp].name, outputs[id].var.name
            )
        } else {
            let i = &inputs[id - no];
            format!("{}.{}", components[i.comp].name, i.var.name)
        }
    };
    let left: Vec<bool> = (0..n).map(|i| indegree[i] > 0).collect();
    let mut path = vec![(0..n).find(|&i| left[i]).unwrap()];
    loop {
        let here = *path.last().unwrap();
        let next = succ[here].iter().copied().find(|&t| left[t]).unwrap();
        if let Some(pos) = path.iter().position(|&p| p == next) {
            let cycle: Vec<usize> = path[pos..].to_vec();
            let mut names: Vec<String> = cycle.iter().map(|&i| name(i)).collect();
            names.push(name(cycle[0]));
            let mut comps: Vec<&str> = cycle
                .iter()
                .map(|&i| {
                    let c = if i < no {
                        outputs[i].comp
                    } else {
                        inputs[i - no].comp
                    };
                    components[c].name.as_str()
                })
                .collect();
            comps.dedup();
            let mut uniq: Vec<&str> = Vec::new();
            for c in comps {
                if !uniq.contains(&c) {
                    uniq.push(c);
                }
            }
            let first = cycle[0];
            let (ci, var) = if first < no {
                (outputs[first].comp, outputs[first].var.name.clone())
            } else {
                (inputs[first - no].comp, inputs[first - no].var.name.clone())
            };
            return Err(Error::new(format!(
                "algebraic loop refused: {} (components {}; every output on it has direct feedthrough per ModelStructure/Outputs)",
                names.join(" -> "),
                uniq.join(", ")
            ))
            .instance(&components[ci].name)
            .variable(var));
        }
        path.push(next);
    }
}

#[cfg(test)]
mod tests {
    use super::{delay_gets, Action};

    /// A motor-like component 1 with two outputs: A feeds through from an input set at level
    /// 1, B from one set at level 3 (behind a controller, component 2). A moves to B's level
    /// (one evaluation of component 1's outputs instead of two) unless a set it feeds needs
    /// it earlier; gets of other components and gets already last stay.
    #[test]
    fn a_get_joins_the_later_get_of_its_component_when_its_consumers_allow() {
        // Outputs: 0 = source (comp 0), 1 = A (comp 1), 2 = B (comp 1), 3 = controller (comp 2).
        let output_comps = [0, 1, 1, 2];
        // Inputs: 0 -> comp 1 (from 0), 1 -> comp 2 (from 0), 2 -> comp 1 (from 3),
        // 3 -> elsewhere from A.
        let plan = [
            Action::Get(0),
            Action::Set(0),
            Action::Set(1),
            Action::Get(1),
            Action::Get(3),
            Action::Set(2),
            Action::Get(2),
            Action::Set(3),
        ];
        // ASAP levels: outputs 0, A 2, B 4, controller 2; inputs 1, 1, 3, then A's consumer.
        for (consumer_level, expected_a) in [(5, 4), (3, 2), (6, 4)] {
            let sources = [0, 0, 3, 1];
            let mut level = vec![0, 2, 4, 2, 1, 1, 3, consumer_level];
            delay_gets(&output_comps, &sources, &plan, &mut level);
            assert_eq!(
                level,
                vec![0, expected_a, 4, 2, 1, 1, 3, consumer_level],
                "A's consumer at level {consumer_level}"
            );
        }
        // Without a consumer A still joins B; nothing moves past the highest get.
        let mut level = vec![0, 2, 4, 2, 1, 1, 3, 3];
        delay_gets(&output_comps, &[0, 0, 3, 3], &plan, &mut level);
        assert_eq!(level, vec![0, 4, 4, 2, 1, 1, 3, 3]);
    }
}
