"""The displacement patch's exact solution (verification/truth/exact.py, "The displacement patch": the
frictionless flat punch, route "punch_wavenumber") and its command.

The route is numerical (a Chebyshev-Galerkin contact solve at complex frequencies, a complex
wavenumber contour, a frequency band to f_max), so its tests are of two kinds: identities it must
satisfy (the face conditions from the field solution, the 1-D plane wave below the patch before the
edges' waves, the quasi-static and high-frequency limits of the contact force, Weber-Schafheitlin
on its contour) and its convergence in every discretisation parameter (basis, contour, field
k-rule, frequency band, damping), each to the bound of the issue (1e-5 rel-L2 for the histories)
or tighter where measured far lower. The full windows' convergence (the numbers in the module
docstring and docs/exact_solutions.md) and the command on steel_plate itself are `slow`.
"""
import dataclasses
import math
import subprocess
import sys
import tomllib

import h5py
import numpy as np
import pytest

from verification.truth import exact
from verification.truth.exact import PUNCH, punch, punch_contact, punch_face, rel_l2, valid_until
from verification.analysis.results import read_results
from verification.tests.conftest import ROOT, edited_scene

SCENE = ROOT / "scenes" / "steel_plate.toml"
RECEIVERS = {"A": (0.050, 0.025), "C": (0.075, 0.025)}
# The bounds: the face conditions within 1e-4 of the peak, the histories converged to 1e-5.
# Measured far lower; the asserted bounds are tighter where that costs nothing.
FACE_TOL = 1e-6            # measured: u3 <= 1.1e-10 of s_hat, sigma33 / sigma13 <= 5e-8 of the mean pressure
HISTORY_TOL = 1e-5
CONTACT_TOL = 1e-11        # the contact coefficients' change with more orders or a finer contour (1e-13 measured)
PLANE_WAVE_TOL = 1e-5      # below the patch before the edges' waves, of the peak 2 u0 (measured 4e-7)
# The CI window: A's P pulse (4.17-4.7 us) and C's first 0.4 us.
T_SHORT = 6e-6


@pytest.fixture(scope="module")
def problem():
    p = exact.problem_from_scene(tomllib.loads(SCENE.read_text()), str(SCENE))
    assert p.kind == "displacement"
    return p


@pytest.fixture(scope="module")
def dt(problem):
    return problem.load.time_function.period / exact.SAMPLES_PER_PERIOD


@pytest.fixture(scope="module")
def short_part(problem, dt):
    """The route's wavenumber part at A and C over [0, T_SHORT] (the command's numerics)."""
    return exact.punch_wavenumber_part(problem, list(RECEIVERS.values()), T_SHORT, dt)


@pytest.fixture(scope="module")
def short(problem, short_part):
    """The route's histories at A and C over [0, T_SHORT]: `punch`, from its two parts."""
    t, part = short_part
    imp = exact._impedance_problem(problem)
    out = {}
    for pt, (u1, u3) in part.items():
        v1, v3 = exact.cagniard(imp, *pt, t)
        out[pt] = (u1 + v1, u3 + v3)
    return t, out


def _freq(f, eps=4.8e5):
    return eps + 2j * math.pi * f


def _history_distance(a, b):
    """rel-L2 of run a against run b at every point of RECEIVERS (both on the same samples)."""
    return {name: rel_l2(*a[1][pt], *b[1][pt]) for name, pt in RECEIVERS.items()}


def test_scene_problem_knows_its_kind(problem):
    """The scene's problem knows its load: kind displacement, u0 = 0.5 um, T = 0.5 us; the traction
    scene stays a traction problem."""
    tf = problem.load.time_function
    assert tf.amplitude == 0.5e-6 and tf.period == 0.5e-6
    traction = ROOT / "scenes" / "steel_plate_traction.toml"
    assert exact.problem_from_scene(tomllib.loads(traction.read_text())).kind == "traction"


@pytest.mark.parametrize("f", [0.0, 2e6, 10e6, 30e6])
def test_face_conditions_from_the_field_solution(problem, f):
    """At x3 = 0, from the field solution's transforms (plane_wave_modes' displacement and
    tractions of the contact pressure) integrated back over k: u3 = s_hat on the patch (up to its
    edges), sigma33 = 0 off it, sigma13 = 0 everywhere, at representative frequencies (s = eps, the
    lowest, to 30 MHz: 93 S wavelengths across the patch)."""
    s = _freq(f)
    b, c = 0.5 * problem.load.width, problem.load.center
    on = c + b * np.array([0.0, 0.5, 0.9, 0.99])
    off = c + b * np.array([1.01, 1.2, 2.0])
    u3, _, s13_on = punch_face(problem, s, on)
    _, s33, s13_off = punch_face(problem, s, off)
    q_mean = abs(punch_contact(problem, [s])[0, 0]) * math.pi / 2.0   # |F| / (2 b) per unit s_hat
    res = (np.max(np.abs(u3 - 1.0)), np.max(np.abs(s33)) / q_mean,
           max(np.max(np.abs(s13_on)), np.max(np.abs(s13_off))) / q_mean)
    print(f"{f / 1e6:g} MHz: u3 - s_hat {res[0]:.1e}, sigma33 off {res[1]:.1e}, sigma13 {res[2]:.1e}")
    assert max(res) <= FACE_TOL


def test_contour_reproduces_weber_schafheitlin():
    """The contact contour (ray, line, way down, Hankel-split tails) with G33 replaced by the static
    1/t: int_0^inf J_m J_n / t dt = delta_mn / (2n) for even m, n, (m, n) != (0, 0) (DLMF 10.22.57;
    zero for m != n of even difference), to 1e-12."""
    nb, p = 60, 15
    contour = exact._PunchContour(PUNCH, nb, p)
    z, t, w, x, _ = contour.band(p, nb, 2)
    a = (x.T * (w / t)) @ x
    n = 2 * np.arange(nb)
    expect = np.diag(np.where(n > 0, 0.5 / np.maximum(n, 1), 0.0))
    a[0, 0] = 0.0
    assert np.max(np.abs(a - expect)) <= 1e-12


def test_contact_converged_in_basis_and_contour(problem):
    """The contact coefficients (per unit s_hat) at frequencies from s = eps to 40 MHz: with
    fewer orders the change shrinks level by level towards the default; more orders, or a finer
    contour (nodes, Z, tails), move them by round-off only."""
    s = _freq(np.array([0.0, 1e6, 4e6, 12e6, 25e6, 40e6]))
    base = punch_contact(problem, s)

    def dist(**kw):
        c = punch_contact(problem, s, dataclasses.replace(PUNCH, **kw))
        n = min(c.shape[1], base.shape[1])
        d = np.zeros_like(base)
        d[:, :n] = c[:, :n] - base[:, :n]
        return float(np.max(np.linalg.norm(d, axis=1) / np.linalg.norm(base, axis=1)))

    fewer = [dist(basis_slope=0.0, basis_margin=-6.0, order_step=2),
             dist(basis_slope=2.0, basis_margin=0.0, order_step=2),
             dist(basis_slope=4.0, basis_margin=4.0)]
    more = dist(basis_slope=8.0, basis_margin=20.0)
    finer = dist(panel_nodes=30, ray_nodes=24, cross_nodes=36, rot_nodes=12, z_factor=1.3)
    print("fewer orders", ", ".join(f"{v:.1e}" for v in fewer), f"more {more:.1e}, finer contour {finer:.1e}")
    assert fewer[0] > fewer[1] > fewer[2]
    assert more <= CONTACT_TOL and finer <= CONTACT_TOL


def test_histories_converged_in_the_frequency_band(problem, dt, short, short_part):
    """The histories at A and C over [0, T_SHORT]: f_max 20 -> 30 -> 40 MHz (the default), the
    differences shrink and the last is within HISTORY_TOL (the band's error falls ~ f_max^-3: the
    full windows' numbers are test_full_windows_converged). Only the wavenumber part depends on
    f_max (route 1's part is the same in all three); the distances are relative to the histories."""
    pts = list(RECEIVERS.values())
    parts = [exact.punch_wavenumber_part(problem, pts, T_SHORT, dt, dataclasses.replace(PUNCH, f_max=f))
             for f in (20e6, 30e6)] + [short_part]

    def dist(a, b):
        return {name: math.sqrt(sum(np.sum((x - y) ** 2) for x, y in zip(a[1][pt], b[1][pt]))
                                / sum(np.sum(v ** 2) for v in short[1][pt])) for name, pt in RECEIVERS.items()}

    d1, d2 = dist(parts[0], parts[1]), dist(parts[1], parts[2])
    print("20 -> 30 MHz", d1, "30 -> 40 MHz", d2)
    for name in RECEIVERS:
        assert d2[name] < d1[name] and d2[name] <= HISTORY_TOL


def test_field_k_rule_converged(problem, dt):
    """The field's trapezoid in k (dk = dk_factor eps / c_P; its error ~ e^{-2 pi / dk_factor}) and
    its reach (decay): dk_factor 0.4 -> 0.25 -> 0.17 (the default) against 0.12 with decay 50, the
    differences shrinking to round-off, on every 8th frequency of the short window's grid (the
    rule acts frequency by frequency), A's and C's spectra together."""
    s, _, _ = exact.punch_grid(T_SHORT, dt)
    s = s[::8]
    c = punch_contact(problem, s)
    pts = list(RECEIVERS.values())

    def spectra(**kw):
        sp = exact._punch_spectra(problem, s, c, pts, dataclasses.replace(PUNCH, **kw))
        return np.concatenate([v for pt in pts for v in sp[pt]])

    ref = spectra(dk_factor=0.12, decay=50.0)
    d = [np.linalg.norm(spectra(dk_factor=f) - ref) / np.linalg.norm(ref) for f in (0.4, 0.25, 0.17)]
    print("dk_factor 0.4, 0.25, 0.17:", ", ".join(f"{v:.1e}" for v in d))
    assert d[0] > d[1] > d[2] and d[2] <= 1e-12


@pytest.mark.parametrize("x1_offset", [0.0, 1e-3])
def test_plane_wave_below_the_patch(problem, dt, x1_offset):
    """Below the patch at 1 mm, until the nearer edge's first (P) wave arrives, the response is the
    1-D plane wave u3 = s(t - x3/c_P), u1 = 0: the prescribed displacement, carried down at c_P.
    (Its amplitude and sign: u3 > 0, into the plate, as s pushes.)"""
    m, load = problem.medium, problem.load
    x1, x3 = load.center + x1_offset, 1e-3
    lo, hi = load.edges
    t_edge = min(math.hypot(x1 - lo, x3), math.hypot(hi - x1, x3)) / m.c_p
    t, out = punch(problem, [(x1, x3)], t_edge, dt)
    u1, u3 = out[(x1, x3)]
    before = t < t_edge
    plane = load.time_function.value(t[before] - x3 / m.c_p)
    peak = 2.0 * load.time_function.amplitude
    assert np.max(plane) > 0.5 * peak     # the pulse has risen past half its peak by then
    err = max(np.max(np.abs(u3[before] - plane)), np.max(np.abs(u1[before]))) / peak
    print(f"x1 = c + {x1_offset * 1e3:g} mm: {err:.1e} of 2 u0 over [0, {t_edge * 1e6:.4f} us)")
    assert err <= PLANE_WAVE_TOL


def test_quasi_static_limit(problem):
    """At small real s the pressure tends to the static punch's, P / (pi sqrt(b^2 - x^2)) (c_j / c_0 -> 0
    for j >= 1, as (s b / c)^2), and the force to the 2-D static compliance's logarithm: u3 = s_hat
    for a force F = pi b c_0 s_hat is s_hat = (C / pi) F [ln(1/s) + const] (the Flamant kernel
    -(C / pi) ln|x| of the static compliance C / |k|, C = (lambda + 2 mu) / (2 mu (lambda + mu))), so
    1 / (b c_0) changes by C ln(s1 / s2) between s1 and s2."""
    m = problem.medium
    b = 0.5 * problem.load.width
    s = np.array([1e4, 1e3, 1e2]) + 0j
    c = punch_contact(problem, s)
    ratio = np.abs(c[:, 1] / c[:, 0])
    inv = (1.0 / (b * c[:, 0])).real
    comp = (m.lam + 2.0 * m.mu) / (2.0 * m.mu * (m.lam + m.mu))
    slopes = [(inv[i + 1] - inv[i]) / math.log(s[i].real / s[i + 1].real) / comp for i in range(2)]
    print("c_1 / c_0", ratio, "slope / C", slopes)
    assert ratio[0] > 50 * ratio[1] > 50 * 50 * ratio[2] and ratio[0] < 1e-3
    assert abs(slopes[1] - 1.0) <= 1e-5 and abs(slopes[0] - 1.0) <= 1e-3


def test_high_frequency_limit_is_the_1d_impedance(problem):
    """At high frequency the force tends to the 1-D impedance's, F = 2 b rho c_P s s_hat (the plane
    wave's pressure on the whole patch; the edges' share falls as the wavelength shrinks)."""
    m = problem.medium
    b = 0.5 * problem.load.width
    f = np.array([2.5e6, 5e6, 10e6, 20e6, 40e6])
    s = _freq(f)
    c0 = punch_contact(problem, s)[:, 0]
    dev = np.abs(math.pi * b * c0 / (2.0 * b * m.rho * m.c_p * s) - 1.0)
    print("|F / (2 b rho c_P s s_hat) - 1|", dict(zip(f / 1e6, dev)))
    assert np.all(np.diff(dev) < 0) and dev[-1] <= 3e-3


def test_route_one_quadrature_for_the_impedance_pressure(problem):
    """The subtracted uniform pressure rho c_P s'(t) by route 1: twice the Gauss nodes and a finer
    step-response rule move it by round-off only (its P1 = rho c_P s(t) is C1 at t = T, not C2)."""
    imp = exact._impedance_problem(problem)
    x1, x3 = RECEIVERS["C"]
    t = np.arange(0.0, valid_until(problem, x1, x3), 5e-9)
    u1, u3 = exact.cagniard(imp, x1, x3, t)
    saved = exact.STEP_NODES
    try:
        exact.STEP_NODES = 16
        v1, v3 = exact.cagniard(imp, x1, x3, t, nodes=2 * exact.GAUSS_NODES)
    finally:
        exact.STEP_NODES = saved
    assert rel_l2(u1, u3, v1, v3) <= 1e-10


def test_nothing_before_the_p_arrival(problem, short):
    """Before the P arrival from the nearest patch point the route's histories are zero to the band's
    leakage (its truncation at f_max): <= 1e-5 of the peak."""
    t, out = short
    for name, pt in RECEIVERS.items():
        u1, u3 = out[pt]
        mag = np.hypot(u1, u3)
        before = t < exact.first_arrival(problem, *pt)
        assert np.max(mag[before]) <= 1e-5 * np.max(mag), name


def run_exact(*args):
    return subprocess.run([sys.executable, "-m", "verification", "exact", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def _scene_copy(tmp_path, **changes):
    return edited_scene(SCENE, tmp_path, **changes)


def test_command_writes_the_results_layout(tmp_path, problem, short):
    """The command on a copy of steel_plate with time.end = T_SHORT: /receivers/A and C in the
    contract's layout with valid_until, B (bottom face) left out and named, the route and numerics
    version, samples at dt = T/500 from 0 to min(end, valid_until); its histories are the route's."""
    scene = _scene_copy(tmp_path, **{"end = 20e-6": f"end = {T_SHORT!r}"})
    out = tmp_path / "exact.h5"
    proc = run_exact(scene, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert not [p for p in tmp_path.iterdir() if p not in (out, scene)]   # no temporary left
    with h5py.File(out) as f:
        a = f.attrs
        assert a["method"] == "exact" and a["scene"] == "steel_plate" and a["scene_toml"] == scene.read_text()
        assert a["route"] == "punch_wavenumber" and "punch" in a["method_description"]
        assert a["numerics_version"] == exact.PUNCH_NUMERICS_VERSION and a["punch_f_max"] == PUNCH.f_max
        assert a["left_out"] == "B" and "bottom" in a["left_out_reasons"]
        assert set(f["receivers"]) == {"A", "C"}
        dt = a["dt"]
        assert dt == problem.load.time_function.period / exact.SAMPLES_PER_PERIOD
        for name, pt in RECEIVERS.items():
            g = f["receivers"][name]
            vu = g.attrs["valid_until"]
            assert vu == valid_until(problem, *pt)
            t = g["t"][()]
            assert t[0] == 0.0 and np.allclose(np.diff(t), dt, rtol=1e-9, atol=0)
            assert t[-1] <= min(T_SHORT, vu) < t[-1] + dt
            for d in ("t", "u1", "u3"):
                assert g[d].dtype == np.float64 and g[d].shape == t.shape
            u1, u3 = short[1][pt]
            assert rel_l2(g["u1"][()], g["u3"][()], u1[:len(t)], u3[:len(t)]) <= 1e-12
    r = read_results(out)
    assert r.method == "exact" and set(r.receivers) == {"A", "C"}


@pytest.mark.parametrize("change,args,key", [
    ({"amplitude = 0.5e-6": "amplitude = 1.2e8"}, (), "source.amplitude"),
    ({'time_function = "raised_cosine"': 'time_function = "ricker"\nfrequency = 2.0e6\ndelay = 0.6e-6'}, (),
     "source.time_function"),
    ({}, ("--check-routes",), "--check-routes"),
])
def test_bad_displacement_scene_is_refused(tmp_path, change, args, key):
    """Refused with one line naming the key, exit 2, and no output file (nor a temporary)."""
    scene = _scene_copy(tmp_path, **change)
    out = tmp_path / "out" / "exact.h5"
    proc = run_exact(scene, "-o", out, *args)
    msg = proc.stderr.strip()
    assert proc.returncode == 2, msg
    assert key in msg and len(msg.splitlines()) == 1, msg
    assert not out.exists() and not (out.parent.exists() and list(out.parent.iterdir()))


# --- slow: the full windows ---------------------------------------------------------------------

@pytest.mark.slow
def test_full_windows_converged(problem, dt):
    """The histories over A's and C's whole windows (to 12.50 and 12.78 us), the route's default
    against: f_max 30 and 50 MHz (shrinking; 40 MHz within HISTORY_TOL of 50), more and fewer orders,
    a finer contour, a finer field k-rule, and the frequency grid's damping (24 over 4 windows, the
    wrap-around e^-24). About 2 minutes."""
    pts = list(RECEIVERS.values())
    t_end = max(valid_until(problem, *pt) for pt in pts)

    def run(**kw):
        return punch(problem, pts, t_end, dt, dataclasses.replace(PUNCH, **kw))

    def windowed(a, b):
        out = {}
        for name, pt in RECEIVERS.items():
            keep = a[0] <= valid_until(problem, *pt)
            out[name] = rel_l2(*(v[keep] for v in a[1][pt]), *(v[keep] for v in b[1][pt]))
        return out

    base = run()
    d30, d50 = windowed(run(f_max=30e6), base), windowed(run(f_max=50e6), base)
    others = {"fewer orders": windowed(run(basis_slope=4.0, basis_margin=4.0), base),
              "more orders": windowed(run(basis_slope=8.0, basis_margin=20.0), base),
              "finer contour": windowed(run(panel_nodes=30, ray_nodes=24, cross_nodes=36, rot_nodes=12,
                                            z_factor=1.3), base),
              "field k": windowed(run(dk_factor=0.12, decay=50.0), base),
              "damping": windowed(run(damping=24.0, periods=4.0), base)}
    print("30 MHz", d30, "50 MHz", d50, others)
    for name in RECEIVERS:
        assert d50[name] < d30[name] and d50[name] <= HISTORY_TOL
        for what, d in others.items():
            assert d[name] <= 0.1 * HISTORY_TOL, what


@pytest.mark.slow
def test_command_on_steel_plate(tmp_path):
    """The command on steel_plate by name (about 15 s): A and C to their windows, and the peak at A
    (u3 = 0.409 um at 4.36 us, the P pulse 25 mm below the patch)."""
    out = tmp_path / "exact.h5"
    proc = run_exact("steel_plate", "-o", out)
    assert proc.returncode == 0, proc.stderr
    r = read_results(out)
    a = r.receivers["A"]
    i = int(np.argmax(np.abs(a.u3)))
    assert a.u3[i] == pytest.approx(0.40925e-6, rel=1e-4) and a.t[i] == pytest.approx(4.361e-6, abs=2e-9)
    assert a.t[-1] == pytest.approx(12.497e-6, abs=1e-9)
