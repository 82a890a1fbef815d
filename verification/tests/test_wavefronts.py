"""The CFRP front check (verification/analysis/wavefronts.py): its geometry, sampling, crossing and
correction on fields whose front is known exactly (kernel tier), the model's two limits and a
whole measure of a delayed model field (analytic tier), the cases left out, and the stored
reference's own reach along every ray (cross-method tier, the issue's 0.5 % goal)."""
import tomllib

import numpy as np
import pytest
from scipy import integrate

from verification.analysis import tiers, wavefronts as wf
from verification.analysis.christoffel import Material, phase_velocity
from verification.truth.reference_file import read_reference, reference_path
from verification.analysis.results import RunResults, Snapshot
from verification.tests.conftest import ROOT

STEEL = Material(7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9)   # isotropic: C13 = C11 - 2 C55
CFRP_TABLE = tomllib.loads((ROOT / "scenes" / "cfrp_plate.toml").read_text())
T = 0.5e-6
# The model's quadrature (PATCH_POINTS trapezoidal nodes, GAUSS_POINTS Gauss points): an analytic-tier
# bound tighter than tiers.CROSS_METHOD, for checks whose only error is that quadrature.
QUADRATURE = 1e-4


def steel_geometry() -> wf.Geometry:
    return wf.Geometry(STEEL, 0.05, 0.005, 0.1, 0.05, T)


def scene_grid(table: dict) -> tuple[np.ndarray, np.ndarray]:
    h = table["snapshots"]["spacing"]
    n1 = round(table["domain"]["width"] / h) + 1
    n3 = round(table["domain"]["height"] / h) + 1
    return np.linspace(0, table["domain"]["width"], n1), np.linspace(0, table["domain"]["height"], n3)


# --- kernel tier: exact up to round-off --------------------------------------------------------

def test_front_speed_of_an_isotropic_solid_is_its_circle():
    c = float(phase_velocity(STEEL, 0.0, "qP"))
    speed = wf.FrontSpeed(STEEL, "qP")
    assert np.max(np.abs(speed.radius / c - 1)) < tiers.KERNEL
    assert speed.travel_time(0.03, 0.04) == pytest.approx(0.05 / c, rel=tiers.KERNEL)


def test_predicted_front_of_an_isotropic_patch_is_the_segment_grown_by_ct():
    """The earliest arrival from a segment: below it the plane wave at depth c t, beside it the
    circle c t about the near edge, along the face c t + a/2 (closed forms)."""
    geom, c, t = steel_geometry(), float(phase_velocity(STEEL, 0.0, "qP")), 2e-6
    speed = wf.FrontSpeed(STEEL, "qP")
    a = geom.width
    assert wf.predicted_front(geom, speed, 0.0, t) == pytest.approx(c * t, rel=tiers.KERNEL)
    assert wf.predicted_front(geom, speed, 90.0, t) == pytest.approx(c * t + a / 2, rel=tiers.KERNEL)
    th = np.radians(45.0)  # 12 mm from the near edge: outside the beam
    r = 0.5 * (a * np.sin(th) + np.sqrt(a ** 2 * np.sin(th) ** 2 - a ** 2 + 4 * (c * t) ** 2))
    assert r * np.sin(th) > a / 2
    assert wf.predicted_front(geom, speed, 45.0, t) == pytest.approx(r, rel=tiers.KERNEL)
    th = np.radians(10.0)  # still below the patch at depth c t
    assert wf.predicted_front(geom, speed, 10.0, t) == pytest.approx(c * t / np.cos(th), rel=tiers.KERNEL)


def test_ray_sampling_reproduces_a_bicubic_field():
    """A field cubic in x1 and x3 is in the spline's space: |u| along a 30 deg ray is the field's."""
    x1, x3 = scene_grid(CFRP_TABLE)
    geom = wf.Geometry.from_scene(CFRP_TABLE)
    g1, g3 = np.meshgrid(x1, x3)
    f1 = lambda p1, p3: 1e-7 * (1 + 40 * p1 - 900 * p1 ** 2 * p3 + 3e5 * p3 ** 3)  # noqa: E731
    f3 = lambda p1, p3: 1e-7 * (2 - 30 * p3 + 5e4 * p1 ** 3 - 700 * p1 * p3)  # noqa: E731
    r = np.linspace(0.004, 0.012, 77)
    p1, p3 = geom.point(30.0, r)
    i1, i3 = wf.grid_box(x1, x3, p1, p3)
    field = wf.RayField(x1[i1], x3[i3], f1(g1, g3)[i3, i1], f3(g1, g3)[i3, i1])
    exact = np.hypot(f1(p1, p3), f3(p1, p3))
    assert np.max(np.abs(field.magnitude(p1, p3) - exact)) < tiers.KERNEL * exact.max()


def test_raised_cosine_lead_closed_form():
    shape = lambda q: np.where((q >= 0) & (q <= T), 1 - np.cos(2 * np.pi * q / T), 0.0)  # noqa: E731
    for alpha in (0.02, 0.1, 0.5):
        lead, peak_t = wf.pulse_lead(shape, alpha, T)
        assert lead == pytest.approx(wf.raised_cosine_lead(alpha, T), rel=tiers.KERNEL)
        assert peak_t == pytest.approx(T / 2, rel=1e-6)  # a flat peak: found to sqrt(round-off)
    assert wf.raised_cosine_lead(0.1, T) == pytest.approx(51.2e-9, abs=0.05e-9)


def test_half_integral_pulse_is_its_definition():
    """The Fresnel closed form against adaptive quadrature of the definition (the (tau - q)^(-1/2)
    end point as quad's algebraic weight)."""
    w = 2 * np.pi / T
    for tau in (0.1 * T, 0.37 * T, T, 1.6 * T, 3.2 * T):
        b = min(tau, T)
        if tau <= T:
            ref, _ = integrate.quad(lambda q: 1 - np.cos(w * q), 0, b, weight="alg", wvar=(0, -0.5),
                                    epsabs=0, epsrel=1e-13)
        else:
            ref, _ = integrate.quad(lambda q: (1 - np.cos(w * q)) / np.sqrt(tau - q), 0, b, epsabs=0, epsrel=1e-13)
        assert float(wf.half_integral_pulse(tau, T)) == pytest.approx(ref, rel=tiers.KERNEL)
    lead, peak_t = wf.pulse_lead(lambda q: wf.half_integral_pulse(q, T), 0.1, T)
    assert lead == pytest.approx(85.1e-9, abs=0.05e-9) and peak_t == pytest.approx(334e-9, abs=1e-9)


@pytest.mark.parametrize("alpha", [0.1, 0.5])
def test_threshold_crossing_of_a_known_front(alpha):
    """Profiles whose front r_f is known: the raised cosine and the edge wave's half-integral along the
    ray, r_f - r = v tau; the crossing is r_f - v x lead, the lead the shape's own."""
    v, r_f = 4000.0, 0.0213
    shapes = {"raised cosine": lambda q: np.where((q >= 0) & (q <= T), 1 - np.cos(2 * np.pi * q / T), 0.0),
              "half-integral": lambda q: np.where(q > 0, wf.half_integral_pulse(q, T), 0.0)}
    for name, shape in shapes.items():
        profile = lambda r, s=shape: s((r_f - np.asarray(r)) / v)  # noqa: E731
        lead, _ = wf.pulse_lead(shape, alpha, T)
        x = wf.threshold_crossing(profile, r_f - 1.2 * v * T, r_f + 0.5 * v * T, alpha)
        assert x.peak_resolved and not x.beyond_window, name
        assert x.r == pytest.approx(r_f - v * lead, rel=tiers.KERNEL), name


def test_measure_of_the_models_own_field_is_the_predicted_front():
    """A run whose snapshots are the model field sampled on the scene's grid reads the predicted front
    exactly: the plan and the measure sample, window and cross alike."""
    x1, x3 = scene_grid(CFRP_TABLE)
    geom = wf.Geometry.from_scene(CFRP_TABLE)
    cases = wf.plan(geom, [4e-6], x1, x3, rays=(30.0, 90.0))
    qp = wf.FrontSpeed(geom.material, "qP")
    g1, g3 = np.meshgrid(x1, x3)
    snaps = []
    for c in cases:
        i1, i3 = c.box
        m = np.zeros_like(g1)
        m[i3, i1] = wf.patch_qP_field(geom, qp, g1[i3, i1].ravel(), g3[i3, i1].ravel(), c.t,
                                      surface=c.theta_deg == 90.0).reshape(g1[i3, i1].shape)
        snaps.append(m)
    for c, m in zip(cases, snaps):
        run = RunResults(None, {}, {}, x1, x3, [Snapshot(c.t, m, np.zeros_like(m))], None)
        e = wf.measure(run, geom, [c])
        row = e["rays"][c.key]["rows"][0]
        assert abs(row["rel"]) < tiers.KERNEL and row["measured_m"] == pytest.approx(c.predicted, rel=tiers.KERNEL)


# --- cases left out --------------------------------------------------------------------------

def test_a_front_outside_the_plate_is_left_out_and_named():
    """Along x1 the qP front is at 55.6 and 73.4 mm at 6 and 8 us: past the side face (50 mm from the
    centre). Those snapshots measured the plate's edge before; now they are left out, with why."""
    x1, x3 = scene_grid(CFRP_TABLE)
    geom = wf.Geometry.from_scene(CFRP_TABLE)
    cases = wf.plan(geom, CFRP_TABLE["snapshots"]["times"], x1, x3, rays=(90.0,))
    skipped = {c.t: c.skip for c in cases if c.skip}
    assert set(skipped) == {6e-6, 8e-6}
    assert "outside the plate" in skipped[6e-6] and "55.64 mm" in skipped[6e-6] and "50.00 mm" in skipped[6e-6]
    assert "73.35 mm" in skipped[8e-6]
    run = RunResults(None, {}, {}, x1, x3, [Snapshot(t, np.zeros((len(x3), len(x1))), np.zeros((len(x3), len(x1))))
                                           for t in CFRP_TABLE["snapshots"]["times"]], None)
    e = wf.measure(run, geom, cases)["rays"]["90"]
    assert [s["t"] for s in e["skipped"]] == [6e-6, 8e-6]
    assert all("outside the plate" in s["reason"] for s in e["skipped"])
    assert [r["t"] for r in e["rows"]] == [2e-6, 4e-6]


# --- analytic tier: the model's limits, a delayed field ------------------------------------------

def test_model_limits_plane_wave_under_the_patch_and_edge_wave_far_off():
    """For an isotropic solid the model is the exact Rayleigh integral: under a wide patch its first
    arrival is the raised cosine itself (alpha = 0.1 crossing 51.2 ns behind the front, to the
    quadrature's 1e-4; measured 2e-5); far out beside a narrow patch it tends to the edge wave's
    half-integral (85.1 ns; at 100 us to 1 %)."""
    qp = wf.FrontSpeed(STEEL, "qP")
    c = float(phase_velocity(STEEL, 0.0, "qP"))
    wide = wf.Geometry(STEEL, 0.05, 0.04, 0.1, 0.05, T)
    narrow = wf.Geometry(STEEL, 0.05, 0.005, 10.0, 10.0, T)
    half_lead = wf.pulse_lead(lambda q: wf.half_integral_pulse(q, T), 0.1, T)[0]
    for geom, theta, t, lead, tol in ((wide, 0.0, 2e-6, wf.raised_cosine_lead(0.1, T), QUADRATURE),
                                      (narrow, 60.0, 100e-6, half_lead, tiers.CROSS_METHOD)):
        r_pred = wf.predicted_front(geom, qp, theta, t)
        prof = lambda r, g=geom, th=theta, tt=t: wf.patch_qP_field(g, qp, *g.point(th, r), tt)  # noqa: E731
        x = wf.threshold_crossing(prof, r_pred - 0.9 * c * T, r_pred + 0.2 * c * T, 0.1, n=801)
        assert x.peak_resolved
        assert (r_pred - x.r) / c == pytest.approx(lead, rel=tol), theta


def test_measure_of_a_delayed_model_field_reads_the_delay():
    """The model field 40 ns late reads as a front short by the predicted front's advance over 40 ns,
    to 1e-4 of the distance on the 60 deg ray at 6 us (its shape moves by far less over 40 ns; what is
    left is the snapshot grid's phase: `resolution`, up to 0.34 % on the 0 deg ray at 2 us)."""
    x1, x3 = scene_grid(CFRP_TABLE)
    geom = wf.Geometry.from_scene(CFRP_TABLE)
    qp = wf.FrontSpeed(geom.material, "qP")
    delay = 40e-9
    g1, g3 = np.meshgrid(x1, x3)
    (c,) = wf.plan(geom, [6e-6], x1, x3, rays=(60.0,))
    i1, i3 = c.box
    m = np.zeros_like(g1)
    m[i3, i1] = wf.patch_qP_field(geom, qp, g1[i3, i1].ravel(), g3[i3, i1].ravel(), c.t - delay).reshape(
        g1[i3, i1].shape)
    run = RunResults(None, {}, {}, x1, x3, [Snapshot(c.t, m, np.zeros_like(m))], None)
    row = wf.measure(run, geom, [c])["rays"][c.key]["rows"][0]
    expected = wf.predicted_front(geom, qp, c.theta_deg, c.t - delay)
    assert (row["measured_m"] - expected) / (c.predicted - c.start) == pytest.approx(0, abs=QUADRATURE)
    wf.resolution(geom, [c], x1, x3)
    assert 0 < c.resolution <= QUADRATURE


# --- cross-method tier: the stored reference along every ray -------------------------------------

def test_stored_reference_reaches_christoffel_along_every_ray():
    """The issue's goal: the stored reference (FEM p4, 0.0625 mm) and its cross-check (EFIT 0.00625 mm)
    within REFERENCE_REACH_TARGET = 0.5 % of the Christoffel front on every (ray, time) used, and every
    ray used at least once (so that the check cannot pass by leaving cases out)."""
    stored = read_reference(reference_path("cfrp_plate"))
    ref = stored.reference
    geom = wf.Geometry.from_scene(CFRP_TABLE)
    cases = wf.plan(geom, CFRP_TABLE["snapshots"]["times"], ref.snapshot_x1, ref.snapshot_x3)
    assert {c.key for c in cases if c.skip is None} == {f"{x:g}" for x in wf.RAYS_DEG}
    assert wf.REFERENCE_REACH_TARGET <= tiers.CROSS_METHOD
    for name, run in (("reference", ref), ("crosscheck", stored.crosscheck)):
        e = wf.measure(run, geom, cases)
        rows = [(k, r) for k, ray in e["rays"].items() for r in ray["rows"]]
        assert len(rows) == sum(c.skip is None for c in cases)
        worst = max(rows, key=lambda kr: abs(kr[1]["rel"]))
        assert all(r["peak_resolved"] and not r["beyond_window"] for _, r in rows), name
        assert abs(worst[1]["rel"]) <= wf.REFERENCE_REACH_TARGET, (name, worst[0], worst[1]["t"], worst[1]["rel"])
        assert e["qP_x1_rel"] is not None and e["qP_x3_rel"] is not None
