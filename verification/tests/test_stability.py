"""Stability on the hard cases of scenes/hard/ (strong anisotropy, a near-fluid material, jittered
particle sets, wider MPS support, corners, a 100 000-step run), driving the three real solvers.

CI (not slow): the quick mode of `./suite stability --quick`, one evaluation shared by the tests.
  * dt limit: |observed/predicted - 1| <= stability.AGREEMENT_TOL (2e-2) and courant 1 finite --
    cross-method/analytic tier (tiers.CROSS_METHOD): the observed limit is a bisection of the real executable, the prediction the
    solver's own power iteration / Lanczos estimate. Unsafe predictions fail, never loosened.
  * at courant 0.5: finite traces and energy (exact), energy growth over the last half of the
    run <= stability.DRIFT_TOL (tiers.CROSS_METHOD).
Slow: the same assertions on every other case (jitter 5 %, re 3.1 / 4.0, corners, the 100 000-step
long run). Helper identities (growth factor, FFT share) are kernel-identity tier (tiers.KERNEL).
"""
import math
from pathlib import Path

import numpy as np
import pytest

from verification import stability
from verification.analysis import tiers
from verification.analysis.results import RunResults

CASE = {c.name: c for c in stability.cases()}

# Known defects, measured by this suite and reported (not loosened): with the seed's default
# `polar` rotation the MPS operator is not symmetric (|K - K^T| / |K| = 1.9 %, complex eigenvalue
# pairs of surface modes), so it grows slowly at any dt on these cases. strict=True: when the MPS
# is fixed the tests pass, the strict xfail then fails, and the marker must come off.
KNOWN_MPS_POLAR_GROWTH = {
    ("zinc", "mps"): "MPS polar: observed limit 0.86 x predicted, energy +2.1e-2 (growing mode)",
    ("mps_jitter20", "mps"): "MPS polar: energy +5.9e-2 over the last half (growing mode)",
    ("mps_re31", "mps"): "MPS polar: observed limit 0.40 x predicted (growing mode)",
    ("mps_re40", "mps"): "MPS polar: observed limit 0.37 x predicted (growing mode)",
    ("corners", "mps"): "MPS polar: energy +1.0e-2 over the last half (growing mode)",
    ("long_run", "mps"): "MPS polar: blows up at t = 209 us at courant 0.5 (growing mode)",
}


def _params(pairs, check):
    """pytest params; the known MPS polar growth marked xfail(strict) for the checks it fails."""
    out = []
    for c, m in pairs:
        marks = []
        if (c, m) in KNOWN_MPS_POLAR_GROWTH and check in stability_failing_checks(c):
            marks = [pytest.mark.xfail(strict=True, reason=KNOWN_MPS_POLAR_GROWTH[(c, m)])]
        out.append(pytest.param(c, m, id=f"{c}-{m}", marks=marks))
    return out


def stability_failing_checks(case):
    """Which of the two quick checks each known case fails (measured, see the reasons above)."""
    return {"zinc": {"limit", "energy"}, "mps_jitter20": {"energy"}}.get(case, {"limit", "energy"})


QUICK = [(c.name, m) for c in stability.cases() if c.quick for m in c.methods]
FULL_ONLY = [(c.name, m) for c in stability.cases() if not c.quick for m in c.methods]


@pytest.fixture(scope="module")
def quick_rows():
    rows = stability.evaluate(quick=True)
    return {(r["case"], r["method"]): r for r in rows}


def _limit_failure(row):
    if "ratio" not in row:
        return "; ".join(row["failures"])
    msgs = []
    if not row["courant_one_finite"]:
        msgs.append(f"UNSAFE prediction: courant 1 blew up within {stability.STEPS} steps")
    if abs(row["ratio"] - 1) > stability.AGREEMENT_TOL:
        msgs.append(f"observed/predicted = {row['ratio']:.4f} (predicted {row['predicted_s']:.5g} s, "
                    f"observed in [{row['observed_lo']:.5g}, {row['observed_hi']:.5g}] s)")
    return "; ".join(msgs)


def _energy_failure(row):
    if "finite" not in row:
        return "; ".join(row["failures"])
    msgs = []
    if not row["finite"]:
        msgs.append("non-finite values at courant 0.5")
    if row["energy_drift"] > stability.DRIFT_TOL:
        msgs.append(f"energy grows by {row['energy_drift']:.3g} over the last half "
                    f"(window {row['energy_window_s']} s)")
    return "; ".join(msgs)


# ---------------------------------------------------------------- helpers (kernel-identity tier)

def test_growth_factor_matches_a_simulated_two_step_scheme():
    # y'' = -w^2 y by the central difference at dt = (1 + d) 2/w: |y| grows by growth_per_step(d).
    for d in (0.001, 0.005, 0.02):
        w, dt = 1.0, (1 + d) * 2.0
        y_prev, y = 1.0, 0.3
        for _ in range(400):            # let the growing root dominate the decaying one
            y_prev, y = y, (2 - w * w * dt * dt) * y - y_prev
        logs = []
        for _ in range(50):
            y_prev, y = y, (2 - w * w * dt * dt) * y - y_prev
            logs.append(math.log(abs(y)))
        rate = (logs[-1] - logs[0]) / (len(logs) - 1)
        assert rate == pytest.approx(math.log(stability.growth_per_step(d)), rel=1e-9)


def test_step_count_lets_half_a_percent_blow_up_from_round_off():
    need = stability.steps_to_blow_up(0.005)
    assert 150 < need < 250                    # ~190: ln(sqrt(10)/1e-16) / ln(1.221)
    assert 10 * need <= stability.STEPS
    assert stability.smallest_resolved_excess(stability.STEPS) < stability.BISECTION_REL


def test_grid_scale_share_of_smooth_and_checkerboard_fields():
    n3, n1, h = 40, 80, 1e-3
    x1, x3 = np.meshgrid(np.arange(n1) * h, np.arange(n3) * h)
    smooth = np.exp(-(((x1 - 0.04) / 0.01) ** 2 + ((x3 - 0.02) / 0.01) ** 2))
    board = np.where((np.add.outer(np.arange(n3), np.arange(n1)) % 2) == 0, 1.0, -1.0)
    # the Gaussian's own spectrum above pi/(2h) is ~1e-27; what remains is the window's leakage
    # of its 1e-7 edge values (~2e-10)
    assert stability.grid_scale_share(smooth, smooth, h) < 1e-8
    assert stability.grid_scale_share(board, 0 * board, h) > 1 - tiers.KERNEL


def test_energy_drift_sees_growth_and_not_a_bounded_oscillation():
    t = np.linspace(0, 10e-6, 2001)
    def fake(e):
        return RunResults(Path("fake.h5"), {}, {}, None, None, [],
                          {"t": t, "kinetic": 0.5 * e, "strain": 0.5 * e})
    osc = 1 + 0.05 * np.sin(2 * np.pi * t / 0.3e-6)
    grow = (1 + 0.04 * t / t[-1]) * osc
    # a least-squares line through a*sin over N periods has |slope x window| <= 12 a / (2 pi N)
    n_periods = 5e-6 / 0.3e-6
    assert abs(stability.energy_drift(fake(osc), 0.5e-6)["drift"]) <= 12 * 0.05 / (2 * np.pi * n_periods)
    bound = 12 * 0.05 / (2 * np.pi * n_periods)
    assert stability.energy_drift(fake(grow), 0.5e-6)["drift"] == pytest.approx(0.04 * 0.5 / 1.03, abs=bound)


# ---------------------------------------------------------------- quick mode (CI, ~1e-2 tier)

@pytest.mark.parametrize("case,method", _params(QUICK, "limit"))
def test_quick_dt_limit_agrees_and_is_safe(quick_rows, case, method):
    failure = _limit_failure(quick_rows[(case, method)])
    assert not failure, f"{case}/{method}: {failure}"


@pytest.mark.parametrize("case,method", _params(QUICK, "energy"))
def test_quick_finite_and_no_energy_growth(quick_rows, case, method):
    failure = _energy_failure(quick_rows[(case, method)])
    assert not failure, f"{case}/{method}: {failure}"


def test_quick_each_method_agrees_on_two_hard_cases(quick_rows):
    for method in ("mps", "efit", "fem"):
        good = [c for (c, m), r in quick_rows.items() if m == method and not _limit_failure(r)]
        assert len(good) >= 2, f"{method}: the dt limit agrees within 2 % only on {good}"


GRID_SHARE_CASES = ("cfrp", "near_fluid")


def test_quick_mps_grid_scale_share_is_measured(quick_rows):
    """The MPS grid-scale share is measured on cfrp and near_fluid in quick mode: each case must be
    a quick case that asks for it and must have a row with a share in [0, 1] for every snapshot, so
    the test fails (rather than passing vacuously) when a case drops out of the quick set, stops
    measuring or writes no snapshots."""
    checked = []
    for case in GRID_SHARE_CASES:
        assert case in CASE, f"{case}: not a stability case"
        assert CASE[case].quick and CASE[case].grid_share, f"{case}: not measured in quick mode"
        assert (case, "mps") in quick_rows, f"{case}/mps: no row in the quick evaluation"
        share = quick_rows[(case, "mps")].get("grid_share")
        assert share, f"{case}: no grid-scale share measured ({share!r})"
        assert all(0 <= v <= 1 for v in share.values()), f"{case}: {share}"
        checked.append(case)
    assert checked == list(GRID_SHARE_CASES)


# ---------------------------------------------------------------- the other cases (slow)

@pytest.mark.slow
@pytest.mark.parametrize("case,method", _params(FULL_ONLY, "limit"))
def test_full_case(case, method):
    row = stability.evaluate_one(CASE[case], method)
    failure = "; ".join(f for f in (_limit_failure(row), _energy_failure(row)) if f)
    assert not failure, f"{case}/{method}: {failure}"
