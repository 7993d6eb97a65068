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
from doc_blocks import noise  # noqa: E402

DOC = DOCS / "detection.md"
SPEC = DOCS / "studies" / "fan2016_sun_tooth.toml"
BLOCK = re.compile(r"<!-- tooth-fault:begin -->.*?<!-- tooth-fault:end -->", re.S)


def _noise_free(spec):
    """The study's last gearbox (the deepest crack) and the same gearbox without its fault, both
    without the noise floor, the other tone and the speed fluctuation: what the fault itself does to
    the detectors of the fault, against what the study's noise floor does."""
    import dataclasses
    c = spec.case(spec.n_cases - 1)
    clean = dataclasses.replace(c, noise={"rms": 0.0, "snr_relative_db": None, "seed": 0}, tone=(0.0, 0.0, 0.0),
                                fluctuation=0.0)
    healthy = dataclasses.replace(clean, changes={k: v for k, v in c.changes.items() if not k.startswith("fault.")})
    a, b = clean.run(), healthy.run()
    lo, hi = spec.nuisance["noise_rms"]
    # the two records are irregular runs (not periodic): their numbers move from build to build at
    # this level, so they are marked as noise (doc_blocks.noise: the check holds the sentence, not them)
    return ["", f"The deepest crack's last gearbox without noise, other tone or speed fluctuation, with and without "
            f"its {c.length_mm:g} mm crack: "
            + noise(f"fault_sidebands_sun {a['fault_sidebands_sun']:.2f} against {b['fault_sidebands_sun']:.2f} N, "
                    f"fault_line_sun {a['fault_line_sun']:.2f} against {b['fault_line_sun']:.2f} N")
            + f"; the study's noise floor is {lo:g}-{hi:g} N rms of white noise over the record's whole band."]


def _figures(res):
    res.plot_pod(float(res.dataset.far.values[0]), size_label="sun root-crack depth [mm]").savefig(
        DOCS / "figures" / "tooth_fault_pod.png", dpi=100)


if __name__ == "__main__":
    study_section_main(__doc__, SPEC, DOC, BLOCK, "tooth-fault",
                       {"detectors": ("fault_line_sun", "fault_sidebands_sun", "fault_line_planet", "nfc", "rms"),
                        "decision_rule": False},
                       _figures, extra=_noise_free)
