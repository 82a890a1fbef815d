"""The reference of a scene and its cross-check, each from three runs of one method by Richardson
extrapolation with the observed order (formulation.md §5: the seed's displacement pulse converges
more slowly than a method's formal order, so the reference may combine its two finest runs by
Richardson extrapolation with the *observed* order, and the report must say so).

Three levels h1 > h2 > h3 of one method give the observed order p from the ratio of the
differences of their histories (all receivers together),

    ||u1 - u2|| / ||u2 - u3|| = (h1^p - h2^p) / (h2^p - h3^p),

and the extrapolated history u* = u3 + (u3 - u2) / ((h2/h3)^p - 1). This is only valid in the
asymptotic range; when the differences do not shrink, or p falls outside [P_MIN, P_MAX], the
finest run is used as it is and the record says why. Histories are put on the finest run's time
axis by cubic splines (the coarse runs' steps are up to 4x longer; linear interpolation would add
~1e-3 at 4 MHz). Snapshots are the finest run's, not extrapolated.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from verification.results import RunResults, Trace

P_MIN, P_MAX = 0.5, 10.0


def _on_axis(tr: Trace, t: np.ndarray) -> np.ndarray:
    """(u1, u3) of a trace at times t (within the trace's span), concatenated."""
    if t[-1] > tr.t[-1] * (1 + 1e-9) + 1e-15:
        raise ValueError(f"a trace ends at {tr.t[-1]:.4g} s, before the window's end {t[-1]:.4g} s")
    return np.concatenate([CubicSpline(tr.t, tr.u1)(t), CubicSpline(tr.t, tr.u3)(t)])


def solve_order(h: tuple[float, float, float], d12: float, d23: float) -> float | None:
    """The p with (h1^p - h2^p) / (h2^p - h3^p) = d12 / d23 (None if there is none in range)."""
    if not (d23 > 0 and d12 > d23 and math.isfinite(d12)):
        return None
    target = d12 / d23
    ratio = lambda p: (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p)  # noqa: E731 (rises with p)
    lo, hi = P_MIN, P_MAX
    if not ratio(lo) <= target <= ratio(hi):
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ratio(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


@dataclasses.dataclass
class Extrapolation:
    spacings: tuple[float, float, float]
    order: float | None              # observed, all receivers together
    order_by_receiver: dict[str, float | None]
    differences: tuple[float, float]  # ||u1 - u2||, ||u2 - u3|| relative to ||u3||
    correction: float | None          # ||u* - u3|| / ||u*||: the finest run's estimated error
    extrapolated: bool
    note: str

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def richardson(runs: list[RunResults], end: float) -> tuple[RunResults, Extrapolation]:
    """The extrapolated results from three runs of one method (any order of `runs`)."""
    if len(runs) != 3:
        raise ValueError(f"Richardson extrapolation needs three levels, got {len(runs)}")
    runs = sorted(runs, key=lambda r: -float(r.attrs["spacing"]))
    h = tuple(float(r.attrs["spacing"]) for r in runs)
    fine = runs[-1]
    t_fine = fine.receivers[next(iter(fine.receivers))].t
    t = t_fine[t_fine <= end * (1 + 1e-12)]
    names = list(fine.receivers)
    vec = [{n: _on_axis(r.receivers[n], t) for n in names} for r in runs]
    stack = lambda k: np.concatenate([vec[k][n] for n in names])  # noqa: E731
    u1, u2, u3 = stack(0), stack(1), stack(2)
    norm3 = np.linalg.norm(u3)
    d12, d23 = np.linalg.norm(u1 - u2) / norm3, np.linalg.norm(u2 - u3) / norm3
    order = solve_order(h, d12, d23)
    by_rec = {n: solve_order(h, np.linalg.norm(vec[0][n] - vec[1][n]), np.linalg.norm(vec[1][n] - vec[2][n]))
              for n in names}
    if order is None:
        note = (f"not extrapolated: the differences ({d12:.3%}, {d23:.3%}) give no order in "
                f"[{P_MIN}, {P_MAX}]; the finest run is the reference")
        return fine, Extrapolation(h, None, by_rec, (d12, d23), None, False, note)
    factor = 1.0 / ((h[1] / h[2]) ** order - 1.0)
    receivers = {}
    for n in names:
        m = len(t)
        ext = vec[2][n] + factor * (vec[2][n] - vec[1][n])
        receivers[n] = Trace(t=t.copy(), u1=ext[:m], u3=ext[m:])
    ustar = u3 + factor * (u3 - u2)
    correction = float(np.linalg.norm(ustar - u3) / np.linalg.norm(ustar))
    attrs = dict(fine.attrs) | {"reference_kind": "richardson", "richardson_order": order,
                                "richardson_spacings": list(h), "wall_time_s": sum(
                                    float(r.attrs["wall_time_s"]) for r in runs)}
    out = dataclasses.replace(fine, path=Path(str(fine.path) + "#richardson"), attrs=attrs,
                              receivers=receivers)
    note = (f"Richardson extrapolation of the two finest runs ({h[1] * 1e3:.4g} and {h[2] * 1e3:.4g} mm) "
            f"with the observed order {order:.2f} (from {h[0] * 1e3:.4g}/{h[1] * 1e3:.4g}/{h[2] * 1e3:.4g} mm); "
            f"the finest run differs from it by {correction:.3%}")
    return out, Extrapolation(h, order, by_rec, (d12, d23), correction, True, note)


def scene_reference(scene_file: str, end: float, run_spec, method: str = "fem"):
    """The reference (method "fem") or the cross-check ("efit") of a scene: its three level runs
    through `run_spec` (a callable RunSpec -> RunResults, e.g. the cached runner) extrapolated."""
    from verification import config
    return richardson([run_spec(s) for s in config.level_specs(scene_file, method)], end)
