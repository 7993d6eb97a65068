"""Slow tier (``python -m pytest -m slow``): the full-size runs behind the documents."""

import json

import pytest

from epicycle.cli import main

pytestmark = pytest.mark.slow


def test_full_reproduction(tmp_path, capsys):
    """`epicycle reproduce` at full size (Table 4's 14 lengths, 4 torques, 300 speeds)."""
    assert main(["reproduce", "--out", str(tmp_path / "report"), "--no-progress", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert (tmp_path / "report" / "index.html").is_file()
    assert set(res["verdicts"]) <= {"agrees", "differs", "cannot be reproduced"}
    assert sum(res["verdicts"].values()) == len(res["claims"]) >= 14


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
