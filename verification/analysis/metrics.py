"""One comparison function for every trace (style.md §6).

`compare(a, b, end)` returns the contract's error measures of run `a` against reference `b` at one
receiver, both resampled onto one time axis over [0, end]:

* rel_l2      ||a - b||_2 / ||b||_2 on the vector (u1, u3)
* rel_l2_abs  the same on |u|
* peak_rel    relative error of max |u|
* shift_s     the lag that maximises the cross-correlation (positive: a arrives late),
              refined below one sample by a parabola through the peak
* correlation zero-lag normalised correlation of the vectors
* envelope_misfit, phase_misfit   Kristekova et al. (2006) single-valued time-frequency misfits
              (continuous Morlet wavelet transform, omega0 = 6), combined over u1 and u3.

A missing receiver or a time axis that does not cover the window is an error, not a warning.
"""
from __future__ import annotations

import collections
import dataclasses
import functools
import hashlib

import numpy as np

from verification.analysis.results import Trace


class ComparisonError(ValueError):
    """The two traces cannot be compared on the requested window."""


@dataclasses.dataclass
class Errors:
    rel_l2: float
    rel_l2_abs: float
    peak_rel: float
    shift_s: float
    correlation: float
    envelope_misfit: float
    phase_misfit: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def common_axis(a: Trace, b: Trace, end: float, n: int | None = None) -> np.ndarray:
    """The comparison time axis over [0, end]: the finer of the two sample steps."""
    for name, tr in (("run", a), ("reference", b)):
        if len(tr.t) < 2:
            raise ComparisonError(f"{name} trace has fewer than two samples")
        if tr.t[0] > 1e-12 * end or tr.t[-1] < end * (1 - 1e-9):
            raise ComparisonError(
                f"{name} trace covers [{tr.t[0]:.4g}, {tr.t[-1]:.4g}] s, not the window [0, {end:.4g}] s")
    if n is None:
        dt = min(np.min(np.diff(a.t)), np.min(np.diff(b.t)))
        n = int(np.ceil(end / dt)) + 1
    return np.linspace(0.0, end, n)


def resample(tr: Trace, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.interp(t, tr.t, tr.u1), np.interp(t, tr.t, tr.u3)


def cross_correlation_shift(a: np.ndarray, b: np.ndarray, dt: float) -> float:
    """Lag (s) maximising sum_k a_k(t) b_k(t - lag) over the stacked components (rows)."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    n = a.shape[1]
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spec = np.zeros(size // 2 + 1, dtype=complex)
    for x, y in zip(a, b):
        spec += np.fft.rfft(x, size) * np.conj(np.fft.rfft(y, size))
    cc = np.fft.irfft(spec, size)
    cc = np.concatenate([cc[-(n - 1):], cc[:n]])  # lags -(n-1) .. n-1
    k = int(np.argmax(cc))
    frac = 0.0
    if 0 < k < len(cc) - 1:
        y0, y1, y2 = cc[k - 1], cc[k], cc[k + 1]
        denom = y0 - 2 * y1 + y2
        if denom != 0:
            frac = 0.5 * (y0 - y2) / denom
    return (k - (n - 1) + frac) * dt


# The transforms are evaluated every `step`-th sample (a power of two) where that still leaves
# STEPS_PER_PERIOD samples per period of the highest analysed frequency: the wavelets' spectra
# vanish (below 1e-100) above 5 fmax, so the coarse transform is the fine one at those samples,
# and |W|^2 (band below 5 fmax) is sampled above its Nyquist rate. The misfits are sums over
# the time-frequency plane on that grid.
STEPS_PER_PERIOD = 10


@functools.lru_cache(maxsize=16)
def _morlet_bank(size: int, step: int, dt: float, freqs: tuple[float, ...], omega0: float) -> np.ndarray:
    """The analytic Morlet wavelets' spectra psi_hat[f, omega] * sqrt(scale) / step on the first
    size / step bins of an FFT grid of `size` points: the same for every trace compared on one
    time axis, so made once."""
    omega = 2 * np.pi * np.fft.fftfreq(size, dt)[: size // step]
    scale = omega0 / (2 * np.pi * np.asarray(freqs))
    psi_hat = np.where(omega > 0, np.exp(-0.5 * (scale[:, None] * omega - omega0) ** 2), 0.0)
    return psi_hat * (np.sqrt(scale)[:, None] / step)


def cwt_step(dt: float, fmax: float) -> int:
    """The largest power of two `step` with step * dt <= 1 / (STEPS_PER_PERIOD * fmax)."""
    step = 1
    while 2 * step * dt <= 1.0 / (STEPS_PER_PERIOD * fmax):
        step *= 2
    return step


def morlet_cwt(x: np.ndarray, dt: float, freqs: np.ndarray, omega0: float = 6.0, step: int = 1) -> np.ndarray:
    """Continuous wavelet transform W[..., f, k] with the analytic Morlet wavelet, via FFT, of a
    trace or of stacked traces (rows), at the samples k * step (every row and frequency in one
    transform). The values at the samples kept are those of the transform at every sample: with
    Y the product spectrum on `size` points, y[step k] = ifft_{size/step}(sum_j Y[l + j size/step])[k]
    / step, and of Y only its first size/step bins are not zero (to below 1e-100) when the
    highest frequency is below 1 / (10 step dt) (cwt_step)."""
    x = np.asarray(x)
    n = x.shape[-1]
    size = 1 << int(np.ceil(np.log2(2 * n)))
    if step < 1 or step & (step - 1) or size // step < 2:
        raise ValueError(f"step {step}: must be a power of two below {size // 2}")
    bank = _morlet_bank(size, step, float(dt), tuple(float(f) for f in freqs), float(omega0))
    X = np.fft.fft(x, size, axis=-1)[..., : size // step]
    out = np.fft.ifft(X[..., None, :] * bank, axis=-1)
    return out[..., : -(-n // step)]


def _digest(*arrays: np.ndarray) -> bytes:
    """A key for arrays by their values (and shapes): equal data, equal key, whichever object holds it."""
    h = hashlib.blake2b(digest_size=20)
    for x in arrays:
        x = np.ascontiguousarray(x)
        h.update(repr((x.shape, x.dtype.str)).encode())
        h.update(x.data)
    return h.digest()


# The reference's transform, by its values: one reference (an exact solution, a stored reference)
# is compared with every run of its scene, on the same axis when its step is the finer.
_REFERENCE_CWT: "collections.OrderedDict[tuple, np.ndarray]" = collections.OrderedDict()
_REFERENCE_CWT_ENTRIES = 4


def _reference_cwt(b: np.ndarray, dt: float, freqs: np.ndarray, step: int) -> np.ndarray:
    key = (_digest(b, freqs), float(dt), step)
    w = _REFERENCE_CWT.get(key)
    if w is None:
        w = morlet_cwt(b, dt, freqs, step=step)
        _REFERENCE_CWT[key] = w
        if len(_REFERENCE_CWT) > _REFERENCE_CWT_ENTRIES:
            _REFERENCE_CWT.popitem(last=False)
    else:
        _REFERENCE_CWT.move_to_end(key)
    return w


def tf_misfits(a: np.ndarray, b: np.ndarray, dt: float, fmin: float, fmax: float,
               nf: int = 48, step: int | None = None) -> tuple[float, float]:
    """Kristekova et al. (2006) single-valued envelope (EM) and phase (PM) misfits of a against
    reference b, summed over the stacked components (rows), on the time-frequency grid of
    cwt_step (every sample when dt is already that coarse; `step` another power of two)."""
    freqs = np.geomspace(fmin, fmax, nf)
    step = cwt_step(dt, fmax) if step is None else step
    wa, wb = morlet_cwt(np.atleast_2d(a), dt, freqs, step=step), _reference_cwt(np.atleast_2d(b), dt, freqs, step)
    ea, eb = np.abs(wa), np.abs(wb)
    dphi = np.angle(wa * np.conj(wb))  # wrapped to (-pi, pi]
    num_e = np.sum((ea - eb) ** 2)
    num_p = np.sum((eb * dphi / np.pi) ** 2)
    den = np.sum(eb ** 2)
    if den == 0:
        raise ComparisonError("reference trace is identically zero")
    return float(np.sqrt(num_e / den)), float(np.sqrt(num_p / den))


# compare()'s results by the values of its inputs: the report compares one run with one exact
# solution in several of its parts (the rows, the headline, the reference check).
_COMPARED: dict[tuple, Errors] = {}


def compare(a: Trace, b: Trace, end: float, fmin: float = 0.2e6, fmax: float = 8e6) -> Errors:
    """All error measures of run a against reference b over [0, end]."""
    key = (_digest(a.t, a.u1, a.u3), _digest(b.t, b.u1, b.u3), float(end), float(fmin), float(fmax))
    if key not in _COMPARED:
        _COMPARED[key] = _compare(a, b, end, fmin, fmax)
    return dataclasses.replace(_COMPARED[key])


def _compare(a: Trace, b: Trace, end: float, fmin: float, fmax: float, step: int | None = None) -> Errors:
    t = common_axis(a, b, end)
    dt = t[1] - t[0]
    a1, a3 = resample(a, t)
    b1, b3 = resample(b, t)
    ref = np.sqrt(np.sum(b1 ** 2 + b3 ** 2))
    if ref == 0:
        raise ComparisonError("reference trace is identically zero")
    rel_l2 = np.sqrt(np.sum((a1 - b1) ** 2 + (a3 - b3) ** 2)) / ref
    ma, mb = np.hypot(a1, a3), np.hypot(b1, b3)
    rel_l2_abs = np.linalg.norm(ma - mb) / np.linalg.norm(mb)
    peak_rel = (ma.max() - mb.max()) / mb.max()
    shift = cross_correlation_shift(np.vstack([a1, a3]), np.vstack([b1, b3]), dt)
    na = np.sqrt(np.sum(a1 ** 2 + a3 ** 2))
    corr = float(np.sum(a1 * b1 + a3 * b3) / (na * ref)) if na > 0 else 0.0
    fmax = min(fmax, 0.25 / dt)
    em, pm = tf_misfits(np.vstack([a1, a3]), np.vstack([b1, b3]), dt, fmin, fmax, step=step)
    return Errors(float(rel_l2), float(rel_l2_abs), float(peak_rel), float(shift), corr, em, pm)


def observed_order(spacings, errors) -> float:
    """Least-squares slope of log(error) on log(spacing)."""
    h = np.log(np.asarray(spacings, dtype=float))
    e = np.log(np.asarray(errors, dtype=float))
    return float(np.polyfit(h, e, 1)[0])


def first_arrival(t: np.ndarray, u: np.ndarray, fraction: float = 0.01) -> float:
    """First time |u| crosses `fraction` of its peak, linearly interpolated."""
    m = np.abs(u)
    thr = fraction * m.max()
    k = int(np.argmax(m >= thr))
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (thr - m[k - 1]) / (m[k] - m[k - 1]) * (t[k] - t[k - 1]))


def errors_against(run_, ref, end: float) -> dict:
    """compare() of a run against a reference at every receiver of the reference (RunResults-like:
    .receivers, .path); a receiver the run lacks is an error naming it."""
    out = {}
    for name, tr in ref.receivers.items():
        if name not in run_.receivers:
            raise ComparisonError(f"{run_.path.name}: receiver {name} missing")
        out[name] = compare(run_.receivers[name], tr, end).as_dict()
    return out


def window_errors(run_, exact_run, windows: dict[str, float]) -> dict:
    """compare() of a run against an exact solution (RunResults-like, e.g. exact.ExactFile.run) at
    every receiver the exact solution has, each over its own window [0, windows[name]] (the time
    before the first reflection can reach it, exact.ExactFile.window_end): rel-L2 on (u1, u3) over
    the window, normalised by the exact history's norm in it, on the common axis (the finer of the
    two steps), as every other comparison. Each record also carries `window_end_s`. A receiver the
    run lacks, one without a window, or a run that ends before the window does is an error."""
    out = {}
    for name, tr in exact_run.receivers.items():
        if name not in run_.receivers:
            raise ComparisonError(f"{getattr(run_, 'path', 'run')}: receiver {name} missing")
        if name not in windows:
            raise ComparisonError(f"receiver {name}: no window end given")
        end = float(windows[name])
        if not 0.0 < end <= tr.t[-1] * (1 + 1e-12):
            raise ComparisonError(f"receiver {name}: window [0, {end:.4g}] s is not within the exact history "
                                  f"[0, {tr.t[-1]:.4g}] s")
        out[name] = compare(run_.receivers[name], tr, end).as_dict() | {"window_end_s": end}
    return out


def rel_l2_shift_removed(a: Trace, b: Trace, end: float, shift_s: float) -> float:
    """rel-L2 of a against b after moving a earlier by shift_s (its cross-correlation lag): how
    much of the error is an arrival-time shift. Samples of a beyond its span count as zero."""
    t = common_axis(a, b, end)
    a1 = np.interp(t + shift_s, a.t, a.u1, left=0.0, right=0.0)
    a3 = np.interp(t + shift_s, a.t, a.u3, left=0.0, right=0.0)
    b1, b3 = resample(b, t)
    ref = np.sqrt(np.sum(b1 ** 2 + b3 ** 2))
    if ref == 0:
        raise ComparisonError("reference trace is identically zero")
    return float(np.sqrt(np.sum((a1 - b1) ** 2 + (a3 - b3) ** 2)) / ref)


def same_axis_rel_l2(a: Trace, b: Trace) -> float:
    """||a - b|| / ||b|| on (u1, u3) sample by sample, for two runs that must share their time axis
    (a rerun against its stored self, the regression tier): inf when the axes differ."""
    if len(a.t) != len(b.t) or np.max(np.abs(a.t - b.t)) > 1e-12 * max(abs(b.t[-1]), 1e-300):
        return float("inf")
    ref = np.sqrt(np.sum(b.u1 ** 2 + b.u3 ** 2))
    if ref == 0:
        raise ComparisonError("reference trace is identically zero")
    return float(np.sqrt(np.sum((a.u1 - b.u1) ** 2 + (a.u3 - b.u3) ** 2)) / ref)
