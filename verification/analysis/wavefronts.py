"""The front check of the CFRP plate (summary key `wavefronts`, contract §5): where the qP front of
each |u| snapshot lies along rays from the patch centre, against the Christoffel group velocity.

What is compared
----------------
A ray leaves the patch centre (xs, 0) at `theta` degrees from x3 (depth) towards +x1:
x(r) = (xs + r sin(theta), r cos(theta)); 0 deg runs straight down, 90 deg along the top face.
The **predicted front** at time t is the earliest qP arrival from any point of the patch, with the
Christoffel group velocity (christoffel.py) in the direction from that point:
tau(x) = min over s in the patch of |x - (s, 0)| / V(direction of x - (s, 0)); the front along the ray
is the r where tau(x(r)) = t (`predicted_front`). For the qP sheet of these materials V is single
valued and convex, so this is exact: under the patch (|x1 - xs| <= a/2) the front is the plane wave's,
at depth V3 t; elsewhere it is the near patch edge's wave surface. The reach error of a run is
(measured - predicted) / (predicted - r0): relative to the distance the front has travelled along
the ray (r0 = 0, except a/2 on the 90 deg ray, which runs along the patch first).

How the front is measured
-------------------------
Along the ray, |u| is sampled through a bicubic spline of u1 and u3 on the snapshot grid (a box of
the grid around the ray's window, `PAD_NODES` nodes beyond it). The window runs from T/2 ahead of
the predicted front (in the ray's time: r = v_ray t, v_ray = d r_predicted / dt) back to T/2 behind
the model pulse's peak (below), or to the qS front if that is nearer. The pulse's own peak P is the
largest |u| in the window; the **threshold crossing** r_alpha is the outermost point where
|u| >= alpha P (alpha = `THRESHOLD` = 0.1), both refined on the spline.

Why 0.1: every pulse shape starts at the same front, so the lower the threshold the less its lead
depends on the shape; but the lower, the more a small ripple moves it: the spline's ahead of a
sharp onset (about 1 % of the peak on the 0 deg ray, where the grid has a node every 81 ns of a
500 ns pulse) and a run's own precursor. At 0.1 the model's leads (below) and the stored
reference's agree to 4.2 ns on every ray but the free surface's (9.7 ns at 4 us).

The crossing lies behind the front (where the signal starts) by a lead that depends on the pulse's
shape along the ray, and that shape is not the source's raised cosine everywhere:

* under the patch (0 deg, and 15 deg at 2 us) the first arrival is the plane wave s(t - x3/V3)
  itself (exact by causality until the patch edges' waves arrive). Its alpha crossing is
  tau_alpha = (T / 2 pi) arccos(1 - 2 alpha) behind the onset: 51.2 ns at alpha = 0.1 for T = 0.5 us
  (T/2 - tau_alpha = 198.8 ns ahead of the pulse centre);
* outside the patch's beam (every other ray) the first arrival is the near edge's diffracted wave:
  in 2-D its leading part is the half-order integral of s (the Rayleigh integral's end point,
  `half_integral_pulse`), which rises more slowly: 85.1 ns at alpha = 0.1, its peak 334 ns behind
  the onset instead of 250 ns;
* in between (near the beam's edge, and on the axis where both edges' waves arrive within T of the
  plane wave) neither limit holds.

So the lead is computed, for each ray and time, from one model that contains all three: the scalar
2-D Rayleigh integral of the prescribed normal displacement over the patch -- exact for an
isotropic half-space with the displacement prescribed on its face -- with the Christoffel qP
travel time tau(x - s) from each patch point in place of R / c (`patch_qP_field`). For an isotropic
solid it gives the plane wave under a wide patch to 4e-5 (test_wavefronts); its far edge wave is
the half-integral. The model is sampled on the same snapshot grid and measured by
the same window, peak and threshold, so its crossing r_alpha,model carries the same sampling and
interpolation as the run's, and the measured front is

    r_measured = r_predicted + (r_alpha,run - r_alpha,model),

i.e. the run's crossing corrected by the model's lead r_predicted - r_alpha,model. On the 90 deg
ray, on the free surface, the Rayleigh integral vanishes with x3; its limiting shape (the integral
without the factor x3) is used. The model is not the elastic solution: the surface outside the
patch is free, not clamped (on the 90 deg ray the reference's lead is 10 ns longer at 4 us), and
the isotropic kernel with an anisotropic travel time is not exact even under the patch (in CFRP,
under a 40 mm patch at 2 us, its crossing lies 54.7 ns behind the front instead of the plane wave's
51.2 ns). What the stored reference's own reach error shows is what it misses.

`resolution` measures the model field made 30 and 60 ns early and late with the same plan: the
error left is the grid's phase under the front, the finest reach error the measure can tell
(0.34 % on the 0 deg ray at 2 us, 0.12-0.17 % later; at most 0.07 % on the others).

When a (ray, time) is used
--------------------------
* the predicted front is at least `MARGIN_PERIODS` pulse lengths (v_ray T) inside every face the
  ray meets, so the front and the window ahead of it are the direct wave's, not a reflection's or
  the plate's edge;
* the qS front (the earliest qS arrival, over every sheet of its cusped wave surface) is behind the
  model pulse's peak, so the window can hold the qP pulse alone (it then ends at the qS front if
  that is nearer than T/2 behind the peak).
A case that fails either is left out and named in `skipped` with the numbers.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy import optimize, special
from scipy.interpolate import RectBivariateSpline

from verification.analysis.christoffel import Material, group_velocity

RAYS_DEG = (0.0, 30.0, 60.0, 90.0)   # from x3 towards +x1
THRESHOLD = 0.1          # the crossing: |u| = THRESHOLD x the qP pulse's own peak along the ray
MARGIN_PERIODS = 1.0     # the predicted front at least this many pulse lengths v_ray T inside the faces
AHEAD_PERIODS = 0.5      # the window reaches this far (x v_ray T) ahead of the predicted front
BEHIND_PERIODS = 0.5     # and this far behind the model pulse's peak
PAD_NODES = 8            # the spline box: this many grid nodes beyond the window on each side
REFERENCE_REACH_TARGET = 0.005   # the goal: the stored reference within 0.5 % on every case used
PROFILE_POINTS = 2001    # samples of |u| along the window (the crossing is then refined by brentq)
PATCH_POINTS = 401       # trapezoidal nodes over the patch in the model (801 moves no lead by 0.01 ns)
GAUSS_POINTS = 32        # Gauss-Legendre nodes of its time integral (64 neither)


# --- group velocity by direction ------------------------------------------------------------

class FrontSpeed:
    """The outermost radius of a mode's wave surface (the Christoffel group velocity curve V(phi))
    in each direction theta from x3 towards +x1, on [-90, 90] deg (into the body): the speed of
    the earliest arrival of that mode in that direction. The qP sheet is convex and single
    valued; the qS sheet of CFRP has cusps, and the outermost of its branches is taken."""

    def __init__(self, material: Material, mode: str, n_phi: int = 1 << 16, n_dir: int = 1 << 13):
        phi = np.linspace(0.0, 2 * np.pi, n_phi + 1)
        v1, v3 = group_velocity(material, phi, mode)
        psi, rho = np.arctan2(v1, v3), np.hypot(v1, v3)
        self.theta = np.linspace(-np.pi / 2, np.pi / 2, n_dir + 1)
        d_theta = self.theta[1] - self.theta[0]
        radius = np.zeros_like(self.theta)
        a, b = psi[:-1], psi[1:]
        keep = (np.abs(b - a) < np.pi) & (np.maximum(a, b) >= -np.pi / 2 - d_theta) & \
               (np.minimum(a, b) <= np.pi / 2 + d_theta)
        a, b, ra, rb = a[keep], b[keep], rho[:-1][keep], rho[1:][keep]
        lo = np.ceil((np.minimum(a, b) + np.pi / 2) / d_theta).astype(int)
        hi = np.floor((np.maximum(a, b) + np.pi / 2) / d_theta).astype(int)
        lo, hi = np.clip(lo, 0, n_dir), np.clip(hi, -1, n_dir)
        count = np.maximum(hi - lo + 1, 0)
        seg = np.repeat(np.arange(len(a)), count)
        j = np.repeat(lo, count) + (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count))
        # radius linear in the angle along each segment of the curve (exact for a circle)
        span = b[seg] - a[seg]
        f = np.where(span != 0, (self.theta[j] - a[seg]) / np.where(span != 0, span, 1.0), 0.0)
        np.maximum.at(radius, j, ra[seg] + f * (rb[seg] - ra[seg]))
        if np.any(radius <= 0):
            raise ValueError(f"{mode}: the wave surface misses some directions (n_phi too small)")
        self.radius = radius

    def __call__(self, theta):
        return np.interp(theta, self.theta, self.radius)

    def travel_time(self, d1, d3):
        """Earliest arrival over the distance (d1, d3) (d3 >= 0)."""
        d1, d3 = np.asarray(d1, float), np.asarray(d3, float)
        dist = np.hypot(d1, d3)
        return np.where(dist > 0, dist / self(np.arctan2(d1, d3)), 0.0)


# --- the geometry of a scene ----------------------------------------------------------------

@dataclasses.dataclass
class Geometry:
    material: Material
    center: float       # xs: the patch centre on x3 = 0 (m)
    width: float        # a: the patch width (m)
    plate_width: float  # W (m)
    plate_height: float  # H (m)
    period: float       # T: the raised cosine's duration (s)

    @classmethod
    def from_scene(cls, table: dict) -> "Geometry":
        src = table["source"]
        if src.get("kind", "displacement") != "displacement" or src.get("time_function") != "raised_cosine" \
                or src.get("profile", "uniform") != "uniform":
            raise ValueError("the front check's model is the uniform displacement patch with the raised cosine "
                             f"(scene has kind={src.get('kind')!r}, time_function={src.get('time_function')!r}, "
                             f"profile={src.get('profile', 'uniform')!r})")
        return cls(Material.from_scene(table), float(src["center"]), float(src["width"]),
                   float(table["domain"]["width"]), float(table["domain"]["height"]), float(src["period"]))

    def direction(self, theta_deg: float) -> tuple[float, float]:
        """(sin, cos) of the ray, exact on the axes (90 deg lies on the top face: cos = 0)."""
        exact = {0.0: (0.0, 1.0), 90.0: (1.0, 0.0)}
        if float(theta_deg) in exact:
            return exact[float(theta_deg)]
        t = np.radians(theta_deg)
        return float(np.sin(t)), float(np.cos(t))

    def point(self, theta_deg: float, r):
        e1, e3 = self.direction(theta_deg)
        r = np.asarray(r, float)
        return self.center + r * e1, r * e3

    def exit_distance(self, theta_deg: float) -> float:
        """Distance along the ray from the patch centre to the face it meets."""
        e1, e3 = self.direction(theta_deg)
        out = []
        if e1 > 0:
            out.append((self.plate_width - self.center) / e1)
        if e1 < 0:
            out.append(self.center / -e1)
        if e3 > 0:
            out.append(self.plate_height / e3)
        return min(out)

    def start_distance(self, theta_deg: float) -> float:
        """Where the front starts along the ray (t -> 0+): the patch edge on the 90 deg ray (it runs
        along the patch), the centre otherwise."""
        return 0.5 * self.width if self.direction(theta_deg)[1] == 0.0 else 0.0


def earliest_arrival(geom: Geometry, speed: FrontSpeed, x1: float, x3: float, n: int = 401) -> float:
    """min over the patch points s of the travel time from (s, 0) to (x1, x3): dense sampling, then
    bounded Brent in the bracket around the best sample (exact for the convex qP sheet; for the
    cusped qS the outermost sheet's speed already makes each sample the earliest arrival)."""
    s = np.linspace(geom.center - 0.5 * geom.width, geom.center + 0.5 * geom.width, n)
    tau = speed.travel_time(x1 - s, np.full_like(s, x3))
    k = int(np.argmin(tau))
    best = float(tau[k])
    lo, hi = s[max(k - 1, 0)], s[min(k + 1, n - 1)]
    if hi > lo:
        res = optimize.minimize_scalar(lambda q: float(speed.travel_time(x1 - q, x3)), bounds=(lo, hi),
                                       method="bounded", options={"xatol": 1e-13})
        best = min(best, float(res.fun))
    return best


def predicted_front(geom: Geometry, speed: FrontSpeed, theta_deg: float, t: float) -> float:
    """The distance r along the ray at which the earliest arrival from the patch is t."""
    f = lambda r: earliest_arrival(geom, speed, *geom.point(theta_deg, r)) - t  # noqa: E731
    hi = t * float(speed.radius.max()) + geom.width
    return float(optimize.brentq(f, 0.0, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))


# --- the pulse shapes -----------------------------------------------------------------------

def raised_cosine_lead(alpha: float, period: float) -> float:
    """The time after the onset at which s(t) = u0 (1 - cos(2 pi t / T)) first reaches alpha of its peak."""
    return period / (2 * np.pi) * float(np.arccos(1.0 - 2.0 * alpha))


def half_integral_pulse(tau, period: float):
    """The half-order integral of the raised cosine, integral_0^tau (1 - cos w q) H(T - q) (tau - q)^(-1/2) dq
    (w = 2 pi / T): the leading shape of a 2-D edge wave (closed form with the Fresnel integrals)."""
    tau = np.asarray(tau, float)
    w = 2 * np.pi / period

    def whole(x):  # the same integral for the unending 1 - cos (zero for x <= 0)
        x = np.maximum(x, 0.0)
        z = np.sqrt(2 * w * x / np.pi)
        S, C = special.fresnel(z)
        return 2 * np.sqrt(x) - np.sqrt(2 * np.pi / w) * (np.cos(w * x) * C + np.sin(w * x) * S)

    return whole(tau) - whole(tau - period)  # 1 - cos has period T: subtract its start T later


def pulse_lead(shape, alpha: float, period: float) -> tuple[float, float]:
    """(lead of the alpha crossing behind the onset, time of the peak) of a pulse shape(tau), tau >= 0."""
    taus = np.linspace(0.0, 3 * period, 30001)
    vals = shape(taus)
    k = int(np.argmax(vals))
    res = optimize.minimize_scalar(lambda q: -float(shape(q)), bounds=(taus[max(k - 1, 0)], taus[k + 1]),
                                   method="bounded", options={"xatol": 1e-16})
    peak_t, peak = float(res.x), -float(res.fun)
    j = int(np.nonzero(vals >= alpha * peak)[0][0])
    lead = optimize.brentq(lambda q: float(shape(q)) - alpha * peak, taus[j - 1], taus[j], xtol=1e-18)
    return float(lead), peak_t


# --- the model field ------------------------------------------------------------------------

def patch_qP_field(geom: Geometry, speed: FrontSpeed, x1, x3, t: float, surface: bool = False,
                   n_patch: int = PATCH_POINTS, n_gauss: int = GAUSS_POINTS) -> np.ndarray:
    """|u| of the model (the module's docstring), arbitrary scale: the 2-D Rayleigh integral of the
    raised-cosine displacement s over the patch, the exact one of an isotropic half-space with the
    displacement prescribed on its face (u = -2 dG/dx3' convolved with s, G = H(t - tau) / (2 pi
    sqrt(t^2 - tau^2))), with the qP travel time tau = tau(x - s) from Christoffel in place of R / c:

        u(x, t) ~ x3 integral ds (1/R) integral_0^inf [s'(t - tau - q) / sqrt(q (q + 2 tau))
                                                        + s(t - tau - q) / (sqrt(q) (q + 2 tau)^(3/2))] dq

    (the 1/c of dG/dR is dropped: a scale). `surface`: its limiting shape on the top face, where the
    factor x3 (the obliquity x3 / R) makes it vanish: the integral without that factor."""
    x1, x3 = np.atleast_1d(np.asarray(x1, float)), np.atleast_1d(np.asarray(x3, float))
    T = geom.period
    w = 2 * np.pi / T
    s = np.linspace(geom.center - 0.5 * geom.width, geom.center + 0.5 * geom.width, n_patch)
    ws = np.full(n_patch, s[1] - s[0])
    ws[[0, -1]] *= 0.5
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    out = np.empty(x1.shape)
    for chunk in np.array_split(np.arange(x1.size), max(1, x1.size // 64)):
        d1 = x1[chunk, None] - s[None, :]
        d3 = np.broadcast_to(x3[chunk, None], d1.shape)
        R = np.maximum(np.hypot(d1, d3), 1e-12)
        tau = speed.travel_time(d1, d3)
        # q = p^2 removes the end point's q^(-1/2): 2 [...] dp, over the pulse's support t - tau - p^2 in [0, T]
        lo = np.sqrt(np.clip(t - tau - T, 0.0, None))
        hi = np.sqrt(np.clip(t - tau, 0.0, None))
        mid, half = 0.5 * (hi + lo), 0.5 * (hi - lo)
        inner = np.zeros_like(tau)
        for xk, wk in zip(xg, wg):
            p = mid + half * xk
            arg = np.clip(t - tau - p * p, 0.0, T)
            b = p * p + 2 * tau
            inner += wk * half * 2 * (w * np.sin(w * arg) / np.sqrt(b) + (1 - np.cos(w * arg)) / b ** 1.5)
        val = (inner / R) @ ws
        out[chunk] = np.abs(val if surface else x3[chunk] * val)
    return out


# --- sampling along a ray and the crossing ---------------------------------------------------

class RayField:
    """|u| through bicubic splines of u1 and u3 (or of one scalar, u3 None) on a box of the snapshot
    grid: x1, x3 the box's coordinates, u1, u3 [n3, n1] its values."""

    def __init__(self, x1: np.ndarray, x3: np.ndarray, u1: np.ndarray, u3: np.ndarray | None):
        kx, ky = min(3, len(x3) - 1), min(3, len(x1) - 1)
        self.s1 = RectBivariateSpline(x3, x1, u1, kx=kx, ky=ky)
        self.s3 = RectBivariateSpline(x3, x1, u3, kx=kx, ky=ky) if u3 is not None else None

    def magnitude(self, p1, p3):
        a = self.s1.ev(p3, p1)
        return np.abs(a) if self.s3 is None else np.hypot(a, self.s3.ev(p3, p1))


def grid_box(x1: np.ndarray, x3: np.ndarray, p1: np.ndarray, p3: np.ndarray, pad: int = PAD_NODES):
    """The slices of the grid that cover the points (p1, p3) with `pad` nodes beyond them."""
    def sl(x, p):
        lo = max(int(np.searchsorted(x, p.min(), side="right")) - 1 - pad, 0)
        hi = min(int(np.searchsorted(x, p.max(), side="left")) + 1 + pad, len(x))
        return slice(lo, hi)
    return sl(x1, p1), sl(x3, p3)


@dataclasses.dataclass
class Crossing:
    r: float | None          # the outermost point where the profile reaches alpha x peak (None: none)
    peak: float
    r_peak: float
    peak_resolved: bool      # the peak is inside the window, not at its inner edge
    beyond_window: bool      # the profile is above the threshold at the window's outer end


def threshold_crossing(profile, r_in: float, r_out: float, alpha: float = THRESHOLD,
                       n: int = PROFILE_POINTS) -> Crossing:
    """The peak P of `profile` (a function of r) over [r_in, r_out] and the outermost r where
    profile >= alpha P, both found on n samples and refined on the profile itself (bounded Brent for
    the peak, brentq for the crossing)."""
    r = np.linspace(r_in, r_out, n)
    vals = profile(r)
    k = int(np.argmax(vals))
    if not vals[k] > 0:
        return Crossing(None, 0.0, float(r[k]), False, False)
    peak, r_peak = float(vals[k]), float(r[k])
    if 0 < k < n - 1:  # the peak's value between the samples (a flat maximum: its value to round-off)
        res = optimize.minimize_scalar(lambda q: -float(profile(np.array([q]))[0]), bounds=(r[k - 1], r[k + 1]),
                                       method="bounded", options={"xatol": 1e-15})
        if -res.fun > peak:
            peak, r_peak = -float(res.fun), float(res.x)
    above = np.nonzero(vals >= alpha * peak)[0]
    j = int(above[-1])
    if j == n - 1:
        return Crossing(float(r[-1]), peak, r_peak, k > 0, True)
    root = optimize.brentq(lambda q: float(profile(np.array([q]))[0]) - alpha * peak, r[j], r[j + 1],
                           xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return Crossing(float(root), peak, r_peak, k > 0, False)


def outermost_local_max(profile, r_in: float, r_out: float, floor: float = 0.5, n: int = PROFILE_POINTS) -> float:
    """The outermost local maximum of the model's profile on [r_in, r_out] that reaches `floor` of the
    largest value there: its pulse's peak (the floor keeps the interpolation's ripples ahead of the
    front out)."""
    r = np.linspace(r_in, r_out, n)
    v = profile(r)
    interior = np.nonzero((v[1:-1] >= v[:-2]) & (v[1:-1] > v[2:]) & (v[1:-1] >= floor * v.max()))[0] + 1
    return float(r[interior[-1]]) if len(interior) else float(r[int(np.argmax(v))])


# --- the plan of one scene and the measure of one run -----------------------------------------

@dataclasses.dataclass
class Case:
    theta_deg: float
    t: float
    predicted: float           # r of the predicted front (m)
    start: float               # r0
    v_ray: float               # dr/dt of the predicted front (m/s)
    exit: float                # r where the ray meets a face
    skip: str | None = None    # why this case is left out
    window: tuple[float, float] | None = None
    box: tuple[slice, slice] | None = None
    model_crossing: float | None = None
    model_peak_r: float | None = None
    resolution: float | None = None   # the measure's own error on a delayed model field (relative, `resolution`)

    @property
    def lead(self) -> float | None:
        return None if self.model_crossing is None else self.predicted - self.model_crossing

    @property
    def key(self) -> str:
        return f"{self.theta_deg:g}"


def plan(geom: Geometry, times, x1: np.ndarray, x3: np.ndarray, rays=RAYS_DEG,
         alpha: float = THRESHOLD) -> list[Case]:
    """Every (ray, time) of a scene: the predicted front, whether it is used (and if not why), its
    window, and the model's crossing on the snapshot grid (x1, x3). Independent of the runs."""
    qp, qs = FrontSpeed(geom.material, "qP"), FrontSpeed(geom.material, "qS")
    T = geom.period
    cases = []
    for theta in rays:
        surface = geom.direction(theta)[1] == 0.0
        exit_r = geom.exit_distance(theta)
        for t in times:
            r_pred = predicted_front(geom, qp, theta, t)
            dt = 1e-3 * T
            v_ray = (predicted_front(geom, qp, theta, t + dt) - predicted_front(geom, qp, theta, t - dt)) / (2 * dt)
            c = Case(float(theta), float(t), r_pred, geom.start_distance(theta), v_ray, exit_r)
            cases.append(c)
            margin = MARGIN_PERIODS * v_ray * T
            if r_pred + margin > exit_r:
                c.skip = (f"outside the plate: the predicted front is at {r_pred * 1e3:.2f} mm along the ray, "
                          f"which meets a face at {exit_r * 1e3:.2f} mm (margin v T = {margin * 1e3:.2f} mm)")
                continue
            r_out = r_pred + AHEAD_PERIODS * v_ray * T
            r_pre = max(c.start, r_pred - 1.5 * v_ray * T)
            p1, p3 = geom.point(theta, np.array([r_pre, r_out]))
            c.box = grid_box(x1, x3, p1, p3)
            i1, i3 = c.box
            g1, g3 = np.meshgrid(x1[i1], x3[i3])
            m = patch_qP_field(geom, qp, g1.ravel(), g3.ravel(), t, surface=surface).reshape(g1.shape)
            field = RayField(x1[i1], x3[i3], m, None)
            prof = lambda r, f=field: f.magnitude(*geom.point(theta, r))  # noqa: E731
            c.model_peak_r = outermost_local_max(prof, r_pre, r_out)
            r_in = max(c.start, c.model_peak_r - BEHIND_PERIODS * v_ray * T)
            # the qS front along the ray: its earliest arrival from the patch
            f_s = lambda r: earliest_arrival(geom, qs, *geom.point(theta, r)) - t  # noqa: E731
            r_qs = float(optimize.brentq(f_s, 0.0, r_out, xtol=1e-9)) if f_s(r_out) > 0 else r_out
            if r_qs >= c.model_peak_r:
                c.skip = (f"qP not separated from qS: the qS front is at {r_qs * 1e3:.2f} mm, ahead of the qP "
                          f"pulse's peak at {c.model_peak_r * 1e3:.2f} mm")
                continue
            r_in = max(r_in, r_qs)
            c.window = (r_in, r_out)
            c.model_crossing = threshold_crossing(prof, r_in, r_out, alpha).r
    return cases


RESOLUTION_DELAYS = (-60e-9, -30e-9, 30e-9, 60e-9)   # over 120 ns: more than a grid step in time on every ray


def resolution(geom: Geometry, cases: list[Case], x1: np.ndarray, x3: np.ndarray,
               delays=RESOLUTION_DELAYS, alpha: float = THRESHOLD) -> None:
    """Each used case's `resolution`: the largest error of the measure, relative to the distance
    travelled, on the model field itself made late by each of `delays` (its front then lies at another
    phase of the snapshot grid; its shape moves by far less than that over 60 ns). What the sampling
    and the spline resolve: 0.34 % on the 0 deg ray at 2 us (81 ns between nodes along x3 for a
    500 ns pulse), up to 7e-4 on the oblique rays and 1e-4 along x1."""
    qp = FrontSpeed(geom.material, "qP")
    for c in cases:
        if c.skip is not None:
            continue
        i1, i3 = c.box
        g1, g3 = np.meshgrid(x1[i1], x3[i3])
        worst = 0.0
        for d in delays:
            m = patch_qP_field(geom, qp, g1.ravel(), g3.ravel(), c.t - d,
                               surface=geom.direction(c.theta_deg)[1] == 0.0).reshape(g1.shape)
            field = RayField(x1[i1], x3[i3], m, None)
            x = threshold_crossing(lambda r, f=field: f.magnitude(*geom.point(c.theta_deg, r)), *c.window, alpha)
            expected = predicted_front(geom, qp, c.theta_deg, c.t - d)
            worst = max(worst, abs(c.predicted + (x.r - c.model_crossing) - expected) / (c.predicted - c.start))
        c.resolution = worst


def _snapshot_at(run, t: float):
    for s in run.snapshots:
        if abs(s.t - t) <= 1e-9 * max(t, 1e-12):
            return s
    return None


def measure(run, geom: Geometry, cases: list[Case], alpha: float = THRESHOLD) -> dict:
    """A run's reach errors on the plan's cases: the summary entry (contract §5 keys qP_x1_rel and
    qP_x3_rel, the means over the 90 deg and 0 deg rays' cases used; `rays` per ray)."""
    rays: dict[str, dict] = {}
    for c in cases:
        ray = rays.setdefault(c.key, {"theta_deg": c.theta_deg, "rel_mean": None, "rows": [], "skipped": []})
        if c.skip is not None:
            ray["skipped"].append({"t": c.t, "predicted_m": c.predicted, "reason": c.skip})
            continue
        snap = _snapshot_at(run, c.t)
        if snap is None or run.snapshot_x1 is None:
            ray["skipped"].append({"t": c.t, "predicted_m": c.predicted,
                                   "reason": "the run has no snapshot at this time"})
            continue
        if snap.u1.shape != (len(run.snapshot_x3), len(run.snapshot_x1)):
            raise ValueError(f"{run.path}: snapshot at t = {c.t:g} s is not on its own grid")
        i1, i3 = c.box
        field = RayField(run.snapshot_x1[i1], run.snapshot_x3[i3], snap.u1[i3, i1], snap.u3[i3, i1])
        prof = lambda r, f=field, th=c.theta_deg: f.magnitude(*geom.point(th, r))  # noqa: E731
        x = threshold_crossing(prof, *c.window, alpha)
        row = {"t": c.t, "predicted_m": c.predicted, "lead_m": c.lead, "lead_s": c.lead / c.v_ray,
               "resolution_rel": c.resolution,
               "v_ray_m_s": c.v_ray, "window_m": list(c.window), "peak": x.peak,
               "peak_resolved": x.peak_resolved, "beyond_window": x.beyond_window,
               "measured_m": None, "rel": None}
        if x.r is not None:
            row["measured_m"] = c.predicted + (x.r - c.model_crossing)
            row["rel"] = (x.r - c.model_crossing) / (c.predicted - c.start)
        ray["rows"].append(row)
    for ray in rays.values():
        rels = [r["rel"] for r in ray["rows"] if r["rel"] is not None]
        ray["rel_mean"] = float(np.mean(rels)) if rels else None
    mean = lambda k: rays[k]["rel_mean"] if k in rays else None  # noqa: E731
    return {"qP_x1_rel": mean("90"), "qP_x3_rel": mean("0"), "threshold": alpha, "rays": rays}


def check_grid(run, x1: np.ndarray, x3: np.ndarray) -> bool:
    """The run's snapshots are on the plan's grid (the scene's one sampling grid)."""
    return (run.snapshot_x1 is not None and len(run.snapshot_x1) == len(x1) and len(run.snapshot_x3) == len(x3)
            and np.allclose(run.snapshot_x1, x1, rtol=0, atol=1e-12)
            and np.allclose(run.snapshot_x3, x3, rtol=0, atol=1e-12))


def front_curve(geom: Geometry, t: float, mode: str = "qP", n: int = 1025) -> tuple[np.ndarray, np.ndarray]:
    """The predicted front at t for the figure: the wave surface t V(phi) from the near patch edge
    (V1 >= 0 from the right edge, V1 < 0 from the left), joined under the patch by the plane wave's
    flat front, for phi in [0, pi] (into the body). The earliest-arrival front for the convex qP
    sheet; for the cusped qS it draws every branch."""
    phi = np.linspace(0.0, np.pi, n)
    v1, v3 = group_velocity(geom.material, phi, mode)
    edge = np.where(v1 >= 0, geom.center + 0.5 * geom.width, geom.center - 0.5 * geom.width)
    return edge + t * v1, t * v3
