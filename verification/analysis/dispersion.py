"""EFIT's grid dispersion, from the staggered grid's own plane-wave relation (formulation.md §3).

On the standard staggered grid (u1, u3, the normal and the shear stresses each at their own half
cell, every derivative a two-point central difference over one spacing h) a plane wave
exp(i(k·x - w t)) sees the symbol i K_j, K_j = (2/h) sin(k_j h / 2), for each derivative, and
leapfrog in time turns w into W = (2/dt) sin(w dt / 2). The staggering makes the phase factors of
the mixed terms cancel, so the discrete Christoffel relation is the continuous one with k -> K,
w -> W (the dispersion analysis of Virieux 1986, here with the orthotropic stiffness):

    rho W^2 = lambda_mode(Gamma(K)),  Gamma11 = C11 K1^2 + C55 K3^2, Gamma33 = C55 K1^2 + C33 K3^2,
                                      Gamma13 = (C13 + C55) K1 K3.

For a frequency f and a direction phi, the discrete wavenumber k_h solves that relation; the
exact one is k = w / v(phi). Over a path of length L the wave's phase error is (k_h - k) L
(positive: the grid's wave lags). The report puts this beside the cross-check's band split at A:
where it is of order one radian, EFIT's levels cannot converge in that band.
"""
from __future__ import annotations

import math

from scipy.optimize import brentq

from verification.analysis.christoffel import Material, phase_velocity


def _discrete_lambda(m: Material, k: float, phi: float, h: float, mode: str) -> float:
    k1, k3 = 2.0 / h * math.sin(0.5 * k * math.cos(phi) * h), 2.0 / h * math.sin(0.5 * k * math.sin(phi) * h)
    g11 = m.C11 * k1 ** 2 + m.C55 * k3 ** 2
    g33 = m.C55 * k1 ** 2 + m.C33 * k3 ** 2
    g13 = (m.C13 + m.C55) * k1 * k3
    a, b = 0.5 * (g11 + g33), 0.5 * (g11 - g33)
    d = math.sqrt(b * b + g13 * g13)
    return a + d if mode == "qP" else a - d


def discrete_wavenumber(m: Material, f: float, phi: float, h: float, dt: float, mode: str) -> float | None:
    """|k| of the grid's plane wave of frequency f along phi (None: beyond what the grid carries)."""
    if not (f > 0 and h > 0 and dt > 0):
        raise ValueError("discrete_wavenumber: f, h and dt must be positive")
    s = math.sin(math.pi * f * dt)
    target = m.rho * (2.0 / dt * s) ** 2
    # the discrete eigenvalue grows with |k| up to the first grid Nyquist along phi
    kmax = math.pi / (h * max(abs(math.cos(phi)), abs(math.sin(phi))))
    g = lambda k: _discrete_lambda(m, k, phi, h, mode) - target  # noqa: E731
    if g(kmax) < 0:
        return None
    return brentq(g, 0.0, kmax, xtol=1e-14 * kmax, rtol=1e-15, maxiter=200)


def phase_error(m: Material, f: float, phi: float, h: float, dt: float, mode: str, distance: float) -> float | None:
    """(k_h - k) * distance in radians for the mode at frequency f along phi."""
    kh = discrete_wavenumber(m, f, phi, h, dt, mode)
    if kh is None:
        return None
    k = 2.0 * math.pi * f / float(phase_velocity(m, phi, mode))
    return (kh - k) * distance


FREQUENCIES_HZ = (2e6, 4e6, 6e6, 10e6, 15e6)


def efit_phase_errors(m: Material, levels: list[tuple[float, float]], source_xy, receiver_xy,
                      frequencies=FREQUENCIES_HZ) -> dict:
    """For each EFIT level (spacing, dt) the phase error of qP and qS from the source centre to the
    receiver along the straight ray (its phase direction: exact on the seed's symmetry axes)."""
    dx, dz = receiver_xy[0] - source_xy[0], receiver_xy[1] - source_xy[1]
    dist, phi = math.hypot(dx, dz), math.atan2(dz, dx)
    rows = []
    for h, dt in levels:
        rows.append({"spacing": float(h), "dt": float(dt),
                     "phase_error_rad": {mode: [phase_error(m, f, phi, h, dt, mode, dist) for f in frequencies]
                                         for mode in ("qP", "qS")}})
    return {"distance_m": dist, "direction_deg": math.degrees(phi),
            "frequencies_hz": list(frequencies), "levels": rows}



PHASE_TOLERANCE_RAD = 0.1  # the cross-check resolves a frequency when both modes stay within this


def resolved_band_edge(m: Material, h: float, dt: float, source_xy, receiver_xy,
                       tolerance: float = PHASE_TOLERANCE_RAD, f_max: float = 100e6, df: float = 0.05e6) -> float:
    """The highest frequency f such that at every frequency up to f the phase error of both qP and
    qS over the straight ray from the source centre to the receiver stays within `tolerance`
    (radians): the upper edge of the band an EFIT level resolves on that path. Scanned in steps
    of `df`, then refined by bisection to 1 kHz; a frequency beyond the grid counts as unresolved."""
    if not (h > 0 and dt > 0 and tolerance > 0):
        raise ValueError("resolved_band_edge: h, dt and tolerance must be positive")
    dx, dz = receiver_xy[0] - source_xy[0], receiver_xy[1] - source_xy[1]
    dist, phi = math.hypot(dx, dz), math.atan2(dz, dx)

    def within(f: float) -> bool:
        for mode in ("qP", "qS"):
            e = phase_error(m, f, phi, h, dt, mode, dist)
            if e is None or abs(e) > tolerance:
                return False
        return True

    lo = 0.0
    while lo + df <= f_max and within(lo + df):
        lo += df
    if lo + df > f_max:
        return f_max
    hi = lo + df
    while hi - lo > 1e3:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if within(mid) else (lo, mid)
    return lo
