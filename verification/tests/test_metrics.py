"""The comparison function on analytic signals (cross-method tier, tiers.CROSS_METHOD, unless named)."""
import numpy as np
import pytest

from verification.analysis import tiers
from verification.analysis.metrics import (ComparisonError, Errors, compare, first_arrival,
                                  observed_order)
from verification.analysis.results import Trace


def pulse(t, t0, f0=2e6):
    a = (np.pi * f0 * (t - t0)) ** 2
    return (1 - 2 * a) * np.exp(-a)


T = np.linspace(0, 10e-6, 2001)


def trace(u1, u3):
    return Trace(T.copy(), u1, u3)


def test_identical_traces_have_zero_error():  # kernel tier
    b = trace(0.3 * pulse(T, 4e-6), pulse(T, 4e-6))
    e = compare(b, b, 10e-6)
    assert e.rel_l2 == 0 and e.rel_l2_abs == 0 and e.peak_rel == 0
    assert abs(e.shift_s) < 1e-15 and e.envelope_misfit == 0 and e.phase_misfit < tiers.KERNEL
    assert e.correlation == pytest.approx(1.0, abs=tiers.KERNEL)


def test_shifted_pulse_gives_the_known_shift():
    b = trace(0 * T, pulse(T, 4e-6))
    misfits = []
    for lag in (0.0123e-6, 0.05e-6, -0.37e-6):
        a = trace(0 * T, pulse(T, 4e-6 + lag))
        e = compare(a, b, 10e-6)
        assert e.shift_s == pytest.approx(lag, abs=2e-3 * 1e-6), lag  # sub-sample: dt = 5 ns
        misfits.append(e.phase_misfit)
    # A small shift is mostly a phase misfit, and it grows with the shift.
    small = compare(trace(0 * T, pulse(T, 4e-6 + 0.0123e-6)), b, 10e-6)
    assert small.phase_misfit > 2 * small.envelope_misfit
    assert misfits[0] < misfits[1] < misfits[2]


def test_scaled_pulse_has_the_known_envelope_misfit_and_no_phase_misfit():
    b = trace(0.5 * pulse(T, 4e-6), pulse(T, 4e-6))
    a = trace(1.1 * b.u1, 1.1 * b.u3)
    e = compare(a, b, 10e-6)
    assert e.envelope_misfit == pytest.approx(0.1, rel=1e-9)  # exact: |W(1.1 b)| = 1.1 |W(b)|
    assert e.phase_misfit == pytest.approx(0.0, abs=tiers.KERNEL)
    assert e.rel_l2 == pytest.approx(0.1, rel=1e-9)
    assert e.peak_rel == pytest.approx(0.1, rel=1e-9)
    assert abs(e.shift_s) < 1e-12


def test_window_not_covered_is_an_error():
    b = trace(0 * T, pulse(T, 4e-6))
    short = Trace(T[:1000], b.u1[:1000], b.u3[:1000])
    with pytest.raises(ComparisonError, match="window"):
        compare(short, b, 10e-6)


def test_observed_order_of_an_exact_power_law():  # kernel tier
    h = np.array([0.4, 0.2, 0.1, 0.05])
    assert observed_order(h, 3.0 * h ** 2) == pytest.approx(2.0, abs=tiers.KERNEL)


def test_first_arrival_interpolates():
    t = np.linspace(0, 1, 1001)
    u = np.where(t > 0.3, t - 0.3, 0.0)
    assert first_arrival(t, u, 0.01) == pytest.approx(0.3 + 0.01 * 0.7, abs=1e-9)


def test_errors_record_has_the_contract_keys():
    keys = set(Errors(0, 0, 0, 0, 1, 0, 0).as_dict())
    assert {"rel_l2", "rel_l2_abs", "peak_rel", "shift_s"} <= keys


def test_the_decimated_wavelet_transform_is_the_full_one_at_its_samples():  # kernel tier
    """metrics.morlet_cwt(step=m) keeps every m-th sample of the full transform: the product
    spectrum has no content (below 1e-100) above the coarse grid's band when cwt_step chose m."""
    from verification.analysis.metrics import cwt_step, morlet_cwt
    t = np.arange(10002) * 1e-9
    x = np.vstack([pulse(t, 3e-6), 0.4 * pulse(t, 6e-6, f0=5e6)])
    freqs = np.geomspace(0.2e6, 8e6, 48)
    full = morlet_cwt(x, 1e-9, freqs)
    step = cwt_step(1e-9, 8e6)
    assert step == 8 and cwt_step(20e-9, 8e6) == 1
    coarse = morlet_cwt(x, 1e-9, freqs, step=step)
    assert coarse.shape == (2, 48, -(-10002 // step))
    assert np.max(np.abs(coarse - full[..., ::step])) <= tiers.KERNEL * np.max(np.abs(full))
    with pytest.raises(ValueError, match="power of two"):
        morlet_cwt(x, 1e-9, freqs, step=3)


def test_the_misfits_on_the_decimated_grid_are_those_of_every_sample():  # cross-method tier
    """The misfits are sums over the time-frequency plane: on cwt_step's grid (10 samples a period
    of the highest frequency) they are those over every sample to well within the tier (measured:
    5e-4 relative on the report's runs at most, the phase misfit)."""
    from verification.analysis import metrics
    t = np.arange(20001) * 0.5e-9
    a, b = Trace(t, 0.3 * pulse(t, 4.02e-6), 1.05 * pulse(t, 4.01e-6)), Trace(t, 0.3 * pulse(t, 4e-6), pulse(t, 4e-6))
    coarse = compare(a, b, t[-1])
    fine = metrics._compare(a, b, t[-1], 0.2e6, 8e6, step=1)
    assert coarse.envelope_misfit == pytest.approx(fine.envelope_misfit, rel=tiers.CROSS_METHOD)
    assert coarse.phase_misfit == pytest.approx(fine.phase_misfit, rel=tiers.CROSS_METHOD)
    assert coarse.rel_l2 == fine.rel_l2


def test_compare_remembers_by_value():  # kernel tier
    b = trace(0.3 * pulse(T, 4e-6), pulse(T, 4e-6))
    a = trace(0.3 * pulse(T, 4.1e-6), pulse(T, 4.1e-6))
    first = compare(a, b, 10e-6)
    again = compare(trace(a.u1.copy(), a.u3.copy()), trace(b.u1.copy(), b.u3.copy()), 10e-6)
    assert again == first and again is not first
    other = compare(trace(a.u1 * (1 + 1e-15), a.u3), b, 10e-6)  # one bit of difference is another input
    assert other.rel_l2 != first.rel_l2 or other.envelope_misfit != first.envelope_misfit
