"""The carrier plate's static finite-element analysis: the paper's first step (section 3.2, Tables 3-4).

Plane stress on P2 triangles (scikit-fem), meshed by Triangle with the crack as a geometric cut
(duplicated nodes) and refinement at its tips; posts and hub as rigid inserts (or elastic posts);
stress intensity factors by the interaction integral; or the plate as a 3-D solid (the cut mesh
extruded into P2 tetrahedra, the post load at its height above the mid-plane).  ``epicycle carrier-fe`` writes the shift
table that ``crack.shift_table`` reads, so both crack models serve any carrier.

=================  ===========================================================================
module             owns
=================  ===========================================================================
``geometry``       :class:`CarrierPlate` (posts, hub, rim, holes, the paper's tangent crack path), checks
``meshing``        domains of loops and crack lines, Triangle meshes graded to the tips, the cut
``elasticity``     plane-stress assembly and solve, rigid inserts, stresses
``solid``          the extruded 3-D solid, six-coordinate rigid inserts, multigrid-preconditioned CG
``fracture``       K_I, K_II by the interaction integral; the handbook centre-crack K_I
``analysis``       one solve, a batch of lengths on the case runner, the cache, the result and its files
``plotting``       mesh, deformed shape, stress, shift curves beside Table 4 (matplotlib)
``command``        the ``epicycle carrier-fe`` command
=================  ===========================================================================

Nothing here is imported by the configuration or the CLI until ``carrier-fe`` runs; scikit-fem,
Triangle and pyamg load when a plate is solved.
"""

__all__ = ["CarrierPlate", "carrier_from_config", "analyse_plate", "analyse_carrier", "CarrierFEResult"]

_LAZY = {"CarrierPlate": "geometry", "carrier_from_config": "geometry", "analyse_plate": "analysis",
         "analyse_carrier": "analysis", "CarrierFEResult": "analysis"}


def __getattr__(name):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(name)
