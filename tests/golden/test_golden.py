"""Golden-master regression: mesh forces of short runs against stored data.

Regenerate with ``python tests/golden/regenerate.py`` (only after a deliberate model change).
Tolerance: 1e-6 of the largest force.  The cases are periodic and stable and run at rtol = 1e-10, so
floating-point reordering (another compiler, another libm) moves them by far less; a change of the
model or the solver moves them by far more.
"""

from pathlib import Path

import numpy as np
import pytest

from regenerate import CASES, run

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("name", sorted(CASES))
def test_mesh_forces_match_golden(name):
    ref = np.load(DATA / f"{name}.npz")
    new = run(name)
    np.testing.assert_allclose(new["time"], ref["time"], rtol=0, atol=1e-12)
    for key in ("F_sp", "F_rp"):
        scale = np.max(np.abs(ref[key]))
        assert np.max(np.abs(new[key] - ref[key])) <= 1e-6 * scale, key
