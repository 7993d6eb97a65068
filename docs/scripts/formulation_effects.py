"""What each difference between the printed equations and the Lagrangian model does.

    python docs/scripts/formulation_effects.py

Builds the fan2016 train (50 % torque, healthy) with the Lagrangian matrices, then changes one
thing at a time towards Eq. (5)-(7)/(18) as printed, and reports the modes of the mean linear
system, the torque left on the rigid-body mode, and what a 0.2 s simulation does.  Output is
quoted in docs/model.md section 4.
"""

import math
import warnings
from dataclasses import replace

import numpy as np

import epicycle
from epicycle.analysis.modal import system_modes
from epicycle.model.system import System
from epicycle.model.torsional import equation_matrices
from epicycle.solvers.methods import Dopri5

warnings.simplefilter("ignore")
cfg = epicycle.load_preset("fan2016")
tr = cfg.train
base = System.from_config(cfg, warn=False)
M_l, G_l, H_l = equation_matrices(tr, "lagrange")
M_p, G_p, H_p = equation_matrices(tr, "paper")
N = tr.n_planets
ca = math.cos(tr.pressure_angle)

H_cos = H_l.copy()
H_cos[1, N:] *= ca                     # carrier equation: r_br cos(alpha) on the ring meshes
variants = {
    "lagrange (default)": (M_l, G_l, H_l),
    "lumped carrier inertia, no planet-carrier coupling (Eq. 6)": (M_p, G_l, H_l),
    "cos(alpha) on the ring meshes in the carrier equation": (M_l, G_l, H_cos),
    "ring-mesh deflection sign of Eq. (7) with Eq. (5)'s planet equation": (M_l, G_p, np.where(np.arange(2 + N)[:, None] == 1, H_l, H_p)),
    "paper as printed (all three)": (M_p, G_p, H_p),
}
null = np.array([tr.ratio_sun_carrier, 1.0] + [tr.r_br / tr.r_bp] * N)   # Willis kinematics, per unit carrier angle
print(f"{'variant':70s} {'lowest |f| [Hz]':>16s} {'unstable modes':>15s}  0.2 s run")
spectra = {}
for name, (M, G, H) in variants.items():
    s = replace(base, M=M, G=G, H=H, formulation="lagrange" if H is H_l and G is G_l else "paper")
    s.__dict__.pop("params", None)
    res = system_modes(s)
    unstable = sum("unstable" in m.kind for m in res.modes)
    nonzero = [abs(m.frequency) for m in res.modes if m.kind != "rigid-body"]
    t_out = np.linspace(0.0, 0.2, 5)
    raw = Dopri5().integrate(s, np.zeros(2 * s.n_dof), 0.2, t_out, max_steps=10 ** 7)
    verdict = "runs 0.2 s" if raw.ok else f"stops at t = {raw.t_stop * 1e3:.2f} ms (status {raw.code})"
    print(f"{name:70s} {min(nonzero):16.1f} {unstable:15d}  {verdict}")
    spectra[name] = ", ".join(f"{m.frequency:.0f}" for m in res.modes if m.kind != "rigid-body")
print()
for name, text in spectra.items():
    print(f"{name}: {text} Hz (negative = imaginary)")

# static torque balance of the rigid-body mode: virtual power of the mean mesh forces at equilibrium
F = cfg.operating.input_torque / (N * tr.r_bs)
for name, H in (("lagrange", H_l), ("cos(alpha) in carrier equation", H_cos)):
    Q = base.torque - H @ np.full(2 * N, F)
    print(f"net generalised force on the rigid-body mode ({name}): {null @ Q:+.3f} N m (referred to the carrier)")
