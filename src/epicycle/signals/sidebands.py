"""Planetary sideband rules: at which carrier orders a ring-fixed sensor hears the mesh.

A sensor fixed on the ring hears planet n's ring-mesh force F_n through a path that depends on
the planet's angle, w(W t - 2 pi (n-1)/N - psi) = sum_k c_k e^(i k (...)) (the planet-pass
window, or any path of :mod:`epicycle.signals.paths`).  Identical, equally spaced planets in a
steady state carry the same force shifted by their mesh phase: harmonic m of planet n's force is
that of planet 1 times e^(i 2 pi m q (n-1)/N), with q = z_s (the phasing the tooth counts imply,
Parker & Lin 2004) or q = 0 (planets forced in phase, the paper's model).  The sum over planets
keeps the window harmonic k only where k = m q (mod N), so the signal has lines only at the
carrier orders

    o = m z_r + k,   k = m q (mod N),

which for q = z_s (and (z_s + z_r)/N whole) are the multiples of N: McFadden & Smith (1985),
Inalpolat & Kahraman (2009).  In-phase planets put harmonic m's own line (k = 0) in the signal;
sequentially phased ones (m z_s = +/-1 mod N) and counter-phased ones (other residues) move it to
the sidebands k = m z_s (mod N).

References
----------
McFadden PD, Smith JD. Proc IMechE C 1985;199(1):65-70.
Inalpolat M, Kahraman A. J Sound Vib 2009;323:677-696.
Parker RG, Lin J. J Mech Des 2004;126(2):365-370.
"""

from __future__ import annotations

import numpy as np

__all__ = ["allowed_orders"]


def allowed_orders(teeth_sun, teeth_ring, n_planets, phasing, max_order):
    """Boolean mask over carrier orders 0..``max_order``: True where the rule allows a line, each
    order counted as a sideband k = o - m z_r of its nearest mesh harmonic m (the window's
    coefficients fall with |k|, so a line half a mesh order away from a harmonic is negligible)."""
    o = np.arange(max_order + 1)
    m = np.rint(o / teeth_ring).astype(int)
    k = o - m * teeth_ring
    q = teeth_sun if phasing == "parker-lin" else 0
    return (k - m * q) % n_planets == 0
