"""Golden-master regression: mesh forces of short runs against stored data.

Regenerate with ``python tests/golden/regenerate.py`` (only after a deliberate model change).
Tolerance: 1e-7 of the largest force: the solver is deterministic, but libm's sin/cos may differ in
the last bit across machines and backlash impacts amplify such differences over time.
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
        assert np.max(np.abs(new[key] - ref[key])) <= 1e-7 * scale, key
