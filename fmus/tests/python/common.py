"""Helpers shared by the FMU test scripts (run by the Rust tests in fmus/tests/ with the
venv's Python, /work/main/.venv/bin/python; see tools/setup)."""

import numpy as np


def expand_schedule(schedule, steps, dt):
    """The input schedule [[start_step, {name: value}], ...] as one row per communication
    point t_k = k * dt, k = 0..steps (fmpy then applies each value exactly at its point:
    no interpolation happens between equal time stamps and grid points)."""
    names = []
    for _, values in schedule:
        for name in values:
            if name not in names:
                names.append(name)
    if not names:
        return None
    current = {}
    rows = []
    index = 0
    for k in range(steps + 1):
        while index < len(schedule) and schedule[index][0] <= k:
            current.update(schedule[index][1])
            index += 1
        rows.append(tuple([k * dt] + [float(current.get(n, 0.0)) for n in names]))
    dtype = [("time", np.double)] + [(n, np.double) for n in names]
    return np.array(rows, dtype=dtype)


def inputs_at(schedule, k):
    """The scheduled value of every input at step k (the same rule as expand_schedule)."""
    current = {}
    for start, values in schedule:
        if start <= k:
            current.update(values)
    return current


def write_table(out, name, columns, rows):
    """One result table: `case`, `columns`, rows of repr() numbers (exact round trip)."""
    out.write(f"case {name}\n")
    out.write("columns " + " ".join(columns) + "\n")
    for row in rows:
        out.write(" ".join(repr(float(x)) for x in row) + "\n")
