//! FMU states (fmi2GetFMUstate / fmi2SetFMUstate) and their byte image
//! (fmi2SerializeFMUstate / fmi2DeSerializeFMUstate; the format is in README.md).

use std::panic::{catch_unwind, AssertUnwindSafe};

use super::accessors::range_check;
use super::{mask, Instance, RunState, State};
use crate::description::ModelDefinition;
use crate::status::Status;
use crate::values::{StateReader, StateWriter, Values};
use crate::variable::{Causality, Value, VarType, Variability};
use crate::InstantiateContext;

/// A snapshot of an instance (fmi2FMUstate): everything needed to repeat from here.
#[derive(Clone, Debug, PartialEq)]
pub struct FmuState {
    pub(crate) guid: String,
    /// The instance's [`RunState`], copied whole.
    pub(crate) run: RunState,
    pub(crate) values: Values,
    pub(crate) model: Vec<u8>,
}

/// Magic bytes at the start of a serialized FMU state.
pub const STATE_MAGIC: &[u8; 8] = b"FMI2RSST";
/// Version of the serialized FMU-state format.
pub const STATE_FORMAT_VERSION: u32 = 1;

impl Instance {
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
            s.run = me.run;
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
                    run: self.run,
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
        self.log_call(format_args!("{F}(time={})", s.run.time));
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
        self.run = s.run;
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
        let image = match deserialize_state(&self.def, bytes, template) {
            Ok(s) => s,
            Err(e) => return Err(self.fail(F, e)),
        };
        if let Err(e) = check_restored_values(&self.def, &image) {
            return Err(self.fail(F, format_args!("the image is refused: {e}")));
        }
        match self.check_restored_model(&image) {
            Ok(Ok(())) => Ok(image),
            Ok(Err(e)) => Err(self.fail(F, format_args!("the image is refused: {e}"))),
            Err(p) => Err(self.on_panic(F, &*p)),
        }
    }

    /// The model's part of an image, on a scratch model (constructed as fmi2Reset does, so the
    /// instance is untouched whatever the image holds): its `deserialize_state`, and for an
    /// image taken after initialization its `check_restored` against the image's values.
    fn check_restored_model(
        &self,
        image: &FmuState,
    ) -> Result<Result<(), String>, Box<dyn std::any::Any + Send>> {
        let ctx = InstantiateContext {
            instance_name: &self.instance_name,
            resource_location: self.resource_location.as_deref(),
            resource_dir: self.resource_dir.as_deref(),
            logger: &self.logger,
            def: &self.def,
        };
        let construct = self.construct;
        let initialized = matches!(
            image.run.state,
            State::StepComplete | State::StepFailed | State::StepCanceled | State::Terminated
        );
        catch_unwind(AssertUnwindSafe(|| {
            let mut model = construct(&ctx)
                .map_err(|e| format!("the model could not be created to check it: {e}"))?;
            model
                .deserialize_state(&image.model)
                .map_err(|e| format!("model state rejected: {e}"))?;
            if initialized {
                model.check_restored(&image.values)?;
            }
            Ok(())
        }))
    }
}

/// The checks of fmi2SetXXX and fmi2SetupExperiment, applied to every value of an image (a
/// forged image must not hand the model or the host what no call could have set): times
/// finite, parameters and inputs finite, parameters inside their declared [min, max],
/// constants at their start values. Inputs outside their range are accepted, as
/// fmi2SetReal accepts them (with a warning there).
fn check_restored_values(def: &ModelDefinition, image: &FmuState) -> Result<(), String> {
    for (what, t) in [
        ("time", image.run.time),
        ("startTime", image.run.start_time),
        ("last successful time", image.run.last_successful_time),
    ] {
        if !t.is_finite() {
            return Err(format!("its {what} {t} is not finite"));
        }
    }
    if let Some(stop) = image.run.stop_time {
        if stop.is_nan() || stop < image.run.start_time {
            return Err(format!(
                "its stopTime {stop} is before its startTime {}",
                image.run.start_time
            ));
        }
    }
    let values = &image.values;
    for r in &def.variables {
        let vr = r.slot as usize;
        let host_kind = matches!(r.var.causality, Causality::Parameter | Causality::Input);
        let number = match r.var.var_type {
            VarType::Real => Some(values.reals[vr]),
            VarType::Integer => Some(f64::from(values.ints[vr])),
            VarType::Boolean | VarType::String => None,
        };
        if let Some(x) = number {
            if host_kind && !x.is_finite() {
                return Err(format!(
                    "variable \"{}\": value {x:?} is not finite",
                    r.var.name
                ));
            }
            if host_kind && range_check(r, x).is_err() {
                let lo = r.var.min.unwrap_or(f64::NEG_INFINITY);
                let hi = r.var.max.unwrap_or(f64::INFINITY);
                return Err(format!(
                    "variable \"{}\": value {x:?} is outside [{lo:?}, {hi:?}]",
                    r.var.name
                ));
            }
        }
        if matches!(r.var.variability, Variability::Constant) {
            let same = match &r.var.start {
                Some(Value::Real(s)) => values.reals[vr].to_bits() == s.to_bits(),
                Some(Value::Integer(s)) => values.ints[vr] == *s,
                Some(Value::Boolean(s)) => values.bools[vr] == *s,
                Some(Value::String(s)) => values.strings[vr] == *s,
                None => true,
            };
            if !same {
                return Err(format!(
                    "constant \"{}\" differs from its declared value",
                    r.var.name
                ));
            }
        }
    }
    Ok(())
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
        let run = &s.run;
        w.u8(run.state as u8);
        w.f64(run.time);
        w.f64(run.start_time);
        w.bool(run.stop_time.is_some());
        w.f64(run.stop_time.unwrap_or(0.0));
        w.f64(run.last_successful_time);
        w.bool(run.terminate_requested);
        w.i32(run.last_step_status as i32);
        w.bool(run.init_dirty);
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
        run: RunState {
            state,
            time,
            start_time,
            stop_time: has_stop.then_some(stop),
            last_successful_time,
            terminate_requested,
            last_step_status,
            init_dirty,
        },
        values,
        model,
    })
}

impl FmuState {
    /// Simulation time of the snapshot.
    pub fn time(&self) -> f64 {
        self.run.time
    }
    pub fn state(&self) -> State {
        self.run.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        Capabilities, FmuModel, Logger, ModelInfo, RealRef, StepOutcome, Values, Variable,
    };

    /// Publishes its time and asks to end the run once a step reaches t = 1 s.
    struct EndsAtOneSecond {
        y: RealRef,
    }

    impl FmuModel for EndsAtOneSecond {
        fn info() -> ModelInfo {
            let mut info = ModelInfo::new("EndsAtOneSecond", "EndsAtOneSecond");
            info.capabilities = Capabilities {
                can_get_and_set_fmu_state: true,
                can_serialize_fmu_state: true,
                ..Capabilities::default()
            };
            info
        }
        fn variables() -> Result<Vec<Variable>, String> {
            Ok(vec![Variable::output("y").depends_on::<&str>(&[])])
        }
        fn new(ctx: &InstantiateContext) -> Result<Self, String> {
            Ok(EndsAtOneSecond { y: ctx.real("y")? })
        }
        fn evaluate_initial(&mut self, values: &mut Values, _log: &Logger) -> Result<(), String> {
            values.set_real(self.y, 0.0);
            Ok(())
        }
        fn exit_initialization(&mut self, values: &mut Values, _: &Logger) -> Result<(), String> {
            values.set_real(self.y, 0.0);
            Ok(())
        }
        fn do_step(&mut self, t: f64, h: f64, values: &mut Values, _: &Logger) -> StepOutcome {
            values.set_real(self.y, t + h);
            if t + h >= 1.0 {
                StepOutcome::Terminate("reached 1 s".into())
            } else {
                StepOutcome::Ok
            }
        }
    }

    /// A state taken in Initialization Mode, then a run that moves every run-state field
    /// (reset, another experiment, a step that ends the run), then the state restored: the
    /// instance's run state is the saved one, field for field, directly and through the
    /// byte image. The fields are named one by one (no `..`), so a field added to
    /// [`RunState`] does not compile here until the run below moves it too.
    #[test]
    fn a_restored_state_brings_back_every_run_state_field() {
        let mut inst = Instance::new::<EndsAtOneSecond>("ends", None, false, None).unwrap();
        assert_eq!(inst.setup_experiment(None, 0.25, Some(2.0)), Status::Ok);
        assert_eq!(inst.enter_initialization_mode(), Status::Ok);
        let saved = inst.get_fmu_state(None).unwrap().unwrap();
        let bytes = inst.serialize_fmu_state(&saved).unwrap();
        let before = inst.run;

        assert_eq!(inst.reset(), Status::Ok);
        assert_eq!(inst.setup_experiment(None, 0.75, None), Status::Ok);
        assert_eq!(inst.enter_initialization_mode(), Status::Ok);
        let y = inst.definition().variable("y").unwrap().vr;
        let mut out = [f64::NAN];
        assert_eq!(inst.get_real(&[y], &mut out), Status::Ok);
        assert_eq!(inst.exit_initialization_mode(), Status::Ok);
        assert_eq!(inst.do_step(0.75, 0.5, true), Status::Discard);

        let RunState {
            state,
            time,
            start_time,
            stop_time,
            last_successful_time,
            terminate_requested,
            last_step_status,
            init_dirty,
        } = inst.run;
        assert_ne!(state, before.state);
        assert_ne!(time, before.time);
        assert_ne!(start_time, before.start_time);
        assert_ne!(stop_time, before.stop_time);
        assert_ne!(last_successful_time, before.last_successful_time);
        assert_ne!(terminate_requested, before.terminate_requested);
        assert_ne!(last_step_status, before.last_step_status);
        assert_ne!(init_dirty, before.init_dirty);

        assert_eq!(inst.set_fmu_state(&saved), Status::Ok);
        assert_eq!(inst.run, before);

        assert_eq!(inst.reset(), Status::Ok);
        assert_eq!(inst.setup_experiment(None, 0.75, None), Status::Ok);
        let image = inst.deserialize_fmu_state(&bytes).unwrap();
        assert_eq!(inst.set_fmu_state(&image), Status::Ok);
        assert_eq!(inst.run, before);
    }
}
