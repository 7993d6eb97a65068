"""Regenerate the golden-master data:  python tests/golden/regenerate.py

Writes tests/golden/data/<case>.npz with the mesh forces of short runs.  Only regenerate after a
deliberate change of the model or the solver, and say so in the commit message.
"""

from pathlib import Path

import numpy as np

import epicycle
from epicycle.model.system import System

DATA = Path(__file__).parent / "data"

#: name -> changes applied to the fan2016 preset.  Only cases whose response is periodic and stable
#: are used: the 50 % torque healthy train is chaotic (round-off differences grow to O(1) within
#: 20 ms), so no stored time history of it can be reproduced across compilers.  rtol = 1e-10 makes
#: the stored solution independent of the step sequence.
_RUN = {"solver.lead_time_s": 0.05, "solver.duration_s": 0.01, "solver.rtol": 1e-10, "solver.atol": 1e-15}
CASES = {
    "fan2016_healthy_200pct": {**_RUN, "operating.input_torque_percent": 200.0},
    "fan2016_crack60_post1_200pct": {**_RUN, "crack.length_mm": 60.0, "operating.input_torque_percent": 200.0},
    # the imposed shift without the post's inertial load (the default before epicycle 0.2)
    "fan2016_crack60_post1_200pct_no_post_inertia": {**_RUN, "crack.length_mm": 60.0, "crack.post_inertia": False,
                                                     "operating.input_torque_percent": 200.0},
    "fan2016_compliant_crack60_post2_200pct": {**_RUN, "crack.model": "compliant-post", "crack.length_mm": 60.0,
                                               "crack.post": 2, "operating.input_torque_percent": 200.0},
}


def run(name):
    cfg = epicycle.load_preset("fan2016").replace(CASES[name])
    sim = epicycle.simulate(System.from_config(cfg, warn=False))
    ds = sim.dataset
    return {"time": ds.time.values, "F_sp": ds.F_sp.values, "F_rp": ds.F_rp.values}


if __name__ == "__main__":
    DATA.mkdir(exist_ok=True)
    for name in CASES:
        np.savez_compressed(DATA / f"{name}.npz", **run(name))
        print("wrote", DATA / f"{name}.npz")
