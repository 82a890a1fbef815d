"""EFIT's grid dispersion (verification/analysis/dispersion.py).

Kernel tier (~1e-12): at the 1-D magic step (v dt = h along an axis) the staggered leapfrog is
exact, so the phase error vanishes. The rest checks the relation's known behaviour: second order in
h at a fixed dt/h, the lag sign of the spatial error, nothing beyond the grid's Nyquist."""
import math

import pytest

from verification.analysis import tiers
from verification.analysis.christoffel import Material, phase_velocity
from verification.analysis.dispersion import discrete_wavenumber, efit_phase_errors, phase_error

CFRP = Material(1600.0, 125.5e9, 8.0e9, 15.1e9, 6.5e9)


@pytest.mark.parametrize("mode,c", [("qP", CFRP.C33), ("qS", CFRP.C55)])
def test_magic_step_is_exact_along_x3(mode, c):
    h = 1e-5
    v = math.sqrt(c / CFRP.rho)
    for f in (1e6, 5e6, 20e6):
        kh = discrete_wavenumber(CFRP, f, math.pi / 2, h, h / v, mode)
        assert kh == pytest.approx(2 * math.pi * f / v, rel=tiers.KERNEL)


@pytest.mark.parametrize("phi_deg", [90.0, 0.0, 30.0])
@pytest.mark.parametrize("mode", ["qP", "qS"])
def test_second_order_at_fixed_courant(mode, phi_deg):
    phi = math.radians(phi_deg)
    vmax = math.sqrt(CFRP.C11 / CFRP.rho)
    e = [phase_error(CFRP, 2e6, phi, h, 0.5 * h / vmax, mode, 0.025) for h in (2e-5, 1e-5, 5e-6)]
    assert all(x > 0 for x in e)  # the spatial error dominates at half the fast speed's step: the wave lags
    assert math.log2(e[1] / e[2]) == pytest.approx(2.0, abs=0.01)


def test_beyond_nyquist_and_bad_input():
    h = 1e-4
    v = math.sqrt(CFRP.C55 / CFRP.rho)
    assert discrete_wavenumber(CFRP, v / h, math.pi / 2, h, 1e-12, "qS") is None  # one cell per wavelength
    with pytest.raises(ValueError):
        discrete_wavenumber(CFRP, 1e6, 0.0, 0.0, 1e-9, "qP")


def test_phase_errors_table_along_the_source_receiver_ray():
    out = efit_phase_errors(CFRP, [(2e-5, 1e-9), (1e-5, 5e-10)], (0.05, 0.0), (0.05, 0.025), (2e6, 10e6))
    assert out["distance_m"] == pytest.approx(0.025) and out["direction_deg"] == pytest.approx(90.0)
    fine = out["levels"][1]["phase_error_rad"]
    assert fine["qS"][1] == pytest.approx(phase_error(CFRP, 10e6, math.pi / 2, 1e-5, 5e-10, "qS", 0.025))
    # the slow qS along x3 lags more than the qP at the same grid (fewer cells per wavelength)
    assert fine["qS"][0] > fine["qP"][0] > 0
    assert phase_velocity(CFRP, math.pi / 2, "qS") < phase_velocity(CFRP, math.pi / 2, "qP")


def test_resolved_band_edge_is_where_the_phase_error_reaches_the_tolerance():
    """The band edge (reference uncertainty (a)): within the tolerance below it, beyond it just
    above (the scan's step and the 1 kHz bisection), and it rises as the grid is refined (the
    spatial error ~ f^3 h^2 at fixed dt/h: halving h raises the edge by about 2^(2/3))."""
    from verification.analysis.dispersion import resolved_band_edge
    h, dt, src, rec = 1e-5, 1e-9, (0.05, 0.0), (0.05, 0.025)
    edge = resolved_band_edge(CFRP, h, dt, src, rec, tolerance=0.1)
    worst = lambda f: max(abs(phase_error(CFRP, f, math.pi / 2, h, dt, m, 0.025)) for m in ("qP", "qS"))  # noqa: E731
    assert worst(edge) <= 0.1 < worst(edge + 2e3)
    finer = resolved_band_edge(CFRP, h / 2, dt / 2, src, rec, tolerance=0.1)
    assert finer / edge == pytest.approx(2 ** (2 / 3), rel=0.05)
    with pytest.raises(ValueError):
        resolved_band_edge(CFRP, 0.0, dt, src, rec)
