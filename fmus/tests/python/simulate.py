"""Runs FMUs standalone with fmpy.simulate_fmu.

usage: simulate.py SPEC.json OUT.txt

SPEC: {"cases": [{"name", "fmu", "dt", "steps", "start_values": {...},
                  "schedule": [[start_step, {input: value}], ...], "outputs": [...]}]}
The communication step is dt (output_interval), the stop time steps * dt; every recorded
row (time plus the outputs) is written to OUT in the format of common.write_table.
"""

import json
import sys

from fmpy import simulate_fmu

from common import expand_schedule, write_table


def main():
    spec_path, out_path = sys.argv[1], sys.argv[2]
    with open(spec_path) as f:
        spec = json.load(f)
    with open(out_path, "w") as out:
        for case in spec["cases"]:
            dt, steps = case["dt"], case["steps"]
            signals = expand_schedule(case.get("schedule", []), steps, dt)
            result = simulate_fmu(
                case["fmu"],
                start_time=0.0,
                stop_time=steps * dt,
                output_interval=dt,
                start_values=case.get("start_values", {}),
                input=signals,
                output=case["outputs"],
            )
            columns = ["time"] + case["outputs"]
            rows = [[row[c] for c in columns] for row in result]
            write_table(out, case["name"], columns, rows)
            print(f"{case['name']}: {len(rows)} rows")


if __name__ == "__main__":
    main()
