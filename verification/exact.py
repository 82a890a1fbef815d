"""Exact reference for Lamb's problem: a uniform normal traction on a strip of an isotropic half-space.

The problem (plane strain, the solvers' conventions, contract §2 and the scene's [source]): the body
is x3 > 0 (x3 points into the plate), its face x3 = 0 is free except on the patch |x1 - c| <= w/2,
where sigma33 = -p(t) and sigma13 = 0, so that the traction on the body is +p e3 (a positive p
pushes the face into the body). t = 0 is the start of the time function, the body is at rest
before it. The seed's raised cosine p(t) = p0 (1 - cos(2 pi t / T)) on [0, T] is the time function
(scene `amplitude` = p0 in Pa, `period` = T; note the peak is 2 p0). Isotropic constants from the
scene: lambda = C13, mu = C55, rho; C11 = C33 = lambda + 2 mu is checked.

Until a wave reflected from the plate's bottom (x3 = H) or sides (x1 = 0, W) can reach a receiver,
the plate's response there is the half-space's: `valid_until` is the earliest such time, the
shortest mirror-image path from any patch point over c_P (P is the fastest wave, and any path
that touches a face is no shorter than the straight line to the receiver's mirror image in it).

Two independent routes, which agree to <= 1e-4 rel-L2 at the seed's receivers A and C
(verification/tests/test_exact.py, kernel tier; measured 8.3e-7 and 3.4e-8, limited by route 2's
40 MHz band: 8.7e-8 and 3.9e-9 at 80 MHz; also below a patch edge and at 1-2 mm depth, 1e-8 to 5e-7):

Route 1, `cagniard` (the one the command writes): Cagniard-de Hoop.
  The line-load solution in the Laplace (s) and horizontal-slowness (p) domain from potentials
  phi, psi (u = grad phi + curl psi e2), with gamma_P,S = sqrt(1/c^2 - p^2) (Re >= 0) and the Rayleigh
  function R(p) = (1/c_S^2 - 2p^2)^2 + 4 p^2 gamma_P gamma_S (Lamb 1904; Pekeris 1955; de Hoop 1960;
  Aki & Richards, Quantitative Seismology, 2002, ch. 6). The strip is integrated in x1 exactly in the
  transform domain: int e^{-s p (x1 - x')} dx' over the patch = [e^{-s p x_R} - e^{-s p x_L}] / (s p)
  with x_R,L = x1 - (c +- w/2), so the strip's response is the sum over its two edges of a Cagniard
  integral with G(p)/p in place of G(p), times 1/s (a time integration). Each edge term is brought to
  the form int h(tau) e^{-s tau} d tau on the Cagniard path p(tau) = (x tau + i z sqrt(tau^2 - r^2/c^2))/r^2
  (de Hoop 1960), h = Im[g(p(tau)) p'(tau)] / pi, including the P-S head wave (the branch-cut
  segment p in (1/c_P, sin(theta)/c_S) of the S term, past the critical angle), as in the Gar6more2D
  documentation (Diaz & Ezziani, INRIA, "Gar6more2D", analytical solution of 2-D wave propagation
  in stratified media by the Cagniard-de Hoop method). The pole at p = 0 that 1/p adds (u3's P term, whose
  G(0) = c_S^2 / c_P is non-zero) is subtracted: its part is the classical scalar edge term, in closed
  form, F_e(tau) = arg p(tau) / pi (plus the residue, the 1-D plane wave p(t - x3/c_P)/(rho c_P) below
  the patch); the remainder (G(p) - G(0))/p is regular. The time function enters as its integral
  P1(t) = int_0^t p (the 1/s): u(t) = int h(tau) P1(t - tau) d tau, which is smooth except at the
  arrivals, where h has 1/sqrt singularities. Before t - T, P1 = p0 T: that part is p0 T times
  the edge's step response S(tau) = int h, a running sum over a grid graded towards the singular
  points; from there to t one panel (two across a head wave's S time) is integrated directly. Every
  panel is integrated by Gauss-Legendre after tau = a + (b - a) sin^2, which removes a 1/sqrt at
  either end, so the quadrature converges exponentially: 48 nodes a panel are within 3e-12 of
  96 (`nodes`; test_exact.py).

Route 2, `wavenumber`: the wavenumber-frequency integral (e.g. Bouchon & Aki 1977, the discrete
  wavenumber method; Kausel, Fundamental Solutions in Elastodynamics, 2006). Fourier in x1 (real k)
  and Laplace at s = eps + i omega (a small imaginary frequency shift, as in the discrete
  wavenumber method), the plane-wave modes of the displacement-stress system (checked against the
  first-order system built from Hooke's law and the momentum equation in the tests), their
  tractions from Hooke's law, a numerical
  2x2 solve of the traction boundary condition for each (k, s) (no Rayleigh function written by
  hand), the strip's transform w sinc(k w / 2 pi) e^{-ikc} and the raised cosine's exact Laplace
  transform; the k-integral by the trapezoidal rule (exponentially accurate: the damping keeps the
  Rayleigh pole and the branch points eps/c off the real axis), the frequency sum by an inverse FFT,
  then the exponential window undone (e^{eps t}).

The command (`python3 -m verification exact SCENE -o OUT.h5`) writes route 1's histories in the
results layout (contract §4) for every receiver strictly inside the plate; receivers on a face are
left out and named (`left_out`, `left_out_reasons`): the bottom and sides are not the half-space's,
and on the loaded face itself the Cagniard path runs along the real axis through the Rayleigh pole,
which this module does not treat. Each receiver's samples run from t = 0 to
min(scene end, valid_until) at dt = T / SAMPLES_PER_PERIOD (1 ns for the seed's T = 0.5 us): the
harness resamples traces by linear interpolation (metrics.resample), whose error on these histories
at 1 ns is below 1e-5 rel-L2 (test_exact.py), far inside any solver's error; a trace that does
not reach the scene's end time tells a comparison that the exact solution ends there.
"""
from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# Raised when a change moves the exact histories (attribute numerics_version of the files written).
EXACT_NUMERICS_VERSION = 1
SAMPLES_PER_PERIOD = 500
ISOTROPY_RTOL = 1e-9
GAUSS_NODES = 48
ROUTES = ("cagniard", "wavenumber")


class ExactError(ValueError):
    """A scene the exact solution does not apply to; the message is one line naming the key."""


# --- the problem -----------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class HalfSpace:
    rho: float
    lam: float
    mu: float

    @property
    def c_p(self) -> float:
        return math.sqrt((self.lam + 2.0 * self.mu) / self.rho)

    @property
    def c_s(self) -> float:
        return math.sqrt(self.mu / self.rho)


@dataclasses.dataclass(frozen=True)
class RaisedCosine:
    """p(t) = p0 (1 - cos(2 pi t / T)) on [0, T] (common/src/time_function.cpp), in Pa."""
    amplitude: float
    period: float

    @property
    def omega(self) -> float:
        return 2.0 * math.pi / self.period

    def value(self, s):
        """p(s); 2 sin^2 form: no cancellation near s = 0."""
        s = np.asarray(s, dtype=float)
        inside = (s >= 0.0) & (s <= self.period)
        return np.where(inside, 2.0 * self.amplitude * np.sin(0.5 * self.omega * s) ** 2, 0.0)

    def integral(self, s):
        """P1(s) = int_0^s p."""
        s = np.asarray(s, dtype=float)
        sc = np.clip(s, 0.0, self.period)
        return self.amplitude * (sc - np.sin(self.omega * sc) / self.omega)

    def laplace(self, s):
        """int_0^T p(t) e^{-st} dt = p0 (1 - e^{-sT}) w^2 / (s (s^2 + w^2)), s complex, Re s > 0."""
        w = self.omega
        return self.amplitude * (1.0 - np.exp(-s * self.period)) * w * w / (s * (s * s + w * w))


@dataclasses.dataclass(frozen=True)
class StripLoad:
    center: float
    width: float
    time_function: RaisedCosine

    @property
    def edges(self) -> tuple[float, float]:
        return self.center - 0.5 * self.width, self.center + 0.5 * self.width


@dataclasses.dataclass(frozen=True)
class Plate:
    width: float
    height: float


@dataclasses.dataclass(frozen=True)
class Problem:
    medium: HalfSpace
    load: StripLoad
    plate: Plate


def first_arrival(problem: Problem, x1: float, x3: float) -> float:
    """The P arrival at (x1, x3) from the nearest patch point: nothing reaches the point earlier."""
    lo, hi = problem.load.edges
    nearest = min(max(x1, lo), hi)
    return math.hypot(x1 - nearest, x3) / problem.medium.c_p


def valid_until(problem: Problem, x1: float, x3: float) -> float:
    """The earliest time a wave reflected from the bottom (x3 = H) or a side (x1 = 0, W) can reach
    (x1, x3): the shortest distance from a patch point to the receiver's mirror image in that face,
    over c_P."""
    lo, hi = problem.load.edges
    W, H = problem.plate.width, problem.plate.height

    def from_patch(y1: float, y3: float) -> float:
        nearest = min(max(y1, lo), hi)
        return math.hypot(y1 - nearest, y3)

    images = ((x1, 2.0 * H - x3), (-x1, x3), (2.0 * W - x1, x3))
    return min(from_patch(*im) for im in images) / problem.medium.c_p


# --- route 1: Cagniard-de Hoop ---------------------------------------------------------------

def _gamma(slowness: float, p):
    """sqrt(slowness^2 - p^2) with Re >= 0, for p in the first quadrant (Re p >= 0, Im p >= 0: the
    paths of an edge at offset >= 0), continued onto the real axis from above (the upper lip of the
    cut p > slowness, where it is -i sqrt(p^2 - slowness^2)). There Im(slowness^2 - p^2) <= 0, so the
    principal root is the one wanted except on the cut itself, where a signed zero may give +i."""
    g = np.sqrt(slowness * slowness - p * p)
    return np.where(g.imag > 0.0, -g, g)


def _g_terms(m: HalfSpace, p, wave: str):
    """G(p)/p of u1 and u3 for one wave (the strip edge's integrand), u3's P pole removed:
    {"x_P": A/R, "z_P": (gamma_P A/R - G(0))/p} or {"x_S": -2 gamma_P gamma_S/R, "z_S": 2 p gamma_P/R},
    A = 1/c_S^2 - 2 p^2, R the Rayleigh function, G(0) = c_S^2/c_P (the 1-D plane wave's)."""
    sp, ss = 1.0 / m.c_p, 1.0 / m.c_s
    gp, gs = _gamma(sp, p), _gamma(ss, p)
    p2 = p * p
    a = ss * ss - 2.0 * p2
    inv_r = 1.0 / (a * a + 4.0 * p2 * gp * gs)
    if wave == "P":
        ar = a * inv_r
        return {"x_P": ar, "z_P": (gp * ar - sp / (ss * ss)) / p}
    gpr = gp * inv_r
    return {"x_S": -2.0 * gs * gpr, "z_S": 2.0 * p * gpr}


# Parity of G/p in p: x terms even (the edge at -x gives the same), z terms odd (the opposite).
_PARITY = {"x_P": 1.0, "x_S": 1.0, "z_P": -1.0, "z_S": -1.0}
_GAUSS_CACHE: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _gauss_sin2(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes on [0, 1] of tau = sin^2(phi), phi Gauss-Legendre on [0, pi/2]: (sin^2, cos^2, weight)."""
    if n not in _GAUSS_CACHE:
        x, w = np.polynomial.legendre.leggauss(n)
        _GAUSS_CACHE[n] = (0.25 * np.pi * (x + 1.0), 0.25 * np.pi * w)
    phi, w = _GAUSS_CACHE[n]
    s, c = np.sin(phi), np.cos(phi)
    return s * s, c * c, 2.0 * s * c * w


def _panel_nodes(lo: np.ndarray, inner: list, hi: np.ndarray, n: int):
    """Quadrature nodes of int_lo^hi f(tau) d tau for each pair (lo, hi), split at the break points
    `inner` (numbers, or arrays of one per pair; where they fall inside); each panel [a, b] mapped
    by tau = a + (b - a) sin^2(phi) (Gauss-Legendre in phi), which removes a 1/sqrt singularity at
    either end. Returns tau, the weights, and each node's panel ends a, b with the exact distances
    tau - a and b - tau (offsets from a break point free of cancellation); shapes (len(lo),
    panels, n). Panels of zero length (a break point outside, or repeated) have zero weight."""
    lo = np.asarray(lo, dtype=float)
    hi = np.maximum(np.asarray(hi, dtype=float), lo)
    cand = [lo] + [np.broadcast_to(np.asarray(c, dtype=float), lo.shape) for c in inner] + [hi]
    br = np.sort(np.clip(np.stack(cand, axis=1), lo[:, None], hi[:, None]), axis=1)
    a, b = br[:, :-1, None], br[:, 1:, None]
    length = b - a
    s2, c2, w = _gauss_sin2(n)
    from_a, to_b = length * s2, length * c2
    return a + from_a, length * w, a, b, from_a, to_b


@dataclasses.dataclass(frozen=True)
class _EdgePath:
    """The Cagniard path of one wave (P or S) for an edge at horizontal offset xe >= 0 from a
    receiver at depth z > 0: p(tau) = (xe tau + i z sqrt(tau^2 - t_w^2)) / r^2 for tau >= t_w = r / c
    (de Hoop 1960), and for the S wave past the critical angle (sin(theta) > c_S / c_P) first the
    upper lip of the cut of gamma_P, p = (xe tau - z sqrt(t_w^2 - tau^2)) / r^2 in (1/c_P, sin(theta)/c_S),
    from the head wave's onset `start` (p = 1/c_P) to t_w."""
    medium: HalfSpace
    wave: str
    xe: float
    z: float

    @property
    def r2(self) -> float:
        return self.xe * self.xe + self.z * self.z

    @property
    def t_w(self) -> float:
        c = self.medium.c_p if self.wave == "P" else self.medium.c_s
        return math.sqrt(self.r2) / c

    @property
    def head(self) -> bool:
        m = self.medium
        return self.wave == "S" and self.xe / math.sqrt(self.r2) > m.c_s / m.c_p

    @property
    def start(self) -> float:
        if not self.head:
            return self.t_w
        sp, ss = 1.0 / self.medium.c_p, 1.0 / self.medium.c_s
        return sp * self.xe + math.sqrt(ss * ss - sp * sp) * self.z

    @property
    def inner(self) -> list[float]:
        return [self.t_w] if self.head else []

    @property
    def names(self) -> tuple[str, str]:
        return ("x_P", "z_P") if self.wave == "P" else ("x_S", "z_S")

    def kernels(self, tau, a, b, from_a, to_b) -> dict[str, np.ndarray]:
        """h(tau) = Im[g(p(tau)) p'(tau)] / pi of both components at quadrature nodes (panels
        wholly on one side of t_w, a break point; distances from it taken from the panel ends)."""
        xe, z, r2, t_w = self.xe, self.z, self.r2, self.t_w
        d = np.where(tau >= t_w, (a - t_w) + from_a, 1.0)   # tau - t_w, exact when a = t_w
        sq = np.sqrt(d * (t_w + tau))
        p = (xe * tau + 1j * z * sq) / r2
        dp = (xe + 1j * z * tau / sq) / r2
        if self.head:
            on_seg = b <= t_w
            e = np.where(on_seg, (t_w - b) + to_b, 1.0)      # t_w - tau, exact when b = t_w
            sq = np.sqrt(e * (t_w + tau))
            p = np.where(on_seg, (xe * tau - z * sq) / r2 + 0j, p)
            dp = np.where(on_seg, (xe + z * tau / sq) / r2 + 0j, dp)
        g = _g_terms(self.medium, p, self.wave)
        return {k: np.imag(g[k] * dp) / math.pi for k in self.names}


def _quadrature(path: "_EdgePath", lo, hi, n: int, inner=(), weight_fn=None) -> dict[str, np.ndarray]:
    """sum over the nodes of h * weight_fn(...) * w for each (lo, hi), split at the path's own
    break points and `inner`."""
    tau, wt, a, b, from_a, to_b = _panel_nodes(lo, [*path.inner, *inner], hi, n)
    h = path.kernels(tau, a, b, from_a, to_b)
    factor = wt if weight_fn is None else wt * weight_fn(a, b, from_a, to_b)
    # Zero-length panels sit on a singular point: zero weight, their value left out.
    return {k: np.sum(np.where(wt > 0.0, v * factor, 0.0), axis=(1, 2)) for k, v in h.items()}


# The step response's grid: graded towards each singular point (the arrival, and the S time of a
# head wave from both sides) from GRADING_START x T by factors of 2, then at most T / 16 apart, so
# that every interval not ending on a singular point lies at least its own length away from it and
# STEP_NODES Gauss nodes integrate it to round-off (Bernstein ellipse rho >= 3 + sqrt(8)).
GRADING_START = 1e-9
STEP_NODES = 10
# A break t - T closer than SNAP x T to a singular point is moved onto it (the panel then ends on
# the singularity; P1 is C2 at t - T, so the moved kink costs ~ SNAP^4).
SNAP = 1e-3


def _step_grid(path: "_EdgePath", top: float, max_step: float, period: float) -> np.ndarray:
    start = path.start
    if top <= start:
        return np.array([start])
    pts = [np.array([start, top]), start + max_step * np.arange(1, int(math.ceil((top - start) / max_step)))]
    levels = GRADING_START * period * 2.0 ** np.arange(int(math.ceil(math.log2(max_step / (GRADING_START * period)))) + 1)
    pts.append(start + levels)
    for c in path.inner:
        pts += [c + levels, c - levels, np.array([c])]
    g = np.unique(np.concatenate(pts))
    return g[(g >= start) & (g <= top)]


def _edge_wave_response(m: HalfSpace, tf: RaisedCosine, xe: float, z: float, wave: str,
                        t: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """int h(tau) P1(t - tau) d tau for the regular terms of wave `wave` of an edge at horizontal
    offset xe >= 0 from the receiver at depth z: {term: array over t}. P1 is constant (p0 T) before
    t - T, so that part is p0 T S(sigma) (the step response at the grid point sigma just before
    t - T, a running sum over the graded grid); the rest, from sigma to t, is integrated directly."""
    path = _EdgePath(m, wave, xe, z)
    period = tf.period
    singular = np.array([path.start, *path.inner])
    # The break t - T, snapped onto a singular point next to it.
    brk = t - period
    near = np.abs(brk[:, None] - singular[None, :])
    j = np.argmin(near, axis=1)
    brk = np.where(near[np.arange(len(t)), j] <= SNAP * period, singular[j], brk)
    grid = _step_grid(path, float(np.max(brk, initial=path.start)), period / 16.0, period)
    if len(grid) > 1:
        inc = _quadrature(path, grid[:-1], grid[1:], STEP_NODES)
        steps = {k: np.concatenate([[0.0], np.cumsum(v)]) for k, v in inc.items()}
    else:
        steps = {k: np.zeros(1) for k in path.names}
    idx = np.clip(np.searchsorted(grid, brk, side="right") - 1, 0, len(grid) - 1)
    sigma = np.where(brk > path.start, grid[idx], path.start)
    total = tf.amplitude * period
    # From sigma to the break (inside one grid interval, where P1 = p0 T): STEP_NODES nodes.
    gap = _quadrature(path, sigma, np.maximum(brk, sigma), STEP_NODES)
    # From the break to t: P1(t - tau), with t - tau = (t - b) + (b - tau) exact near tau = t.
    short = _quadrature(path, np.maximum(brk, path.start), t, n,
                        weight_fn=lambda a, b, fa, tb: tf.integral((t[:, None, None] - b) + tb))
    return {k: short[k] + total * (gap[k] + np.where(brk > path.start, steps[k][idx], 0.0)) for k in path.names}


def _edge_scalar_response(m: HalfSpace, tf: RaisedCosine, xe: float, z: float, t: np.ndarray,
                          n: int) -> np.ndarray:
    """int F_e(tau) p(t - tau) d tau for u3's P pole part of an edge at signed offset xe: F_e = 1
    from x3/c_P to t_P for xe < 0 (the residue, the 1-D plane wave), then arg p(tau) / pi."""
    sp = 1.0 / m.c_p
    r = math.hypot(xe, z)
    t_p = sp * r
    start = sp * z if xe < 0 else t_p
    inner = [t_p] if xe < 0 and t_p > start else []
    lo = np.maximum(t - tf.period, start)   # p(t - tau) = 0 before t - T
    tau, wt, a, b, from_a, to_b = _panel_nodes(lo, inner, t, n)
    d = np.where(tau >= t_p, (a - t_p) + from_a, 0.0)
    f = np.where(tau >= t_p, np.arctan2(z * np.sqrt(d * (t_p + tau)), xe * tau) / math.pi, 1.0)
    pt = tf.value((t[:, None, None] - b) + to_b)
    return np.sum(np.where(wt > 0.0, f * pt * wt, 0.0), axis=(1, 2))


def cagniard(problem: Problem, x1: float, x3: float, t, nodes: int = GAUSS_NODES,
             chunk: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Route 1: (u1, u3) at the interior point (x1, x3 > 0) at the times t (s)."""
    if not x3 > 0.0:
        raise ExactError(f"cagniard: x3 = {x3:g}: the point must be inside the body (x3 > 0)")
    m, tf = problem.medium, problem.load.time_function
    t = np.atleast_1d(np.asarray(t, dtype=float))
    lo, hi = problem.load.edges
    edges = ((x1 - hi, +1.0), (x1 - lo, -1.0))   # [e^{-sp x_R} - e^{-sp x_L}] / (sp)
    u1, u3 = np.zeros(len(t)), np.zeros(len(t))
    with np.errstate(divide="ignore", invalid="ignore"):
        _cagniard_chunks(m, tf, edges, x3, t, nodes, chunk, u1, u3)
    return u1, u3


def _cagniard_chunks(m, tf, edges, x3, t, nodes, chunk, u1, u3) -> None:
    for k0 in range(0, len(t), chunk):
        tc = t[k0:k0 + chunk]
        for xe, sign in edges:
            u3[k0:k0 + chunk] += sign / (m.rho * m.c_p) * _edge_scalar_response(m, tf, xe, x3, tc, nodes)
            mirror = 1.0 if xe >= 0 else -1.0
            for wave in ("P", "S"):
                terms = _edge_wave_response(m, tf, abs(xe), x3, wave, tc, nodes)
                for name, val in terms.items():
                    par = 1.0 if mirror > 0 else _PARITY[name]
                    if name.startswith("x"):
                        u1[k0:k0 + chunk] += sign * par / m.mu * val
                    else:
                        u3[k0:k0 + chunk] += sign * par / m.mu * val


# --- route 2: wavenumber-frequency integral --------------------------------------------------

def plane_wave_modes(m: HalfSpace, k, s):
    """The two plane waves decaying into the body, u = U e^{i k x1 - nu x3} e^{st}: displacement
    U and traction on x3 = const, T = (sigma13, sigma33), from Hooke's law: {wave: (U, T, nu)}."""
    lam, mu = m.lam, m.mu
    out = {}
    for wave, c in (("P", m.c_p), ("S", m.c_s)):
        nu = np.sqrt(k * k + (s / c) ** 2)      # principal root: Re nu > 0 for Re s > 0
        if wave == "P":                          # grad of e^{ikx - nu z}
            u = (1j * k, -nu)
        else:                                    # curl of e^{ikx - nu z} e2: (-d/dz, d/dx)
            u = (nu + 0 * k, 1j * k)
        d1 = (1j * k * u[0], 1j * k * u[1])      # d/dx1
        d3 = (-nu * u[0], -nu * u[1])            # d/dx3
        t13 = mu * (d3[0] + d1[1])
        t33 = lam * d1[0] + (lam + 2.0 * mu) * d3[1]
        out[wave] = (u, (t13, t33), nu)
    return out


def wavenumber(problem: Problem, x1: float, x3: float, t_end: float, f_max: float = 40e6,
               periods: float = 3.0, damping: float = 18.0, dk_factor: float = 0.17,
               decay: float = 40.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Route 2: (t, u1, u3) at (x1, x3 > 0) on t in [0, t_end], sampled at 1 / (2 f_max).

    The FFT period is `periods` x t_end, the damping eps = `damping` / period (the wrap-around of
    later times enters at e^{-damping}); dk = dk_factor x eps / c_P (the branch points of nu_P lie
    eps / c_P from the real k axis: trapezoid error ~ e^{-2 pi / dk_factor}); k runs to where
    e^{-nu x3} < e^{-decay}. Frequencies above f_max are left out (the raised cosine's spectrum
    falls as f^-3)."""
    if not x3 > 0.0:
        raise ExactError(f"wavenumber: x3 = {x3:g}: the point must be inside the body (x3 > 0)")
    m, load = problem.medium, problem.load
    tf = load.time_function
    dt = 0.5 / f_max
    n_t = 2 * int(math.ceil(0.5 * periods * t_end / dt))
    period = n_t * dt
    eps = damping / period
    omega = 2.0 * math.pi * np.arange(n_t // 2 + 1) / period
    s_all = eps + 1j * omega
    dk = dk_factor * eps / m.c_p
    xr = x1 - load.center
    spec1 = np.zeros(len(s_all), dtype=complex)
    spec3 = np.zeros(len(s_all), dtype=complex)
    c_min = 0.9 * m.c_s   # below the Rayleigh speed: k past the pole and both branch points
    block = 32
    for i0 in range(0, len(s_all), block):
        s = s_all[i0:i0 + block, None]
        k_max = math.hypot(abs(s_all[min(i0 + block, len(s_all)) - 1]) / c_min, decay / x3)
        k = np.arange(int(math.ceil(k_max / dk)) + 1) * dk
        wk = np.full(len(k), dk)
        wk[0] *= 0.5                              # trapezoid on [0, K], the k < 0 half by symmetry
        kk = k[None, :]
        modes = plane_wave_modes(m, kk, s)
        (up, tp, nup), (us, ts, nus) = modes["P"], modes["S"]
        # The strip's transform (centred) times the time function's: sigma33 = -p on the patch.
        load_k = -load.width * np.sinc(kk * load.width / (2.0 * math.pi)) * tf.laplace(s)
        det = tp[0] * ts[1] - ts[0] * tp[1]
        a_p = -ts[0] * load_k / det
        a_s = tp[0] * load_k / det
        ep, es = np.exp(-nup * x3), np.exp(-nus * x3)
        u1k = a_p * up[0] * ep + a_s * us[0] * es      # odd in k
        u3k = a_p * up[1] * ep + a_s * us[1] * es      # even in k
        spec1[i0:i0 + block] = (u1k * (1j * np.sin(kk * xr))) @ wk / math.pi
        spec3[i0:i0 + block] = (u3k * np.cos(kk * xr)) @ wk / math.pi
    t = np.arange(n_t) * dt
    keep = t <= t_end * (1 + 1e-12)
    grow = np.exp(eps * t[keep])
    u1 = np.fft.irfft(spec1, n_t)[keep] / dt * grow
    u3 = np.fft.irfft(spec3, n_t)[keep] / dt * grow
    return t[keep], u1, u3


# --- scenes ----------------------------------------------------------------------------------

def _get(table: dict, file: str, key: str, kind=(int, float)):
    node = table
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise ExactError(f"{file}: {key}: missing")
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, kind):
        raise ExactError(f"{file}: {key}: wrong type ({type(node).__name__})")
    return node


def problem_from_scene(table: dict, file: str = "scene") -> Problem:
    """The half-space problem of a scene; ExactError (one line, naming the key) when the exact
    solution does not apply: a non-isotropic material, a displacement source, another time
    function or profile."""
    rho = float(_get(table, file, "material.rho"))
    c11, c13, c33, c55 = (float(_get(table, file, f"material.{k}")) for k in ("C11", "C13", "C33", "C55"))
    if rho <= 0 or c55 <= 0:
        raise ExactError(f"{file}: material: rho and C55 must be positive (rho = {rho:g}, C55 = {c55:g})")
    lam, mu = c13, c55
    iso = lam + 2.0 * mu
    if abs(c11 - iso) > ISOTROPY_RTOL * iso or abs(c33 - iso) > ISOTROPY_RTOL * iso:
        raise ExactError(f"{file}: material: not isotropic (C11 = {c11:g}, C33 = {c33:g}, C13 + 2 C55 = {iso:g} Pa): "
                         "the exact half-space solution needs C11 = C33 = C13 + 2 C55")
    if lam + mu <= 0:   # plane strain: lambda + mu > 0 (positive bulk modulus)
        raise ExactError(f"{file}: material: C13 + C55 = {lam + mu:g} Pa is not positive")
    kind = _get(table, file, "source.kind", str)
    if kind != "traction":
        raise ExactError(f"{file}: source.kind: '{kind}': the exact solution is for a traction patch (kind = \"traction\")")
    tfn = _get(table, file, "source.time_function", str)
    if tfn != "raised_cosine":
        raise ExactError(f"{file}: source.time_function: '{tfn}': the exact solution is implemented for the raised cosine only")
    profile = table.get("source", {}).get("profile", "uniform")
    if profile != "uniform":
        raise ExactError(f"{file}: source.profile: '{profile}': the exact solution is for a uniform patch")
    amplitude = float(_get(table, file, "source.amplitude"))
    period = float(_get(table, file, "source.period"))
    if period <= 0:
        raise ExactError(f"{file}: source.period: {period:g} is not positive")
    center, width = float(_get(table, file, "source.center")), float(_get(table, file, "source.width"))
    pw, ph = float(_get(table, file, "domain.width")), float(_get(table, file, "domain.height"))
    if width <= 0 or center - 0.5 * width < 0 or center + 0.5 * width > pw:
        raise ExactError(f"{file}: source: the patch [{center - 0.5 * width:g}, {center + 0.5 * width:g}] m "
                         f"is not on the face [0, {pw:g}] m")
    return Problem(HalfSpace(rho, lam, mu), StripLoad(center, width, RaisedCosine(amplitude, period)), Plate(pw, ph))


def receiver_placement(problem: Problem, x1: float, x3: float) -> str | None:
    """None for a receiver strictly inside the plate, else why it is left out."""
    W, H = problem.plate.width, problem.plate.height
    if x3 == 0.0:
        return ("on the loaded face x3 = 0 (left out: there the Cagniard path runs through the Rayleigh pole, "
                "which this solution does not treat)")
    if x3 == H:
        return "on the bottom face x3 = H (not a half-space point)"
    if x1 == 0.0 or x1 == W:
        return "on a side face (not a half-space point)"
    return None


def scene_end(table: dict, file: str) -> float:
    end = _get(table, file, "time.end", (int, float, str))
    if isinstance(end, str):
        raise ExactError(f"{file}: time.end: '{end}': the exact command needs a numeric end time")
    return float(end)


def known_scenes() -> dict[str, str]:
    from verification import config
    return {**config.REPORT_SCENES, **config.CI_REPORT_SCENES, **config.EXACT_SCENES}


def resolve_scene(scene: str) -> Path:
    """A built-in scene's name (config) or a scene file's path."""
    known = known_scenes()
    if scene in known:
        return ROOT / known[scene]
    p = Path(scene)
    if p.is_file():
        return p
    if not p.is_absolute() and (ROOT / p).is_file():
        return ROOT / p
    raise ExactError(f"no scene named or at '{scene}' (known: {', '.join(sorted(known))})")


@dataclasses.dataclass
class ReceiverHistory:
    name: str
    x1: float
    x3: float
    t: np.ndarray
    u1: np.ndarray
    u3: np.ndarray
    valid_until: float
    first_arrival: float
    seconds: float


def exact_histories(problem: Problem, receivers: list[dict], end: float, dt: float, nodes: int = GAUSS_NODES):
    """Route 1 at every receiver inside the plate: ([ReceiverHistory], {left-out name: reason})."""
    done, left_out = [], {}
    for rec in receivers:
        name, x1, x3 = rec["name"], float(rec["x1"]), float(rec["x3"])
        why = receiver_placement(problem, x1, x3)
        if why is not None:
            left_out[name] = why
            continue
        t0 = time.monotonic()
        window = valid_until(problem, x1, x3)
        t_last = min(end, window)
        t = np.arange(int(math.floor(t_last / dt * (1 + 1e-12))) + 1) * dt
        u1, u3 = cagniard(problem, x1, x3, t, nodes=nodes)
        done.append(ReceiverHistory(name, x1, x3, t, u1, u3, window, first_arrival(problem, x1, x3),
                                    time.monotonic() - t0))
    return done, left_out


def _version() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
                              text=True, check=True).stdout.strip() or "unknown"
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _receivers(table: dict, file: str, problem: Problem) -> list[dict]:
    recs = table.get("receivers", [])
    if not isinstance(recs, list) or not recs:
        raise ExactError(f"{file}: receivers: no [[receivers]] tables")
    W, H = problem.plate.width, problem.plate.height
    for i, rec in enumerate(recs):
        if not isinstance(rec, dict):
            raise ExactError(f"{file}: receivers[{i}]: not a table")
        name = _get(rec, file, "name", str)
        x1, x3 = float(_get(rec, file, "x1")), float(_get(rec, file, "x3"))
        if not (0.0 <= x1 <= W and 0.0 <= x3 <= H):
            raise ExactError(f"{file}: receivers.{name}: ({x1:g}, {x3:g}) m is outside the plate")
    return recs


def write_exact(scene_file: Path, out: Path, route_check: bool = False) -> dict:
    """Compute the exact histories of a scene and write them to `out` (a temporary file renamed
    at the end: a failure leaves no file). Returns a summary per receiver."""
    import h5py

    started = time.monotonic()
    text = scene_file.read_text()
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ExactError(f"{scene_file}: not valid TOML ({e})") from None
    name = _get(table, str(scene_file), "name", str)
    problem = problem_from_scene(table, str(scene_file))
    end = scene_end(table, str(scene_file))
    receivers = _receivers(table, str(scene_file), problem)
    dt = problem.load.time_function.period / SAMPLES_PER_PERIOD
    setup = time.monotonic() - started
    histories, left_out = exact_histories(problem, receivers, end, dt)
    checks = {}
    if route_check:
        for h in histories:
            checks[h.name] = route_agreement(problem, h.x1, h.x3, min(end, h.valid_until))
    wall = time.monotonic() - started
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            a = f.attrs
            a["method"] = "exact"
            a["scene"] = name
            a["scene_toml"] = text
            a["version"] = _version()
            a["numerics_version"] = EXACT_NUMERICS_VERSION
            # No discretisation: no spacing, unknowns or stability limit (NaN: does not apply).
            a["spacing"] = 0.0
            a["n_unknowns"] = 0
            a["threads"] = 1
            a["dt"] = dt
            a["n_steps"] = max((len(h.t) - 1 for h in histories), default=0)
            a["courant"] = math.nan
            a["stable_dt"] = math.nan
            a["wall_time_s"] = wall
            a["setup_time_s"] = setup
            a["route"] = "cagniard"
            a["method_description"] = (
                "exact 2-D plane-strain half-space response to a uniform normal traction on the patch "
                "(Lamb's problem), Cagniard-de Hoop (Lamb 1904, Pekeris 1955, de Hoop 1960), strip "
                "integrated exactly in x1, convolved with the raised cosine by Gauss-Legendre panels; "
                "verification/exact.py")
            a["sample_rule"] = (f"dt = period / {SAMPLES_PER_PERIOD}; each receiver from t = 0 to "
                                "min(time.end, valid_until)")
            a["valid_until_rule"] = ("earliest reflected P path: shortest distance from a patch point to the "
                                     "receiver's mirror image in the bottom or a side face, over c_P")
            a["gauss_nodes"] = GAUSS_NODES
            a["lambda"], a["mu"], a["rho"] = problem.medium.lam, problem.medium.mu, problem.medium.rho
            a["c_p"], a["c_s"] = problem.medium.c_p, problem.medium.c_s
            a["left_out"] = ",".join(left_out)
            a["left_out_reasons"] = "; ".join(f"{k}: {v}" for k, v in left_out.items())
            g = f.create_group("receivers")
            for h in histories:
                r = g.create_group(h.name)
                r.create_dataset("t", data=h.t)
                r.create_dataset("u1", data=h.u1)
                r.create_dataset("u3", data=h.u3)
                r.attrs["valid_until"] = h.valid_until
                r.attrs["first_arrival"] = h.first_arrival
                r.attrs["x1"], r.attrs["x3"] = h.x1, h.x3
                r.attrs["seconds"] = h.seconds
                if h.name in checks:
                    r.attrs["wavenumber_route_rel_l2"] = checks[h.name]
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return {"receivers": {h.name: {"valid_until": h.valid_until, "samples": len(h.t), "t_last": float(h.t[-1]),
                                   "seconds": h.seconds,
                                   **({"wavenumber_route_rel_l2": checks[h.name]} if h.name in checks else {})}
                          for h in histories},
            "left_out": left_out, "wall_time_s": wall}


@dataclasses.dataclass
class ExactFile:
    """An exact file as the harness reads it: the histories (a RunResults in the results layout),
    each receiver's `valid_until`, and the receivers left out with their reasons."""
    run: object                      # verification.results.RunResults
    valid_until: dict[str, float]
    left_out: dict[str, str]

    def window_end(self, name: str) -> float:
        """The end of the receiver's comparison window: its last exact sample, min(time.end,
        valid_until) on the file's dt (at most one dt, 1 ns, short of valid_until)."""
        return min(self.valid_until[name], float(self.run.receivers[name].t[-1]))


def read_exact(path: Path) -> ExactFile:
    """Read a file `write_exact` wrote; ExactError (one line, naming the file) when it is not one."""
    import h5py

    from verification.results import ResultsLayoutError, read_results
    try:
        r = read_results(path)
        with h5py.File(path, "r") as f:
            valid = {n: float(g.attrs["valid_until"]) for n, g in f["receivers"].items()}
    except (OSError, KeyError, ResultsLayoutError) as e:
        raise ExactError(f"{path}: not an exact file ({type(e).__name__}: {e})") from None
    if r.attrs.get("method") != "exact":
        raise ExactError(f"{path}: not an exact file (method = {r.attrs.get('method')!r})")
    names = [n for n in str(r.attrs.get("left_out", "")).split(",") if n]
    reasons = str(r.attrs.get("left_out_reasons", ""))
    left = {}
    for i, n in enumerate(names):
        start = reasons.find(f"{n}: ")
        stop = reasons.find(f"; {names[i + 1]}: ") if i + 1 < len(names) else len(reasons)
        left[n] = reasons[start + len(n) + 2:stop] if start >= 0 else "left out"
    return ExactFile(r, valid, left)


def cached_exact(scene_file: Path, cache_dir: Path) -> Path:
    """The scene's exact file in `cache_dir`/exact/ (the harness's results/), written on first use
    (seconds a receiver). Keyed by the scene text, EXACT_NUMERICS_VERSION and this module's source:
    any edit here recomputes it."""
    import hashlib
    text = Path(scene_file).read_text()
    h = hashlib.sha256(text.encode())
    h.update(f"exact_numerics_version={EXACT_NUMERICS_VERSION}".encode())
    h.update(Path(__file__).read_bytes())
    name = tomllib.loads(text).get("name", Path(scene_file).stem)
    out = Path(cache_dir) / "exact" / f"{name}_{h.hexdigest()[:20]}.h5"
    if not out.exists():
        write_exact(Path(scene_file), out)
    return out


def rel_l2(a1, a3, b1, b3) -> float:
    """||a - b|| / ||b|| on the vector (u1, u3), sample by sample."""
    return float(np.sqrt(np.sum((a1 - b1) ** 2 + (a3 - b3) ** 2) / np.sum(b1 ** 2 + b3 ** 2)))


def route_agreement(problem: Problem, x1: float, x3: float, t_end: float, **kw) -> float:
    """rel-L2 of route 2 against route 1 over [0, t_end], on route 2's samples."""
    t, w1, w3 = wavenumber(problem, x1, x3, t_end, **kw)
    c1, c3 = cagniard(problem, x1, x3, t)
    return rel_l2(w1, w3, c1, c3)


# --- command ---------------------------------------------------------------------------------

def add_arguments(p) -> None:
    p.add_argument("scene", help="scene name (steel_plate_traction) or file")
    p.add_argument("-o", "--output", required=True, help="results file to write (HDF5, contract §4 layout)")
    p.add_argument("--check-routes", action="store_true",
                   help="also run the wavenumber route at each receiver and store its rel-L2 distance")


def main(args) -> int:
    try:
        scene_file = resolve_scene(args.scene)
        summary = write_exact(scene_file, Path(args.output), route_check=args.check_routes)
    except ExactError as e:
        print(f"exact: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"exact: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("exact: interrupted", file=sys.stderr)
        return 130
    for n, r in summary["receivers"].items():
        extra = f", wavenumber route {r['wavenumber_route_rel_l2']:.2e}" if "wavenumber_route_rel_l2" in r else ""
        print(f"exact: {n}: {r['samples']} samples to {r['t_last'] * 1e6:.3f} us (valid until "
              f"{r['valid_until'] * 1e6:.3f} us), {r['seconds']:.1f} s{extra}", file=sys.stderr)
    for n, why in summary["left_out"].items():
        print(f"exact: {n} left out: {why}", file=sys.stderr)
    print(f"exact: wrote {args.output}", file=sys.stderr)
    return 0
