"""Reads the BENCH/RATIO/FIT lines that tools/bench collected and prints the results table
with the ratios against the peers measured in the same command.

    python summarize.py LOG
"""
import re
import sys

values = {}
lines = open(sys.argv[1]).read().splitlines()
for line in lines:
    m = re.match(r"BENCH (.*) median_ns=([0-9.eE+-]+) p25_ns=([0-9.eE+-]+) p75_ns=([0-9.eE+-]+)", line)
    if m:
        values.setdefault(m.group(1), []).append(tuple(float(x) for x in m.group(2, 3, 4)))


def median(xs):
    xs = sorted(xs)
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def get(name):
    """Median over the repeats of a benchmark (each repeat's own median), with min/max."""
    if name not in values:
        return None
    meds = [v[0] for v in values[name]]
    return median(meds), min(meds), max(meds), len(meds)


def fmt_time(ns):
    if ns < 1e3:
        return "%.1f ns" % ns
    if ns < 1e6:
        return "%.2f us" % (ns / 1e3)
    if ns < 1e9:
        return "%.1f ms" % (ns / 1e6)
    return "%.3f s" % (ns / 1e9)


print("\n== summary (median over repeats; [min .. max] of the repeats' medians) ==")
for name in values:
    m, lo, hi, n = get(name)
    print("%-52s %12s  [%s .. %s, %d repeat(s)]" % (name, fmt_time(m), fmt_time(lo), fmt_time(hi), n))

print("\n== ratios (ours / peer; < 1 means ours is faster) ==")


def ratio(label, a, b, invert=False):
    x, y = get(a), get(b)
    if x is None or y is None:
        print("%-60s n/a (%s missing)" % (label, a if x is None else b))
        return
    r = y[0] / x[0] if invert else x[0] / y[0]
    print("%-60s %10.3f" % (label, r))
    print("RATIO %s median=%.4f" % (label, r))


ratio("fmi doStep (six-motor) / in-process rk4 step [<= 2]", "sixmotor: set+fmi2DoStep(1 ms)+get via C ABI",
      "sixmotor: in-process rk4 step (advance)")
ratio("mission: ours run cpu / libcosim run cpu [<= 1]", "ours run cpu", "libcosim run cpu")
ratio("mission: ours total cpu / libcosim total cpu", "ours total cpu (mean)", "libcosim total cpu")
ratio("mission: ours total wall / libcosim total wall", "ours total", "libcosim total")
ratio("mission: fmpy simulate_ssp total cpu / ours total cpu (x slower)", "ours total cpu (mean)",
      "fmpy simulate_ssp total cpu", invert=True)
ratio("quadrotor 1 ms step: RotorPy simulate() / ours ClosedLoop (x slower)",
      "ClosedLoop quadrotor (crazyflie21-brushed), ideal", "rotorpy: simulate() per 1 ms step", invert=True)
ratio("quadrotor 1 ms step: RotorPy minimal loop / ours ClosedLoop (x slower)",
      "ClosedLoop quadrotor (crazyflie21-brushed), ideal", "rotorpy: vehicle.step+controller per 1 ms", invert=True)
ours_step = get("ours run cpu")
if ours_step:
    print("%-60s %10.3e" % ("mission: our master, communication steps per CPU second", 30000 / (ours_step[0] * 1e-9)))
fmi = get("sixmotor: set+fmi2DoStep(1 ms)+get via C ABI")
if fmi:
    print("%-60s %10.3e [>= 1e6]" % ("plant fmi2DoStep(1 ms) per second, one core", 1e9 / fmi[0]))
for line in lines:
    if line.startswith("FIT ") or line.startswith("RATIO "):
        print(line)
