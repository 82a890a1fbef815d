"""Richardson extrapolation of the reference (verification/reference.py) on synthetic histories
u_h(t) = u*(t) + C h^p e(t): the observed order and u* come back (kernel tier, ~1e-9: the only
error is the cubic spline onto the finest run's axis), and a non-converging sequence is refused."""
from pathlib import Path

import numpy as np
import pytest

from verification.reference import richardson, solve_order
from verification.results import RunResults, Trace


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
    from verification import config
    fem = [s.spacing for s in config.level_specs("scenes/steel_plate.toml", "fem")]
    assert fem == [None, 2.5e-4, 1.25e-4]  # raised: the scene's 0.5 mm, half and a quarter
    cfem = [s.spacing for s in config.level_specs("scenes/cfrp_plate.toml", "fem")]
    assert cfem[1] is None and cfem[0] == pytest.approx(5e-4 * 5 / 3) and cfem[2] == pytest.approx(2.5e-4)
    efit = [s.spacing for s in config.level_specs("scenes/steel_plate.toml", "efit")]
    assert efit == [None, 2.5e-5, 1.25e-5]  # raised: the scene's 0.05 mm, half and a quarter
    cfrp = [s.spacing for s in config.level_specs("scenes/cfrp_plate.toml", "efit")]
    assert cfrp[0] == pytest.approx(1e-4) and cfrp[1] is None and cfrp[2] == pytest.approx(2.5e-5)
