"""Richardson extrapolation of the reference (verification/analysis/reference.py) on synthetic histories
u_h(t) = u*(t) + C h^p e(t): the observed order and u* come back (kernel tier, ~1e-9: the only
error is the cubic spline onto the finest run's axis), and a non-converging sequence is refused."""
from pathlib import Path

import numpy as np
import pytest

from verification.analysis import tiers
from verification.analysis.reference import richardson, solve_order
from verification.analysis.results import RunResults, Trace


def synthetic(h: float, p: float, dt: float, c: float | None = None) -> RunResults:
    c = 0.01 / 5e-4 ** p if c is None else c  # a 1 % error at h = 0.5 mm
    t = np.arange(0.0, 10e-6 + dt / 2, dt)
    pulse = lambda s: np.exp(-((s - 4e-6) / 0.6e-6) ** 2)  # noqa: E731
    err = lambda s: np.sin(2e6 * np.pi * s) * pulse(s)  # noqa: E731
    traces = {n: Trace(t=t, u1=k * pulse(t) + c * h ** p * err(t), u3=-k * pulse(t) + 2 * c * h ** p * err(t))
              for n, k in (("A", 1.0), ("B", 0.5))}
    return RunResults(path=Path(f"/x/{h}.h5"), attrs={"spacing": h, "wall_time_s": 1.0, "method": "fem"},
                      receivers=traces, snapshot_x1=None, snapshot_x3=None, snapshots=[], energy=None)


@pytest.mark.parametrize("p", [1.3, 2.0, 3.7])
def test_richardson_recovers_order_and_limit(p):
    h = (5e-4 * 5 / 3, 5e-4, 2.5e-4)
    runs = [synthetic(x, p, dt) for x, dt in zip(h, (4e-9, 2e-9, 1e-9))]
    ref, info = richardson(runs[::-1], 10e-6)  # any order of the levels
    assert info.extrapolated and info.order == pytest.approx(p, rel=1e-6)
    exact = synthetic(0.0, p, 1e-9)
    for n in ("A", "B"):
        assert np.allclose(ref.receivers[n].u1, exact.receivers[n].u1, rtol=0, atol=1e-9)
        assert np.allclose(ref.receivers[n].u3, exact.receivers[n].u3, rtol=0, atol=1e-9)
    assert ref.attrs["reference_kind"] == "richardson"


def test_non_converging_levels_fall_back_to_the_finest():
    runs = [synthetic(h, 2.0, 1e-9, c=c) for h, c in ((8e-4, 1.0), (5e-4, 40.0), (2.5e-4, 2000.0))]
    ref, info = richardson(runs, 10e-6)
    assert not info.extrapolated and info.order is None and ref is runs[-1]
    assert solve_order((2.0, 1.0, 0.5), 1.0, 2.0) is None


# Harness unit: the levels the report runs (config.level_specs), coarsest first.
def test_level_specs_default_and_raised():
    from verification.runs import config
    fem = [s.spacing for s in config.level_specs("scenes/steel_plate.toml", "fem")]
    assert fem == [1.5625e-4, 2.5e-3 / 24, 2.5e-3 / 32]  # raised, on the graded mesh (its options below)
    cfem = [s.spacing for s in config.level_specs("scenes/cfrp_plate.toml", "fem")]
    assert cfem == [2.5e-4, 1.25e-4, 6.25e-5]  # raised once more: half, a quarter and an eighth
    # the default levels of a scene not raised, where no coarser level tiles the patch (2.5 mm
    # cells, patch edges at 47.5 / 52.5 mm): the scene's, half of it and a quarter
    ci = [s.spacing for s in config.level_specs("scenes/cfrp_plate_ci.toml", "fem")]
    assert ci[0] is None and ci[1:] == pytest.approx([1.25e-3, 6.25e-4])
    efit = [s.spacing for s in config.level_specs("scenes/steel_plate.toml", "efit")]
    assert efit == [2.5e-5, 1.25e-5, 6.25e-6]  # raised: half, a quarter and an eighth of the scene's
    cfrp = [s.spacing for s in config.level_specs("scenes/cfrp_plate.toml", "efit")]
    assert cfrp == [2.5e-5, 1.25e-5, 6.25e-6]  # raised likewise
    # the report scenes' cross-check at the stability limit on the mirror half; the reference at
    # its scene's courant on the mirror half; the CI scenes' the same way; an unnamed scene as it says
    for scene in ("scenes/cfrp_plate.toml", "scenes/steel_plate.toml", "scenes/cfrp_plate_ci.toml"):
        assert {(s.courant, s.extra) for s in config.level_specs(scene, "efit")} == {(1.0, ("--mirror-x1",))}
    for scene in ("scenes/cfrp_plate.toml", "scenes/cfrp_plate_ci.toml"):
        assert {(s.courant, s.extra) for s in config.level_specs(scene, "fem")} == {(None, ("--mirror-x1",))}
    # steel_plate's FEM levels with the level options of scenes/reference_levels.toml: the graded mesh
    assert {(s.courant, s.extra) for s in config.level_specs("scenes/steel_plate.toml", "fem")} == {
        (None, ("--mirror-x1", "--edge-layers", "2", "--edge-growth", "2"))}
    assert {(s.courant, s.extra) for s in config.level_specs("scenes/block_ricker_ci.toml", "fem")} == {(None, ())}


# --- the diagnostics of where the uncertainty lies (reference.band_split, scalar_limit, ...) ---
from verification.analysis.christoffel import Material  # noqa: E402
from verification.analysis.metrics import compare  # noqa: E402
from verification.analysis.reference import (band_split, direct_window_end, reference_diagnostics,  # noqa: E402
                                    scalar_limit)


def _trace(t, u1, u3):
    return Trace(t=t, u1=u1, u3=u3)


def test_band_split_is_parseval_of_rel_l2_and_puts_a_tone_in_its_band():
    """Kernel tier: the band shares' squares add up to compare's rel_l2² (tiers.KERNEL), and a difference
    that is a 5 MHz tone lies in the 4-6 MHz band only."""
    t = np.arange(0.0, 10e-6 + 0.5e-9, 1e-9)
    pulse = np.exp(-((t - 4e-6) / 0.4e-6) ** 2)
    tone = 1e-3 * np.sin(2 * np.pi * 5e6 * t)
    a, b = _trace(t, pulse + tone, -pulse), _trace(t, pulse, -pulse)
    bands = band_split(a, b, 10e-6)
    total = np.sqrt(sum(x["difference"] ** 2 for x in bands))
    assert total == pytest.approx(compare(a, b, 10e-6).rel_l2, rel=tiers.KERNEL)
    assert np.sqrt(sum(x["signal"] ** 2 for x in bands)) == pytest.approx(1.0, rel=tiers.KERNEL)
    inside = [x for x in bands if x["f_lo_hz"] == 4e6][0]["difference"]
    assert inside / total > 0.999
    wobbly = _trace(t, pulse * (1 + 1e-3 * np.cos(2 * np.pi * 30e6 * t)), -pulse)
    shares = band_split(wobbly, b, 10e-6)
    assert shares[-1]["difference"] / np.sqrt(sum(x["difference"] ** 2 for x in shares)) > 0.999


def test_scalar_limit_recovers_order_and_limit_and_refuses_a_sign_change():
    h = (4e-4, 2e-4, 1e-4)
    for p, c in ((1.0, 3.0), (2.0, -5e3)):
        q = tuple(7.0 + c * x ** p for x in h)
        r = scalar_limit(h, q)
        assert r["order"] == pytest.approx(p, rel=1e-9) and r["limit"] == pytest.approx(7.0, rel=tiers.KERNEL)
    r = scalar_limit(h, (7.1, 6.9, 7.05))
    assert r["order"] is None and r["limit"] is None


def test_direct_window_end_is_halfway_between_p_and_s_in_steel():
    steel = Material(7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9)
    cp, cs = np.sqrt(282.7e9 / 7850.0), np.sqrt(80.8e9 / 7850.0)
    for rec in ((0.05, 0.025), (0.075, 0.025)):
        d = np.hypot(rec[0] - 0.05, rec[1])
        assert direct_window_end(steel, (0.05, 0.0), rec) == pytest.approx(0.5 * (d / cp + d / cs), rel=1e-4)


def _scaled(h: float, amp: float, delay: float, method: str) -> RunResults:
    t = np.arange(0.0, 10e-6 + 0.5e-9, 1e-9)
    pulse = lambda s: np.exp(-((s - 3e-6) / 0.5e-6) ** 2) + 0.5 * np.exp(-((s - 7e-6) / 0.5e-6) ** 2)  # noqa: E731
    tr = Trace(t=t, u1=0.3 * amp * pulse(t - delay), u3=amp * pulse(t - delay))
    return RunResults(path=Path(f"/x/{method}{h}.h5"), attrs={"spacing": h, "wall_time_s": 1.0, "method": method},
                      receivers={"A": tr}, snapshot_x1=None, snapshot_x3=None, snapshots=[], energy=None)


def test_reference_diagnostics_finds_common_limits_of_opposite_first_order_amplitudes():
    """Two methods whose amplitudes converge at first order from opposite sides and whose arrivals
    converge at second order to one limit: the limits agree (1e-6, the spline resampling), the
    finest runs do not."""
    fem = [_scaled(h, 1 + 20 * h, -2e-9 * (h / 1.25e-4) ** 2, "fem") for h in (5e-4, 2.5e-4, 1.25e-4)]
    efit = [_scaled(h, 1 - 100 * h, 4e-9 * (h / 1.25e-5) ** 2, "efit") for h in (5e-5, 2.5e-5, 1.25e-5)]
    d = reference_diagnostics({"fem": fem, "efit": efit}, fem[-1], efit[-1], "A", 10e-6, 5e-6)
    assert d["methods"]["fem"]["limits"]["norm"]["order"] == pytest.approx(1.0, abs=1e-6)
    assert d["methods"]["efit"]["limits"]["centroid_direct_s"]["order"] == pytest.approx(2.0, abs=1e-3)
    gap = d["efit_minus_fem"]
    assert abs(gap["norm"]["finest_rel"]) > 3e-3 and abs(gap["norm"]["limits_rel"]) < 1e-6
    # each pair of successive levels split over the bands: Parseval of the pair's difference in
    # the reference's norm, both on the comparison axis of the pair (metrics.common_axis)
    from verification.analysis.metrics import common_axis, resample
    for method, runs in (("fem", fem), ("efit", efit)):
        pairs = d["methods"][method]["level_bands"]
        assert [p["spacings"] for p in pairs] == [[runs[0].attrs["spacing"], runs[1].attrs["spacing"]],
                                                  [runs[1].attrs["spacing"], runs[2].attrs["spacing"]]]
        for p, c, f in zip(pairs, runs, runs[1:]):
            total = np.sqrt(sum(b["difference"] ** 2 for b in p["bands"]))
            t = common_axis(c.receivers["A"], f.receivers["A"], 10e-6)
            vec = lambda r: np.concatenate(resample(r.receivers["A"], t))  # noqa: E731
            expect = np.linalg.norm(vec(c) - vec(f)) / np.linalg.norm(vec(fem[-1]))
            assert total == pytest.approx(expect, rel=tiers.KERNEL), method
    assert abs(gap["centroid_direct_s"]["limits_s"]) < 1e-13 < abs(gap["centroid_direct_s"]["finest_s"])


# Harness unit: the default levels of a scene that RAISED_LEVELS does not name (the seed's plate
# under another name): 5/3 of the scene's cell size (2x does not put faces at the patch edges,
# 47.5 / 52.5 mm), the scene's, half of it.
def test_level_specs_default_coarse_factor(tmp_path):
    from verification.runs import config
    text = (config.ROOT / "scenes/cfrp_plate.toml").read_text().replace('name = "cfrp_plate"', 'name = "unraised"')
    scene = tmp_path / "unraised.toml"
    scene.write_text(text)
    fem = [s.spacing for s in config.level_specs(str(scene), "fem")]
    assert fem[1] is None and fem[0] == pytest.approx(5e-4 * 5 / 3) and fem[2] == pytest.approx(2.5e-4)
    efit = [s.spacing for s in config.level_specs(str(scene), "efit")]
    assert efit[1] is None and efit[0] == pytest.approx(1e-4) and efit[2] == pytest.approx(2.5e-5)
