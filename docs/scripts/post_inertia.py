"""What the cracked post's inertial load (crack.post_inertia) changes on the paper's case (60 mm, 50 %).

    python docs/scripts/post_inertia.py            # print the table and write it into docs/results.md
    python docs/scripts/post_inertia.py --check    # exit 1 if docs/results.md's table differs

The slow test tier runs ``--check``.
"""

import re
import sys
from pathlib import Path

from epicycle import load_preset, simulate
from epicycle.diagnosis.features import crack_feature, feature_options
from epicycle.model.system import System

if __name__ == "__main__":
    base = load_preset("fan2016").replace({"crack.length_mm": 60.0, "operating.input_torque_percent": 50.0})
    rows = {}
    for label, on in (("without", False), ("with", True)):
        cfg = base.replace({"crack.post_inertia": on})
        sim = simulate(System.from_config(cfg, warn=False), feature_options(cfg, 10))
        f = crack_feature(sim.sensor(), sim.dataset, 1)
        ds = sim.dataset
        rows[label] = {"mean F_sp planet 1 [N]": float(ds.F_sp.mean("time")[0]),
                       "mean F_sp planet 2 [N]": float(ds.F_sp.mean("time")[1]),
                       "peak-to-peak F_sp planet 1 [N]": float(ds.F_sp[:, 0].max() - ds.F_sp[:, 0].min()),
                       "peak-to-peak F_rp planet 1 [N]": float(ds.F_rp[:, 0].max() - ds.F_rp[:, 0].min()),
                       "A_total at N f_c [N]": f.A_total, "A_fc (1 x f_c) [N]": f.A_fc,
                       "sun-side planet 1 alone [N]": f.A_sun_planet}
        rows[label + "_per"] = sim.periodicity.verdict
    lines = ["| 60 mm, 50 % torque, 10 revolutions | without | with |", "|---|---|---|"]
    lines += [f"| {k} | {rows['without'][k]:.5g} | {rows['with'][k]:.5g} |" for k in rows["without"]]
    lines.append(f"| periodicity | {rows['without_per']} | {rows['with_per']} |")
    block = "<!-- post-inertia:begin -->\n" + "\n".join(lines) + "\n<!-- post-inertia:end -->"
    path = Path(__file__).resolve().parents[1] / "results.md"
    text = path.read_text()
    found = re.search(r"<!-- post-inertia:begin -->.*?<!-- post-inertia:end -->", text, re.S)
    if "--check" in sys.argv:
        sys.exit(0 if found and found.group(0) == block else 1)
    path.write_text(text.replace(found.group(0), block) if found else text)
    print(block)
