"""The sweep store's life: atomic creation, a writer lock, the spec's digest, per-case checksums.

* **Creation** is crash-consistent from the first byte: the skeleton is written under a hidden
  temporary name beside the store and renamed into place (an atomic directory rename), so a store
  either does not exist or is complete; temporaries left by a killed creator are removed.
* **Lock**: ``<store>.lock`` beside the store, created exclusively, holds the writer's host and pid.
  A second writer is refused (one line); a lock whose process is gone (SIGKILL) is stale and taken
  over.
* **Digest**: the store records the SHA-256 of the spec's full content (base configuration, axes,
  cases, random fields, seed, run options) and the epicycle version; a resume with another spec or
  version is refused (one line).
* **Checksums**: each case's values are hashed (BLAKE2b over the stored bytes of every variable of
  the case) and the digest is written with them, before the case's ``done`` flag.  :func:`verify`
  recomputes them, names every damaged case and variable (deleted, truncated or altered chunks) and
  returns the flags with those cases marked missing, so that a resume recomputes them.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import shutil
import socket
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .strict_json import dumps

__all__ = ["spec_digest", "create_store", "StoreLock", "case_checksum", "checksum_width", "verify", "CHECKSUM_LEN",
           "CaseWriter"]

CHECKSUM_LEN = 16           # hex characters of the per-case BLAKE2b digest (8 bytes)


def spec_digest(spec) -> str:
    """SHA-256 of everything in a :class:`~epicycle.sweep.SweepSpec` (or a spec with a
    ``digest_content()`` method, such as :class:`~epicycle.detect.StudySpec`) that decides its results."""
    if hasattr(spec, "digest_content"):
        return hashlib.sha256(dumps(spec.digest_content(), sort_keys=True).encode()).hexdigest()
    content = {"base": spec.base.to_toml(), "axes": spec.axes, "cases": list(spec.cases),
               "random": {k: list(v) for k, v in sorted(spec.random.items())}, "seed": spec.seed,
               "samples": spec.samples, "revolutions": spec.revolutions, "fs_hz": spec.fs,
               "indicators": spec.indicators, "signals": spec.signals}
    return hashlib.sha256(dumps(content, sort_keys=True).encode()).hexdigest()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:          # exists, owned by someone else
        return True
    return True


def _owner() -> str:
    return f"{socket.gethostname()} {os.getpid()}"


class StoreLock:
    """The writer lock of a store: ``<store>.lock`` (see the module docstring)."""

    def __init__(self, store):
        self.store = Path(store)
        self.path = self.store.with_name(self.store.name + ".lock")
        self.held = False

    def acquire(self):
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self._holder()
                if holder is not None and holder != _owner() and self._live(holder):
                    host, pid = holder.split(" ", 1)
                    raise ConfigError(f"sweep store {str(self.store)!r}: in use by process {pid} on {host} "
                                      f"(lock {self.path.name}); a second writer is refused") from None
                try:                                  # stale (its process is gone) or ours: take it over
                    self.path.unlink()
                except FileNotFoundError:
                    pass
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(_owner())
            self.held = True
            return self
        raise ConfigError(f"sweep store {str(self.store)!r}: could not take the lock {self.path.name}")

    def _holder(self):
        try:
            return self.path.read_text().strip() or None
        except FileNotFoundError:
            return None

    @staticmethod
    def _live(holder: str) -> bool:
        host, _, pid = holder.partition(" ")
        if host != socket.gethostname():
            return True                               # another machine's: cannot tell, so respect it
        return pid.isdigit() and _alive(int(pid))

    def release(self):
        if self.held and self._holder() == _owner():
            self.path.unlink(missing_ok=True)
        self.held = False

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
        return False


def _temporaries(store: Path):
    return sorted(store.parent.glob(f".{store.name}.creating-*"))


def create_store(store, template, encoding):
    """Write ``template`` (an xarray Dataset) as a new Zarr store at ``store``, atomically."""
    store = Path(store)
    for tmp in _temporaries(store):                   # left by a creator that was killed
        pid = tmp.name.rsplit("-", 1)[-1]
        if not (pid.isdigit() and _alive(int(pid))):
            shutil.rmtree(tmp, ignore_errors=True)
    tmp = store.with_name(f".{store.name}.creating-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    template.to_zarr(str(tmp), mode="w", encoding=encoding, zarr_format=2)
    try:
        os.rename(tmp, store)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        raise ConfigError(f"sweep store {str(store)!r}: exists (resume it, or write another store)") from None


def _digest(name, a, size):
    a = np.ascontiguousarray(a)
    h = hashlib.blake2b(digest_size=size)
    h.update(name.encode() + b"\0" + str(a.dtype).encode() + b"\0" + a.tobytes())
    return h.hexdigest()


def case_checksum(values: dict) -> str:
    """A case's checksum: BLAKE2b (8 bytes, hex) of all its stored values, then 2 bytes (hex) per
    variable in name order, which name the damaged variable.  ``values``: ``{name: ndarray in its
    stored dtype}``."""
    names = sorted(values)
    parts = [_digest(n, values[n], 8) for n in names]
    whole = hashlib.blake2b("".join(parts).encode(), digest_size=CHECKSUM_LEN // 2).hexdigest()
    return whole + "".join(p[:4] for p in parts)


def checksum_width(n_variables: int) -> int:
    return CHECKSUM_LEN + 4 * n_variables


def open_group(store):
    """The store's Zarr group, read from each variable's own metadata (not the consolidated copy,
    which would hide a damaged ``.zarray`` that xarray then fails on)."""
    import zarr
    return zarr.open_group(str(store), mode="r", zarr_format=2, use_consolidated=False)


def check_metadata(store, names):
    """Raise a one-line :class:`ConfigError` naming the first variable among ``names`` (and
    ``done``, ``checksum``) whose metadata cannot be read: a resume cannot repair that."""
    g = open_group(store)
    for name in ["done", "checksum", *sorted(names)]:
        try:
            g[name]
        except Exception as exc:  # noqa: BLE001 - any reader failure means "unreadable metadata"
            raise ConfigError(f"sweep store {str(store)!r}: the metadata of variable {name!r} is unreadable "
                              f"({type(exc).__name__}); a resume cannot repair it, remove the store to start "
                              "again") from None


class CaseWriter:
    """Commits finished cases into an open store: a case's values with their checksum, then its
    ``done`` flag (a separate write: the commit point, so that a kill between the two leaves a
    case that a resume recomputes).  The Zarr group's arrays are opened once, and each write goes
    to zarr's I/O loop in one round trip; an xarray region write per case re-read the store's
    metadata each time (~40 ms a case, measured: 20 % of a 0.2 s sweep case)."""

    def __init__(self, store):
        import zarr
        group = zarr.open_group(str(store), mode="r+", zarr_format=2, use_consolidated=False)
        self.arrays = {name: group[name] for name in group.array_keys()}     # metadata read once

    def commit(self, index, values: dict, ok: bool):
        """Write ``values`` (``{name: value in its stored dtype}``) and their checksum at ``index``,
        then the done flag (1 if ``ok``, else 2)."""
        width = checksum_width(len(values))
        checksum = np.array(case_checksum({k: np.asarray(v) for k, v in values.items()}).encode(), dtype=f"S{width}")
        self._set_all(index, dict(values, checksum=checksum))
        self._set_all(index, {"done": np.int8(1 if ok else 2)})

    def _set_all(self, index, values):
        """Every value written concurrently in one round trip (a synchronous assignment each cost
        ~2.5 ms of thread hand-off, measured)."""
        import asyncio

        from zarr.core.sync import sync

        async def _all():
            await asyncio.gather(*(self.arrays[name].async_array.setitem(index, np.asarray(v))
                                   for name, v in values.items()))
        sync(_all())


def verify(store, shape, names):
    """Check every finished case of ``store``; ``names`` are the variables written per case.

    Returns ``(flags, damaged)``: the ``done`` flags (0 missing, 1 done, 2 failed) with every damaged
    or unreadable case set to 0, and a list of ``(case index, variable, reason)``.
    """
    check_metadata(store, names)
    g = open_group(store)
    damaged = []
    flags = np.zeros(shape, dtype=np.int8)
    try:
        flags[...] = g["done"][...]
    except Exception:  # noqa: BLE001 - an unreadable chunk: read the flags case by case
        for idx in itertools.product(*(range(n) for n in shape)):
            try:
                flags[idx] = g["done"][idx]
            except Exception as exc:  # noqa: BLE001
                damaged.append((idx, "done", f"unreadable ({type(exc).__name__})"))
                flags[idx] = 0
    if not flags.any():                  # nothing finished (a new store): nothing to check
        return flags, damaged
    names = sorted(names)
    whole = {}
    for name in names:
        try:
            whole[name] = g[name][...]
        except Exception:  # noqa: BLE001 - read this variable case by case below
            whole[name] = None
    try:
        sums = g["checksum"][...]
    except Exception:  # noqa: BLE001
        sums = None
    for idx in itertools.product(*(range(n) for n in shape)):
        if flags[idx] == 0:
            continue
        vals, bad = {}, None
        for name in names:
            try:
                raw = whole[name][idx] if whole[name] is not None else g[name][idx]
                vals[name] = np.asarray(raw, dtype=g[name].dtype)         # a bytes scalar keeps its width
            except Exception as exc:  # noqa: BLE001
                bad = (name, f"unreadable ({type(exc).__name__})")
                break
        if bad is None:
            try:
                stored = (sums[idx] if sums is not None else g["checksum"][idx])
            except Exception as exc:  # noqa: BLE001
                bad = ("checksum", f"unreadable ({type(exc).__name__})")
            else:
                stored = stored.decode() if isinstance(stored, bytes) else str(stored)
                now = case_checksum(vals)
                if stored != now:
                    per_s, per_n = stored[CHECKSUM_LEN:], now[CHECKSUM_LEN:]
                    culprit = [n for k, n in enumerate(names) if per_s[4 * k:4 * k + 4] != per_n[4 * k:4 * k + 4]]
                    bad = (", ".join(culprit) or "values",
                           "values do not match the case's checksum (a chunk was deleted or altered)")
        if bad is not None:
            damaged.append((idx, *bad))
            flags[idx] = 0
    return flags, damaged


def clear_damaged_chunks(store, damaged):
    """Rewrite, with the variable's fill value, every chunk that holds a damaged case of a damaged
    variable (``damaged`` as :func:`verify` returns it), so that the cases can be written again
    into a store whose chunks hold several cases (a write into a chunk reads it first, and a
    truncated chunk cannot be read).  Every case of such a chunk was flagged by :func:`verify`,
    since none of its values could be read or matched its checksum; a 1-D ``case`` layout."""
    import zarr
    g = zarr.open_group(str(store), mode="r+", zarr_format=2, use_consolidated=False)
    todo = {}
    for idx, var, _ in damaged:
        for name in str(var).split(", "):
            if name in g:
                todo.setdefault(name, set()).add(int(idx[0]))
    for name, cases in sorted(todo.items()):
        arr = g[name]
        size, n = arr.chunks[0], arr.shape[0]
        fill = arr.fill_value if arr.fill_value is not None else 0
        for c in sorted({i // size for i in cases}):
            a, b = c * size, min((c + 1) * size, n)
            arr[a:b] = np.full(b - a, fill, dtype=arr.dtype)
