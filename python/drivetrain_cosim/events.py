"""Transient events of the closed loop (SPEC §13.6): grid loss (IEC 61400-1
DLC 2.3) and emergency stop (DLC 5.1), the shutdown pitch manoeuvre and the
high-speed-shaft (HSS) friction brake.

Numbers (NREL 5-MW reference turbine, Jonkman et al. 2009, NREL/TP-500-38060,
and its ServoDyn input ``NRELOffshrBsline5MW_Onshore_ServoDyn.dat``):
shutdown pitch rate 8 deg/s to 90 deg (feather); HSS brake torque
``HSSBrTqF`` = 28,116.2 N.m, reached after a linear ramp of ``HSSBrDT`` =
0.6 s.

Event at t_e (both kinds): from the first communication point t_k >= t_e the
generator's electrical torque is 0 and the pitch follows
``beta(t) = min(90 deg, beta_e + 8 deg/s (t - t_e))`` from the pitch
``beta_e`` in force at t_e; ROSCO's torque and pitch commands are then
ignored (ROSCO is still called every step with the measured speeds, the pitch
in force and the electrical torque, so its states stay defined).

Brake: emergency stop, brake deployment starts at ``t_b = t_e +
brake_delay`` (``brake_delay`` None means 0); grid loss, at ``t_e +
brake_delay`` if the case gives a delay, and never if ``brake_delay`` is None
(the turbine then stops by pitch alone). Capacity
``T_b(t) = T_max clip((t - t_b)/0.6 s, 0, 1)``.

Friction (Karnopp stick-slip, applied at each communication point t_k and
held over the step like every other input): with the generator speed
omega (positive in normal rotation), the torque driving the generator node
T_d (the FMU's ``generator_shaft_torque``; for the rigid plant the rotor
torque over the ratio) and the inertia J of the generator node (the FMU
model's generator inertia; the whole train referred to the HSS for the rigid
plant):

* slip, ``T = T_b sign(omega)``, while |omega| > ``stick_speed`` and the
  speed predicted under that torque, ``omega + dt (T_d - T)/J``, keeps the
  sign of omega;
* stick otherwise: ``T = clip(T_d + J omega/dt, -T_b, T_b)``: the torque that
  balances the drive torque and brings the remaining speed to zero over the
  step, limited by the brake's capacity. A stuck generator stays stuck while
  |T_d| <= T_b; a larger drive torque slips it in its own direction. The
  brake torque therefore always opposes the generator's motion (or its
  tendency to move) and never drives it backwards.

Held explicitly over a step, the hold cannot follow a drive torque that
changes within the step: the generator keeps a speed of about
dt (change of T_d in the step)/J, i.e. dt dT/(2J) while the train rings
smoothly against the held generator and dt dT/J after a sudden change
(an FMU with linear meshes switches their loaded flank when the rotor
torque changes sign, one with backlash has its teeth re-contact: jumps of a
few kN m in the shaft torque). A linear extrapolation of T_d over the step
roughly halves the first and doubles the second (measured on the planetary
5 MW example), so it is not used.

This is the discrete-time rule of ElastoDyn's ``FixHSSBrTq`` (the brake
torque that would reverse the HSS within a step is replaced by the one that
stops it) with a Karnopp stick band, evaluated at the co-simulation level
with the generator node's own inertia: that inertia, not the whole train's,
is what the brake acts on at the step's time scale in a flexible train (the
high-speed shaft winds against it at ~16 Hz in the 5 MW examples).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: Event kinds of a load case / closed loop.
EVENT_KINDS = ("none", "grid_loss", "estop")


@dataclasses.dataclass(frozen=True)
class ShutdownSettings:
    """The NREL 5-MW shutdown numbers (SI except the pitch in degrees)."""

    #: Shutdown pitch rate [deg/s] (Jonkman et al. 2009: 8 deg/s).
    pitch_rate_deg_s: float = 8.0
    #: Feathered pitch [deg].
    feather_pitch_deg: float = 90.0
    #: Fully deployed HSS brake torque [N.m] (ServoDyn HSSBrTqF).
    brake_torque_n_m: float = 28_116.2
    #: Time from brake initiation to full torque [s] (ServoDyn HSSBrDT, linear ramp).
    brake_ramp_s: float = 0.6
    #: Generator speed [rad/s] below which the brake sticks (Karnopp band).
    stick_speed_rad_s: float = 1.0e-3

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"shutdown {f.name} = {v!r}: must be finite and > 0")


@dataclasses.dataclass(frozen=True)
class TransientEvent:
    """A grid loss or emergency stop at ``time`` [s]; ``brake_delay`` [s]
    after it the HSS brake starts to deploy (None: estop at once, grid loss
    never)."""

    kind: str
    time: float
    brake_delay: float | None = None

    def __post_init__(self):
        if self.kind == "none":
            raise ValueError("event = 'none': a TransientEvent is a grid_loss or an estop (use None for no event)")
        check_event(self.kind, self.time, self.brake_delay, duration=None)

    @property
    def brake_start(self) -> float | None:
        """Time [s] at which the brake starts to deploy, None if never."""
        if self.kind == "estop":
            return self.time + (self.brake_delay or 0.0)
        return None if self.brake_delay is None else self.time + self.brake_delay

    def describe(self) -> str:
        name = {"grid_loss": "grid loss", "estop": "emergency stop"}[self.kind]
        b = self.brake_start
        brake = "no brake" if b is None else f"brake from {b:g} s"
        return f"{name} at {self.time:g} s ({brake})"


def check_event(kind, event_time, brake_delay, duration: float | None, prefix: str = "") -> None:
    """Refuses, naming the field (``prefix`` + its name) and value: an
    unknown ``kind``; for a real event a missing or non-finite
    ``event_time``, or one outside the case (need 0 < event_time <
    ``duration`` [s]); a ``brake_delay`` < 0 or non-finite; event fields
    given with kind ``none``."""
    if kind not in EVENT_KINDS:
        raise ValueError(f"{prefix}event = {kind!r}: unknown event; events are {list(EVENT_KINDS)}")
    if kind == "none":
        for name, v in (("event_time", event_time), ("brake_delay", brake_delay)):
            if v is not None:
                raise ValueError(f"{prefix}{name} = {v!r} s given without an event ({prefix}event = 'none')")
        return
    if event_time is None or not isinstance(event_time, (int, float)) or not math.isfinite(event_time):
        raise ValueError(f"{prefix}event_time = {event_time!r} s: event {kind!r} needs a finite event time")
    if event_time <= 0.0 or (duration is not None and event_time >= duration):
        inside = f"0 < event_time < duration {duration!r} s" if duration is not None else "event_time > 0"
        raise ValueError(f"{prefix}event_time = {event_time!r} s: outside the case (need {inside})")
    if brake_delay is not None and (not isinstance(brake_delay, (int, float)) or not math.isfinite(brake_delay)
                                    or brake_delay < 0.0):
        raise ValueError(f"{prefix}brake_delay = {brake_delay!r} s: must be finite and >= 0")


def parse_event(spec: str, brake_delay: float | None = None) -> TransientEvent | None:
    """``estop@30`` / ``grid_loss@30`` [s] (``none`` gives None)."""
    if spec is None or spec.strip() == "none":
        if brake_delay is not None:
            raise ValueError(f"--brake-delay {brake_delay!r} s given without --event")
        return None
    kind, sep, at = spec.partition("@")
    kind = kind.strip().replace("-", "_")
    if kind not in EVENT_KINDS[1:] or not sep:
        raise ValueError(f"--event {spec!r}: expected estop@T or grid_loss@T (T the event time in s)")
    try:
        t = float(at)
    except ValueError:
        raise ValueError(f"--event {spec!r}: event time {at!r} is not a number of seconds") from None
    return TransientEvent(kind, t, brake_delay)


def brake_capacity(t, brake_start: float | None, settings: ShutdownSettings = ShutdownSettings()):
    """Brake torque capacity T_b(t) [N.m]: 0 before ``brake_start``, then a
    linear ramp to the full torque over ``brake_ramp_s``."""
    if brake_start is None:
        return np.zeros_like(np.asarray(t, dtype=float)) if np.ndim(t) else 0.0
    x = np.clip((np.asarray(t, dtype=float) - brake_start) / settings.brake_ramp_s, 0.0, 1.0)
    out = settings.brake_torque_n_m * x
    return out if np.ndim(t) else float(out)


def shutdown_pitch_deg(t, event_time: float, pitch_at_event_deg: float,
                       settings: ShutdownSettings = ShutdownSettings()):
    """Pitch [deg] of the shutdown manoeuvre at t >= ``event_time``: from
    the pitch in force at the event towards feather at the shutdown rate
    (a pitch already beyond feather is held)."""
    target = settings.feather_pitch_deg
    p = pitch_at_event_deg + settings.pitch_rate_deg_s * (np.asarray(t, dtype=float) - event_time)
    out = np.minimum(p, max(target, pitch_at_event_deg))
    return out if np.ndim(t) else float(out)


class FrictionBrake:
    """The HSS brake's Karnopp stick-slip rule (module docs)."""

    def __init__(self, settings: ShutdownSettings = ShutdownSettings()):
        self.settings = settings

    def torque(self, capacity: float, omega: float, drive_torque: float, inertia: float, dt: float):
        """(brake torque [N.m], positive opposing normal rotation, and True
        if the brake sticks) over the next step of length ``dt`` [s]."""
        if capacity <= 0.0:
            return 0.0, False
        if abs(omega) > self.settings.stick_speed_rad_s:
            slip = math.copysign(capacity, omega)
            predicted = omega + dt * (drive_torque - slip) / inertia
            if predicted * omega > 0.0:
                return slip, False
        hold = drive_torque + inertia * omega / dt
        # |hold| > capacity: the drive overpowers the brake, which slips
        # opposing the drive's direction.
        return float(min(max(hold, -capacity), capacity)), abs(hold) <= capacity
