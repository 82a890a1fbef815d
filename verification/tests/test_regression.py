"""The CI regression check (`./suite regress`) as tests: every built solver on the coarse CI scene
against its stored baseline (regression tier, tiers.REGRESSION = 1e-10 per receiver, sample by
sample); EFIT against FEM on the smooth-source block (cross-method tier, tiers.CROSS_METHOD) and the
MPS's convergence towards FEM there; and the guard of the numerics versions (harness units)."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from verification import regress
from verification.analysis import tiers
from verification.analysis.results import RunResults, Trace
from verification.runs.runner import METHODS, RunSpec


@pytest.mark.parametrize("method", METHODS)
def test_against_baseline(method):
    if method not in regress.built_methods():
        pytest.fail(f"{method}_solver is not built")
    checks = regress.run_regression([method])
    failed = [c.line() for c in checks if not c.ok]
    assert not failed, "\n".join(failed)


def test_cross_method_on_the_smooth_block():
    checks = regress.cross_method_checks()
    failed = [c.line() for c in checks if not c.ok]
    print("\n".join(c.line() for c in checks))
    assert len(checks) == 4
    assert not failed, "\n".join(failed)


def _results(version: int, scale: float = 1.0) -> RunResults:
    t = np.linspace(0.0, 1e-5, 201)
    u = np.sin(2e6 * np.pi * t) * np.exp(-((t - 4e-6) / 1e-6) ** 2)
    attrs = {"method": "efit", "spacing": 1e-4, "dt": 5e-8, "n_steps": 200, "courant": 0.9, "version": "x",
             "numerics_version": version}
    return RunResults(Path("/x.h5"), attrs, {"A": Trace(t, u * scale, -u * scale)}, None, None, [], None)


def test_the_tier_sees_a_change_that_keeps_the_version(tmp_path, monkeypatch):
    """A change of 1e-9 relative (far below what the old 1e-3 tier saw) under the same numerics
    version fails, naming where to raise the version; --update refuses it unless forced; a raised
    version fails until the baselines are rewritten, and then passes."""
    monkeypatch.setattr(regress, "BASELINE_DIR", tmp_path)
    monkeypatch.setattr(regress, "ROOT", tmp_path)
    spec = RunSpec("efit", "scenes/steel_plate_ci.toml")
    end = 1e-5
    monkeypatch.setattr(regress.config, "end_time", lambda f: end)
    regress.write_baseline(regress.baseline_path("s", "efit"), _results(1), spec)
    assert all(c.ok for c in regress.regression_checks("s", "f", "efit", _results(1)))
    moved = regress.regression_checks("s", "f", "efit", _results(1, 1 + 1e-9))
    assert not any(c.ok for c in moved) and "efit_reference/include/efit/kernels.hpp" in moved[0].name
    assert moved[0].value == pytest.approx(1e-9, rel=1e-3) and moved[0].value > tiers.REGRESSION
    assert regress.update_baseline("s", "f", "efit", _results(1, 1 + 1e-9), spec)  # refused
    assert regress.read_baseline(regress.baseline_path("s", "efit"))[0]["A"].u1[50] == _results(1).receivers["A"].u1[50]
    raised = regress.regression_checks("s", "f", "efit", _results(2, 1 + 1e-9))
    assert len(raised) == 1 and not raised[0].ok and "numerics version 1" in raised[0].name
    assert regress.update_baseline("s", "f", "efit", _results(2, 1 + 1e-9), spec) == []
    assert all(c.ok for c in regress.regression_checks("s", "f", "efit", _results(2, 1 + 1e-9)))
    # a different time axis is not compared at all
    r = _results(2)
    r.receivers["A"] = dataclasses.replace(r.receivers["A"], t=r.receivers["A"].t * 1.001)
    assert regress.regression_checks("s", "f", "efit", r)[0].value == np.inf
