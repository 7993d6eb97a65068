"""Regenerate the command outputs quoted in docs/tutorial.md (and the fit numbers in docs/results.md).

    python docs/scripts/make_tutorial.py            # rewrite the docs from fresh runs
    python docs/scripts/make_tutorial.py --check    # exit 1 if the docs differ from fresh runs

Every fenced block of docs/tutorial.md whose first line is ``$ epicycle ...`` is run (in one
temporary directory, in order, so later commands see the files earlier ones wrote) and the rest of
the block is replaced by what the command printed (stderr and stdout, in order; ``(exit code N)``
when it is not 0).  A comment ``<!-- output: head H, tail T -->`` before a block keeps only the
first H and last T lines (with ``...`` between).  Timings (``123.4 ms``, ``1.2 s``) are masked when
comparing, and residuals at the level of rounding (below 1e-6) agree within a factor of 3 (:func:`agree`);
every other number must be printed exactly as the docs show it.
``tests/unit/test_docs.py`` re-runs the quick blocks in the default tier and all blocks in the slow tier.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
TUTORIAL = DOCS / "tutorial.md"
RESULTS = DOCS / "results.md"
BLOCK = re.compile(r"(?P<pre>(?:<!-- output: head (?P<h>\d+), tail (?P<t>\d+) -->\n)?```\n)(?P<cmd>\$ epicycle [^\n]*)\n"
                   r"(?P<out>.*?)```", re.S)
TIMING = re.compile(r"\d[\d,]*(\.\d+)?\s?(ms|s)\b")
#: commands that take more than a few seconds: re-run only by the slow test tier
SLOW = ("features", "diagnose", "sweep-speed", "reproduce", "stability-map", "carrier-fe")


def mask(text: str) -> str:
    return TIMING.sub("<time>", text)


#: a number printed in scientific notation with a negative exponent below 1e-6: a residual at the
#: level of rounding (a periodicity check's agreement, a torque balance), whose digits change with
#: the build (docs/model.md, "Floating-point reproducibility")
ROUNDING_LEVEL = 1e-6


#: an irregular (not periodic) response amplifies the build's rounding: its numbers agree within
#: this relative difference or one unit of their last printed digit
IRREGULAR_RTOL = 0.01


def _last_digit(token: str) -> float:
    mant, _, exp = token.replace(",", "").lower().partition("e")
    decimals = len(mant.partition(".")[2])
    return 10.0 ** (int(exp or 0) - decimals)


def agree(doc: str, got: str) -> bool:
    """True when a fresh output matches the docs' one: timings masked, every word exactly, every
    number as printed, except rounding-level residuals (magnitude below :data:`ROUNDING_LEVEL`),
    which must agree within a factor of 3 (they are measured, not predicted, to one digit).

    The numbers of a run whose periodicity verdict is "not periodic" (an irregular, rattling
    response) depend on the build's rounding, amplified over the run: the same command gave
    76,676, 76,616 and 76,773 accepted steps with the same kernels on two machines and two ways of
    compiling them (docs/model.md,
    floating-point reproducibility).  Their words must still agree exactly, their numbers within
    :data:`IRREGULAR_RTOL` or one unit of the last printed digit."""
    import math
    if str(Path(__file__).parent) not in sys.path:
        sys.path.insert(0, str(Path(__file__).parent))
    from doc_blocks import NUMBER, _value
    a, b = mask(doc), mask(got)
    if NUMBER.split(a) != NUMBER.split(b):
        return False
    for x, y in zip(NUMBER.findall(a), NUMBER.findall(b)):
        if x == y:
            continue
        u, v = abs(_value(x)), abs(_value(y))
        if "not periodic" in a and "not periodic" in b and \
                abs(_value(x) - _value(y)) <= max(IRREGULAR_RTOL * max(u, v), _last_digit(x) * 1.0001):
            continue
        if not (0 < u < ROUNDING_LEVEL and 0 < v < ROUNDING_LEVEL and abs(math.log10(u / v)) <= math.log10(3)):
            return False
    return True


def blocks(text: str):
    return list(BLOCK.finditer(text))


def is_slow(cmd: str) -> bool:
    return shlex.split(cmd[2:])[1] in SLOW


def run(cmd: str, cwd: Path) -> str:
    argv = [sys.executable, "-m", "epicycle.cli.main"] + shlex.split(cmd[2:])[1:]
    env = dict(os.environ, COLUMNS="100", EPICYCLE_CACHE=str(cwd / "cache"))
    p = subprocess.run(argv, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                       timeout=1800)
    out = p.stdout.rstrip("\n")
    return out + (f"\n(exit code {p.returncode})" if p.returncode else "")


def shorten(out: str, head, tail) -> str:
    if head is None:
        return out
    lines = out.splitlines()
    h, t = int(head), int(tail)
    return out if len(lines) <= h + t else "\n".join(lines[:h] + ["..."] + lines[-t:])


def regenerate(text: str, cwd: Path, quick_only: bool = False):
    """(new text, {command: (doc output, fresh output)}) for every (or every quick) block."""
    out, pos, fresh = [], 0, {}
    for m in blocks(text):
        cmd = m.group("cmd")
        new = m.group("out")
        if not (quick_only and is_slow(cmd)):
            got = shorten(run(cmd, cwd), m.group("h"), m.group("t")) + "\n"
            fresh[cmd] = (m.group("out"), got)
            new = got
        out.append(text[pos:m.start("out")] + new)
        pos = m.end("out")
    out.append(text[pos:])
    return "".join(out), fresh


FITS = re.compile(r"<!-- fits:begin -->.*?<!-- fits:end -->", re.S)


def fits_text(cwd: Path) -> str | None:
    """The R^2 range of the N f_c total against crack length, from the tutorial's features run."""
    path = cwd / "feat" / "features.nc"
    if not path.is_file():
        return None
    import xarray as xr
    fits = json.loads(xr.open_dataset(path).attrs["fits_json"])
    r2 = [v["r2"] for v in fits["against_length"].values()]
    slope = [v["slope"] for v in fits["against_length"].values()]
    return (f"<!-- fits:begin -->R² = {min(r2):.3f} to {max(r2):.3f} per torque, slope {min(slope):.3f} to "
            f"{max(slope):.3f} N/mm<!-- fits:end -->")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="compare instead of writing; exit 1 on a difference")
    ap.add_argument("--quick", action="store_true", help="only the quick blocks")
    args = ap.parse_args()
    text = TUTORIAL.read_text()
    with tempfile.TemporaryDirectory() as tmp:
        cwd = Path(tmp)
        new, fresh = regenerate(text, cwd, quick_only=args.quick)
        fits = None if args.quick else fits_text(cwd)
    results = RESULTS.read_text()
    new_results = FITS.sub(fits, results) if fits else results
    if args.check:
        bad = [c for c, (doc, got) in fresh.items() if not agree(doc, got)]
        if fits and mask(new_results) != mask(results):
            bad.append("docs/results.md fits")
        for c in bad:
            print(f"differs: {c}")
        sys.exit(1 if bad else 0)
    TUTORIAL.write_text(new)
    RESULTS.write_text(new_results)
    print(f"rewrote {TUTORIAL} ({len(fresh)} blocks) and {RESULTS}")


if __name__ == "__main__":
    main()
