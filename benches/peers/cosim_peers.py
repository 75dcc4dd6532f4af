"""Master peers for tools/bench: the same SSP system run by libcosim (libcosimpy) and by
fmpy's simulate_ssp, timed in this process.

    python cosim_peers.py pack SSD OUT.ssp          the .ssd with its FMUs as one .ssp archive
    python cosim_peers.py libcosim SSP STEP STOP    load, then step to STOP; prints BENCH lines
    python cosim_peers.py fmpy SSP STEP STOP        fmpy.ssp.simulation.simulate_ssp

Times are wall seconds: `load` (unpack + instantiate + initialise), `run` (the steps only,
libcosim) and `total`. libcosim keeps the last values of every variable (the last-value
observer, which libcosim always has); fmpy records every output at every step in memory.
"""
import os
import re
import sys
import time
import zipfile


def pack(ssd, out):
    text = open(ssd).read()
    base = os.path.dirname(os.path.abspath(ssd))
    sources = sorted(set(re.findall(r'source="([^"]+\.fmu)"', text)))
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for s in sources:
            name = "resources/" + os.path.basename(s)
            text = text.replace('source="%s"' % s, 'source="%s"' % name)
            z.write(os.path.join(base, s), name)
        z.writestr("SystemStructure.ssd", text)


def bench(name, seconds):
    print("BENCH %s median_ns=%.3f p25_ns=%.3f p75_ns=%.3f" % (name, seconds * 1e9, seconds * 1e9, seconds * 1e9))


def run_libcosim(ssp, step, stop):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
    log_output_level(CosimLogLevel.ERROR)
    c0 = time.process_time()
    t0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(ssp, step_size=int(round(step * 1e9)))
    t1 = time.perf_counter()
    n = int(round(stop / step))
    c1 = time.process_time()
    ok = ex.step(n)
    t2 = time.perf_counter()
    c2 = time.process_time()
    status = ex.status()
    if not ok or status.current_time != n * int(round(step * 1e9)):
        raise SystemExit("libcosim did not reach t = %s (at %s ns)" % (stop, status.current_time))
    bench("libcosim load", t1 - t0)
    bench("libcosim run", t2 - t1)
    bench("libcosim total", t2 - t0)
    # CPU time of every thread of the process (libcosim steps its slaves on a thread pool).
    bench("libcosim run cpu", c2 - c1)
    bench("libcosim total cpu", c2 - c0)


def run_fmpy(ssp, step, stop):
    # simulate_ssp starts every connector at 0.0, and our controller refuses a zero attitude
    # quaternion at its first doStep. One change, outside the stepping loop: after each FMU
    # is initialised, its connectors start from its own values (inputs: their start values,
    # e.g. qw = 1; outputs: the initial outputs). The per-step work is simulate_ssp's own.
    import fmpy.ssp.simulation as sim
    from fmpy.ssp.simulation import simulate_ssp
    original = sim.instantiate_fmu

    def instantiate_then_read(component, *args, **kwargs):
        original(component, *args, **kwargs)
        for connector in component.connectors:
            if connector.kind in ("input", "output"):
                connector.value = sim.get_value(component, connector.name)

    sim.instantiate_fmu = instantiate_then_read
    c0 = time.process_time()
    t0 = time.perf_counter()
    r = simulate_ssp(ssp, stop_time=stop, step_size=step)
    t1 = time.perf_counter()
    c1 = time.process_time()
    if len(r) < int(round(stop / step)) - 1:
        raise SystemExit("fmpy returned %d rows" % len(r))
    bench("fmpy simulate_ssp total", t1 - t0)
    bench("fmpy simulate_ssp total cpu", c1 - c0)


if __name__ == "__main__":
    mode, args = sys.argv[1], sys.argv[2:]
    if mode == "pack":
        pack(*args)
    elif mode == "libcosim":
        run_libcosim(args[0], float(args[1]), float(args[2]))
    elif mode == "fmpy":
        run_fmpy(args[0], float(args[1]), float(args[2]))
