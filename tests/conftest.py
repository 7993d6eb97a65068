"""Shared fixtures.  Test tiers: tests/reference (published tables, figures, closed forms),
tests/golden (regression data), tests/unit (analytic, property and bad-input tests)."""

import warnings

import pytest

import epicycle


@pytest.fixture(scope="session")
def fan():
    return epicycle.load_preset("fan2016")


@pytest.fixture(autouse=True)
def _quiet_epicycle_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", epicycle.EpicycleWarning)
        yield
