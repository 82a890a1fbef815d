"""The homogeneity check (verification/runs/homogeneity.py): which problem each method solves.

* The check itself (no solver): the scaled scene, its refusals, the residual (kernel tier).
* CI, one coarse case per method and MPS variant (steel_plate_ci, 10 us, the scene's resolutions):
  every method in the linear kinematics gives histories proportional to the amplitude, to the
  kernel tier (tiers.KERNEL); green_lagrange is reported, and must be seen to be non-linear (else
  the check could not tell the two apart).
"""
import math
import tomllib

import numpy as np
import pytest

from verification.analysis import tiers
from verification.runs import homogeneity
from verification.analysis.results import RunResults, Trace
from verification.runs.runner import RunSpec
from verification.tests.conftest import ROOT, executable

CI_SCENE = "scenes/steel_plate_ci.toml"


@pytest.fixture
def results_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("WAVE_RESULTS_DIR", str(tmp_path / "results"))
    return tmp_path / "results"


def test_scaled_scene_changes_only_the_amplitude_and_the_name(results_dir):
    src = ROOT / CI_SCENE
    out = homogeneity.scaled_scene(src, 0.01)
    a, b = tomllib.loads(src.read_text()), tomllib.loads(out.read_text())
    assert b["source"]["amplitude"] == a["source"]["amplitude"] * 0.01
    assert b["name"] == "steel_plate_ci_amplitude_0.01"
    a["source"].pop("amplitude"), b["source"].pop("amplitude"), a.pop("name"), b.pop("name")
    assert a == b
    assert out.is_relative_to(results_dir)
    # the same call again leaves the file as it is (a cache key reads its bytes)
    mtime = out.stat().st_mtime_ns
    assert homogeneity.scaled_scene(src, 0.01) == out and out.stat().st_mtime_ns == mtime


@pytest.mark.parametrize("factor", [0.0, math.nan, math.inf, -math.inf])
def test_a_zero_or_non_finite_factor_is_refused(results_dir, factor):
    with pytest.raises(homogeneity.HomogeneityError, match="factor: must be a finite number other than zero"):
        homogeneity.scaled_scene(ROOT / CI_SCENE, factor)
    assert not (results_dir / "scenes").exists() or not list((results_dir / "scenes").iterdir())


def test_a_scene_with_zero_amplitude_is_refused(results_dir):
    with pytest.raises(homogeneity.HomogeneityError, match="source.amplitude: must be a finite number other than zero"):
        homogeneity.scaled_scene(ROOT / "scenes" / "bad" / "amplitude_zero.toml")


def test_the_command_refuses_a_zero_factor_with_one_line(results_dir, capsys):
    from verification.cli import main
    assert main(["homogeneity", "--scene", "steel_plate_ci", "--method", "efit", "--factor", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--factor" in err, err


def _results(u1, u3, t=None):
    t = np.arange(len(u1), dtype=float) if t is None else t
    return RunResults(None, {}, {"A": Trace(t, np.asarray(u1, float), np.asarray(u3, float))}, None, None, [], None)


def test_residual_is_zero_for_a_proportional_run_and_sees_a_quadratic_term():
    # kernel tier: the same history scaled by the factor
    x = np.sin(np.linspace(0, 7, 400))
    full, scaled = _results(x, 2 * x), _results(0.01 * x, 0.02 * x)
    h = homogeneity.residual(full, scaled, 0.01)
    assert h["max"] < tiers.KERNEL and h["passed"]
    # a response u + eps u^2 (a quadratic non-linearity): the residual is its size, and fails
    eps = 1e-3
    full, scaled = _results(x + eps * x * x, 0 * x), _results(0.01 * x + eps * (0.01 * x) ** 2, 0 * x)
    h = homogeneity.residual(full, scaled, 0.01)
    expect = np.linalg.norm(0.99 * eps * x * x) / np.linalg.norm(x + eps * x * x)
    assert h["max"] == pytest.approx(expect, rel=1e-9)
    assert not h["passed"] and "FAIL" in homogeneity.verdict(h)


def test_residual_refuses_different_time_axes():
    x = np.ones(10)
    with pytest.raises(homogeneity.HomogeneityError, match="time axes differ"):
        homogeneity.residual(_results(x, x), _results(x, x, t=np.arange(10) * 1.5), 0.01)


# One coarse case per method and MPS variant (CI): the linear kinematics to the kernel tier.
LINEAR_CASES = [
    ("efit", ()), ("fem", ()),
    ("mps", ()), ("mps", ("--rotation", "bond")),
    ("mps", ("--variant", "corrected")), ("mps", ("--variant", "drp")), ("mps", ("--variant", "lsmps")),
    ("mps", ("--variant", "corrected", "--boundary", "face")), ("mps", ("--variant", "drp", "--boundary", "face")),
    ("mps", ("--variant", "lsmps", "--boundary", "face")),
]


@pytest.mark.parametrize("method,extra", LINEAR_CASES, ids=lambda x: " ".join(x) if isinstance(x, tuple) else x)
def test_every_method_is_linear_at_the_scenes_amplitude(results_dir, method, extra):
    executable(f"{method}_solver")
    spec = RunSpec(method, CI_SCENE, extra=extra, ranks=2 if method == "fem" else 1)
    h = homogeneity.check(spec, threads=2, show_progress=False)
    print(f"{spec.describe()}: homogeneity residual {h['max']:.2e} {h['receivers']}")
    assert h["max"] < tiers.KERNEL, h


@pytest.mark.parametrize("extra", [("--kinematics", "green_lagrange"),
                                   ("--variant", "drp", "--boundary", "face", "--kinematics", "green_lagrange")],
                         ids=["seed", "drp/face"])
def test_green_lagrange_is_reported_and_seen_to_be_non_linear(results_dir, extra):
    executable("mps_solver")
    spec = RunSpec("mps", CI_SCENE, extra=extra)
    h = homogeneity.check(spec, threads=2, show_progress=False)
    print(f"{spec.describe()}: homogeneity residual {h['max']:.2e} (green_lagrange: reported, not a failure)")
    # The check's power to fail: the geometrically exact model's departure is far above round-off.
    assert h["max"] > homogeneity.FAIL_ABOVE and not h["passed"]
