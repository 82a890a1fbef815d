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

from verification.analysis.results import RunResults, Trace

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


# --- Where the reference's uncertainty lies (report diagnostics) --------------------------------
#
# The per-sample Richardson above assumes one power law for the whole history. On the seed's
# steel plate the successive level differences of either method are far from parallel (the
# cosine between them is ~0.5), so its extrapolation is no sharper than the finest run. Two views
# that do not need that assumption:
#
# * band_split: the difference of two histories split over frequency bands (Parseval, so the
#   squares of the bands add up to rel_l2²), beside the signal's own share of each band;
# * level_scalars / scalar_limit: scalar measures of each level (the history's norm over the whole
#   window and over the direct arrival, the direct arrival's energy centroid in time), each
#   extrapolated with its own observed order. If the two methods' limits of these agree, the
#   methods converge to the same amplitude and timing even where their waveforms still differ.

BAND_EDGES_HZ = (0.0, 2e6, 4e6, 6e6, 10e6, math.inf)


def _rfft_power(x: np.ndarray) -> np.ndarray:
    """|X_k|² with the one-sided weights that make sum(power) = sum(x²) (Parseval)."""
    n = x.shape[-1]
    p = np.abs(np.fft.rfft(x)) ** 2
    w = np.full(p.shape[-1], 2.0)
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    return p * w / n


def band_split(a: Trace, b: Trace, end: float, edges=BAND_EDGES_HZ, norm_of: Trace | None = None) -> list[dict]:
    """||a - b|| per frequency band as a share of ||b|| (or of ||norm_of||: e.g. two levels of one
    method measured against the reference's norm), on (u1, u3), metrics.compare's time axis and
    resampling; and the share of that norm in each band."""
    from verification.analysis.metrics import common_axis, resample

    t = common_axis(a, b, end)
    (a1, a3), (b1, b3) = resample(a, t), resample(b, t)
    if norm_of is not None:
        b1n, b3n = resample(norm_of, t)
    else:
        b1n, b3n = b1, b3
    f = np.fft.rfftfreq(len(t), t[1] - t[0])
    pd = _rfft_power(a1 - b1) + _rfft_power(a3 - b3)
    pb = _rfft_power(b1n) + _rfft_power(b3n)
    total = pb.sum()
    if total == 0:
        raise ValueError("reference trace is identically zero")
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        w = (f >= lo) & (f < hi)
        out.append({"f_lo_hz": lo, "f_hi_hz": hi if math.isfinite(hi) else None,
                    "signal": float(np.sqrt(pb[w].sum() / total)),
                    "difference": float(np.sqrt(pd[w].sum() / total))})
    return out


def direct_window_end(material, source_xy: tuple[float, float], receiver_xy: tuple[float, float]) -> float:
    """Halfway between the qP and the qS arrival from the source centre to a receiver (group
    velocities along the ray, from the Christoffel wave surfaces): the end of the direct-P window."""
    from verification.analysis.christoffel import wave_surface

    dx, dz = receiver_xy[0] - source_xy[0], receiver_xy[1] - source_xy[1]
    dist, ang = math.hypot(dx, dz), math.atan2(dz, dx)
    times = []
    for mode in ("qP", "qS"):
        v1, v3 = wave_surface(material, mode, 32768)
        off = np.abs(np.angle(np.exp(1j * (np.arctan2(v3, v1) - ang))))
        near = off <= off.min() + 2e-3  # the fastest branch near the ray (qS may fold)
        times.append(dist / float(np.max(np.hypot(v1, v3)[near])))
    return 0.5 * (times[0] + times[1])


def level_scalars(run_: RunResults, receiver: str, end: float, t_direct: float) -> dict:
    """Scalar measures of one run's history at one receiver, on a uniform axis at its own
    smallest step (cubic spline; rectangle sums)."""
    tr = run_.receivers[receiver]
    dt = np.diff(tr.t)
    if np.any(dt <= 0):
        raise ValueError(f"{run_.path.name}: the time axis of receiver {receiver} is not increasing")
    t = np.linspace(0.0, end, int(np.ceil(end / dt.min())) + 1)
    u = _on_axis(tr, t)
    e = u[:len(t)] ** 2 + u[len(t):] ** 2
    step = t[1] - t[0]
    d = t < t_direct
    return {"spacing": float(run_.attrs["spacing"]),
            "norm": float(np.sqrt(e.sum() * step)),
            "norm_direct": float(np.sqrt(e[d].sum() * step)),
            "centroid_direct_s": float((t[d] * e[d]).sum() / e[d].sum())}


def scalar_limit(h: tuple[float, float, float], q: tuple[float, float, float]) -> dict:
    """A scalar's observed order and Richardson limit from three levels (None when its differences
    change sign or do not shrink: not in the asymptotic range)."""
    d12, d23 = q[0] - q[1], q[1] - q[2]
    order = solve_order(h, abs(d12), abs(d23)) if d12 * d23 > 0 else None
    limit = None if order is None else q[2] + (q[2] - q[1]) / ((h[1] / h[2]) ** order - 1.0)
    return {"order": order, "limit": limit, "finest": q[2]}


SCALARS = ("norm", "norm_direct", "centroid_direct_s")


def reference_diagnostics(levels: dict[str, list[RunResults]], ref: RunResults, cross: RunResults,
                          receiver: str, end: float, t_direct: float) -> dict:
    """The band split of cross-check against reference at one receiver, and for each method
    ("fem", "efit": three level runs each) the scalar measures per level with their limits; the
    relative gap of the two methods' limits (centroid: in seconds)."""
    out = {"receiver": receiver, "direct_window_end_s": t_direct,
           "bands": band_split(cross.receivers[receiver], ref.receivers[receiver], end), "methods": {}}
    for method, runs in levels.items():
        runs = sorted(runs, key=lambda r: -float(r.attrs["spacing"]))
        rows = [level_scalars(r, receiver, end, t_direct) for r in runs]
        h = tuple(r["spacing"] for r in rows[-3:])
        # Which method is still moving in which band: each pair of successive levels' difference
        # per band, as a share of the reference's norm (a band where a method's last difference
        # is as large as the signal is not resolved by that method's levels).
        pairs = [{"spacings": [float(c.attrs["spacing"]), float(f.attrs["spacing"])],
                  "bands": [{k: x[k] for k in ("f_lo_hz", "f_hi_hz", "difference")}
                            for x in band_split(c.receivers[receiver], f.receivers[receiver], end,
                                                norm_of=ref.receivers[receiver])]}
                 for c, f in zip(runs, runs[1:])]
        out["methods"][method] = {"levels": rows, "level_bands": pairs,
                                  "limits": {k: scalar_limit(h, tuple(r[k] for r in rows[-3:])) for k in SCALARS}}
    if len(out["methods"]) == 2:
        # `levels` is {reference method: ..., cross-check method: ...} (the registry's policy: fem,
        # efit); the gap keeps its contract name efit_minus_fem: cross-check minus reference.
        reference_method, crosscheck_method = out["methods"]
        gap = {}
        for k in SCALARS:
            a, b = (out["methods"][m]["limits"][k] for m in (crosscheck_method, reference_method))
            fa, fb = a["finest"], b["finest"]
            la, lb = a["limit"], b["limit"]
            if k.startswith("centroid"):
                gap[k] = {"finest_s": fa - fb, "limits_s": None if la is None or lb is None else la - lb}
            else:
                gap[k] = {"finest_rel": (fa - fb) / fb, "limits_rel": None if la is None or lb is None else (la - lb) / lb}
        out["efit_minus_fem"] = gap
    return out
