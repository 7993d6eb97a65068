"""The sweep store's life: atomic creation, a writer lock, the spec's digest, per-case checksums.

* **Creation** is crash-consistent from the first byte: the skeleton is written under a hidden
  temporary name beside the store and renamed into place (an atomic directory rename), so a store
  either does not exist or is complete; temporaries left by a killed creator are removed.
* **Lock**: ``<store>.lock`` beside the store, held by an OS lock (``flock``) that ends with its
  process; the file names the writer's host and pid.  A second writer is refused (one line); the
  lock of a process that is gone (SIGKILL) is free.
* **Digest**: the store records the SHA-256 of the spec's full content (base configuration, axes,
  cases, random fields, seed, run options, and the content of every input file its cases read, e.g.
  a ``crack.shift_table``) and the epicycle version; a resume with another spec, a changed input file
  (named) or another version is refused (one line).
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

from epicycle.errors import ConfigError
from epicycle.strict_json import dumps

__all__ = ["verify_static", "repair_static", "static_checksums", "check_files", "spec_digest", "spec_input_files", "changed_input", "input_file_digests", "create_store", "StoreLock", "case_checksum", "checksum_width", "verify", "CHECKSUM_LEN",
           "CaseWriter"]

CHECKSUM_LEN = 16           # hex characters of the per-case BLAKE2b digest (8 bytes)


def input_file_digests(paths) -> dict:
    """{resolved path: SHA-256 of its content} of the input files a spec's cases read."""
    out = {}
    for p in paths:
        try:
            out[str(p)] = hashlib.sha256(Path(p).read_bytes()).hexdigest()
        except OSError as exc:
            raise ConfigError(f"input file {str(p)!r}: cannot be read ({exc.strerror})") from None
    return out


def spec_input_files(spec) -> dict:
    """The input files of a sweep or study spec, with their content hashes: the base configuration's
    and those named by the spec's own values (``crack.shift_table`` axes, cases or populations)."""
    paths = list(spec.base.input_files())
    values = []
    for name, vals in (getattr(spec, "axes", None) or {}).items():
        if name == "crack.shift_table":
            values += list(vals)
    for case in getattr(spec, "cases", None) or ():
        if isinstance(case, dict) and "crack.shift_table" in case:
            values.append(case["crack.shift_table"])
    for v in dict.fromkeys(values):
        paths += spec.base.replace({"crack.shift_table": v}).input_files()
    for pop in getattr(spec, "populations_", ()):
        paths += [Path(f) for f, _ in pop.files]
    return input_file_digests(dict.fromkeys(paths))


def changed_input(recorded_json: str | None, spec) -> str | None:
    """The first input file whose content differs from the store's record (None: none does)."""
    import json
    try:
        before = json.loads(recorded_json) if recorded_json else {}
    except ValueError:
        return None
    now = spec_input_files(spec)
    for path in sorted(set(before) | set(now)):
        if before.get(path) != now.get(path):
            return path
    return None


def spec_digest(spec) -> str:
    """SHA-256 of everything in a :class:`~epicycle.diagnosis.sweep.SweepSpec` (or a spec with a
    ``digest_content()`` method, such as :class:`~epicycle.diagnosis.detection_study.StudySpec`) that decides its results."""
    if hasattr(spec, "digest_content"):
        content = dict(spec.digest_content(), input_files=spec_input_files(spec))
        return hashlib.sha256(dumps(content, sort_keys=True).encode()).hexdigest()
    content = {"input_files": spec_input_files(spec), "base": spec.base.to_toml(), "axes": spec.axes, "cases": list(spec.cases),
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
    """The writer lock of a store: ``<store>.lock`` beside it, held by an OS lock (``flock``) on the
    open file, which the kernel releases when its process ends however it ends (no stale lock to
    judge: a SIGKILLed holder's file is simply taken).  The holder writes its host and pid into the
    file for the refusal's message.  After taking the lock a process checks that the path still
    names the file it locked (a releaser unlinks it), so that two processes never hold it at once."""

    def __init__(self, store):
        self.store = Path(store)
        self.path = self.store.with_name(self.store.name + ".lock")
        self.held = False
        self._fd = None

    def acquire(self):
        import fcntl
        for _ in range(100):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_RDWR, 0o644)
            except OSError as exc:
                raise ConfigError(f"sweep store {str(self.store)!r}: cannot create its lock {self.path.name} "
                                  f"({exc.strerror})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = self._read(fd)
                os.close(fd)
                host, _, pid = (holder or "? ?").partition(" ")
                raise ConfigError(f"sweep store {str(self.store)!r}: in use by process {pid} on {host} "
                                  f"(lock {self.path.name}); a second writer is refused") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:                       # unlinked by its releaser after we opened it: again
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, _owner().encode())
            self._fd, self.held = fd, True
            return self
        raise ConfigError(f"sweep store {str(self.store)!r}: could not take the lock {self.path.name}")

    @staticmethod
    def _read(fd) -> str | None:
        try:
            os.lseek(fd, 0, os.SEEK_SET)
            return os.read(fd, 256).decode("utf-8", "replace").strip() or None
        except OSError:
            return None

    def _holder(self):
        try:
            return self.path.read_text(errors="replace").strip() or None
        except FileNotFoundError:
            return None

    def release(self):
        if self.held and self._fd is not None:
            self.path.unlink(missing_ok=True)          # still locked by us: no one else holds this path
            os.close(self._fd)                        # releases the flock
        self._fd, self.held = None, False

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
    template = template.copy()
    template.attrs["static_checksums_json"] = dumps(static_checksums(template))
    template.to_zarr(str(tmp), mode="w", encoding=encoding, zarr_format=2)
    try:
        os.rename(tmp, store)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        raise ConfigError(f"sweep store {str(store)!r}: exists (resume it, or write another store)") from None


def static_names(template) -> list:
    """The arrays written once at creation (coordinates, the draw of every case): every variable of
    ``template`` but the per-case ones (its ``checksum_variables``, ``done`` and ``checksum``)."""
    per_case = set(str(template.attrs.get("checksum_variables", "")).split(",")) | {"done", "checksum"}
    return sorted(str(n) for n in template.variables if str(n) not in per_case)


def static_checksums(template) -> dict:
    """{name: BLAKE2b of its values} of the :func:`static_names` arrays."""
    return {n: _digest(n, np.asarray(template[n].values), 8) for n in static_names(template)}


def verify_static(store) -> list:
    """``(name, reason)`` of every array written at creation that is gone or altered (a deleted
    coordinate directory, a changed draw), from the store's ``static_checksums_json``."""
    import json
    g = open_group(store)
    try:
        expected = json.loads(g.attrs.get("static_checksums_json", "{}"))
    except (TypeError, ValueError):
        return [("static_checksums_json", "unreadable")]
    bad = []
    for name, digest in sorted(expected.items()):
        try:
            arr = g[name]
            now = _digest(name, np.asarray(arr[...], dtype=arr.dtype), 8)
        except Exception as exc:  # noqa: BLE001 - any reader failure: gone or damaged
            bad.append((name, f"unreadable ({type(exc).__name__})"))
            continue
        if now != digest:
            bad.append((name, "values differ from those written at creation"))
    return bad


def repair_static(store, template, damaged):
    """Rewrite the damaged creation-time arrays (``damaged`` from :func:`verify_static`) from
    ``template``, the spec's own (a resume's repair)."""
    import zarr
    g = zarr.open_group(str(store), mode="r+", zarr_format=2, use_consolidated=False)
    for name, _ in damaged:
        if name not in template.variables:
            continue
        v = np.asarray(template[name].values)
        try:
            g[name][...] = v
        except Exception:  # noqa: BLE001 - its metadata is gone too: write the array anew
            a = g.create_array(name, shape=v.shape, dtype=v.dtype, chunks=v.shape or None, overwrite=True,
                               fill_value=None)
            a.attrs["_ARRAY_DIMENSIONS"] = list(template[name].dims)
            a[...] = v


def check_files(store):
    """Refuse (one line) a store holding anything but directories and regular files: a chunk that is
    a link (to an endless device, another file) or a special file would be read without bound."""
    root = Path(store)
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st = os.lstat(p)
            import stat as _stat
            if _stat.S_ISLNK(st.st_mode) or not (_stat.S_ISDIR(st.st_mode) or _stat.S_ISREG(st.st_mode)):
                raise ConfigError(f"store {str(root)!r}: {str(p.relative_to(root))!r} is a link or not a regular file "
                                  "(a store holds only regular files); remove it, and a resume recomputes its cases")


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
    check_files(store)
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
    for idx in zip(*np.nonzero((flags < 0) | (flags > 2))):
        damaged.append((tuple(int(i) for i in idx), "done", f"invalid flag {int(flags[idx])} (accepted: 0, 1, 2)"))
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
                stored = stored.decode("ascii", "replace") if isinstance(stored, bytes) else str(stored)
                now = case_checksum(vals)
                if len(stored) != len(now) or any(ch not in "0123456789abcdef" for ch in stored):
                    bad = ("checksum", "the stored checksum is not a checksum (its chunk was altered)")
                elif stored != now:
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
