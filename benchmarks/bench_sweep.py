"""Benchmark: sweep throughput on 1 and 2 worker processes for the paper's 2 s case.

    python benchmarks/bench_sweep.py [--cases 8]

Each case is fan2016 at 50 % torque with a crack (11 kept carrier revolutions = 1.88 s after one of
lead), like the paper's 2 s run.  Reports cases/s, the scaling efficiency at 2 workers and the
scheduler + storage overhead: 1 - (sum of the cases' own compute seconds) / (workers x wall), the
wall measured from the first submission to the last write (cluster start-up reported apart).
"""

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from epicycle.sweep import load_spec, run_sweep


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=8)
    args = ap.parse_args()
    d = Path(tempfile.mkdtemp())
    lengths = ", ".join(str(10.0 + 10 * i) for i in range(args.cases))
    (d / "spec.toml").write_text(f'[base]\npreset = "fan2016"\n[axes]\n"crack.length_mm" = [{lengths}]\n'
                                 '[run]\nrevolutions = 11\n')
    spec = load_spec(d / "spec.toml")
    rows = {}
    for w in (1, 2):
        t0 = time.perf_counter()
        ds = run_sweep(spec, d / f"s{w}.zarr", workers=w, progress=False)
        total = time.perf_counter() - t0
        wall = ds.attrs["last_run_seconds"]
        compute = float(np.nansum(ds.seconds.values))
        rows[w] = (args.cases / wall, wall, total - wall, compute, 1 - compute / (w * wall))
    print(f"{'workers':>7s} {'cases/s':>8s} {'wall [s]':>9s} {'start-up [s]':>13s} {'case time [s]':>14s} {'overhead':>9s}")
    for w, (rate, wall, start, comp, over) in rows.items():
        print(f"{w:7d} {rate:8.2f} {wall:9.2f} {start:13.2f} {comp / args.cases:14.3f} {over:9.1%}")
    eff = rows[2][0] / (2 * rows[1][0])
    print(f"scaling efficiency at 2 workers: {eff:.1%} (target >= 85 %); overhead target <= 5 %")
    shutil.rmtree(d)


if __name__ == "__main__":
    main()
