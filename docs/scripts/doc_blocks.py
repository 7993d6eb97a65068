"""The generated blocks of a document: replace one with a fresh run, or check that it matches."""

from __future__ import annotations


def write_or_check(path, block, new, label, check, on_write=None) -> int:
    """Replace the ``block`` (a compiled regex) of ``path`` with ``new``, or with ``check`` compare them.

    Returns the exit code: 0 (written, or matching), 1 (``check`` and the block differs).
    ``on_write`` runs after writing (the figures).
    """
    text = path.read_text()
    if not block.search(text):
        raise SystemExit(f"{path.name} has no {label} block ({block.pattern})")
    if check:
        if block.search(text).group(0) != new:
            print(f"{path.name}'s {label} section differs from a fresh run:\n" + new)
            return 1
        print(f"{path.name}'s {label} section matches a fresh run")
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
