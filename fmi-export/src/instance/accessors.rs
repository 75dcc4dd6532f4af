//! fmi2Get{Real,Integer,Boolean,String} and fmi2Set{...}: value references, the per-state
//! rules of the spec (which variable may be read or set when), the declared ranges.

use std::ffi::CString;
use std::fmt::Display;

use super::{mask, Instance, State};
use crate::description::{ResolvedVariable, SetPhase};
use crate::status::Status;
use crate::values::Values;
use crate::variable::{Causality, VarType};

impl Instance {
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
        let range = self.def.vr_range(t);
        let range = if range.is_empty() {
            format!("the model has no {} variables", t.xml_name())
        } else {
            format!(
                "valid {} value references: {}..={}",
                t.xml_name(),
                range.start,
                range.end - 1
            )
        };
        self.fail(
            func,
            format_args!("unknown {} value reference {vr} ({range})", t.xml_name()),
        )
    }

    /// The storage slots of the value references `vrs` of the non-Real base type `t` (value
    /// references are unique across types, each type's a range of its own; Real's start at 0,
    /// so their slots are the value references and fmi2Get/SetReal skip this).
    /// The returned vector is `slot_buf`'s allocation: a caller that gives it back there
    /// (`self.slot_buf = slots`) lets the next call reuse it.
    fn slots(&mut self, func: &str, t: VarType, vrs: &[u32]) -> Result<Vec<u32>, Status> {
        let mut out = std::mem::take(&mut self.slot_buf);
        out.clear();
        for &vr in vrs {
            match self.def.slot_of(t, vr) {
                Some(slot) => out.push(slot),
                None => return Err(self.unknown_vr(func, t, vr)),
            }
        }
        Ok(out)
    }

    fn set_phase(&self) -> SetPhase {
        match self.run.state {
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
        let s = self.run.state.name();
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
        let in_init = self.run.state == State::InitializationMode;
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
        if in_init && self.run.init_dirty {
            match self.call_model(func, |m, v, l| m.evaluate_initial(v, l))? {
                Ok(()) if !self.outputs_finite() => return Err(self.non_finite_output(func)),
                Ok(()) => self.run.init_dirty = false,
                Err(e) => return Err(self.fail(func, e)),
            }
        }
        if self.outputs_dirty && self.run.state == State::StepComplete {
            match self.call_model(func, |m, v, l| m.evaluate_outputs(v, l))? {
                Ok(()) if !self.outputs_finite() => return Err(self.non_finite_output(func)),
                Ok(()) => self.outputs_dirty = false,
                Err(e) => return Err(self.fail(func, e)),
            }
        }
        Ok(())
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
        let state = self.run.state.name();
        self.logger.warning(format_args!(
            "{func}: variable \"{name}\" = {x} is not finite (state {state}: the values of a call that failed)"
        ));
        Status::Warning
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        self.get_copied("fmi2GetInteger", VarType::Integer, vrs, out, |v| &v.ints)
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        self.get_copied("fmi2GetBoolean", VarType::Boolean, vrs, out, |v| &v.bools)
    }

    /// fmi2GetInteger / fmi2GetBoolean: the values of `store` at the slots of `vrs`, after the
    /// same checks (array length, value references, state) for both.
    fn get_copied<T: Copy>(
        &mut self,
        func: &str,
        t: VarType,
        vrs: &[u32],
        out: &mut [T],
        store: fn(&Values) -> &[T],
    ) -> Status {
        if out.len() < vrs.len() {
            return self.fail(func, "value array shorter than vr array");
        }
        let vrs = match self.slots(func, t, vrs) {
            Ok(slots) => slots,
            Err(s) => return s,
        };
        let status = match self.prepare_get(func, t, &vrs) {
            Ok(()) => {
                copy_from(store(&self.values), &vrs, out);
                Status::Ok
            }
            Err(s) => s,
        };
        self.slot_buf = vrs;
        status
    }

    pub fn get_string(&mut self, vrs: &[u32], out: &mut Vec<String>) -> Status {
        const F: &str = "fmi2GetString";
        let vrs = match self.slots(F, VarType::String, vrs) {
            Ok(slots) => slots,
            Err(s) => return s,
        };
        if let Err(s) = self.prepare_get(F, VarType::String, &vrs) {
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
        let vrs = match self.slots(F, VarType::String, vrs) {
            Ok(slots) => slots,
            Err(s) => return s,
        };
        if let Err(s) = self.prepare_get(F, VarType::String, &vrs) {
            return s;
        }
        self.string_buf.clear();
        self.string_ptrs.clear();
        for &vr in &vrs {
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
        let host_vrs = vrs;
        let translated = if t == VarType::Real {
            None
        } else {
            match self.slots(func, t, vrs) {
                Ok(slots) => Some(slots),
                Err(s) => return s,
            }
        };
        let vrs = translated.as_deref().unwrap_or(vrs);
        let status = self.set_slots(func, t, host_vrs, vrs, vals, check, apply);
        if let Some(slots) = translated {
            self.slot_buf = slots;
        }
        status
    }

    /// [`Self::set_generic`] once the value references are storage slots (`vrs`; the
    /// host's own are `host_vrs`, for the call log).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn set_slots<T: SetValue>(
        &mut self,
        func: &str,
        t: VarType,
        host_vrs: &[u32],
        vrs: &[u32],
        vals: &[T],
        check: impl Fn(&ResolvedVariable, T) -> Result<Option<String>, String>,
        apply: impl FnOnce(&mut Values, &[u32], &[T]),
    ) -> Status {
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
        if self.run.state == State::InitializationMode {
            self.run.init_dirty = true;
        }
        if self.run.state == State::StepComplete {
            self.outputs_dirty = true;
        }
        if self.logger.calls_enabled() {
            let list: Vec<String> = vals.iter().map(|v| v.to_string()).collect();
            self.log_call(format_args!(
                "{func}(vr={host_vrs:?}, value=[{}])",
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

pub(super) fn range_check(r: &ResolvedVariable, x: f64) -> Result<Option<String>, String> {
    let lo = r.var.min.unwrap_or(f64::NEG_INFINITY);
    let hi = r.var.max.unwrap_or(f64::INFINITY);
    if x >= lo && x <= hi {
        return Ok(None);
    }
    // The smallest positive normal number as a minimum is how an inclusive FMI bound states
    // a strict `> 0`: said as such rather than as its 300 decimal places.
    let msg = if lo == f64::MIN_POSITIVE && hi == f64::INFINITY {
        format!(
            "variable \"{}\": value {x} is out of range: allowed > 0",
            r.var.name
        )
    } else {
        format!(
            "variable \"{}\": value {x} is outside [{lo}, {hi}]",
            r.var.name
        )
    };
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
