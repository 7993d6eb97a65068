"""Slow tier (``python -m pytest -m slow``): the full-size runs behind the documents."""

import json

import pytest

from epicycle.cli.main import main

pytestmark = pytest.mark.slow


def test_full_reproduction(tmp_path, capsys):
    """`epicycle reproduce` at full size (Table 4's 14 lengths, 4 torques, 300 speeds)."""
    assert main(["reproduce", "--out", str(tmp_path / "report"), "--no-progress", "--json"]) == 0
    res = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    assert (tmp_path / "report" / "index.html").is_file()
    assert set(res["verdicts"]) <= {"agrees", "differs", "cannot be reproduced"}
    assert sum(res["verdicts"].values()) == len(res["claims"]) >= 14
    verdict = {c["item"]: c["verdict"] for c in res["claims"]}
    assert verdict["Table 8: carrier speed"] == "agrees" and verdict["Table 8: planet speed"] == "differs"
    assert verdict["Fig. 16: the dynamic model against an ANSYS random-vibration analysis"] == "cannot be reproduced"
    assert verdict["Conclusions: the features indicate crack length and location"] == "differs"
    computed = [c for c in res["claims"] if c["item"].startswith(("Fig. 11", "Fig. 12", "Fig. 13-14", "Conclusions"))]
    assert computed and all(c["detail"].startswith("criterion:") for c in computed)


def test_full_feature_curves_both_models(tmp_path, capsys):
    assert main(["features", "--crack-model", "both", "--out-dir", str(tmp_path), "--no-progress", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["failed"] == 0 and len(res["files"]) == 7


def test_paper_run_two_seconds(capsys, tmp_path):
    """The paper's 2 s run (60 mm, 50 %): the cracked planet's mean sun-mesh force is back-flank
    (negative) and the others carry the rest; measured values in docs/model.md section 5."""
    assert main(["demo", "--out-dir", str(tmp_path), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["status"] == "success"
    assert res["F_sp_mean_N"][0] < 0 < min(res["F_sp_mean_N"][1:])
