"""Start-up of the command line: `epicycle preset list` against `python -c "import numpy"`.

    python benchmarks/bench_startup.py [--repeat 5]

Each command runs in a fresh process; the median of ``--repeat`` runs is reported, and the ratio
(target: at most 2x, issue 12).  Also lists the heavy modules that `--help`, `preset list`,
`preset show`, `frequencies` and a refused flag load (target: none of scipy.signal, xarray, numba,
matplotlib, dask).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

HEAVY = ("scipy.signal", "xarray", "numba", "matplotlib", "dask", "distributed", "zarr", "netCDF4", "h5py", "pandas")
COMMANDS = (["--help"], ["preset", "list"], ["preset", "show", "fan2016"], ["frequencies"],
            ["simulate", "--crack-lenght", "5"])


def _time(argv, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(argv, capture_output=True, check=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def loaded_heavy_modules(args):
    code = ("import sys\nfrom epicycle.cli import main\ntry:\n    main(%r)\nexcept SystemExit:\n    pass\n"
            "print('HEAVY:' + ','.join(m for m in %r if m in sys.modules))" % (list(args), HEAVY))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.splitlines()
    line = [ln for ln in out if ln.startswith("HEAVY:")]
    return [m for m in line[-1][6:].split(",") if m] if line else ["(could not tell)"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    numpy_s = _time([sys.executable, "-c", "import numpy"], args.repeat)
    preset_s = _time([sys.executable, "-m", "epicycle.cli", "preset", "list"], args.repeat)
    print(f"python -c 'import numpy'      median of {args.repeat}: {numpy_s * 1e3:7.1f} ms")
    print(f"epicycle preset list          median of {args.repeat}: {preset_s * 1e3:7.1f} ms")
    print(f"ratio: {preset_s / numpy_s:.2f}x (target <= 2x: {'met' if preset_s <= 2 * numpy_s else 'NOT met'})")
    heavy = {" ".join(c): loaded_heavy_modules(c) for c in COMMANDS}
    for c, mods in heavy.items():
        print(f"epicycle {c:32s} heavy modules loaded: {', '.join(mods) or 'none'}")
    print(json.dumps({"numpy_s": numpy_s, "preset_list_s": preset_s, "ratio": preset_s / numpy_s, "heavy": heavy}))


if __name__ == "__main__":
    main()
