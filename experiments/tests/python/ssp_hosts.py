"""Runs shipped .ssp archives, unmodified, in other hosts and writes the results as CSV.

    ssp_hosts.py hosts OUTDIR SSP:FMPY_STOP:LIBCOSIM_STOP ...
        per archive NAME.ssp: fmpy's simulate_ssp with the archive's own parameter values,
        exactly as the README shows it (a stop time of 0 skips that host):
            simulate_ssp(SSP, stop_time=STOP, step_size=0.001,
                         parameter_set=read_ssv(SSP, "resources/NAME.ssv"))
        into OUTDIR/NAME-fmpy.csv, then libcosim (libcosimpy), no step given (the step is the
        archive's osp:FixedStepAlgorithm), into OUTDIR/NAME-libcosim.csv. Prints one line per
        run: `NAME HOST step_ns N seconds S` (the step taken, the wall time).
    ssp_hosts.py libcosim SSP STOP OUT.csv
        libcosim alone, on an .ssp or .ssd.
    ssp_hosts.py bindings SSP ...
        what fmpy's own reader (fmpy.ssp.ssd.read_ssd, read_ssv) finds in each archive, as one
        JSON object per line: the system's name, the sources of the bindings on the system,
        the inline bindings of the components and the parameters of the archive's .ssv, each
        as [name, type, value] with the name as fmpy's simulate_ssp matches it
        (component.variable).

fmpy's simulate_ssp reads no DefaultExperiment, so the caller passes the stop time and step;
nothing else is passed (no patched functions). Rows are labelled with the time at the end of
the step that produced them (fmpy labels them with its start). The libcosim CSV has every
Real output of every component at every step.
"""
import json
import os
import sys
import time


def write(out, names, rows):
    with open(out, "w") as f:
        f.write(",".join('"%s"' % n for n in names) + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")


def stem(ssp):
    return os.path.splitext(os.path.basename(ssp))[0]


def run_fmpy(ssp, stop, out):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv
    step = 0.001
    r = simulate_ssp(ssp, stop_time=stop, step_size=step,
                     parameter_set=read_ssv(ssp, "resources/%s.ssv" % stem(ssp)))
    names = list(r.dtype.names)
    write(out, names, [[row["time"] + step] + [row[n] for n in names[1:]] for row in r])


def run_libcosim(ssp, stop, out):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(ssp)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    columns = {}
    for info in ex.slave_infos():
        name = info.name.decode()
        idx = ex.slave_index_from_instance_name(name)
        for v in ex.slave_variables(idx):
            if v.causality == 2 and v.type == 0:  # output, real
                columns.setdefault(idx, []).append((name + "." + v.name.decode(), v.reference))
    if not ex.step(1):
        raise SystemExit("libcosim: the first step failed")
    step_ns = ex.status().current_time
    names = ["time"] + [n for cols in columns.values() for n, _ in cols]
    rows = []
    n = int(round(stop * 1e9 / step_ns))
    for k in range(1, n + 1):
        if k > 1 and not ex.step(1):
            raise SystemExit("libcosim: step %d failed" % k)
        row = [k * step_ns * 1e-9]
        for idx, cols in columns.items():
            row.extend(obs.last_real_values(idx, [vr for _, vr in cols]))
        rows.append(row)
    write(out, names, rows)
    return step_ns


def hosts(outdir, specs):
    for spec in specs:
        ssp, fmpy_stop, libcosim_stop = spec.rsplit(":", 2)
        name = stem(ssp)
        if float(fmpy_stop) > 0:
            t0 = time.time()
            run_fmpy(ssp, float(fmpy_stop), os.path.join(outdir, name + "-fmpy.csv"))
            print("%s fmpy step_ns 1000000 seconds %.2f" % (name, time.time() - t0), flush=True)
        if float(libcosim_stop) > 0:
            t0 = time.time()
            step_ns = run_libcosim(ssp, float(libcosim_stop),
                                   os.path.join(outdir, name + "-libcosim.csv"))
            print("%s libcosim step_ns %d seconds %.2f" % (name, step_ns, time.time() - t0),
                  flush=True)


def bindings(archives):
    from fmpy.ssp.ssd import read_ssd, read_ssv
    for ssp in archives:
        ssd = read_ssd(ssp)
        system = ssd.system
        entry = {
            "name": ssd.name,
            "system_sources": [b.source for b in system.parameterBindings],
            "inline": [],
        }
        for component in system.elements:
            for b in component.parameterBindings:
                for parameter_set in b.parameterValues:
                    for p in parameter_set.parameters:
                        entry["inline"].append(
                            [component.name + "." + p.name, p.type, p.value])
        # What a user passes: the archive's own .ssv, read as fmpy reads it.
        ssv = read_ssv(ssp, "resources/%s.ssv" % stem(ssp))
        entry["ssv"] = [[p.name, p.type, p.value] for p in ssv.parameters]
        print(json.dumps(entry), flush=True)


if __name__ == "__main__":
    mode, args = sys.argv[1], sys.argv[2:]
    if mode == "hosts":
        hosts(args[0], args[1:])
    elif mode == "libcosim":
        print("step_ns", run_libcosim(args[0], float(args[1]), args[2]))
    elif mode == "bindings":
        bindings(args)
    else:
        raise SystemExit("unknown mode " + mode)
