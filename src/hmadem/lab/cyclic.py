"""Steady-state amplitudes of a cyclic IDT E* record (sine fits or peak-to-peak)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from .checks import as_array, positive_scalar
from .records import LabRecord, as_record

__all__ = ["CYCLIC_METHODS", "CyclicAmplitudes", "cyclic_amplitudes", "estimate_frequency"]

# --------------------------------------------------------------- cyclic amplitudes

CYCLIC_METHODS = ("fit", "peak")
_MIN_SAMPLES_PER_CYCLE = 8


@dataclass(frozen=True)
class CyclicAmplitudes:
    """Steady-state amplitudes of a cyclic test over its last ``n_cycles`` cycles.

    Amplitudes are positive magnitudes (half the peak-to-peak), SI. Phase lags are the
    lag of each deformation behind the load, degrees, in (-90, 90]; a deformation
    channel recorded with the opposite sign of the load (a shortening read negative)
    is reported with ``*_inverted = True`` and its lag corrected for it. ``*_drift_*``
    is the linear drift (creep) removed, per second. ``*_r2`` is the R^2 of the
    sinusoid-plus-drift fit of each channel.
    """

    method: str
    frequency_hz: float
    frequency_source: str  #: "given" or "estimated"
    n_cycles: int
    t_start_s: float
    t_end_s: float
    n_samples: int
    load_amplitude_n: float
    load_mean_n: float
    load_r2: float
    dv_amplitude_m: float | None = None
    dh_amplitude_m: float | None = None
    dv_phase_lag_deg: float | None = None
    dh_phase_lag_deg: float | None = None
    dv_inverted: bool | None = None
    dh_inverted: bool | None = None
    dv_drift_m_per_s: float | None = None
    dh_drift_m_per_s: float | None = None
    dv_r2: float | None = None
    dh_r2: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """Every field under its own name (all plain scalars)."""
        return asdict(self)


def estimate_frequency(time_s: Any, signal: Any) -> float:
    """Dominant frequency of a cyclic signal, Hz (FFT peak of the detrended signal).

    The record is resampled on a uniform grid, detrended, Hann-windowed and zero-padded
    8x; the FFT peak is refined by a parabola through the three highest bins.
    """
    func = "estimate_frequency"
    t = as_array(func, "time_s", time_s).ravel()
    y = as_array(func, "signal", signal).ravel()
    if t.size != y.size or t.size < 8:
        raise InputError(
            f"{func}(): time_s and signal must have the same length >= 8, got "
            f"{t.size}, {y.size}"
        )
    n = t.size
    dt = (t[-1] - t[0]) / (n - 1)
    tu = t[0] + dt * np.arange(n)
    yu = np.interp(tu, t, y)
    yu = yu - np.polyval(np.polyfit(tu - tu[0], yu, 1), tu - tu[0])
    if np.ptp(yu) <= 1e-12 * max(1.0, float(np.max(np.abs(y)))):
        raise InputError(f"{func}(): signal must vary, got a constant (or linear) signal")
    yu = yu * np.hanning(n)
    npad = 8 * int(2 ** math.ceil(math.log2(n)))
    spec = np.abs(np.fft.rfft(yu, npad))
    freqs = np.fft.rfftfreq(npad, dt)
    # skip the DC lobe: the Hann window's main lobe is 2 bins of the unpadded FFT wide
    lo = 2 * npad // n + 1
    if lo >= spec.size - 1:
        raise InputError(f"{func}(): record too short to estimate a frequency")
    k = lo + int(np.argmax(spec[lo:]))
    if 0 < k < spec.size - 1:
        y0, y1, y2 = np.log(spec[k - 1 : k + 2] + 1e-300)
        den = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den != 0 else 0.0
    else:
        shift = 0.0
    f = float((k + shift) * (freqs[1] - freqs[0]))
    if f * (t[-1] - t[0]) < 1.0:
        raise InputError(
            f"{func}(): record must hold at least one cycle of its dominant frequency, "
            f"got {f * (t[-1] - t[0]):.2f} cycle(s)"
        )
    return f


def _design(tau: np.ndarray, omega: float) -> np.ndarray:
    return np.column_stack([np.ones_like(tau), tau, np.cos(omega * tau), np.sin(omega * tau)])


def _fit_channel(tau: np.ndarray, y: np.ndarray, omega: float):
    """Least squares y = c0 + c1 tau + A cos(w tau) + B sin(w tau)."""
    x = _design(tau, omega)
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    resid = y - x @ coef
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    ss_res = float(np.sum(resid**2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else (1.0 if ss_res == 0 else 0.0)
    return coef, ss_res, r2


def _window(func: str, t: np.ndarray, f: float, n_cycles: int) -> np.ndarray:
    period = 1.0 / f
    dt_med = float(np.median(np.diff(t)))
    if dt_med * f > 1.0 / _MIN_SAMPLES_PER_CYCLE:
        raise InputError(
            f"{func}(): record must be sampled at >= {_MIN_SAMPLES_PER_CYCLE} samples per "
            f"cycle, got {1.0 / (dt_med * f):.1f} at {f:g} Hz"
        )
    t_start = t[-1] - n_cycles * period
    available = (t[-1] - t[0]) * f
    if t_start < t[0] - 0.5 * dt_med:
        raise InputError(
            f"{func}(): n_cycles must be <= the complete cycles in the record "
            f"({int(math.floor(available + 1e-9))} at {f:g} Hz), got {n_cycles}"
        )
    return t >= t_start - 0.5 * dt_med


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def cyclic_amplitudes(
    record: LabRecord,
    frequency_hz: float | None = None,
    *,
    n_cycles: int = 5,
    method: str = "fit",
) -> CyclicAmplitudes:
    """Steady-state load and deformation amplitudes of a cyclic (IDT E*) test.

    The analysis window is the last ``n_cycles`` complete cycles at ``frequency_hz``;
    without a frequency it is estimated from the load (FFT peak, then refined by a
    bounded scalar minimisation of the sinusoid-fit residual with scipy). Each channel
    is fitted by least squares with ``c0 + c1 t + A cos(wt) + B sin(wt)`` (mean, linear
    drift, sinusoid). ``method="fit"`` takes the amplitude sqrt(A^2 + B^2) of that fit;
    ``method="peak"`` removes the fitted drift and averages half the peak-to-peak of
    each cycle. Phase lags always come from the fit.
    """
    func = "cyclic_amplitudes"
    rec = as_record(func, record)
    if method not in CYCLIC_METHODS:
        raise InputError(f"{func}(): method must be one of {CYCLIC_METHODS}, got {method!r}")
    if isinstance(n_cycles, bool) or not isinstance(n_cycles, (int, np.integer)) or n_cycles < 1:
        raise InputError(f"{func}(): n_cycles must be a positive integer, got {n_cycles!r}")
    n_cycles = int(n_cycles)
    t, load = rec.time_s, rec.load_n
    if frequency_hz is None:
        f = estimate_frequency(t, load)
        source = "estimated"
        f = _refine_frequency(func, t, load, f, n_cycles)
    else:
        f = positive_scalar(func, "frequency_hz", frequency_hz)
        source = "given"
    mask = _window(func, t, f, n_cycles)
    tw = t[mask]
    t0 = t[-1] - n_cycles / f
    tau = tw - t0
    omega = 2 * math.pi * f

    def analyse(y: np.ndarray):
        coef, _, r2 = _fit_channel(tau, y, omega)
        amp_fit = float(math.hypot(coef[2], coef[3]))
        phase = float(math.atan2(coef[3], coef[2]))
        if method == "fit":
            amp = amp_fit
        else:
            detr = y - coef[0] - coef[1] * tau
            cyc = np.minimum(np.floor(tau * f), n_cycles - 1)
            halves = [
                0.5 * float(np.ptp(detr[cyc == k])) for k in range(n_cycles) if np.any(cyc == k)
            ]
            amp = float(np.mean(halves))
        return amp, phase, float(coef[0]), float(coef[1]), r2

    p_amp, p_phase, p_mean, _, p_r2 = analyse(load[mask])
    if p_amp == 0:
        raise InputError(f"{func}(): load must oscillate at {f:g} Hz, got a zero amplitude")
    out: dict[str, Any] = {}
    for name in ("dv", "dh"):
        y = getattr(rec, f"{name}_m")
        if y is None:
            continue
        amp, phase, _, drift, r2 = analyse(y[mask])
        lag = _wrap(phase - p_phase)
        inverted = abs(lag) > math.pi / 2
        if inverted:
            lag = _wrap(lag - math.pi)
        if lag == -math.pi / 2:
            lag = math.pi / 2
        out.update(
            {
                f"{name}_amplitude_m": amp,
                f"{name}_phase_lag_deg": math.degrees(lag),
                f"{name}_inverted": bool(inverted),
                f"{name}_drift_m_per_s": drift,
                f"{name}_r2": r2,
            }
        )
    return CyclicAmplitudes(
        method=method,
        frequency_hz=f,
        frequency_source=source,
        n_cycles=n_cycles,
        t_start_s=float(tw[0]),
        t_end_s=float(tw[-1]),
        n_samples=int(tw.size),
        load_amplitude_n=p_amp,
        load_mean_n=p_mean,
        load_r2=p_r2,
        **out,
    )


def _refine_frequency(func: str, t: np.ndarray, y: np.ndarray, f0: float, n_cycles: int) -> float:
    """Refine f0 by minimising the residual of the sinusoid fit over the last cycles."""
    from scipy.optimize import minimize_scalar

    duration = t[-1] - t[0]
    f = f0
    for _ in range(2):
        mask = _window(func, t, f, n_cycles)
        tw = t[mask]
        yw = y[mask]
        t_ref = tw[0]
        span = max(1.0 / duration, 0.02 * f)
        lo, hi = max(f - span, 0.5 * f), f + span

        def resid(freq: float) -> float:
            return _fit_channel(tw - t_ref, yw, 2 * math.pi * freq)[1]

        res = minimize_scalar(resid, bounds=(lo, hi), method="bounded", options={"xatol": f * 1e-7})
        f = float(res.x)
    return f


