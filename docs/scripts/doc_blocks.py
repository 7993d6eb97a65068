"""The generated blocks of a document: replace one with a fresh run, or check that it matches."""

from __future__ import annotations

import math
import re

# a number standing on its own (not part of a name such as fig11 or f_c): sign, digits with
# thousands commas, decimals, exponent
NUMBER = re.compile(r"(?<![\w.])[+\-\u2212]?\d[\d,]*(?:\.\d+)?(?:[eE][+\-]?\d+)?(?![\w])")


def _value(token: str) -> float:
    return float(token.replace(",", "").replace("\u2212", "-"))


# a span of numbers at the noise level of irregular runs, as a generator writes it: an invisible
# marker, then the span in italics (:func:`noise`)
NOISE = re.compile(r"<!-- ~ -->\*[^*\n]*\*")


def noise(text: str) -> str:
    """``text`` (numbers at the noise level of an irregular run: they change from build to build,
    docs/model.md "Floating-point reproducibility") marked for :func:`differences`, shown in italics."""
    return f"<!-- ~ -->*{text}*"


def differences(old: str, new: str, rtol: float, atol: float) -> list[str]:
    """What differs between two generated blocks when every word must agree and every number
    within ``rtol`` (relative to the larger size) or ``atol``: an empty list when they agree.
    Spans marked by :func:`noise` are compared as present or absent only: their numbers carry no
    claim (the words around them, the verdicts, do)."""
    old, new = NOISE.sub("<!-- ~ -->*~*", old), NOISE.sub("<!-- ~ -->*~*", new)
    old_text, new_text = NUMBER.split(old), NUMBER.split(new)
    if old_text != new_text:
        lines = [f"  text: {a!r} -> {b!r}" for a, b in zip(old_text, new_text) if a != b]
        return lines or [f"  text: {len(old_text) - 1} numbers -> {len(new_text) - 1}"]
    out = []
    for a, b in zip(NUMBER.findall(old), NUMBER.findall(new)):
        x, y = _value(a), _value(b)
        if not math.isclose(x, y, rel_tol=rtol, abs_tol=atol):
            out.append(f"  number: {a} -> {b}")
    return out


def write_or_check(path, block, new, label, check, on_write=None, tolerance=None) -> int:
    """Replace the ``block`` (a compiled regex) of ``path`` with ``new``, or with ``check`` compare them.

    ``tolerance``: None, the block must match digit for digit; ``(rtol, atol)``, every word and
    verdict must match and every number agree within ``rtol`` or ``atol`` (the sections built from
    irregular runs, whose numbers change with the build: docs/model.md, "Floating-point
    reproducibility").  Returns the exit code: 0 (written, or matching), 1 (``check`` and the block
    differs).  ``on_write`` runs after writing (the figures).
    """
    text = path.read_text()
    if not block.search(text):
        raise SystemExit(f"{path.name} has no {label} block ({block.pattern})")
    if check:
        old = block.search(text).group(0)
        if tolerance is None:
            diff = [] if old == new else ["  (digit for digit)"]
        else:
            diff = differences(old, new, *tolerance)
        if diff:
            print(f"{path.name}'s {label} section differs from a fresh run:\n" + "\n".join(diff) + "\n" + new)
            return 1
        within = "" if tolerance is None else f" (words exactly, numbers within {tolerance[0] * 100:g}% or {tolerance[1]:g})"
        print(f"{path.name}'s {label} section matches a fresh run{within}")
        return 0
    path.write_text(block.sub(lambda _: new, text))
    if on_write is not None:
        on_write()
    print(f"rewrote the {label} section of {path}")
    return 0


def script_args(doc, argv=None):
    """The arguments every results script takes: ``--check`` and ``--workers``."""
    import argparse
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--workers", type=int)
    return ap.parse_args(argv)
