"""PySINDy's STLSQ on the same regression as the residual analysis (peer timing).

Run `cargo bench --bench residual` first (it writes target/residual-bench/regression.csv),
then, in a venv with pysindy from PyPI:
    python3 -m venv /tmp/sindy && /tmp/sindy/bin/pip install pysindy
    /tmp/sindy/bin/python benches/pysindy_peer.py
"""
import pathlib
import time

import numpy as np
import pysindy as ps

path = pathlib.Path(__file__).resolve().parent.parent / "target/residual-bench/regression.csv"
data = np.loadtxt(path, delimiter=",", skiprows=1)
names = path.read_text().splitlines()[0].split(",")[1:]
y, x = data[:, 0], data[:, 1:]
# Columns scaled to unit norm, as STLSQ thresholds need comparable columns.
scale = np.linalg.norm(x, axis=0)
scale[scale == 0] = 1.0
xs = x / scale
opt = ps.STLSQ(threshold=0.05, alpha=0.0, max_iter=20)
times = []
for _ in range(7):
    t = time.perf_counter()
    opt.fit(xs, y.reshape(-1, 1))
    times.append(time.perf_counter() - t)
# Quartiles interpolated as the Rust benches' bench_util::stats does.
p25, median, p75 = np.percentile(times, [25, 50, 75])
coef = opt.coef_.ravel() / scale
print(
    f"rows {x.shape[0]} columns {x.shape[1]}; STLSQ fit median {median:.6f} s "
    f"(p25-p75 {p25:.6f}-{p75:.6f}, min {min(times):.6f}, {len(times)} runs)"
)
for n, c in zip(names, coef):
    if c != 0.0:
        print(f"  {n}: {c:.4e}")
