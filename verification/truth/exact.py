"""Exact references for the steel plate's two loads on an isotropic half-space: Lamb's problem (a
uniform normal traction on a strip, source.kind = "traction") and the frictionless flat punch (a
prescribed normal displacement on the strip, source.kind = "displacement"; its own section below,
"The displacement patch").

The traction problem (plane strain, the solvers' conventions, contract §2 and the scene's [source]):
the body is x3 > 0 (x3 points into the plate), its face x3 = 0 is free except on the patch |x1 - c| <= w/2,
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

The displacement patch (`punch`, the command's route "punch_wavenumber" for kind = "displacement").
  The problem (../shared/spec/formulation.md, source S15): on the patch |x1 - c| <= b (b = w/2) of
  the face the normal displacement is prescribed for all t, u3(x1, 0, t) = s(t) = u0 (1 - cos(2 pi t
  / T)) on [0, T] and 0 after it (the patch stays clamped), the shear traction sigma13 is zero on the
  whole face (u1 free on the patch), and off the patch the face is free; a positive s pushes into
  the body (+x3), as a positive p does. A mixed boundary problem: the unknown is the contact
  pressure q(x1, t) (sigma33 = -q on the patch, the traction route's sign), solved at each complex
  frequency s = eps + i omega of route 2's grid (Laplace in t, Fourier in x1).
  Basis (Gladwell, Contact Problems in the Classical Theory of Elasticity, 1980, ch. on the plane
  punch): q = s_hat sum_j c_j T_2j(xi) / sqrt(1 - xi^2), xi = (x1 - c) / b, even orders by
  symmetry; the weight is the flat punch's inverse-square-root edge singularity, and the static
  punch is the single term j = 0. Its transform is q_hat(k) = b pi sum_j c_j (-1)^j J_2j(k b) e^{-ikc}
  (int T_n(xi) (1 - xi^2)^(-1/2) e^{-i kappa xi} d xi = pi (-i)^n J_n(kappa); DLMF 10.9.2). The face's
  normal compliance G33 = u3_hat / q_hat at x3 = 0 is plane_wave_modes' 2x2 traction solve with
  sigma13 = 0, written out (`face_compliance`): (s/c_S)^2 nu_P / (mu R), R the Rayleigh function,
  computed without its cancellation at |k| >> |s|/c (`_rayleigh`); 1/(rho c_P s) at k = 0, the 1-D
  impedance, (lambda + 2 mu) / (2 mu (lambda + mu) |k|) for |k| >> |s|/c, the static (Flamant)
  compliance (e.g. Kausel, Fundamental Solutions in Elastodynamics, 2006). Galerkin (u3 = s_hat
  on the patch tested with T_2i(xi) / sqrt(1 - xi^2)): sum_j A_ij c_j = pi delta_i0 with
  A_ij = pi (-1)^(i+j) int_0^inf G33(t/b, s) J_2i(t) J_2j(t) dt (t = k b), a symmetric system,
  condition numbers 20-70; the total force is F = pi b c_0 s_hat.
  Orders: across the patch the pressure carries the P and S waves grazing from the edges, e^{i
  kappa xi} with kappa up to kappa_S = |s| b / c_S, whose Chebyshev coefficients J_n(kappa) vanish
  super-exponentially past n ~ kappa + O(kappa^(1/3)) (an Airy transition): the orders run to
  kappa_S + 6 kappa_S^(1/3) + 10 (12 to 124 terms, orders to 246 at 40 MHz; the last
  coefficients are 1e-14 of c_0).
  The k-integral on a complex contour, exact to round-off (no truncated tail): G33 is analytic in the
  first quadrant of t (its branch points +-i s b/c and Rayleigh poles +-i s b/c_R lie in the second
  and fourth quadrants, eps b/c from the real axis, which a real-axis rule would have to resolve;
  on the imaginary axis for a real s), so the
  path goes from 0 up the ray arg t = pi/4 (graded geometrically towards 0, where the branch points
  are |s| b/c_P away), along Im t = H = 4 (Gauss-Legendre panels of 12 with 20 nodes: the
  singularities and J's e^{+-2it} are >= H away) and back to the real axis at Z (past the Rayleigh
  pole and 1.15 x the highest order). Beyond Z, where G33 ~ 1/t (the static compliance: the
  integrand falls only as 1/t^2, oscillating), the Hankel split J_m J_n = (J_m J_n + Y_m Y_n)/2 +
  H1_m H1_n / 4 + H2_m H2_n / 4 (DLMF 10.4.3-4): the first does not oscillate (its phase ~ (m^2 -
  n^2) / 2t) and is integrated on the real axis in u = Z/t in (0, 1], which maps its algebraic tail
  onto a smooth integrand; the other two decay as e^{-+2it} and are rotated up and down from Z
  (DLMF 10.17 for their decay; G33 has no singularity in Re t >= Z). The contour is s-independent,
  so its Bessel tables are computed once per band of frequencies (orders, Z) and each frequency
  costs one symmetric rank-k product (zsyrk). Checked: with G33 replaced by 1/t the rule gives
  Weber-Schafheitlin's int J_m J_n / t = delta_mn / 2n (DLMF 10.22.57) to 6e-14.
  The field: route 2's wavenumber integral (real k, trapezoid, dk = 0.17 eps / c_P) with q_hat in
  place of the uniform strip's transform. But the patch's pressure tends at high frequency to the
  1-D impedance pressure q0 = rho c_P s'(t) (its total force F / (2 b rho c_P s s_hat) -> 1), so
  the histories' spectra fall only as f^-3 and a 40 MHz band would leave ~1e-4 at A (20 -> 40 MHz
  moves A by 8.9e-4). So q0 (uniform, ImpedancePressure: p = rho c_P s'(t), P1 = rho c_P s(t)) is
  subtracted and its part computed by route 1 (Cagniard-de Hoop, all frequencies); only the rest,
  the edges' diffraction, goes through the k-integral, up to f_max = 40 MHz. The FFT runs on the
  output grid dt = T/500 (frequencies above f_max zero), period 3 x the latest window, eps =
  18 / period, as route 2.
  Measured (test_exact_punch.py; the histories over A's and C's windows, rel-L2): the face
  conditions from the field solution at x3 = 0 (u3 - s_hat on the patch, sigma33 off it, sigma13,
  at s = eps and 2, 10, 30 MHz) within 1e-10 of s_hat and 5e-8 of the mean pressure; f_max 20 / 30 /
  40 / 50 MHz against 60 MHz: A 5.3e-6 / 1.6e-6 / 6.3e-7 / 2.8e-7, C 1.4e-5 / 4.0e-6 / 1.6e-6 /
  7.3e-7 (order ~3.2: 40 MHz is within ~1e-6 (A) and ~2e-6 (C) of the limit); fewer (4 k^(1/3) + 4)
  or more (8 k^(1/3) + 20) orders 1e-14; a finer contour (30 nodes a panel, Z x 1.13, finer tails)
  4e-13; the field's dk x 0.7 and decay 50 8e-16; damping 24 over 4 windows, or 14, 1e-8 / 2e-8.
  Below the patch at 1 mm the 1-D plane wave u3 = s(t - x3/c_P), u1 = 0, until the nearer edge's
  first P wave, to 2.3e-8 (centre) and 3.5e-7 (1 mm off it) of 2 u0; at small real s the pressure
  tends to the static punch's (c_1 / c_0 = 1.1e-4, 1.6e-6, 2.1e-8 at s = 1e4, 1e3, 1e2 1/s) with
  1 / (b c_0) = C ln(1/s) + const, C = (lambda + 2 mu) / (2 mu (lambda + mu)) the static
  compliance's constant (the 2-D punch's logarithm, e.g. Karasudhi, Keer & Lee, J. Appl. Mech. 1968;
  the slope is C within 7e-7), and at high frequency F -> 2 b rho c_P s s_hat (1.7e-3 off at 40 MHz,
  falling as 1/f: the edges' share).
  The command on steel_plate takes about 13-15 s on one core (A and C on one frequency grid: the
  contact solve ~8 s for 1534 frequencies, the field integral ~4 s, route 1's part ~1 s).
  Choices: the Galerkin test functions are the basis' (a symmetric system, the weight's edge
  singularity integrated exactly by the transform) rather than collocation; the contour rather
  than subtracting the static 1/k asymptote with closed-form tails (that leaves a 1/k^3
  remainder whose oscillating tail still needs the large-argument Bessel asymptotics, poor for
  orders ~ 100); the impedance subtraction rather than a wider band (the cost grows as f_max^4).

The command (`python3 -m verification exact SCENE -o OUT.h5`) writes route 1's histories (the
punch route's for a displacement patch, same layout, route "punch_wavenumber") in the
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

ROOT = Path(__file__).resolve().parents[2]
# Raised when a change moves the exact histories (attribute numerics_version of the files written).
EXACT_NUMERICS_VERSION = 1
SAMPLES_PER_PERIOD = 500
ISOTROPY_RTOL = 1e-9
# A displacement patch's peak 2 u0 at most this fraction of the patch width (linear elasticity; a
# larger one is taken for a unit mistake, e.g. a traction amplitude in Pa under kind = "displacement").
DISPLACEMENT_LIMIT = 0.01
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

    @property
    def total(self) -> float:
        """P1 after the pulse, int_0^T p = p0 T."""
        return self.amplitude * self.period


@dataclasses.dataclass(frozen=True)
class ImpedancePressure:
    """p(t) = Z s'(t), Z = rho c_P, for a face displacement s(t) (a RaisedCosine, amplitude in m): the
    pressure a uniform strip needs to move its face by s(t) in the 1-D plane wave u3 = s(t - x3/c_P)
    (the displacement patch's high-frequency limit; the route for it subtracts this load and
    computes its part by route 1). P1 = int_0^t p = Z s(t), zero again after the pulse."""
    impedance: float
    displacement: RaisedCosine

    @property
    def period(self) -> float:
        return self.displacement.period

    @property
    def total(self) -> float:
        return 0.0

    def value(self, t):
        d = self.displacement
        t = np.asarray(t, dtype=float)
        inside = (t >= 0.0) & (t <= d.period)
        return np.where(inside, self.impedance * d.amplitude * d.omega * np.sin(d.omega * t), 0.0)

    def integral(self, t):
        return self.impedance * self.displacement.value(t)

    def laplace(self, s):
        return self.impedance * s * self.displacement.laplace(s)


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
    """The half-space problem of a scene. kind "traction": sigma33 = -p(t) on the patch (Lamb's
    problem), load.time_function in Pa; kind "displacement": u3 = s(t) prescribed on the patch, zero
    shear traction (the frictionless flat punch), load.time_function in m."""
    medium: HalfSpace
    load: StripLoad
    plate: Plate
    kind: str = "traction"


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
    offset xe >= 0 from the receiver at depth z: {term: array over t}. P1 is constant (tf.total, p0 T
    for the raised cosine) before t - T, so that part is tf.total S(sigma) (the step response at the
    grid point sigma just before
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
    total = tf.total
    # From sigma to the break (inside one grid interval, where P1 = tf.total): STEP_NODES nodes.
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


# --- the displacement patch: the frictionless flat punch -------------------------------------

@dataclasses.dataclass(frozen=True)
class PunchNumerics:
    """The displacement patch's numerical parameters (module docstring, "The displacement patch");
    the defaults are the command's, each converged beyond the route's 1e-5 (test_exact_punch.py).

    Frequencies: the FFT period is `periods` x the window, eps = `damping` / period, frequencies to
    `f_max`. Field k-integral (real axis, trapezoid): dk = `dk_factor` x eps / c_P, to where
    e^{-nu x3} < e^{-decay} (as route 2). Basis: the even Chebyshev orders n <= kappa_S +
    `basis_slope` kappa_S^(1/3) + `basis_margin` (kappa_S = |s| b / c_S; orders counted in steps of
    `order_step`). Contact k-integral (t = k b): the ray t = r e^{i pi/4} to height `height`
    (`ray_nodes` a panel, graded geometrically towards 0), the line Im t = `height` in panels of
    `panel` with `panel_nodes` Gauss nodes, down to the real axis at Z >= `z_factor` x the highest
    order and past the Rayleigh pole; beyond Z the Hankel split: the non-oscillating part on the
    real axis (t = Z/u, panels of `cross_phase` radians of its phase, `cross_nodes` each), the two
    oscillating ones rotated up and down (y in [0, `rot_length`], `rot_panels` x `rot_nodes`).
    `subtract`: the 1-D impedance pressure's part by route 1 (False: all of it by the k-integral,
    which converges far more slowly in f_max; for the tests)."""
    f_max: float = 40e6
    periods: float = 3.0
    damping: float = 18.0
    dk_factor: float = 0.17
    decay: float = 40.0
    basis_slope: float = 6.0
    basis_margin: float = 10.0
    order_step: int = 4
    height: float = 4.0
    panel: float = 12.0
    panel_nodes: int = 20
    ray_nodes: int = 16
    z_factor: float = 1.15
    cross_nodes: int = 24
    cross_phase: float = 8.0
    rot_nodes: int = 8
    rot_panels: int = 10
    rot_length: float = 20.0
    block: int = 32
    subtract: bool = True


PUNCH = PunchNumerics()
# Raised when a change moves the displacement patch's histories (its files' numerics_version).
PUNCH_NUMERICS_VERSION = 1


def rayleigh_speed(m: HalfSpace) -> float:
    """c_R: the root xi = c_R / c_S in (0, 1) of (2 - xi^2)^2 = 4 sqrt(1 - xi^2) sqrt(1 - xi^2 c_S^2 / c_P^2)."""
    from scipy.optimize import brentq
    r = (m.c_s / m.c_p) ** 2

    def f(x):
        return (2.0 - x * x) ** 2 - 4.0 * math.sqrt(1.0 - x * x) * math.sqrt(1.0 - r * x * x)
    return m.c_s * brentq(f, 1e-6, 1.0 - 1e-15, xtol=1e-15, rtol=1e-15)


def _rayleigh(k2, sp2, ss2, nup, nus):
    """R = X - Y, X = (2 k^2 + s^2/c_S^2)^2, Y = 4 k^2 nu_P nu_S (mu^2 R is the 2x2 traction
    determinant of plane_wave_modes), free of its cancellation at |k| >> |s|/c: of X - Y and X + Y
    the larger is computed directly and R from (X - Y)(X + Y) = N(k^2), the quartic
    16 k^6 (ss2 - sp2) + 8 k^4 ss2 (3 ss2 - 2 sp2) + 8 k^2 ss2^3 + ss2^4 (ss2, sp2 = s^2/c_S^2, s^2/c_P^2)."""
    x = (2.0 * k2 + ss2) ** 2
    y = 4.0 * k2 * nup * nus
    d, e = x - y, x + y
    n = ((16.0 * (ss2 - sp2) * k2 + 8.0 * ss2 * (3.0 * ss2 - 2.0 * sp2)) * k2 + 8.0 * ss2 ** 3) * k2 + ss2 ** 4
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.abs(d) >= np.abs(e), d, n / e)


def _wavenumbers(m: HalfSpace, k, s):
    k2 = k * k
    sp2, ss2 = (s / m.c_p) ** 2, (s / m.c_s) ** 2
    nup, nus = np.sqrt(k2 + sp2), np.sqrt(k2 + ss2)
    return k2, sp2, ss2, nup, nus, _rayleigh(k2, sp2, ss2, nup, nus)


def face_compliance(m: HalfSpace, k, s):
    """G33(k, s) = u3 / q on the face x3 = 0 for sigma33 = -q e^{ikx1}, sigma13 = 0 (plane_wave_modes'
    2x2 traction solve, written out: s^2/c_S^2 nu_P / (mu R)); k complex on the contour (Re k >= 0,
    Im k >= 0, and the real axis beyond the Rayleigh pole either side). 1/(rho c_P s) at k = 0 (the
    1-D impedance), (lambda + 2 mu) / (2 mu (lambda + mu) k) for |k| >> |s|/c (the static compliance)."""
    k2, sp2, ss2, nup, nus, r = _wavenumbers(m, k, s)
    return ss2 * nup / (m.mu * r)


_GL01: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _gauss01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    if n not in _GL01:
        x, w = np.polynomial.legendre.leggauss(n)
        _GL01[n] = (0.5 * (x + 1.0), 0.5 * w)
    return _GL01[n]


def _panels(edges, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights of int over [edges[0], edges[-1]], n a panel."""
    x, w = _gauss01(n)
    e = np.asarray(edges, dtype=float)
    a, d = e[:-1, None], np.diff(e)[:, None]
    return (a + d * x).ravel(), (d * w).ravel()


def _hankel_orders(kind: int, n_top: int, t) -> np.ndarray:
    """H^(kind)_n(t), n = 0..n_top, at points t with |t| > n_top: scipy's orders 0 and 1, then the
    upward recurrence H_{n+1} = (2n/t) H_n - H_{n-1}, stable for the Hankel functions (the dominant
    solution: within 3e-13 of max |H| of scipy's for 1.15 n_top <= |t| <= 3.5 n_top; further out both
    carry the phase error ~ eps |t| of the argument's own rounding). Real t: J = Re H1, Y = Im H1."""
    from scipy.special import hankel1, hankel2
    f = hankel1 if kind == 1 else hankel2
    t = np.asarray(t)
    out = np.empty((len(t), n_top + 1), dtype=complex)
    out[:, 0] = f(0, t)
    if n_top >= 1:
        out[:, 1] = f(1, t)
    for n in range(1, n_top):
        out[:, n + 1] = (2.0 * n / t) * out[:, n] - out[:, n - 1]
    return out


class _PunchContour:
    """The s-independent quadrature of int_0^inf G(t) X_m(t) X_n(t) dt, t = k b, for the Galerkin
    matrix (X_n = (-1)^(n/2) J_n, n even), Bessel tables computed once: the line Im t = H (shared,
    to the largest Z) and, per band (Z, orders, ray grading), the ray from 0, the way down to the
    real axis at Z and the three tails beyond Z (J_m J_n = (J_m J_n + Y_m Y_n)/2 + H1_m H1_n/4 +
    H2_m H2_n/4)."""

    def __init__(self, num: PunchNumerics, nb_max: int, p_max: int):
        from scipy.special import jv
        self.num = num
        self.n = 2 * np.arange(nb_max)
        self.sign = (-1.0) ** np.arange(nb_max)
        H, L = num.height, num.panel
        x, w = _panels(H + L * np.arange(p_max + 1), num.panel_nodes)
        self.t_line = x + 1j * H
        self.w_line = w + 0j
        self.j_line = jv(self.n, self.t_line[:, None]) * self.sign
        self.bands: dict = {}

    def band(self, p: int, nb: int, level: int):
        """(Z, t, w, X, n_main) of a band: rows t (nodes), w (weights, with the tails' 1/2 and 1/4 and
        dt/dy), X[row, order]: int G X_m X_n ~ sum_rows w G(t) X_m X_n; the first n_main rows are
        the contour from 0 to Z."""
        key = (p, nb, level)
        if key in self.bands:
            return self.bands[key]
        from scipy.special import jv
        num = self.num
        H, L = num.height, num.panel
        z = 2.0 * H + L * p
        n, sg = self.n[:nb], self.sign[:nb]
        reach = H * math.sqrt(2.0)
        up, down = np.exp(0.25j * math.pi), np.exp(-0.25j * math.pi)
        r, wr = _panels([0.0, *(reach * 2.0 ** -np.arange(level, -1, -1.0))], num.ray_nodes)
        rd, wd = _panels([0.0, reach], num.panel_nodes)
        t_main = np.concatenate([up * r, self.t_line[:p * num.panel_nodes], (z - H) + 1j * H + down * rd])
        w_main = np.concatenate([up * wr, self.w_line[:p * num.panel_nodes], down * wd])
        x_main = np.concatenate([jv(n, (up * r)[:, None]) * sg, self.j_line[:p * num.panel_nodes, :nb],
                                 jv(n, ((z - H) + 1j * H + down * rd)[:, None]) * sg])
        n_top = float(n[-1])
        pieces = max(1, int(math.ceil(n_top * n_top / (2.0 * z) / num.cross_phase)))
        u, wu = _panels(np.linspace(0.0, 1.0, pieces + 1), num.cross_nodes)
        tc = z / u
        y, wy = _panels(np.linspace(0.0, num.rot_length, num.rot_panels + 1), num.rot_nodes)
        t = np.concatenate([t_main, tc, tc, z + 1j * y, z - 1j * y])
        w = np.concatenate([w_main, 0.5 * z / (u * u) * wu, 0.5 * z / (u * u) * wu, 0.25j * wy, -0.25j * wy])
        top = int(n[-1])
        hc = _hankel_orders(1, top, tc)[:, ::2] * sg
        x = np.concatenate([x_main, hc.real, hc.imag, _hankel_orders(1, top, z + 1j * y)[:, ::2] * sg,
                            _hankel_orders(2, top, z - 1j * y)[:, ::2] * sg])
        self.bands[key] = (z, t, w, x, len(t_main))
        return self.bands[key]


_CONTOURS: dict = {}
CONTOUR_CACHE_BYTES = 2 ** 30


def _contour(num: PunchNumerics, nb_max: int, p_max: int) -> _PunchContour:
    """The contact contour of these numerics, kept for the process (its bands are s-independent):
    rebuilt larger when a call needs more orders or a longer line (the bands carried over), the
    oldest bands dropped past CONTOUR_CACHE_BYTES."""
    key = (num.height, num.panel, num.panel_nodes, num.ray_nodes, num.cross_nodes, num.cross_phase,
           num.rot_nodes, num.rot_panels, num.rot_length)
    old = _CONTOURS.get(key)
    if old is None or len(old.n) < nb_max or len(old.t_line) < p_max * num.panel_nodes:
        new = _PunchContour(num, max(nb_max, len(old.n) if old else 0),
                            max(p_max, len(old.t_line) // num.panel_nodes if old else 0))
        if old is not None:
            new.bands.update(old.bands)
        _CONTOURS.clear()
        _CONTOURS[key] = old = new
    size = sum(b[3].nbytes for b in old.bands.values())
    while size > CONTOUR_CACHE_BYTES and old.bands:
        size -= old.bands.pop(next(iter(old.bands)))[3].nbytes
    return old


def _punch_plan(problem: Problem, s, num: PunchNumerics):
    """Per frequency: (orders nb, line panels p, ray level) of its band."""
    m = problem.medium
    b = 0.5 * problem.load.width
    a = np.abs(s)
    kappa = a * b / m.c_s
    need = kappa + num.basis_slope * np.cbrt(kappa) + num.basis_margin
    nb = np.maximum(np.ceil((0.5 * need + 1.0) / num.order_step) * num.order_step, 2).astype(int)
    n_top = 2.0 * (nb - 1)
    H, L = num.height, num.panel
    z = np.maximum(np.maximum(num.z_factor * n_top, a * b / rayleigh_speed(m) + 4.0 * H), 8.0 * H)
    p = np.ceil((z - 2.0 * H) / L).astype(int)
    delta = a * b / m.c_p       # the branch points' distance from t = 0
    reach = H * math.sqrt(2.0)
    level = np.clip(np.ceil(np.log2(4.0 * reach / delta)), 1, 60).astype(int)
    return nb, p, level


def punch_contact(problem: Problem, s, num: PunchNumerics = PUNCH) -> np.ndarray:
    """The contact pressure per unit s_hat at the complex frequencies s: c[i, j] with
    q(x1, s) = s_hat(s) sum_j c[i, j] T_2j(xi) / sqrt(1 - xi^2), xi = (x1 - c) / b (zero past each
    frequency's own orders). Galerkin: sum_n A_mn c_n = pi delta_m0,
    A_mn = pi (-1)^((m+n)/2) int_0^inf G33(t/b, s) J_m(t) J_n(t) dt."""
    from scipy.linalg.blas import zsyrk
    m = problem.medium
    b = 0.5 * problem.load.width
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    nb, p, level = _punch_plan(problem, s, num)
    contour = _contour(num, int(nb.max()), int(p.max()))
    out = np.zeros((len(s), int(nb.max())), dtype=complex)
    for i in range(len(s)):
        z, t, w, x, _ = contour.band(int(p[i]), int(nb[i]), int(level[i]))
        g = w * face_compliance(m, t / b, s[i])
        xg = x * np.sqrt(g)[:, None]
        upper = zsyrk(math.pi, xg, trans=1)
        a = upper + np.triu(upper, 1).T
        rhs = np.zeros(nb[i], dtype=complex)
        rhs[0] = math.pi
        out[i, :nb[i]] = np.linalg.solve(a, rhs)
    return out


def _face_integral(contour: _PunchContour, band, kernel, coef, xi, num: PunchNumerics, odd: bool = False):
    """The inverse transform at x1 = c + b xi (|xi| != 1) of kernel(t) q_hat(t), q_hat = b pi S(t),
    S = sum_j coef_j X_2j(t) (the pressure series' transform, even in t): int_0^inf kernel S cos(t xi)
    dt for an even kernel, i int_0^inf kernel S sin(t xi) dt for an odd one. Along the band's
    contour to Z; beyond it S = (S1 + S2) / 2 (the Hankel series) and the cosine or sine is split
    into e^{+-it xi}: each of the four terms ~ e^{i rho t} is rotated to where it decays (up for
    rho > 0, down for rho < 0; the scaled Hankel functions, y to 36 / |rho|)."""
    from scipy.special import hankel1e, hankel2e
    z, t, w, x, n_main = band
    nb = len(coef)
    n, sg = contour.n[:nb], contour.sign[:nb]
    tm, wm, sm = t[:n_main], w[:n_main], x[:n_main, :nb] @ coef
    sigma, gamma = (-1.0, 1j) if odd else (1.0, 1.0)
    front = 1j if odd else 1.0
    out = []
    for v in np.atleast_1d(xi):
        trig = np.sin(tm * v) if odd else np.cos(tm * v)
        val = np.sum(wm * kernel(tm) * sm * trig)
        for hankel, rho, f in ((hankel1e, 1.0 + v, 1.0), (hankel1e, 1.0 - v, sigma),
                               (hankel2e, v - 1.0, 1.0), (hankel2e, -1.0 - v, sigma)):
            # y to 36 / |rho| (e^{-36}), panels growing by 2 from z / 8 (the kernel's and the Hankel
            # series' own scale, |t| ~ z)
            span = 36.0 / abs(rho)
            first = min(z, span) / 8.0
            y, wy = _panels([0.0, *(first * 2.0 ** np.arange(int(math.ceil(math.log2(span / first))) + 1))],
                            2 * num.rot_nodes)
            direction = 1j if rho > 0 else -1j
            tt = z + direction * y
            series = (hankel(n, tt[:, None]) * sg) @ coef
            val += f / (4.0 * gamma) * np.sum(direction * wy * kernel(tt) * series * np.exp(1j * rho * tt))
        out.append(front * val)
    return np.array(out)


def punch_face(problem: Problem, s: complex, x1, num: PunchNumerics = PUNCH):
    """(u3, sigma33, sigma13) on the face x3 = 0 at the points x1 (none on a patch edge), per unit
    s_hat, at one complex frequency s: the transforms of the field solution (the contact pressure's
    series through plane_wave_modes, its tractions and the stable determinant mu^2 R) integrated
    back over k on the contact contour (_face_integral). On the patch u3 = 1 is prescribed, off it
    sigma33 = 0; sigma13 = 0 everywhere."""
    m, load = problem.medium, problem.load
    b = 0.5 * load.width
    c = punch_contact(problem, [s], num)[0]
    nb, p, level = (int(v[0]) for v in _punch_plan(problem, np.array([s]), num))
    c = c[:nb]
    xi = (np.atleast_1d(np.asarray(x1, dtype=float)) - load.center) / b
    if np.any(np.abs(np.abs(xi) - 1.0) < 1e-6):
        raise ExactError("punch_face: a point on a patch edge (the pressure is singular there)")
    # The contour's panels resolve e^{+-2it} (J_m J_n); cos(t xi) J_n oscillates up to e^{+-i(1+|xi|)t}.
    finer = max(1, int(math.ceil(0.5 * (1.0 + float(np.max(np.abs(xi)))))))
    fine = dataclasses.replace(num, panel=num.panel / finer)
    # Past Z, H1_n(t) e^{-it xi} ~ e^{i(phi_n(t) - xi t)}, phi_n' = sqrt(1 - n^2/t^2) (Debye): it decays
    # upwards only where phi_n' > |xi|, so on the patch Z is pushed past n / sqrt(1 - xi^2).
    inside = np.abs(xi[np.abs(xi) < 1.0])
    if len(inside):
        z_need = 1.1 * 2.0 * (nb - 1) / math.sqrt(1.0 - float(np.max(inside)) ** 2)
        p = max(p, int(math.ceil((z_need - 2.0 * num.height) / num.panel)))
    contour = _PunchContour(fine, nb, p * finer)
    band = contour.band(p * finer, nb, level)

    def fields(t):
        k = t / b
        (up, tp, _), (us, ts, _) = plane_wave_modes(m, k, s).values()
        det = m.mu * m.mu * _wavenumbers(m, k, s)[-1]
        a_p, a_s = ts[0] / det, -tp[0] / det           # sigma33 = -1, sigma13 = 0 on the face
        return (a_p * up[1] + a_s * us[1], a_p * tp[1] + a_s * ts[1], a_p * tp[0] + a_s * ts[0])

    u3 = _face_integral(contour, band, lambda t: fields(t)[0], c, xi, num)
    s33 = _face_integral(contour, band, lambda t: fields(t)[1], c, xi, num)
    s13 = _face_integral(contour, band, lambda t: fields(t)[2], c, xi, num, odd=True)
    return u3, s33, s13


def _impedance_problem(problem: Problem) -> Problem:
    """The uniform strip pressure p = rho c_P s'(t) (ImpedancePressure) as a traction problem (route 1)."""
    m, load = problem.medium, problem.load
    tf = ImpedancePressure(m.rho * m.c_p, load.time_function)
    return Problem(m, StripLoad(load.center, load.width, tf), problem.plate, "traction")


def _punch_spectra(problem: Problem, s_all, c_all, points, num: PunchNumerics = PUNCH):
    """(u1, u3) spectra at the points (x1, x3 > 0) of the contact pressure c_all (per unit s_hat,
    punch_contact) times s_hat, less the uniform 1-D impedance pressure when num.subtract: the
    wavenumber integral of route 2 (real k, trapezoid, dk = dk_factor eps / c_P) with the pressure's
    transform q_hat = b pi sum_j c_j (-1)^j J_2j(k b) in place of the uniform strip's."""
    from scipy.special import jv
    m, load = problem.medium, problem.load
    b = 0.5 * load.width
    tf = load.time_function
    imp = ImpedancePressure(m.rho * m.c_p, tf)
    s_all = np.asarray(s_all, dtype=complex)
    eps = float(s_all[0].real)
    dk = num.dk_factor * eps / m.c_p
    c_min = 0.9 * m.c_s   # below the Rayleigh speed: k past the pole and both branch points
    nb_each = np.array([np.max(np.nonzero(row)[0], initial=0) + 1 for row in c_all])
    orders = 2 * np.arange(c_all.shape[1])
    sign = (-1.0) ** np.arange(c_all.shape[1])
    out = {pt: (np.zeros(len(s_all), dtype=complex), np.zeros(len(s_all), dtype=complex)) for pt in points}
    for x3 in sorted({pt[1] for pt in points}):
        group = [pt for pt in points if pt[1] == x3]
        k_max = np.hypot(np.abs(s_all) / c_min, num.decay / x3)
        k_all = np.arange(int(math.ceil(float(k_max.max()) / dk)) + 1) * dk
        kb = k_all * b
        table = np.zeros((len(k_all), c_all.shape[1]))
        for j, n in enumerate(orders):       # J_n(kb) < 1e-300 well left of its turning point n
            live = kb > n - 30.0 * np.cbrt(n) - 40.0
            table[live, j] = jv(n, kb[live]) * sign[j]
        for i0 in range(0, len(s_all), num.block):
            sl = slice(i0, min(i0 + num.block, len(s_all)))
            s = s_all[sl, None]
            nk = int(math.ceil(float(k_max[sl].max()) / dk)) + 1
            nb = int(nb_each[sl].max())
            k = k_all[None, :nk]
            wk = np.full(nk, dk)
            wk[0] *= 0.5                      # trapezoid on [0, K], the k < 0 half by symmetry
            shat = tf.laplace(s)
            qk = b * math.pi * (table[:nk, :nb] @ c_all[sl, :nb].T).T * shat
            if num.subtract:
                qk = qk - imp.laplace(s) * load.width * np.sinc(k * b / math.pi)
            k2, sp2, ss2, nup, nus, r = _wavenumbers(m, k, s)
            a_p = -(2.0 * k2 + ss2) * qk / (m.mu * r)
            a_s = 2j * k * nup * qk / (m.mu * r)
            ep, es = np.exp(-nup * x3), np.exp(-nus * x3)
            u1k = 1j * k * a_p * ep + nus * a_s * es         # odd in k
            u3k = -nup * a_p * ep + 1j * k * a_s * es        # even in k
            for pt in group:
                xr = pt[0] - load.center
                out[pt][0][sl] = (u1k * (1j * np.sin(k * xr))) @ wk / math.pi
                out[pt][1][sl] = (u3k * np.cos(k * xr)) @ wk / math.pi
    return out


def punch_grid(t_end: float, dt: float, num: PunchNumerics = PUNCH):
    """The frequency grid of a window [0, t_end] on the samples dt: (s, n_t, eps), FFT period
    n_t dt = num.periods x t_end, eps = num.damping / period, frequencies to num.f_max."""
    n_t = 2 * int(math.ceil(0.5 * num.periods * t_end / dt))
    period = n_t * dt
    eps = num.damping / period
    n_f = min(n_t // 2 + 1, int(math.floor(num.f_max * period)) + 1)
    return eps + 2j * math.pi * np.arange(n_f) / period, n_t, eps


def punch_wavenumber_part(problem: Problem, points, t_end: float, dt: float, num: PunchNumerics = PUNCH):
    """The wavenumber-frequency part of `punch` (the contact pressure less the impedance pressure
    when num.subtract): (t, {point: (u1, u3)}) on t = j dt in [0, t_end]."""
    if not all(x3 > 0.0 for _, x3 in points):
        raise ExactError("punch: the points must be inside the body (x3 > 0)")
    s_all, n_t, eps = punch_grid(t_end, dt, num)
    c_all = punch_contact(problem, s_all, num)
    spectra = _punch_spectra(problem, s_all, c_all, list(points), num)
    t = np.arange(int(math.floor(t_end / dt * (1 + 1e-12))) + 1) * dt
    grow = np.exp(eps * t)
    return t, {pt: tuple(np.fft.irfft(v, n_t)[:len(t)] / dt * grow for v in spectra[pt]) for pt in points}


def punch(problem: Problem, points, t_end: float, dt: float, num: PunchNumerics = PUNCH,
          nodes: int = GAUSS_NODES):
    """The displacement patch's (u1, u3) at the points (x1, x3 > 0) on t = j dt in [0, t_end]:
    (t, {point: (u1, u3)}). The uniform impedance pressure's part by route 1 (cagniard with
    ImpedancePressure), the rest (all of it if not num.subtract) by the wavenumber-frequency
    integral of the contact pressure (punch_wavenumber_part): FFT period num.periods x t_end on the
    grid dt (so the frequencies above num.f_max are zero and the samples are the band-limited
    series' values)."""
    t, out = punch_wavenumber_part(problem, points, t_end, dt, num)
    if num.subtract:
        imp = _impedance_problem(problem)
        for pt in points:
            v1, v3 = cagniard(imp, pt[0], pt[1], t, nodes=nodes)
            out[pt] = (out[pt][0] + v1, out[pt][1] + v3)
    return t, out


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
    """The half-space problem of a scene, of its source's kind (traction: Lamb's problem; displacement:
    the frictionless flat punch); ExactError (one line, naming the key) when the exact solution
    does not apply: a non-isotropic material, another source kind, time function or profile, a
    displacement amplitude that is not small against the patch (DISPLACEMENT_LIMIT)."""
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
    if kind not in ("traction", "displacement"):
        raise ExactError(f"{file}: source.kind: '{kind}': the exact solution is for a traction or a displacement patch "
                         "(kind = \"traction\" or \"displacement\")")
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
    if kind == "displacement" and not 2.0 * abs(amplitude) <= DISPLACEMENT_LIMIT * width:
        raise ExactError(f"{file}: source.amplitude: {amplitude:g} m with source.kind = \"displacement\": the "
                         f"peak 2 u0 must be small against the patch width {width:g} m (at most "
                         f"{DISPLACEMENT_LIMIT:g} of it: linear elasticity); is it a traction amplitude in Pa?")
    return Problem(HalfSpace(rho, lam, mu), StripLoad(center, width, RaisedCosine(amplitude, period)), Plate(pw, ph),
                   kind)


def receiver_placement(problem: Problem, x1: float, x3: float) -> str | None:
    """None for a receiver strictly inside the plate, else why it is left out."""
    W, H = problem.plate.width, problem.plate.height
    if x3 == 0.0 and problem.kind == "displacement":
        return ("on the loaded face x3 = 0 (left out: there the field's k-integral has no e^(-nu x3) decay; "
                "the face's values at single frequencies are punch_face's)")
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
    from verification.runs import config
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
    """Route 1 (traction) or the punch route (displacement) at every receiver inside the plate:
    ([ReceiverHistory], {left-out name: reason})."""
    if problem.kind == "displacement":
        return _punch_histories(problem, receivers, end, dt, nodes)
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


def _punch_histories(problem: Problem, receivers: list[dict], end: float, dt: float, nodes: int = GAUSS_NODES):
    """The punch route at every receiver inside the plate, on one frequency grid (the latest
    receiver's window; the contact pressure is solved once): each receiver's samples from 0 to
    min(end, valid_until); `seconds` is the shared time split evenly plus nothing of its own."""
    left_out, inside = {}, []
    for rec in receivers:
        name, x1, x3 = rec["name"], float(rec["x1"]), float(rec["x3"])
        why = receiver_placement(problem, x1, x3)
        if why is not None:
            left_out[name] = why
        else:
            inside.append((name, x1, x3))
    if not inside:
        return [], left_out
    t0 = time.monotonic()
    last = {name: min(end, valid_until(problem, x1, x3)) for name, x1, x3 in inside}
    t, fields = punch(problem, [(x1, x3) for _, x1, x3 in inside], max(last.values()), dt, nodes=nodes)
    share = (time.monotonic() - t0) / len(inside)
    done = []
    for name, x1, x3 in inside:
        n = int(math.floor(last[name] / dt * (1 + 1e-12))) + 1
        u1, u3 = fields[(x1, x3)]
        done.append(ReceiverHistory(name, x1, x3, t[:n].copy(), u1[:n].copy(), u3[:n].copy(),
                                    valid_until(problem, x1, x3), first_arrival(problem, x1, x3), share))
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
    if route_check and problem.kind != "traction":
        raise ExactError(f"{scene_file}: --check-routes: the second route is the traction patch's; the displacement "
                         "patch has one route (its checks are verification/tests/test_exact_punch.py)")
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
            a["numerics_version"] = EXACT_NUMERICS_VERSION if problem.kind == "traction" else PUNCH_NUMERICS_VERSION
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
            if problem.kind == "traction":
                a["route"] = "cagniard"
                a["method_description"] = (
                    "exact 2-D plane-strain half-space response to a uniform normal traction on the patch "
                    "(Lamb's problem), Cagniard-de Hoop (Lamb 1904, Pekeris 1955, de Hoop 1960), strip "
                    "integrated exactly in x1, convolved with the raised cosine by Gauss-Legendre panels; "
                    "verification/truth/exact.py")
            else:
                a["route"] = "punch_wavenumber"
                a["method_description"] = (
                    "exact 2-D plane-strain half-space response to a prescribed normal displacement on the "
                    "patch with zero shear traction (the frictionless flat punch, a mixed boundary problem): "
                    "contact pressure at complex frequencies by a Chebyshev-Galerkin method (T_n / sqrt(1 - xi^2), "
                    "Gladwell 1980) with the face compliance integrated on a complex wavenumber contour; the "
                    "uniform 1-D impedance pressure rho c_P s'(t) by Cagniard-de Hoop, the rest by the "
                    "wavenumber-frequency integral (Bouchon & Aki 1977) to f_max; verification/truth/exact.py")
                a["punch_f_max"] = PUNCH.f_max
                a["punch_periods"], a["punch_damping"] = PUNCH.periods, PUNCH.damping
                a["punch_basis_rule"] = (f"even Chebyshev orders n <= kappa_S + {PUNCH.basis_slope:g} kappa_S^(1/3) + "
                                         f"{PUNCH.basis_margin:g}, kappa_S = |s| b / c_S")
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
    run: object                      # verification.analysis.results.RunResults
    valid_until: dict[str, float]
    left_out: dict[str, str]

    def window_end(self, name: str) -> float:
        """The end of the receiver's comparison window: its last exact sample, min(time.end,
        valid_until) on the file's dt (at most one dt, 1 ns, short of valid_until)."""
        return min(self.valid_until[name], float(self.run.receivers[name].t[-1]))


def read_exact(path: Path) -> ExactFile:
    """Read a file `write_exact` wrote; ExactError (one line, naming the file) when it is not one."""
    import h5py

    from verification.analysis.results import ResultsLayoutError, read_results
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


def cached_exact_path(scene_file: Path, cache_dir: Path) -> Path:
    """Where cached_exact keeps the scene's exact file: keyed by the scene text,
    EXACT_NUMERICS_VERSION and this module's source (any edit here recomputes it)."""
    import hashlib
    text = Path(scene_file).read_text()
    h = hashlib.sha256(text.encode())
    h.update(f"exact_numerics_version={EXACT_NUMERICS_VERSION}".encode())
    h.update(Path(__file__).read_bytes())
    name = tomllib.loads(text).get("name", Path(scene_file).stem)
    return Path(cache_dir) / "exact" / f"{name}_{h.hexdigest()[:20]}.h5"


def cached_exact(scene_file: Path, cache_dir: Path) -> Path:
    """The scene's exact file in `cache_dir`/exact/ (the harness's results/), written on first use
    (seconds a receiver)."""
    out = cached_exact_path(scene_file, cache_dir)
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
