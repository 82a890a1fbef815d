"""The exact reference for Lamb's problem (verification/truth/exact.py) and its command.

Kernel tier (identities of an analytic formula): the two independent routes (Cagniard-de Hoop and
the wavenumber-frequency integral) agree at A and C within the issue's bound ROUTE_AGREEMENT_TOL;
route 1's quadrature is converged; below the patch, before the edges' diffraction arrives, the
solution is the 1-D plane wave p/(rho c_P) to tiers.KERNEL (the amplitude and the sign convention:
x3 into the plate, a positive p pushes the face in); nothing arrives before the P arrival from the
nearest patch point; the mirror symmetry about the patch centre; route 2's plane-wave modes solve the
first-order elastic system; the window (valid_until) against a hand calculation; the command's file
and its bad input.

Cross-method tier (tiers.CROSS_METHOD): the FEM (p = 4, 1.25 mm, the CI scene's own resolution, on
the mirror half) on steel_plate_traction_ci against the exact solution in A's and C's windows.
"""
import math
import subprocess
import sys
import tomllib

import h5py
import numpy as np
import pytest

from verification.analysis import tiers
from verification.truth import exact
from verification.truth.exact import cagniard, first_arrival, rel_l2, valid_until, wavenumber
from verification.analysis.metrics import compare, observed_order
from verification.analysis.results import read_results
from verification.tests.conftest import ROOT, edited_scene, executable

SCENE = ROOT / "scenes" / "steel_plate_traction.toml"
CI_SCENE = ROOT / "scenes" / "steel_plate_traction_ci.toml"
# The issue's bound on the two routes' distance (rel-L2 over each receiver's window). Route 2 leaves
# out frequencies above 40 MHz (the raised cosine's spectrum falls as f^-3): measured 8.3e-7 at A and
# 3.4e-8 at C; with 80 MHz 8.7e-8 and 3.9e-9 (route 2's own convergence); route 1 is within 7e-12 of
# twice its nodes (QUADRATURE_TOL).
ROUTE_AGREEMENT_TOL = 1e-4
# Route 1 at its default nodes against twice as many: measured 1.1e-12 (A) and 6.9e-12 (C) rel-L2.
QUADRATURE_TOL = 1e-10
# The harness resamples by linear interpolation (metrics.resample): the file's dt = T/500 keeps the
# interpolation error of these histories (worst case, at the midpoints) within this. Measured 2.3e-6
# (A), 8.6e-7 (C).
INTERPOLATION_TOL = 1e-5
RECEIVERS = {"A": (0.050, 0.025), "C": (0.075, 0.025)}


@pytest.fixture(scope="module")
def problem():
    return exact.problem_from_scene(tomllib.loads(SCENE.read_text()), str(SCENE))


@pytest.mark.parametrize("name", sorted(RECEIVERS))
def test_the_two_routes_agree(problem, name):
    """Kernel tier: route 2 (wavenumber-frequency) against route 1 (Cagniard-de Hoop) over the
    receiver's window, on route 2's samples (12.5 ns)."""
    x1, x3 = RECEIVERS[name]
    t, w1, w3 = wavenumber(problem, x1, x3, valid_until(problem, x1, x3))
    c1, c3 = cagniard(problem, x1, x3, t)
    err = rel_l2(w1, w3, c1, c3)
    print(f"{name}: routes rel-L2 {err:.3e} over {t[-1] * 1e6:.3f} us")
    assert err <= ROUTE_AGREEMENT_TOL
    assert np.max(np.hypot(c1, c3)) > 1e-7   # a real signal (0.4 um and 0.26 um peaks)


@pytest.mark.parametrize("name", sorted(RECEIVERS))
def test_route_one_quadrature_is_converged(problem, name):
    """Kernel tier: twice the Gauss nodes a panel and a finer step-response rule move it by
    round-off only."""
    x1, x3 = RECEIVERS[name]
    t = np.arange(0.0, valid_until(problem, x1, x3), 5e-9)
    u1, u3 = cagniard(problem, x1, x3, t)
    saved = exact.STEP_NODES
    try:
        exact.STEP_NODES = 16
        v1, v3 = cagniard(problem, x1, x3, t, nodes=2 * exact.GAUSS_NODES)
    finally:
        exact.STEP_NODES = saved
    assert rel_l2(u1, u3, v1, v3) <= QUADRATURE_TOL


@pytest.mark.parametrize("x1,x3", [(0.050, 0.002), (0.051, 0.002), (0.0485, 0.004)])
def test_plane_wave_below_the_patch(problem, x1, x3):
    """Kernel tier: below the patch, until the first edge's diffraction arrives, the response is the
    1-D plane wave u3 = P1(t - x3/c_P) / (rho c_P), P1 = int_0^t p, and u1 = 0. This fixes the
    amplitude and the sign: a positive p pushes the face into the plate, u3 > 0 (x3 into it)."""
    m, load = problem.medium, problem.load
    lo, hi = load.edges
    t_edge = min(math.hypot(x1 - lo, x3), math.hypot(x1 - hi, x3)) / m.c_p
    t = np.linspace(0.0, t_edge, 60)[:-1]
    u1, u3 = cagniard(problem, x1, x3, t)
    plane = load.time_function.integral(t - x3 / m.c_p) / (m.rho * m.c_p)
    assert np.max(plane) > 0 and np.all(plane >= 0)
    assert np.max(np.abs(u3 - plane)) <= tiers.KERNEL * np.max(plane)
    assert np.max(np.abs(u1)) <= tiers.KERNEL * np.max(plane)


@pytest.mark.parametrize("name", sorted(RECEIVERS))
def test_nothing_before_the_p_arrival(problem, name):
    """Kernel tier: the P arrival is the distance from the nearest patch point over c_P (by hand:
    A 25 mm straight below the centre; C from the patch's right edge (52.5, 0) mm); route 1 is
    exactly zero before it and moves right after; route 2 is zero there to its agreement level."""
    x1, x3 = RECEIVERS[name]
    c_p = problem.medium.c_p
    by_hand = {"A": 0.025 / c_p, "C": math.hypot(0.0225, 0.025) / c_p}[name]
    ta = first_arrival(problem, x1, x3)
    assert ta == pytest.approx(by_hand, rel=tiers.KERNEL)
    t = np.linspace(0.0, ta, 200, endpoint=False)
    u1, u3 = cagniard(problem, x1, x3, t)
    assert np.all(u1 == 0.0) and np.all(u3 == 0.0)
    v1, v3 = cagniard(problem, x1, x3, ta + np.array([5e-9, 20e-9]))
    assert np.all(np.abs(v3) > 0)
    tw, w1, w3 = wavenumber(problem, x1, x3, valid_until(problem, x1, x3))
    before = tw < ta
    assert np.max(np.hypot(w1[before], w3[before])) <= ROUTE_AGREEMENT_TOL * np.max(np.hypot(w1, w3))


def test_first_motion_points_away_from_the_patch(problem):
    """Kernel tier (signs): on the P arrival the body moves away from the patch: at A straight
    down (u3 > 0, u1 = 0 by symmetry), at C (right of the patch) down and to the right."""
    for name, (x1, x3) in RECEIVERS.items():
        ta = first_arrival(problem, x1, x3)
        u1, u3 = cagniard(problem, x1, x3, np.array([ta + 0.3 * problem.load.time_function.period]))
        assert u3[0] > 0, name
        if name == "A":
            assert abs(u1[0]) <= tiers.KERNEL * u3[0]
        else:
            assert u1[0] > 0 and u1[0] / u3[0] == pytest.approx((x1 - problem.load.edges[1]) / x3, rel=0.5)


def test_mirror_symmetry_about_the_patch_centre(problem):
    """Kernel tier: u1 is odd and u3 even about x1 = c (the left and right edges' terms swap)."""
    c = problem.load.center
    t = np.linspace(3e-6, 12e-6, 400)
    r1, r3 = cagniard(problem, c + 0.025, 0.02, t)
    l1, l3 = cagniard(problem, c - 0.025, 0.02, t)
    scale = np.max(np.hypot(r1, r3))
    assert np.max(np.abs(l1 + r1)) <= tiers.KERNEL * scale
    assert np.max(np.abs(l3 - r3)) <= tiers.KERNEL * scale


def test_plane_wave_modes_solve_the_first_order_system(problem):
    """Kernel tier: route 2's modes u = U e^{i k x1 - nu x3} with their tractions T = (s13, s33) solve
    d/dx3 (U, T) = M (U, T), M from Hooke's law and rho s^2 u = div sigma (written out here, not
    taken from the module)."""
    m = problem.medium
    lam, mu, rho = m.lam, m.mu, m.rho
    k = np.array([0.0, 1e3, 2.2e4, 9e4])
    s = 2e5 + 1j * 2 * np.pi * 5e6
    for wave, (u, tr, nu) in exact.plane_wave_modes(m, k, s).items():
        for j in range(len(k)):
            ik = 1j * k[j]
            # u1' = s13/mu - ik u3; u3' = (s33 - lam ik u1)/(lam + 2mu); s11 = (lam+2mu) ik u1 + lam u3'
            # s13' = rho s^2 u1 - ik s11; s33' = rho s^2 u3 - ik s13
            y = np.array([u[0] if np.ndim(u[0]) == 0 else u[0][j], u[1][j], tr[0][j], tr[1][j]])
            du3 = (y[3] - lam * ik * y[0]) / (lam + 2 * mu)
            s11 = (lam + 2 * mu) * ik * y[0] + lam * du3
            rhs = np.array([y[2] / mu - ik * y[1], du3, rho * s * s * y[0] - ik * s11, rho * s * s * y[1] - ik * y[2]])
            lhs = -nu[j] * y
            assert np.max(np.abs(lhs - rhs)) <= tiers.KERNEL * np.max(np.abs(rhs)), (wave, k[j])
            assert nu[j].real > 0


def test_window_against_a_hand_calculation(problem):
    """Kernel tier: valid_until = the shortest reflected P path from the patch, by hand: A (50, 25)
    mm via the bottom, image (50, 75): 75 mm; C (75, 25) via the right side, image (125, 25), from the
    patch edge (52.5, 0): hypot(72.5, 25) mm (its bottom path, hypot(22.5, 75), is longer); a point
    near the left side (10, 5) via its image (-10, 5) from (47.5, 0): hypot(57.5, 5) mm."""
    c_p = problem.medium.c_p
    assert valid_until(problem, 0.050, 0.025) == pytest.approx(0.075 / c_p, rel=tiers.KERNEL)
    assert valid_until(problem, 0.075, 0.025) == pytest.approx(math.hypot(0.0725, 0.025) / c_p, rel=tiers.KERNEL)
    assert math.hypot(0.0725, 0.025) < math.hypot(0.0225, 0.075)
    assert valid_until(problem, 0.010, 0.005) == pytest.approx(math.hypot(0.0575, 0.005) / c_p, rel=tiers.KERNEL)
    assert 0.075 / c_p == pytest.approx(12.4978e-6, rel=1e-5)


def run_exact(*args):
    return subprocess.run([sys.executable, "-m", "verification", "exact", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_command_writes_the_results_layout(tmp_path, problem):
    """The command on the CI scene (by name): /receivers/A and C in the contract's layout with
    valid_until, B (bottom face) left out and named; the harness's reader opens it; the samples are
    route 1's, at dt = T/500 from 0 to min(end, valid_until); linear interpolation of them is
    within INTERPOLATION_TOL."""
    out = tmp_path / "exact.h5"
    proc = run_exact("steel_plate_traction_ci", "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert not [p for p in tmp_path.iterdir() if p != out]   # no temporary left
    table = tomllib.loads(CI_SCENE.read_text())
    end = table["time"]["end"]
    with h5py.File(out) as f:
        assert f.attrs["method"] == "exact" and f.attrs["scene"] == "steel_plate_traction_ci"
        assert f.attrs["scene_toml"] == CI_SCENE.read_text()
        assert f.attrs["route"] == "cagniard" and "Cagniard" in f.attrs["method_description"]
        assert f.attrs["left_out"] == "B" and "bottom" in f.attrs["left_out_reasons"]
        assert set(f["receivers"]) == {"A", "C"}
        dt = f.attrs["dt"]
        assert dt == pytest.approx(table["source"]["period"] / exact.SAMPLES_PER_PERIOD, rel=tiers.KERNEL)
        for name, (x1, x3) in RECEIVERS.items():
            g = f["receivers"][name]
            vu = g.attrs["valid_until"]
            assert vu == pytest.approx(valid_until(problem, x1, x3), rel=tiers.KERNEL)
            t = g["t"][()]
            assert t[0] == 0.0 and np.allclose(np.diff(t), dt, rtol=1e-9, atol=0)
            assert t[-1] <= min(end, vu) < t[-1] + dt
            for d in ("t", "u1", "u3"):
                assert g[d].dtype == np.float64 and g[d].shape == t.shape
    r = read_results(out)
    assert r.method == "exact" and set(r.receivers) == {"A", "C"}
    a = r.receivers["A"]
    pick = np.arange(0, len(a.t), 97)
    u1, u3 = cagniard(problem, *RECEIVERS["A"], a.t[pick])
    assert rel_l2(a.u1[pick], a.u3[pick], u1, u3) <= tiers.KERNEL
    # Linear interpolation at the midpoints (the worst case), on a stretch around the arrivals.
    mid = 0.5 * (a.t[1:] + a.t[:-1])[4000:9000:11]
    v1, v3 = cagniard(problem, *RECEIVERS["A"], mid)
    assert rel_l2(np.interp(mid, a.t, a.u1), np.interp(mid, a.t, a.u3), v1, v3) <= INTERPOLATION_TOL


def _traction_scene(tmp_path, **changes):
    return edited_scene(CI_SCENE, tmp_path, **changes)


@pytest.mark.parametrize("change,key", [
    ({"C33 = 282.7e9": "C33 = 15.1e9"}, "material: not isotropic"),
    ({'kind = "traction"': 'kind = "displacement"'}, "source.kind"),
    ({'time_function = "raised_cosine"': 'time_function = "ricker"\nfrequency = 2.0e6\ndelay = 0.6e-6'},
     "source.time_function"),
    ({"[[receivers]]\nname = \"A\"\nx1 = 0.050": "[[receivers]]\nname = \"A\"\nx1 = 0.150"}, "receivers.A"),
])
def test_bad_scene_is_refused(tmp_path, change, key):
    """Refused with one line naming the key, exit 2, and no output file (nor a temporary)."""
    scene = _traction_scene(tmp_path, **change)
    out = tmp_path / "out" / "exact.h5"
    proc = run_exact(scene, "-o", out)
    msg = proc.stderr.strip()
    assert proc.returncode == 2, msg
    assert key in msg and len(msg.splitlines()) == 1, msg
    assert not out.exists() and not (out.parent.exists() and list(out.parent.iterdir()))


def test_missing_scene_is_refused(tmp_path):
    out = tmp_path / "exact.h5"
    proc = run_exact("no_such_scene", "-o", out)
    msg = proc.stderr.strip()
    assert proc.returncode == 2 and "no scene named or at 'no_such_scene'" in msg and len(msg.splitlines()) == 1, msg
    assert not list(tmp_path.iterdir())


def test_non_isotropic_seed_scene_is_refused(tmp_path):
    """The seed's CFRP plate by name: refused for its material before anything else."""
    out = tmp_path / "exact.h5"
    proc = run_exact("cfrp_plate_ci", "-o", out)
    assert proc.returncode == 2 and "not isotropic" in proc.stderr, proc.stderr
    assert not list(tmp_path.iterdir())


# --- cross-method tier: a solver against the exact solution -------------------------------------

def _fem_errors(tmp_path, monkeypatch, spacing=None):
    from verification.runs import runner
    executable("fem_solver")
    monkeypatch.setenv("WAVE_RESULTS_DIR", str(tmp_path / "results"))
    spec = runner.RunSpec("fem", str(CI_SCENE), spacing=spacing, extra=("--mirror-x1",))
    run = runner.run(spec, show_progress=False)
    out = tmp_path / "exact.h5"
    proc = run_exact(CI_SCENE, "-o", out)
    assert proc.returncode == 0, proc.stderr
    ref = read_results(out)
    return {name: compare(run.receivers[name], tr, tr.t[-1]) for name, tr in ref.receivers.items()}


def test_coarse_fem_against_the_exact_solution(tmp_path, monkeypatch):
    """Cross-method tier: FEM p = 4 at 1.25 mm (steel_plate_traction_ci's own resolution; mirror
    half, about 5 s) against the exact solution over each receiver's window [0, 10 us]. Measured
    rel-L2 7.3e-3 at A, 3.6e-3 at C; at 0.833 / 0.625 / 0.5 mm 3.2e-3 / 1.8e-3 / 1.2e-3 at A
    (order 2.0, test_fem_order_against_the_exact_solution). The traction source's amplitude and
    sign: the least-squares amplitude ratio FEM / exact is 0.99993."""
    errors = _fem_errors(tmp_path, monkeypatch)
    for name, e in errors.items():
        print(f"{name}: rel_l2 {e.rel_l2:.3e} peak_rel {e.peak_rel:+.2e} shift {e.shift_s:.2e} s")
        assert e.rel_l2 <= tiers.CROSS_METHOD, name


@pytest.mark.slow
def test_fem_order_against_the_exact_solution(tmp_path, monkeypatch):
    """Cross-method tier (slow, about 35 s): the FEM p = 4's error at A against the exact solution
    falls at order >= FEM_MIN_ORDER over 1.25 / 0.833 / 0.625 mm (measured 2.0: the patch's
    discontinuous load and the second-order time step, not p + 1)."""
    spacings = [1.25e-3, 0.8333333333333334e-3, 0.625e-3]
    errs = []
    for h in spacings:
        errs.append(_fem_errors(tmp_path / f"h{h:g}", monkeypatch, spacing=h)["A"].rel_l2)
    print(dict(zip(spacings, errs)))
    assert observed_order(spacings, errs) >= FEM_MIN_ORDER


FEM_MIN_ORDER = 1.8
