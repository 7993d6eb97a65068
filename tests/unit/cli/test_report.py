"""The one-command reproduction and its HTML report, including a headless-browser check."""

import re
import shutil
import subprocess

import pytest

from epicycle.cli.report import write_report
from epicycle.cli.reproduce import reproduce

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    rep = reproduce(quick=True, workers=2, progress=False)
    return rep, write_report(rep, out)


def test_report_has_every_item_with_a_verdict(report):
    rep, path = report
    text = path.read_text()
    for item in ("Table 8: carrier speed", "Eq. (14) fits Table 4", "Eq. (5), (7), (18)", "Fig. 10", "Fig. 11",
                 "Fig. 12", "Fig. 13", "Fig. 15", "Fig. 16"):
        assert item in text, item
    verdicts = {c.verdict for c in rep.claims}
    assert verdicts <= {"agrees", "differs", "cannot be reproduced"} and "cannot be reproduced" in verdicts
    by_item = {c.item: c for c in rep.claims}
    assert by_item["Table 8: carrier speed"].verdict == "agrees"          # 350.49 against 350 r/min
    assert by_item["Table 8: planet speed"].verdict == "differs"          # 984.37 against 982 r/min
    for item in ("Fig. 11: five peaks per revolution, a sharp change when planet 1 passes",
                 "Fig. 12: f_c and f_m prominent, asymmetric sidebands", "Fig. 13-14: ring-side amplitude rises about linearly",
                 "Conclusions: the features indicate crack length and location"):
        assert by_item[item].detail.startswith("criterion:"), item       # computed, with the criterion stated
    assert "Diagnosis round trip (simulated signals, 20 dB noise)" in rep.tables and rep.timings["diagnosis"] > 0.5
    assert rep.references and all(r.key for r in rep.references)
    for name in ("fig08_shift_law", "fig10_speed_sweep", "fig11_sensor_time", "fig12_sensor_spectrum",
                 "fig13_amplitudes", "fig14_feature_curves", "fig15_total"):
        assert (path.parent / "figures" / f"{name}.png").stat().st_size > 1000
        assert (path.parent / "figures" / f"{name}.svg").stat().st_size > 1000
    assert (path.parent / "data" / "fig10_speed_sweep.nc").is_file()
    assert "http://" not in text and "https://" not in text        # self-contained: no network


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium installed (Debian package 'chromium'); .ci/run installs it")
def test_report_in_headless_chromium(report, tmp_path):
    rep, path = report
    flags = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", "--enable-logging=stderr", "--v=0"]
    dom = subprocess.run(flags + ["--dump-dom", path.as_uri()], capture_output=True, text=True, timeout=120)
    m = re.search(r'data-images-ok="(\d+)/(\d+)"', dom.stdout)
    assert m, dom.stderr[-2000:]
    assert m.group(1) == m.group(2) == str(len(rep.figures))
    assert 'data-js-errors="0"' in dom.stdout
    console = [ln for ln in dom.stderr.splitlines() if "CONSOLE" in ln and ("ERROR" in ln or "Uncaught" in ln)]
    assert not console, console
    shot = tmp_path / "report.png"
    subprocess.run(flags + [f"--screenshot={shot}", "--window-size=1200,2400", path.as_uri()], capture_output=True,
                   timeout=120)
    assert shot.stat().st_size > 10_000
    keep = path.parent / "screenshot.png"
    shutil.copy(shot, keep)


@pytest.mark.slow
def test_reproduce_lateral_model(tmp_path):
    """`epicycle reproduce --model lateral`: the same steps on fan2016_lateral, every claim with a
    verdict, the accelerometer's unit in the measured values, the report saying which model ran."""
    rep = reproduce(quick=True, workers=2, progress=False, model="lateral")
    path = write_report(rep, tmp_path)
    by_item = {c.item: c for c in rep.claims}
    assert {c.verdict for c in rep.claims} <= {"agrees", "differs", "cannot be reproduced"}
    assert "m/s^2" in by_item["Fig. 12: f_c and f_m prominent, asymmetric sidebands"].epicycle
    assert "housing-motion term" in by_item["Fig. 11: five peaks per revolution, a sharp change when planet 1 passes"].epicycle
    assert "lateral model" in path.read_text()
