"""Transmission paths: from each planet's ring-mesh force to the housing accelerometer.

A sensor fixed on the housing hears the ring-planet mesh forces through the structure between
them, and that structure sees each planet from where the planet is: the path depends on the
planet's angular distance delta from the sensor (measured in the direction of carrier rotation,
the convention of :mod:`epicycle.signals.sensor`).  Three paths, one object each:

* :class:`MassScalePath` (``path = "mass-scale"``): a(t) = sum_n w(delta_n) F_n(t) / m_path, the
  planet-pass window over an effective mass.  Frequency-flat: every level scales with m_path.
* :class:`FrequencyResponsePath` (``path = "frf"``): a complex frequency response H(f, delta)
  [m/s^2 per N], measured or computed, read from a file (:func:`read_frf`).  Each planet's force
  is shared between the two neighbouring angles of the table's grid (linear weights), so a force
  emitted at a grid angle passes exactly through that angle's response; each grid angle's source
  is then filtered by its H (FFT; ``path_mode = "at-rest"``, zero-padded: the path at rest before
  the record's first sample, or ``"periodic"``: the record taken as one period of a steady state).
* :class:`ModalHousingPath` (``path = "modal"``): a few housing modes r with frequency f_r, damping
  ratio zeta_r, modal mass m_r and mode-shape values phi_r(delta) at the ring-mesh positions and
  s_r at the sensor: m_r (q_r'' + 2 zeta_r w_r q_r' + w_r^2 q_r) = sum_n phi_r(delta_n) F_n(t),
  a(t) = sum_r s_r q_r''.  Integrated after the gear model (the housing does not act back on the
  gears) exactly for forces cubic between samples (:func:`cubic_hold_response`), from rest at
  the record's first sample.

Every path is linear in the forces and time-invariant at a fixed position, so the planetary
sideband rules of McFadden & Smith (1985) and Inalpolat & Kahraman (2009) follow from the train's
symmetry whatever the path (docs/model.md section 15).

References
----------
McFadden PD, Smith JD. An explanation for the asymmetry of the modulation sidebands about the
tooth meshing frequency in epicyclic gear vibration. Proc IMechE C 1985;199(1):65-70.
Inalpolat M, Kahraman A. A theoretical and experimental investigation of modulation sidebands of
planetary gear sets. J Sound Vib 2009;323:677-696.
Ewins DJ. Modal testing: theory, practice and application. 2nd ed. Research Studies Press; 2000
(receptance, accelerance and the modal sum).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from epicycle.errors import ConfigError, check_int, check_range

__all__ = ["PATH_KINDS", "MassScalePath", "FrequencyResponsePath", "HousingMode", "ModalHousingPath",
           "read_frf", "write_frf", "modal_frf", "sdof_accelerance", "angle_weights", "path_from_table"]

PATH_KINDS = ("mass-scale", "frf", "modal")
PATH_MODES = ("at-rest", "periodic")
TWO_PI = 2 * math.pi


def sdof_accelerance(f, frequency, damping, mass=1.0):
    """Accelerance [m/s^2 per N] of a single-degree-of-freedom system at ``f`` [Hz]:
    -w^2 / (m (w_n^2 - w^2 + 2 i zeta w_n w)), w = 2 pi f, w_n = 2 pi ``frequency`` (Ewins 2000)."""
    w = TWO_PI * np.asarray(f, dtype=float)
    wn = TWO_PI * frequency
    return -w ** 2 / (mass * (wn ** 2 - w ** 2 + 2j * damping * wn * w))


def angle_weights(x, grid):
    """Linear (hat) weights of the angles ``x`` [rad] on the periodic ``grid`` [rad, increasing in
    [0, 2 pi), first 0]: (index of the grid angle below, index above, weight of the one above)."""
    x = np.mod(np.asarray(x, dtype=float), TWO_PI)
    A = grid.size
    if A == 1:
        z = np.zeros(x.shape, dtype=np.intp)
        return z, z, np.zeros(x.shape)
    j = np.clip(np.searchsorted(grid, x, side="right") - 1, 0, A - 1)
    upper = np.append(grid[1:], TWO_PI)
    u = (x - grid[j]) / (upper[j] - grid[j])
    return j, (j + 1) % A, np.clip(u, 0.0, 1.0)


def _periodic_interp(x, angles, values):
    """Values of a periodic table (angles [rad] in [0, 2 pi), first 0) at ``x`` [rad], linearly."""
    j0, j1, u = angle_weights(x, angles)
    return (1 - u) * values[j0] + u * values[j1]


# ---------------------------------------------------------------------------------------- paths
@dataclass(frozen=True)
class MassScalePath:
    """The planet-pass window over an effective mass: a = sum_n w(delta_n) F_n / m_path.

    ``mass`` [kg]; ``None``: the lateral model's ring mass (the torsional model needs a value).
    """

    mass: float | None = None
    kind = "mass-scale"

    def __post_init__(self):
        if self.mass is not None:
            check_range("sensor.path_mass_kg", self.mass, 0, 1e6, lo_open=True, unit="kg")

    def acceleration(self, t, delta, forces, window, mass=None):
        m = self.mass if self.mass is not None else mass
        if m is None:
            raise ConfigError("sensor.path_mass_kg: needed for path = 'mass-scale' on the torsional model "
                              "(accepted: (0, 1e6] kg; the lateral model's default is its ring mass)")
        return np.sum(window * forces, axis=1) / m

    def describe(self, mass=None) -> dict:
        m = self.mass if self.mass is not None else mass
        return {"path": self.kind, "path_mass_kg": float(m) if m is not None else "unset"}

    def fingerprint(self) -> str:
        return f"mass-scale:{self.mass!r}"


@dataclass(frozen=True, eq=False)
class FrequencyResponsePath:
    """A complex frequency response H(f, delta) [m/s^2 per N] from a ring-mesh force at the angular
    distance delta from the sensor to the sensor's acceleration.

    Parameters
    ----------
    frequency : ndarray (F,)
        [Hz], strictly increasing, >= 0.  H is linear in frequency between rows and zero outside.
    angle : ndarray (A,)
        [rad], strictly increasing in [0, 2 pi), first 0 (periodic: the last step closes the circle).
    response : ndarray (F, A), complex
        H [m/s^2 per N].
    mode : str
        ``"at-rest"`` (zero-padded: the path at rest before the record's first sample, so the
        record starts with the path's transient) or ``"periodic"`` (circular: the record is one
        period of a steady state).  The FFT filter is the band-limited continuous path: its
        ringing reaches a little before the record's end (docs/model.md section 15).
    source : str
        Where the table came from (a file name), recorded in results.
    """

    frequency: np.ndarray
    angle: np.ndarray
    response: np.ndarray
    mode: str = "at-rest"
    source: str = "<array>"
    kind = "frf"

    def __post_init__(self):
        f, a, h = (np.asarray(v) for v in (self.frequency, self.angle, self.response))
        check_frf_grid(f, np.degrees(a), h, "sensor.path_file")
        if self.mode not in PATH_MODES:
            raise ConfigError(f"sensor.path_mode = {self.mode!r}: not known (accepted: "
                              f"{', '.join(map(repr, PATH_MODES))})")
        object.__setattr__(self, "frequency", f.astype(float))
        object.__setattr__(self, "angle", a.astype(float))
        object.__setattr__(self, "response", h.astype(complex))

    def response_at(self, f):
        """H at the frequencies ``f`` [Hz] (F', A): linear in real and imaginary parts, zero outside."""
        f = np.asarray(f, dtype=float)
        out = np.zeros((f.size, self.angle.size), dtype=complex)
        inside = (f >= self.frequency[0]) & (f <= self.frequency[-1])
        for j in range(self.angle.size):
            h = self.response[:, j]
            out[inside, j] = np.interp(f[inside], self.frequency, h.real) + 1j * np.interp(f[inside], self.frequency, h.imag)
        return out

    def acceleration(self, t, delta, forces, window=None, mass=None):
        import scipy.fft
        t = np.asarray(t, dtype=float)
        n = t.size
        dt = (t[-1] - t[0]) / (n - 1)
        nfft = n if self.mode == "periodic" else scipy.fft.next_fast_len(2 * n, real=True)
        H = self.response_at(np.fft.rfftfreq(nfft, dt))
        j0, j1, u = angle_weights(delta, self.angle)
        F = np.asarray(forces, dtype=float)
        Y = np.zeros(nfft // 2 + 1, dtype=complex)
        for j in range(self.angle.size):
            s = np.sum(np.where(j0 == j, (1 - u) * F, 0.0) + np.where(j1 == j, u * F, 0.0), axis=1)
            if np.any(s):
                Y += H[:, j] * scipy.fft.rfft(s, nfft)
        return scipy.fft.irfft(Y, nfft)[:n]

    def describe(self, mass=None) -> dict:
        return {"path": self.kind, "path_file": self.source, "path_mode": self.mode,
                "path_band_hz": [float(self.frequency[0]), float(self.frequency[-1])],
                "path_angles": int(self.angle.size)}

    def fingerprint(self) -> str:
        return _digest("frf", self.mode, self.frequency, self.angle, self.response.real, self.response.imag)


@dataclass(frozen=True, eq=False)
class HousingMode:
    """One housing mode: ``frequency`` [Hz], ``damping`` ratio, ``modal_mass`` [kg], the mode shape
    at the ring-mesh positions (a periodic table: ``shape_angle`` [rad] from the sensor, first 0,
    and ``shape_value``; or ``nodal_diameters`` n: phi = cos(n delta), a ring mode with an antinode
    at the sensor), and ``sensor_shape`` at the sensor (``None``: the shape at delta = 0)."""

    frequency: float
    damping: float
    modal_mass: float = 1.0
    shape_angle: np.ndarray = field(default_factory=lambda: np.zeros(1))
    shape_value: np.ndarray = field(default_factory=lambda: np.ones(1))
    sensor_shape: float | None = None
    nodal_diameters: int | None = None

    def __post_init__(self):
        check_range("sensor.modes.frequency_hz", self.frequency, 0, 1e7, lo_open=True, unit="Hz")
        check_range("sensor.modes.damping_ratio", self.damping, 0, 1, lo_open=True, hi_open=True)
        check_range("sensor.modes.modal_mass_kg", self.modal_mass, 0, 1e9, lo_open=True, unit="kg")
        a, v = np.atleast_1d(np.asarray(self.shape_angle, float)), np.atleast_1d(np.asarray(self.shape_value, float))
        if a.shape != v.shape:
            raise ConfigError("sensor.modes.shape: one value per angle")
        check_angle_grid(np.degrees(a), "sensor.modes.shape")
        if not np.all(np.isfinite(v)):
            raise ConfigError("sensor.modes.shape: non-finite value (accepted: finite numbers)")
        object.__setattr__(self, "shape_angle", a)
        object.__setattr__(self, "shape_value", v)
        if self.nodal_diameters is not None:
            check_int("sensor.modes.nodal_diameters", self.nodal_diameters, 0, 1000)
        s = float(self.shape(0.0)) if self.sensor_shape is None else \
            check_range("sensor.modes.sensor_shape", self.sensor_shape, -1e6, 1e6)
        object.__setattr__(self, "sensor_shape", s)

    def shape(self, delta):
        """phi_r at the angular distances ``delta`` [rad]."""
        if self.nodal_diameters is not None:
            return np.cos(self.nodal_diameters * np.asarray(delta, dtype=float))
        return _periodic_interp(delta, self.shape_angle, self.shape_value)

    def state_space(self):
        """(A, B, C, D) of q'' with the modal force as input: x = (q, q')."""
        w = TWO_PI * self.frequency
        A = np.array([[0.0, 1.0], [-w * w, -2 * self.damping * w]])
        B = np.array([[0.0], [1.0 / self.modal_mass]])
        return A, B, A[1:2, :].copy(), B[1:2, :].copy()


@dataclass(frozen=True, eq=False)
class ModalHousingPath:
    """A housing of a few modes (:class:`HousingMode`) driven by the ring-mesh forces."""

    modes: tuple
    mode: str = "at-rest"
    kind = "modal"

    def __post_init__(self):
        if not self.modes:
            raise ConfigError("sensor.modes: path = 'modal' needs at least one [[sensor.modes]] table")
        if self.mode not in PATH_MODES:
            raise ConfigError(f"sensor.path_mode = {self.mode!r}: not known (accepted: "
                              f"{', '.join(map(repr, PATH_MODES))})")

    def acceleration(self, t, delta, forces, window=None, mass=None):
        """``"at-rest"``: each mode integrated in time from rest at the first sample, the force
        cubic between samples (:func:`cubic_hold_response`, error O((w dt)^4) at a line of
        frequency w); ``"periodic"``: the record as one period of a steady state, each mode's
        force filtered by its exact accelerance at the record's harmonics."""
        t = np.asarray(t, dtype=float)
        dt = (t[-1] - t[0]) / (t.size - 1)
        F = np.asarray(forces, dtype=float)
        out = np.zeros(t.size)
        for m in self.modes:
            g = np.sum(m.shape(delta) * F, axis=1)
            if self.mode == "periodic":
                G = sdof_accelerance(np.fft.rfftfreq(t.size, dt), m.frequency, m.damping, m.modal_mass)
                out += m.sensor_shape * np.fft.irfft(G * np.fft.rfft(g), t.size)
            else:
                out += m.sensor_shape * cubic_hold_response(m.state_space(), dt, g)
        return out

    def describe(self, mass=None) -> dict:
        return {"path": self.kind, "path_mode": self.mode, "path_modes_hz": [float(m.frequency) for m in self.modes],
                "path_modes_damping": [float(m.damping) for m in self.modes]}

    def fingerprint(self) -> str:
        return _digest("modal", self.mode, *[np.array([m.frequency, m.damping, m.modal_mass, m.sensor_shape,
                                            -1 if m.nodal_diameters is None else m.nodal_diameters]) for m in self.modes],
                       *[np.concatenate([m.shape_angle, m.shape_value]) for m in self.modes])

    def frf(self, frequency, angle):
        """The path's H(f, delta) on a grid (``frequency`` [Hz], ``angle`` [rad]): the modal sum."""
        return modal_frf(self.modes, frequency, angle)


def _cubic_coefficients(u):
    """Coefficients (T-1, 4) of the cubic u_k(s) = sum_p c_p s^p, s in [0, 1], through the four
    samples around each interval (nodes -1, 0, 1, 2; one-sided at the ends)."""
    T = u.size
    if T < 4:
        raise ConfigError(f"sensor.path = 'modal': a record of {T} samples (accepted: at least 4)")
    def inverse(nodes):
        return np.linalg.inv(np.vander(np.asarray(nodes, dtype=float), 4, increasing=True))
    k = np.arange(1, T - 2)
    c = np.empty((T - 1, 4))
    c[1:T - 2] = np.column_stack([u[k - 1], u[k], u[k + 1], u[k + 2]]) @ inverse([-1, 0, 1, 2]).T
    c[0] = inverse([0, 1, 2, 3]) @ u[:4]
    c[T - 2] = inverse([-2, -1, 0, 1]) @ u[T - 4:]
    return c


def cubic_hold_response(system, dt, u):
    """Output of x' = A x + B u, y = C x + D u (one input, one output) from rest, x(0) = 0, for
    ``u`` sampled every ``dt`` and taken between samples as the cubic through its four nearest
    samples (error O(dt^4) for a smooth force).

    Over a step x_(k+1) = Phi x_k + sum_p G_p c_kp with Phi = e^(A dt) and
    G_p = int_0^dt e^(A (dt - s)) B (s / dt)^p ds, all blocks of one matrix exponential (A with a
    chain of integrators); the recursion runs in Phi's eigenvectors as first-order filters
    (scipy's ``lfilter``)."""
    import scipy.linalg
    import scipy.signal
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in system)
    n = A.shape[0]
    M = np.zeros((n + 4, n + 4))
    M[:n, :n], M[:n, n] = A, B[:, 0]
    M[n:n + 3, n + 1:n + 4] = np.eye(3)
    E = scipy.linalg.expm(M * dt)
    G = np.column_stack([E[:n, n + p] * math.factorial(p) / dt ** p for p in range(4)])    # (n, 4)
    u = np.asarray(u, dtype=float)
    v = _cubic_coefficients(u) @ G.T                                       # (T-1, n)
    lam, P = np.linalg.eig(E[:n, :n])
    r = np.linalg.solve(P, v.T.astype(complex))                            # (n, T-1)
    w = np.zeros((n, u.size), dtype=complex)
    for i in range(n):
        w[i, 1:] = scipy.signal.lfilter([1.0], [1.0, -lam[i]], r[i])
    x = (P @ w).real
    return (C @ x)[0] + D[0, 0] * u


def _digest(*parts) -> str:
    import hashlib
    h = hashlib.sha256()
    for part in parts:
        h.update(part.encode() if isinstance(part, str) else np.ascontiguousarray(part, dtype=float).tobytes())
    return h.hexdigest()[:20]


def modal_frf(modes, frequency, angle):
    """H(f, delta) = sum_r s_r phi_r(delta) A_r(f) of housing modes, A_r the modal accelerance
    (:func:`sdof_accelerance`); shape (len(frequency), len(angle))."""
    f = np.asarray(frequency, dtype=float)
    out = np.zeros((f.size, np.size(angle)), dtype=complex)
    for m in modes:
        out += m.sensor_shape * np.outer(sdof_accelerance(f, m.frequency, m.damping, m.modal_mass), m.shape(angle))
    return out


# ------------------------------------------------------------------------------ files and checks
def check_angle_grid(angle_deg, field_name):
    """Refuse an angle grid [deg] that is not strictly increasing from 0 in [0, 360) or does not
    cover the circle (its closing step, last to 360, wider than its widest step)."""
    a = np.asarray(angle_deg, dtype=float)
    if a.ndim != 1 or a.size < 1:
        raise ConfigError(f"{field_name}: no angles (accepted: a grid from 0 deg)")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{field_name}: non-finite angle (accepted: finite, from 0 to below 360 deg)")
    if a[0] != 0 or a[-1] >= 360 or np.any(np.diff(a) <= 0):
        raise ConfigError(f"{field_name}: angles {a[0]:g}..{a[-1]:g} deg (accepted: strictly increasing from 0 "
                          "to below 360 deg)")
    if a.size > 1 and 360 - a[-1] > np.max(np.diff(a)) * (1 + 1e-9):
        raise ConfigError(f"{field_name}: the angle grid 0..{a[-1]:g} deg does not cover 360 deg (accepted: a "
                          "closing step, last angle to 360, no wider than the widest step)")


def check_frf_grid(frequency, angle_deg, response, field_name):
    """Refuse a frequency-response table of the wrong shape, non-finite values, frequencies that
    do not increase, or an angle grid that does not cover 360 deg (:func:`check_angle_grid`)."""
    f, h = np.asarray(frequency), np.asarray(response)
    if f.ndim != 1 or f.size < 2:
        raise ConfigError(f"{field_name}: {f.size} frequencies (accepted: at least 2)")
    if h.shape != (f.size, np.size(angle_deg)):
        raise ConfigError(f"{field_name}: response of shape {h.shape}, expected (frequencies, angles) = "
                          f"({f.size}, {np.size(angle_deg)})")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(h))):
        raise ConfigError(f"{field_name}: non-finite value (accepted: finite frequencies and responses)")
    if f[0] < 0 or np.any(np.diff(f) <= 0):
        raise ConfigError(f"{field_name}: frequencies not increasing from >= 0 Hz (accepted: strictly increasing, "
                          ">= 0 Hz)")
    check_angle_grid(angle_deg, field_name)


FRF_COLUMNS = ("frequency_hz", "angle_deg", "real", "imag")


def write_frf(path, frequency, angle_deg, response) -> Path:
    """Write H(f, delta) as CSV (rows frequency_hz, angle_deg, real, imag, frequency-major) or, for
    a ``.nc`` name, netCDF (variables ``real``, ``imag`` on ``frequency_hz`` x ``angle_deg``)."""
    f, a, h = np.asarray(frequency, float), np.asarray(angle_deg, float), np.asarray(response, complex)
    check_frf_grid(f, a, h, str(path))
    p = Path(path)
    if p.suffix.lower() in (".nc", ".nc4"):
        import xarray as xr
        dims = ("frequency_hz", "angle_deg")
        xr.Dataset({"real": (dims, h.real, {"units": "m s-2 N-1"}), "imag": (dims, h.imag, {"units": "m s-2 N-1"})},
                   coords={"frequency_hz": f, "angle_deg": a},
                   attrs={"description": "transmission path H(f, angle from the sensor)"}).to_netcdf(p)
        return p
    F, A = np.meshgrid(f, a, indexing="ij")
    rows = np.column_stack([F.ravel(), A.ravel(), h.real.ravel(), h.imag.ravel()])
    np.savetxt(p, rows, delimiter=",", header=",".join(FRF_COLUMNS), comments="", fmt="%.17g")
    return p


def read_frf(path, mode="at-rest") -> FrequencyResponsePath:
    """Read a transmission path H(f, delta) from CSV or netCDF (:func:`write_frf`'s layouts);
    refuse a malformed table with one line naming the file and what is wrong."""
    p = Path(path)
    src = f"sensor.path_file {str(path)!r}"
    if not p.is_file():
        raise ConfigError(f"{src}: no such file")
    if p.suffix.lower() in (".nc", ".nc4"):
        import xarray as xr
        try:
            ds = xr.load_dataset(p)
        except Exception as exc:  # noqa: BLE001
            raise ConfigError(f"{src}: not a readable netCDF file ({type(exc).__name__})") from None
        missing = [v for v in ("real", "imag") if v not in ds]
        if missing:
            raise ConfigError(f"{src}: no variable {missing[0]!r} (accepted: 'real', 'imag' on frequency_hz x angle_deg)")
        if ds["real"].dims != ("frequency_hz", "angle_deg") or ds["imag"].dims != ("frequency_hz", "angle_deg"):
            raise ConfigError(f"{src}: 'real' and 'imag' must have dims (frequency_hz, angle_deg), got "
                              f"{ds['real'].dims} and {ds['imag'].dims}")
        f, a = ds["frequency_hz"].values, ds["angle_deg"].values
        if f.dtype.kind not in "iuf" or a.dtype.kind not in "iuf":
            raise ConfigError(f"{src}: frequency_hz and angle_deg must be numbers")
        h = ds["real"].values + 1j * ds["imag"].values
    else:
        f, a, h = _read_frf_csv(p, src)
    check_frf_grid(f, a, h, src)
    return FrequencyResponsePath(f, np.radians(a), h, mode=mode, source=p.name)


def _read_frf_csv(p, src):
    try:
        text = p.read_text()
    except (UnicodeDecodeError, OSError) as exc:
        raise ConfigError(f"{src}: not a readable text file ({type(exc).__name__})") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ConfigError(f"{src}: empty file")
    head = [c.strip().lower() for c in lines[0].split(",")]
    if tuple(head) != FRF_COLUMNS:
        raise ConfigError(f"{src}: header {','.join(head)!r} (accepted: {','.join(FRF_COLUMNS)})")
    rows = []
    for i, ln in enumerate(lines[1:], start=2):
        cells = ln.split(",")
        if len(cells) != 4:
            raise ConfigError(f"{src}: line {i} has {len(cells)} columns (accepted: 4, {','.join(FRF_COLUMNS)})")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise ConfigError(f"{src}: line {i} is not numeric") from None
    if not rows:
        raise ConfigError(f"{src}: no data rows")
    r = np.array(rows)
    if not np.all(np.isfinite(r)):
        raise ConfigError(f"{src}: non-finite value (accepted: finite frequencies and responses)")
    f_col = r[:, 0]
    if np.any(np.diff(f_col) < 0):
        raise ConfigError(f"{src}: frequencies not increasing (accepted: rows sorted by frequency, then angle)")
    f = np.unique(f_col)
    A = r.shape[0] // f.size
    if A * f.size != r.shape[0] or np.any(np.bincount(np.searchsorted(f, f_col)) != A):
        raise ConfigError(f"{src}: {r.shape[0]} rows are not a full grid of {f.size} frequencies x angles "
                          "(accepted: every angle at every frequency)")
    ang = r[:, 1].reshape(f.size, A)
    if np.any(ang != ang[0]):
        raise ConfigError(f"{src}: the angles differ between frequencies (accepted: one angle grid)")
    return f, ang[0], (r[:, 2] + 1j * r[:, 3]).reshape(f.size, A)


# ---------------------------------------------------------------------------------------- config
def _mode_from_table(i, m):
    name = f"sensor.modes[{i}]"
    if not isinstance(m, dict):
        raise ConfigError(f"{name}: expected a table (frequency_hz, damping_ratio, modal_mass_kg, shape or "
                          "nodal_diameters, sensor_shape)")
    known = {"frequency_hz", "damping_ratio", "modal_mass_kg", "shape", "nodal_diameters", "sensor_shape"}
    for key in m:
        if key not in known:
            raise ConfigError(f"{name}.{key}: not a key of a housing mode (accepted: {', '.join(sorted(known))})")
    for key in ("frequency_hz", "damping_ratio"):
        if key not in m:
            raise ConfigError(f"{name}.{key}: missing")
    if "shape" in m and "nodal_diameters" in m:
        raise ConfigError(f"{name}: give shape or nodal_diameters, not both")
    if "shape" in m:
        rows = m["shape"]
        if not (isinstance(rows, list) and rows and all(isinstance(r, list) and len(r) == 2 for r in rows)):
            raise ConfigError(f"{name}.shape: expected rows [[angle_deg, value], ...] from 0 deg")
        ang = [check_range(f"{name}.shape", r[0], 0, 360, hi_open=True, unit="deg") for r in rows]
        val = [check_range(f"{name}.shape", r[1], -1e6, 1e6) for r in rows]
        nd = None
    else:       # an n-diameter ring mode with an antinode at the sensor: phi = cos(n delta)
        ang, val, nd = [0.0], [1.0], check_int(f"{name}.nodal_diameters", m.get("nodal_diameters", 0), 0, 1000)
    try:
        return HousingMode(frequency=m["frequency_hz"], damping=m["damping_ratio"],
                           modal_mass=m.get("modal_mass_kg", 1.0), shape_angle=np.radians(ang),
                           shape_value=np.array(val), sensor_shape=m.get("sensor_shape"), nodal_diameters=nd)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("sensor.modes", name, 1)) from None


def path_from_table(sn: dict, folder=None):
    """The transmission path of a configuration's ``[sensor]`` table (``path``, ``path_mass_kg``,
    ``path_file``, ``path_mode``, ``[[sensor.modes]]``); ``folder``: where relative files are."""
    kind = sn.get("path", "mass-scale")
    if kind not in PATH_KINDS:
        raise ConfigError(f"sensor.path = {kind!r}: not known (accepted: {', '.join(map(repr, PATH_KINDS))})")
    owners = {"path_mass_kg": ("mass-scale",), "path_file": ("frf",), "modes": ("modal",), "path_mode": ("frf", "modal")}
    for key, kinds in owners.items():
        if key in sn and kind not in kinds:
            raise ConfigError(f"sensor.{key}: only with sensor.path = {' or '.join(map(repr, kinds))} (this sensor's "
                              f"path: {kind!r})")
    if kind == "mass-scale":
        return MassScalePath(sn.get("path_mass_kg"))
    mode = sn.get("path_mode", "at-rest")
    if mode not in PATH_MODES:
        raise ConfigError(f"sensor.path_mode = {mode!r}: not known (accepted: {', '.join(map(repr, PATH_MODES))})")
    if kind == "frf":
        if "path_file" not in sn:
            raise ConfigError("sensor.path_file: needed for sensor.path = 'frf' (a CSV or netCDF table of H(f, angle))")
        p = Path(sn["path_file"])
        if not p.is_absolute() and folder is not None:
            p = Path(folder) / p
        return read_frf(p, mode=mode)
    modes = sn.get("modes")
    if not isinstance(modes, list) or not modes:
        raise ConfigError("sensor.modes: path = 'modal' needs at least one [[sensor.modes]] table")
    return ModalHousingPath(tuple(_mode_from_table(i, m) for i, m in enumerate(modes)), mode=mode)
