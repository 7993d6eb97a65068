"""Regenerate the golden-master data:  python tests/golden/regenerate.py

Writes tests/golden/data/<case>.npz with the mesh forces of short runs.  Only regenerate after a
deliberate change of the model or the solver, and say so in the commit message.
"""

from pathlib import Path
import warnings

import numpy as np

import epicycle

DATA = Path(__file__).parent / "data"

#: name -> changes applied to the fan2016 preset.  Short windows keep chaotic cases comparable.
CASES = {
    "fan2016_healthy_50pct": {"solver.lead_time_s": 0.01, "solver.duration_s": 0.01},
    "fan2016_crack60_post1_50pct": {"crack.length_mm": 60.0, "solver.lead_time_s": 0.01, "solver.duration_s": 0.01},
    "fan2016_crack100_post3_100pct": {"crack.length_mm": 100.0, "crack.post": 3, "operating.input_torque_percent": 100.0,
                                      "solver.lead_time_s": 0.01, "solver.duration_s": 0.01},
}


def run(name):
    cfg = epicycle.load_preset("fan2016").replace(CASES[name])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", epicycle.EpicycleWarning)
        sim = epicycle.simulate(cfg)
    ds = sim.dataset
    return {"time": ds.time.values, "F_sp": ds.F_sp.values, "F_rp": ds.F_rp.values}


if __name__ == "__main__":
    DATA.mkdir(exist_ok=True)
    for name in CASES:
        np.savez_compressed(DATA / f"{name}.npz", **run(name))
        print("wrote", DATA / f"{name}.npz")
