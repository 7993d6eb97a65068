"""Why a freshly compiled kernel and the same kernel loaded from numba's cache round differently.

    python docs/scripts/build_reproducibility.py           # run, rewrite the section of docs/model.md
    python docs/scripts/build_reproducibility.py --check   # exit 1 if the section differs from a fresh run

Runs the paper's case (60 mm, 50 % torque, 1 s) in the torsional and the lateral model, each in a
fresh process with a cache directory of its own (``NUMBA_CACHE_DIR``): compiled fresh (the cache is
written), loaded from that cache, loaded again, and loaded in a process that first compiles another
function calling the steppers' right-hand-side entry (``kernels.structured.rhs_structured``), so
that a standalone copy of that entry exists before the stepper is loaded.  Then the same with a copy
of the package whose kernels are compiled without reassociation (``reassoc`` removed from
``kernels.common._FAST``).  It prints the right-hand-side calls and the last sample of F_sp of
planet 1 and the verdicts they support (two runs agree when both are equal exactly), and the
2 s run's time in both builds (best of 3, loaded from the cache; not part of the section); the section between
``<!-- reproducibility:begin -->`` and ``<!-- reproducibility:end -->`` of docs/model.md is
generated.  Last, ``epicycle compile`` in a cache directory of its own, then the case: a process
after it runs what a plain cache load runs.  The slow test tier runs ``--check``.  About 7 minutes
(the compiles).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from doc_blocks import script_args, write_or_check

DOCS = Path(__file__).resolve().parents[1]
MODEL = DOCS / "model.md"
SOURCE = DOCS.parent / "src" / "epicycle"
BLOCK = re.compile(r"<!-- reproducibility:begin -->.*?<!-- reproducibility:end -->", re.S)
PRESETS = {"torsional": "fan2016", "lateral": "fan2016_lateral"}
FAST_LINE = re.compile(r'^_FAST = \{"nsz", "arcp", "contract", "reassoc"\}$', re.M)

RUN = """
import json, sys, warnings
import numpy as np
import epicycle
warnings.simplefilter("ignore")
cfg = epicycle.load_preset(sys.argv[1]).replace({"crack.length_mm": 60.0, "solver.duration_s": 1.0})
if sys.argv[2] == "entry-first":
    import numba
    from epicycle.kernels.common import JIT_OPTIONS
    from epicycle.kernels.structured import rhs_structured
    from epicycle.model.system import System
    model = System.from_config(cfg, warn=False)
    p = model.params

    @numba.njit(error_model="numpy", fastmath=JIT_OPTIONS["fastmath"])
    def other_caller(t, y, PS, dy, state, xv):
        rhs_structured(t, y, PS, dy, state, xv)

    m = p.gidx.shape[0]
    y = np.zeros(2 * model.n_dof)
    other_caller(0.0, y, p.PS, np.zeros_like(y), np.zeros(m, dtype=np.int64), np.zeros(2 * m))
sim = epicycle.simulate(cfg)
out = {"calls": int(sim.status.info["rhs_calls"]), "F": float(sim.arrays.values("F_sp")[-1, 0])}
if sys.argv[2] == "timed":              # the 2 s run, best of 3 (printed, not in the section)
    import time
    long = cfg.replace({"solver.duration_s": 2.0})
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        epicycle.simulate(long)
        times.append(time.perf_counter() - t0)
    out["seconds_2s"] = min(times)
print(json.dumps(out))
"""

STATES = (("compiled fresh", "plain"), ("loaded from the cache", "timed"), ("loaded again", "plain"),
          ("loaded, the entry compiled first by another function", "entry-first"))
AFTER_COMPILE = "loaded, after epicycle compile"


def _run(preset, mode, cache, pythonpath=None):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    out = subprocess.run([sys.executable, "-c", RUN, preset, mode], capture_output=True, text=True, env=env,
                         timeout=1800)
    if out.returncode != 0:
        raise SystemExit(f"the {preset} run ({mode}) failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _without_reassociation(root: Path) -> Path:
    """A copy of the package whose kernels compile without ``reassoc``; returns its parent."""
    shutil.copytree(SOURCE, root / "epicycle", ignore=shutil.ignore_patterns("__pycache__"))
    common = root / "epicycle" / "kernels" / "common.py"
    text, n = FAST_LINE.subn('_FAST = {"nsz", "arcp", "contract"}', common.read_text())
    if n != 1:
        raise SystemExit(f"{common}: the _FAST line was not found (the script needs updating)")
    common.write_text(text)
    return root


def run():
    """{(build, state, family): {"calls", "F"}} for the default build and the one without reassociation."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        builds = {"as shipped": None, "without reassociation": _without_reassociation(tmp / "noreassoc")}
        for build, path in builds.items():
            for family, preset in PRESETS.items():
                cache = tmp / f"cache-{build.replace(' ', '-')}-{family}"
                states = STATES if path is None else STATES[:2]
                for state, mode in states:
                    out[(build, state, family)] = _run(preset, mode, cache, path)
                    print(f"{build:22s} {family:9s} {state:55s} {out[(build, state, family)]}", file=sys.stderr)
        # `epicycle compile` first (its own process), then the run: a cache load like any other
        cache = tmp / "cache-after-compile"
        env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
        subprocess.run([sys.executable, "-m", "epicycle.cli.main", "compile", "--workers", "1", "--no-progress"],
                       check=True, capture_output=True, env=env, timeout=3600)
        for family, preset in PRESETS.items():
            out[("as shipped", AFTER_COMPILE, family)] = _run(preset, "plain", cache)
    return out


def timings(res) -> str:
    """The 2 s runs' best-of-3 times of both builds (printed: timings are not part of the section)."""
    state = STATES[1][0]
    t = {(b, f): res[(b, state, f)]["seconds_2s"] for b in ("as shipped", "without reassociation") for f in PRESETS}
    return "\n".join(f"{b:22s} 2 s run, best of 3: torsional {t[(b, 'torsional')] * 1e3:.1f} ms, lateral "
                     f"{t[(b, 'lateral')] * 1e3:.1f} ms, ratio {t[(b, 'lateral')] / t[(b, 'torsional')]:.2f}"
                     for b in ("as shipped", "without reassociation"))


def _key(r):
    return {k: r[k] for k in ("calls", "F")}


def section(res) -> str:
    lines = ["<!-- reproducibility:begin -->",
             "| build, state (60 mm, 50 %, 1 s) | torsional: RHS calls | F_sp(end), planet 1 [N] | "
             "lateral: RHS calls | F_sp(end), planet 1 [N] |", "|---|---|---|---|---|"]
    for build, state, _ in [k for k in res if k[2] == "torsional"]:
        cells = []
        for family in PRESETS:
            r = res[(build, state, family)]
            cells += [f"{r['calls']:,}", f"{r['F']:.6f}"]
        lines.append(f"| {build}, {state} | " + " | ".join(cells) + " |")
    lines.append("")

    def same(a, b, family):
        return _key(res[a + (family,)]) == _key(res[b + (family,)])

    fresh, cached, again, entry = (("as shipped", s) for s, _ in STATES)
    compiled = ("as shipped", AFTER_COMPILE)
    nofresh, nocached = (("without reassociation", s) for s, _ in STATES[:2])
    for family in PRESETS:
        lines.append(
            f"* {family}: fresh compile and cache load {'agree' if same(fresh, cached, family) else 'differ'}; "
            f"two cache loads {'agree' if same(cached, again, family) else 'differ'}; a cache load after another "
            f"function compiled the entry {'agrees with' if same(cached, entry, family) else 'differs from'} a plain "
            f"one; without reassociation fresh compile and cache load "
            f"{'agree' if same(nofresh, nocached, family) else 'differ'}; after `epicycle compile` a run "
            f"{'agrees with' if same(cached, compiled, family) else 'differs from'} the plain cache load.")
    lines.append("<!-- reproducibility:end -->")
    return "\n".join(lines)


def main(argv=None):
    args = script_args(__doc__, argv)
    res = run()
    print(timings(res))
    return write_or_check(MODEL, BLOCK, section(res), "reproducibility", args.check)


if __name__ == "__main__":
    sys.exit(main())
