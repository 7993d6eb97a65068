"""The tooth-fault study of docs/detection.md from docs/studies/fan2016_sun_tooth.toml.

    python docs/scripts/tooth_fault_results.py [--study-dir DIR]           # run (or resume) the study, rewrite the section
    python docs/scripts/tooth_fault_results.py --check [--study-dir DIR]   # exit 1 if the section differs

240 cases (a faulted case's configuration tabulates the faulty tooth's meshes: a few seconds the
first time each worker meets a depth); the section between ``<!-- tooth-fault:begin -->`` and
``<!-- tooth-fault:end -->`` is generated as the detection section of docs/results.md is
(:func:`detection_results.section`: the chosen detector with its held-out FAR and MIL-HDBK-1823A
a90 and a90/95, the fault lines, the paper's feature and the rms against their null bands, the null
depth against the healthy population, the census and the regime).  Without ``--check`` the figure
docs/figures/tooth_fault_pod.png is rewritten.  The slow test tier runs ``--check``: words and
verdicts exactly, numbers within 15 % or 0.05 (irregular runs), ties marked as noise.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from detection_results import study_section_main  # noqa: E402

DOC = DOCS / "detection.md"
SPEC = DOCS / "studies" / "fan2016_sun_tooth.toml"
BLOCK = re.compile(r"<!-- tooth-fault:begin -->.*?<!-- tooth-fault:end -->", re.S)


def _figures(res):
    res.plot_pod(float(res.dataset.far.values[0]), size_label="sun root-crack depth [mm]").savefig(
        DOCS / "figures" / "tooth_fault_pod.png", dpi=100)


if __name__ == "__main__":
    study_section_main(__doc__, SPEC, DOC, BLOCK, "tooth-fault",
                       {"detectors": ("fault_line_sun", "fault_line_planet", "nfc", "rms"), "decision_rule": False},
                       _figures)
