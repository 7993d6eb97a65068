"""Shared fixtures.  Test tiers: tests/reference (published tables, figures, closed forms),
tests/golden (regression data), tests/unit (analytic, property and bad-input tests)."""

import os
import tempfile
import warnings

import pytest

# the tests never write the user's cache (~/.cache/epicycle): calibration curves go to a temporary one
os.environ["EPICYCLE_CACHE"] = tempfile.mkdtemp(prefix="epicycle-test-cache-")

import epicycle


@pytest.fixture(scope="session")
def fan():
    return epicycle.load_preset("fan2016")


@pytest.fixture(autouse=True)
def _quiet_epicycle_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", epicycle.EpicycleWarning)
        yield
