"""Process 2 of the serialization test: a fresh process and a fresh instance that never ran
restores OUT_DIR/state.bin and continues with the same inputs.

usage: serialize_restore.py SPEC.json OUT_DIR   (the SPEC of serialize_save.py)

Per case, first feeds the FMU broken images of the state (truncated, garbage) and prints
`<name> REFUSED <what>` for each one the FMU rejects (the FMU's own message, logged through
fmpy's logger, is printed just before it) or `<name> ACCEPTED <what>`. Then restores the
real bytes into an instance initialized with the case's start values and writes
OUT_DIR/<name>.restored.txt (the format of <name>.continued.txt); with "cold": true also
into an instance that was only instantiated (OUT_DIR/<name>.cold.txt).
"""

import json
import os
import sys

from fmpy.fmi1 import FMICallException

from common import write_table
from serialize_save import initialize, open_fmu, run_steps


def restore(spec, out_dir):
    name = spec["name"]
    with open(os.path.join(out_dir, f"{name}.state.bin"), "rb") as f:
        data = f.read()
    broken = [
        ("truncated", data[: len(data) // 2]),
        ("garbage", bytes((i * 37 + 11) % 256 for i in range(len(data)))),
    ]
    for what, image in broken:
        # Each refusal puts the instance into Error (as the standard's fmi2Error means), so
        # each broken image gets its own instance.
        probe, _ = open_fmu(spec["fmu"], "probe")
        try:
            probe.deSerializeFMUstate(image)
            print(f"{name} ACCEPTED {what}", flush=True)
        except FMICallException:
            print(f"{name} REFUSED {what}", flush=True)
        probe.freeInstance()
    # The usual host: instantiate and initialize with the same start values, then restore.
    fmu, variables = open_fmu(spec["fmu"], "restorer")
    initialize(fmu, variables, spec)
    continue_from(fmu, variables, spec, data, os.path.join(out_dir, f"{name}.restored.txt"))
    print(f"{name}: restored {len(data)} bytes into an initialized instance")
    if spec.get("cold", False):
        # A host that restores right after fmi2Instantiate: the state must carry everything.
        fmu, variables = open_fmu(spec["fmu"], "cold")
        continue_from(fmu, variables, spec, data, os.path.join(out_dir, f"{name}.cold.txt"))
        print(f"{name}: restored {len(data)} bytes into a never-initialized instance")


def continue_from(fmu, variables, spec, data, path):
    state = fmu.deSerializeFMUstate(data)
    fmu.setFMUstate(state)
    fmu.freeFMUstate(state)
    rows = run_steps(fmu, variables, spec, spec["steps_before"], spec["steps_after"])
    with open(path, "w") as out:
        write_table(out, "restored", ["time"] + spec["outputs"], rows)
    fmu.terminate()
    fmu.freeInstance()


def main():
    spec_path, out_dir = sys.argv[1], sys.argv[2]
    with open(spec_path) as f:
        cases = json.load(f)["cases"]
    for spec in cases:
        restore(spec, out_dir)


if __name__ == "__main__":
    main()
