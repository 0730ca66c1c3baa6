"""Hub-height longitudinal wind for the closed loop (all speeds in m/s, times in s).

A wind is any callable ``v(t) -> float``.  Three kinds are provided:

* :class:`ConstantWind` and :class:`StepWind` for controller checks;
* :func:`kaimal_series` / :class:`SampledWind`: turbulent longitudinal wind
  from the IEC 61400-1 (ed. 3) Kaimal spectrum, made by an inverse real FFT
  with random phases.  It is a plain library function so that load-case
  sweeps can call it directly with (mean, seed, ...).

Discretisation of the Kaimal spectrum (why it is done this way)
----------------------------------------------------------------
The record has period T = N*dt and resolves frequencies f_k = k/T,
k = 1..K, K = (N-1)//2 (the Nyquist bin of an even N is left empty: a real
Nyquist term cannot carry a random phase).  Each bin gets the exact
integral of the one-sided PSD over its cell, using the closed-form Kaimal
CDF; the first cell starts at 0 Hz and the last one extends to infinity.
So the variance of the whole record is sigma^2 and its mean is the
requested mean, exactly by Parseval (amplitudes are deterministic, only
phases are random) -- IEC defines sigma_1 as the 10-minute standard
deviation, which is what a 600 s record then carries.  The energy below
1.5/T ends up in the period-T harmonic; use T >= 600 s (the default) so that
this is the IEC 10-minute content and cut shorter simulations out of it.

Bit-for-bit reproducibility: the phases are, by definition,
``numpy.random.default_rng(seed).uniform(0, 2*pi, K)`` and the series is
``numpy.fft.irfft`` of the resulting spectrum, so (mean, seed, duration, dt,
i_ref, hub_height, sigma) fully determine the array.
"""

from __future__ import annotations

import math
import numpy as np

#: IEC 61400-1 ed. 3, normal turbulence model: sigma_1 = I_ref (0.75 V_hub + b)
IEC_NTM_B_M_S = 5.6
#: IEC 61400-1 ed. 3 reference turbulence intensities per turbulence category
IEC_I_REF = {"A": 0.16, "B": 0.14, "C": 0.12}


def iec_sigma1(mean_speed: float, i_ref: float = IEC_I_REF["B"]) -> float:
    """Longitudinal turbulence standard deviation [m/s] of the IEC normal
    turbulence model (NTM, 90 % quantile): sigma_1 = I_ref (0.75 V_hub + 5.6)."""
    return i_ref * (0.75 * mean_speed + IEC_NTM_B_M_S)


def iec_length_scale(hub_height: float = 90.0) -> float:
    """Kaimal integral scale L_1 = 8.1 Lambda_1 [m] of the longitudinal
    component, with the IEC turbulence scale parameter Lambda_1 = 0.7 z_hub
    for z_hub <= 60 m, else 42 m."""
    lambda1 = 0.7 * hub_height if hub_height <= 60.0 else 42.0
    return 8.1 * lambda1


def kaimal_psd(f, mean_speed: float, sigma: float, length_scale: float):
    """One-sided Kaimal PSD of the longitudinal component [(m/s)^2/Hz]
    (IEC 61400-1 ed. 3, Annex B): 4 sigma^2 (L/V) / (1 + 6 f L/V)^(5/3)."""
    tau = length_scale / mean_speed
    return 4.0 * sigma**2 * tau / (1.0 + 6.0 * np.asarray(f, dtype=float) * tau) ** (5.0 / 3.0)


def kaimal_cdf(f, mean_speed: float, sigma: float, length_scale: float):
    """Variance [(m/s)^2] of the Kaimal PSD between 0 and f (closed form of
    the integral of :func:`kaimal_psd`); tends to sigma^2 as f -> inf."""
    tau = length_scale / mean_speed
    return sigma**2 * (1.0 - (1.0 + 6.0 * np.asarray(f, dtype=float) * tau) ** (-2.0 / 3.0))


def kaimal_series(mean_speed: float, seed: int, duration: float = 600.0, dt: float = 0.01,
                  i_ref: float = IEC_I_REF["B"], hub_height: float = 90.0,
                  sigma: float | None = None):
    """Turbulent longitudinal hub-height wind by inverse FFT of the Kaimal spectrum.

    Returns ``(t, u)``: ``t = arange(N) * dt`` [s] and ``u`` [m/s], N =
    round(duration/dt).  The record is periodic with period N*dt; its mean
    is ``mean_speed`` and its standard deviation is ``sigma`` (default
    :func:`iec_sigma1` of ``mean_speed`` and ``i_ref``) up to rounding, see
    the module docstring.  Length scale from :func:`iec_length_scale`.
    """
    if mean_speed <= 0.0:
        raise ValueError(f"mean_speed must be > 0 m/s, got {mean_speed}")
    if dt <= 0.0 or duration <= 0.0:
        raise ValueError(f"duration and dt must be > 0 s, got {duration}, {dt}")
    n = int(round(duration / dt))
    if n < 3:
        raise ValueError(f"duration/dt = {duration}/{dt} gives {n} samples; need >= 3")
    sig = iec_sigma1(mean_speed, i_ref) if sigma is None else float(sigma)
    length = iec_length_scale(hub_height)
    period = n * dt
    k_max = (n - 1) // 2  # last bin with a free phase (Nyquist excluded)
    k = np.arange(1, k_max + 1)
    # cell edges: [0, 1.5/T), [(k-1/2)/T, (k+1/2)/T), ..., [(K-1/2)/T, inf)
    edges = np.concatenate(([0.0], (k[:-1] + 0.5) / period, [np.inf]))
    energy = np.diff(kaimal_cdf(edges, mean_speed, sig, length))  # variance per bin [(m/s)^2]
    phases = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, k_max)
    spectrum = np.zeros(n // 2 + 1, dtype=complex)
    spectrum[0] = n * mean_speed
    # irfft scales by 1/N and pairs each bin with its conjugate: amplitude 2|X|/N = sqrt(2 E)
    spectrum[1:k_max + 1] = n * np.sqrt(energy / 2.0) * np.exp(1j * phases)
    u = np.fft.irfft(spectrum, n=n)
    return np.arange(n) * dt, u


class ConstantWind:
    """v(t) = speed [m/s]."""

    def __init__(self, speed: float):
        self.speed = float(speed)

    def __call__(self, t: float) -> float:
        return self.speed

    def describe(self) -> str:
        return f"constant {self.speed:g} m/s"


class StepWind:
    """v(t) = before [m/s] for t < t_step [s], after from t_step on."""

    def __init__(self, before: float, after: float, t_step: float):
        self.before, self.after, self.t_step = float(before), float(after), float(t_step)
        # times are built as k*dt; a relative 1e-12 keeps 1000*0.01 on the "after" side
        self._edge = self.t_step - 1e-12 * max(1.0, abs(self.t_step))

    def __call__(self, t: float) -> float:
        return self.after if t >= self._edge else self.before

    def describe(self) -> str:
        return f"step {self.before:g} -> {self.after:g} m/s at t = {self.t_step:g} s"


class SampledWind:
    """Wind given as samples u [m/s] at times t [s], linearly interpolated
    (exact at the samples).  ``periodic=True`` wraps t into the record
    period len(t)*dt (a :func:`kaimal_series` record is periodic)."""

    def __init__(self, t, u, periodic: bool = False, label: str = "sampled"):
        self.t = np.asarray(t, dtype=float)
        self.u = np.asarray(u, dtype=float)
        if self.t.shape != self.u.shape or self.t.size < 2:
            raise ValueError("t and u must be 1-D arrays of the same length >= 2")
        self.periodic = periodic
        self.label = label
        if periodic:
            dt = self.t[1] - self.t[0]
            self.period = self.t[-1] - self.t[0] + dt
            # close the period so that interpolation between the last and first sample works
            self._t = np.append(self.t, self.t[0] + self.period)
            self._u = np.append(self.u, self.u[0])
        else:
            self._t, self._u = self.t, self.u

    def __call__(self, t: float) -> float:
        if self.periodic:
            t = self.t[0] + math.fmod(t - self.t[0], self.period)
        elif t < self._t[0] - 1e-9 or t > self._t[-1] + 1e-9:
            raise ValueError(f"t = {t} s outside the wind record [{self._t[0]}, {self._t[-1]}] s")
        return float(np.interp(t, self._t, self._u))

    def describe(self) -> str:
        return self.label


class KaimalWind(SampledWind):
    """A :func:`kaimal_series` record as a wind callable (periodic)."""

    def __init__(self, mean_speed: float, seed: int, duration: float = 600.0, dt: float = 0.01,
                 i_ref: float = IEC_I_REF["B"], hub_height: float = 90.0,
                 sigma: float | None = None):
        t, u = kaimal_series(mean_speed, seed, duration, dt, i_ref, hub_height, sigma)
        self.mean_speed, self.seed, self.i_ref, self.hub_height = mean_speed, seed, i_ref, hub_height
        self.sigma = iec_sigma1(mean_speed, i_ref) if sigma is None else float(sigma)
        super().__init__(t, u, periodic=True,
                         label=(f"Kaimal {mean_speed:g} m/s, seed {seed}, sigma {self.sigma:.3f} m/s "
                                f"(I_ref {i_ref:g}, z_hub {hub_height:g} m, record {len(t) * dt:g} s)"))


def parse_wind(spec: str, t_end: float, dt: float):
    """Wind from a CLI string: ``step:V0:V1:T``, ``kaimal:MEAN:SEED`` or ``const:V``.

    A Kaimal record is generated over max(600 s, t_end + dt) at the loop
    step dt, so a short run is the start of an IEC 10-minute realisation.
    """
    parts = spec.split(":")
    try:
        kind = parts[0].lower()
        if kind == "step" and len(parts) == 4:
            return StepWind(float(parts[1]), float(parts[2]), float(parts[3]))
        if kind == "kaimal" and len(parts) == 3:
            return KaimalWind(float(parts[1]), int(parts[2]), duration=max(600.0, t_end + dt), dt=dt)
        if kind == "const" and len(parts) == 2:
            return ConstantWind(float(parts[1]))
    except ValueError as err:
        raise ValueError(f"bad --wind {spec!r}: {err}") from None
    raise ValueError(f"bad --wind {spec!r}: expected step:V0:V1:T, kaimal:MEAN:SEED or const:V")
