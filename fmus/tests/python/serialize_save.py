"""Process 1 of the serialization test: runs an FMU with fmpy's FMU2Slave, serializes its
state after `steps_before` steps, and keeps going for `steps_after` steps.

usage: serialize_save.py SPEC.json OUT_DIR

SPEC: {"cases": [{"name", "fmu", "dt", "steps_before", "steps_after", "start_values": {...},
                  "schedule": [[start_step, {input: value}], ...], "outputs": [...]}]}
Writes, per case, OUT_DIR/<name>.state.bin (the serialized FMU state) and
OUT_DIR/<name>.continued.txt (time and outputs after each of the steps that follow the save).
"""

import json
import os
import sys

from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave

from common import inputs_at, write_table


_extracted = {}


def open_fmu(path, name):
    """A new instance (its own fmi2Instantiate) of the FMU at path; the FMU is unzipped once
    per process."""
    md = read_model_description(path)
    if path not in _extracted:
        _extracted[path] = extract(path)
    unzipped = _extracted[path]
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate()
    variables = {v.name: v for v in md.modelVariables}
    return fmu, variables


def set_value(fmu, variable, value):
    vr = [variable.valueReference]
    if variable.type == "Real":
        fmu.setReal(vr, [float(value)])
    elif variable.type == "Integer":
        fmu.setInteger(vr, [int(value)])
    elif variable.type == "Boolean":
        fmu.setBoolean(vr, [bool(value)])
    else:
        fmu.setString(vr, [str(value)])


def get_values(fmu, variables, names):
    out = []
    for name in names:
        v = variables[name]
        if v.type == "Real":
            out.append(fmu.getReal([v.valueReference])[0])
        elif v.type == "Integer":
            out.append(float(fmu.getInteger([v.valueReference])[0]))
        elif v.type == "Boolean":
            out.append(float(fmu.getBoolean([v.valueReference])[0]))
    return out


def initialize(fmu, variables, spec):
    """setupExperiment, the start values, the inputs of step 0, and initialization."""
    fmu.setupExperiment(startTime=0.0)
    for variable, value in spec.get("start_values", {}).items():
        set_value(fmu, variables[variable], value)
    fmu.enterInitializationMode()
    for variable, value in inputs_at(spec["schedule"], 0).items():
        set_value(fmu, variables[variable], value)
    fmu.exitInitializationMode()


def run_steps(fmu, variables, spec, first, count):
    """Steps first..first+count-1 with the schedule's inputs; returns the recorded rows."""
    dt = spec["dt"]
    rows = []
    for k in range(first, first + count):
        for variable, value in inputs_at(spec["schedule"], k).items():
            set_value(fmu, variables[variable], value)
        t = k * dt
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=(k + 1) * dt - t)
        rows.append([(k + 1) * dt] + get_values(fmu, variables, spec["outputs"]))
    return rows


def save(spec, out_dir):
    name = spec["name"]
    fmu, variables = open_fmu(spec["fmu"], "saver")
    initialize(fmu, variables, spec)
    run_steps(fmu, variables, spec, 0, spec["steps_before"])
    state = fmu.getFMUstate()
    data = fmu.serializeFMUstate(state)
    fmu.freeFMUstate(state)
    with open(os.path.join(out_dir, f"{name}.state.bin"), "wb") as f:
        f.write(data)
    rows = run_steps(fmu, variables, spec, spec["steps_before"], spec["steps_after"])
    with open(os.path.join(out_dir, f"{name}.continued.txt"), "w") as out:
        write_table(out, "continued", ["time"] + spec["outputs"], rows)
    fmu.terminate()
    fmu.freeInstance()
    print(f"{name}: saved {len(data)} bytes after {spec['steps_before']} steps")


def main():
    spec_path, out_dir = sys.argv[1], sys.argv[2]
    with open(spec_path) as f:
        cases = json.load(f)["cases"]
    for spec in cases:
        save(spec, out_dir)


if __name__ == "__main__":
    main()
