"""Analytic tier: the harness's Christoffel speeds on the spec's axis values."""
import numpy as np
import pytest

from verification.analysis.christoffel import Material, group_velocity, phase_velocity

STEEL = Material(7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9)
CFRP = Material(1600.0, 125.5e9, 8.0e9, 15.1e9, 6.5e9)


def test_axis_speeds():
    assert phase_velocity(STEEL, 0.3, "qP") == pytest.approx(6001, abs=0.5)
    assert phase_velocity(STEEL, 1.1, "qS") == pytest.approx(3208, abs=0.5)
    assert phase_velocity(CFRP, 0.0, "qP") == pytest.approx(8856, abs=1)
    assert phase_velocity(CFRP, np.pi / 2, "qP") == pytest.approx(3072, abs=1)
    assert phase_velocity(CFRP, 0.0, "qS") == pytest.approx(2016, abs=1)


def test_group_equals_phase_on_axes():
    v1, v3 = group_velocity(CFRP, 0.0, "qP")
    assert v1 == pytest.approx(phase_velocity(CFRP, 0.0, "qP"), rel=1e-8) and abs(v3) < 1e-3
