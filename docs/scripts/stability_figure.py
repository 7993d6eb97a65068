"""docs/figures/stability_map.png and the tongue numbers of docs/results.md (between the
``stability:begin``/``stability:end`` markers).

    python docs/scripts/stability_figure.py           # write the figure and the numbers
    python docs/scripts/stability_figure.py --check   # exit 1 if docs/results.md's numbers differ

The slow test tier runs ``--check``.
"""

import re
import sys
from pathlib import Path

import numpy as np

import epicycle
from epicycle.analysis.stability import stability_map

DOCS = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"<!-- stability:begin -->.*?<!-- stability:end -->", re.S)


def tongues():
    sm = stability_map(epicycle.load_preset("fan2016"), np.linspace(5000, 16000, 56), values=np.linspace(0, 0.6, 13),
                       progress=False)
    mu = sm.dataset.max_multiplier.values
    sp, v = sm.dataset.speed_rpm.values, sm.dataset.value.values
    unstable = mu > 1 + 1e-6
    rows, j = [], 0
    cols = unstable.any(axis=1)
    while j < sp.size:                                   # contiguous unstable speed ranges = tongues
        if cols[j]:
            k = j
            while k + 1 < sp.size and cols[k + 1]:
                k += 1
            onset = min(v[unstable[i]].min() for i in range(j, k + 1))
            rows.append(f"- tongue between {sp[j]:.0f} and {sp[k]:.0f} r/min (at k_a/k_m = {v[-1]:g}); unstable from "
                        f"k_a/k_m = {onset:g}; largest |mu| {mu[j:k + 1].max():.4f}")
            j = k + 1
        else:
            j += 1
    text = (f"{int(unstable.sum())} of {mu.size} cells unstable (56 speeds 5000-16000 r/min x 13 values of "
            "k_a/k_m 0-0.6, grid spacing 200 r/min x 0.05):\n" + "\n".join(rows))
    return sm, f"<!-- stability:begin -->\n{text}\n<!-- stability:end -->"


if __name__ == "__main__":
    sm, block = tongues()
    results = (DOCS / "results.md").read_text()
    if "--check" in sys.argv:
        found = BLOCK.search(results)
        sys.exit(0 if found and found.group(0) == block else 1)
    sm.plot().savefig(DOCS / "figures" / "stability_map.png", dpi=100)
    (DOCS / "results.md").write_text(BLOCK.sub(lambda m: block, results))
    print(block)
