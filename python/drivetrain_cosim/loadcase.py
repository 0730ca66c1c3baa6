"""One design load case: (wind speed, turbulence, seed, duration, FMU, options) -> a time series.

A case is a frozen dataclass, so it hashes and compares by value; its
``case_id`` is a digest of every field, so a results file names exactly
the case that made it. The transient-event fields (``event``,
``event_time``, ``brake_delay``) enter the digest only when the case has
an event: a normal-production case (``event = 'none'``, both others None)
keeps the digest it had before those fields existed, so earlier sweeps
resume and post-process unchanged. The wind is the seed's Kaimal record
(:func:`~drivetrain_cosim.wind.kaimal_series`, IEC 61400-1 class B by
default), generated over max(600 s, duration): a case is reproducible bit
for bit from its fields, and a short case is the start of an IEC 10-minute
realisation.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import shutil
import tempfile
import time

import numpy as np

from .events import EVENT_KINDS, TransientEvent, check_event
from .wind import IEC_I_REF, KaimalWind, ConstantWind

#: The event fields and their defaults (a case without an event).
_EVENT_DEFAULTS = {"event": "none", "event_time": None, "brake_delay": None}


def _optional_float(name, v):
    """None for an absent value (None, '' or 'none' in a table), else a float."""
    if v is None or (isinstance(v, str) and v.strip().lower() in ("", "none")):
        return None
    try:
        return float(v)
    except (TypeError, ValueError):
        raise ValueError(f"load case {name} = {v!r}: not a number") from None


@dataclasses.dataclass(frozen=True)
class LoadCase:
    """One closed-loop run. Speeds in m/s, times in s."""

    wind_speed: float
    seed: int
    duration: float = 600.0
    #: IEC reference turbulence intensity I_ref (class B: 0.14); 0 gives a
    #: steady (laminar) wind, for power-curve checks.
    i_ref: float = IEC_I_REF["B"]
    #: Communication and ROSCO step.
    dt: float = 0.01
    #: Start of the analysed window (the start-up transient is left out).
    transient: float = 0.0
    #: The torque-drive FMU (path as given; part of the identity).
    fmu: str = ""
    #: FMU parameters (name -> value), e.g. {"reduced_modes": 40}; a tuple
    #: of pairs so the case stays hashable.
    fmu_parameters: tuple = ()
    #: Transient event (SPEC §13.6): 'none', 'grid_loss' (IEC DLC 2.3) or
    #: 'estop' (DLC 5.1); see :mod:`drivetrain_cosim.events`.
    event: str = "none"
    #: Event time [s], 0 < event_time < duration (None without an event).
    event_time: float | None = None
    #: Delay [s] from the event to the start of the HSS brake's deployment;
    #: None: estop brakes at the event, a grid loss never brakes.
    brake_delay: float | None = None

    def __post_init__(self):
        # One type per field, so equal cases have one digest (8 and 8.0 alike)
        # and a case rebuilt from its dict is the same case.
        for name, kind in (("wind_speed", float), ("seed", int), ("duration", float), ("i_ref", float),
                           ("dt", float), ("transient", float), ("fmu", str)):
            object.__setattr__(self, name, kind(getattr(self, name)))
        object.__setattr__(self, "fmu_parameters", tuple(sorted(dict(self.fmu_parameters).items())))
        for name in ("wind_speed", "duration", "dt", "transient", "i_ref"):
            v = getattr(self, name)
            if not np.isfinite(v):
                raise ValueError(f"load case {name} = {v!r}: must be finite")
        if self.wind_speed <= 0.0:
            raise ValueError(f"load case wind_speed = {self.wind_speed!r} m/s: must be > 0")
        if self.duration <= 0.0 or self.dt <= 0.0 or self.dt > self.duration:
            raise ValueError(f"load case duration = {self.duration!r} s, dt = {self.dt!r} s: need 0 < dt <= duration")
        if not 0.0 <= self.transient < self.duration:
            raise ValueError(f"load case transient = {self.transient!r} s: need 0 <= transient < duration {self.duration!r} s")
        if self.i_ref < 0.0:
            raise ValueError(f"load case i_ref = {self.i_ref!r}: must be >= 0")
        if not isinstance(self.event, str):
            raise ValueError(f"load case event = {self.event!r}: unknown event; events are {list(EVENT_KINDS)}")
        object.__setattr__(self, "event", self.event.strip())
        for name in ("event_time", "brake_delay"):
            object.__setattr__(self, name, _optional_float(name, getattr(self, name)))
        check_event(self.event, self.event_time, self.brake_delay, duration=self.duration, prefix="load case ")

    def transient_event(self) -> TransientEvent | None:
        """The case's event for :func:`~drivetrain_cosim.run_closed_loop`, or None."""
        return None if self.event == "none" else TransientEvent(self.event, self.event_time, self.brake_delay)

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["fmu_parameters"] = dict(self.fmu_parameters)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "LoadCase":
        d = dict(d)
        params = d.pop("fmu_parameters", {}) or {}
        if isinstance(params, str):
            params = json.loads(params) if params.strip() else {}
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"load case: unknown field(s) {unknown}; fields are {sorted(known)}")
        types = {"wind_speed": float, "seed": int, "duration": float, "i_ref": float, "dt": float,
                 "transient": float, "fmu": str, "event": str,
                 "event_time": lambda v: _optional_float("event_time", v),
                 "brake_delay": lambda v: _optional_float("brake_delay", v)}
        kw = {}
        for k, v in d.items():
            try:
                kw[k] = types[k](v)
            except (TypeError, ValueError) as err:
                raise ValueError(f"load case {k} = {v!r}: {err}") from None
        return cls(**kw, fmu_parameters=tuple(sorted(params.items())))

    @property
    def case_id(self) -> str:
        """``v<speed>_s<seed>_<digest>`` (``..._<event>_<digest>`` with an
        event): readable, and unique per field set. Event fields at their
        defaults are left out of the digest (module docs)."""
        d = self.as_dict()
        if all(d[k] == v for k, v in _EVENT_DEFAULTS.items()):
            for k in _EVENT_DEFAULTS:
                del d[k]
        digest = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]
        tag = "" if self.event == "none" else f"_{self.event}{self.event_time:g}"
        return f"v{self.wind_speed:05.2f}_s{self.seed}{tag}_{digest}"

    def wind(self):
        if self.i_ref == 0.0:
            return ConstantWind(self.wind_speed)
        return KaimalWind(self.wind_speed, self.seed, duration=max(600.0, self.duration + self.dt), dt=self.dt,
                          i_ref=self.i_ref)


def run_case(case: LoadCase, workdir: str | None = None):
    """Runs ``case`` (ROSCO closed loop on the case's FMU, every bearing
    reported) and returns ``(columns, summary)``: a dict of equal-length
    arrays (``time_s``, speeds, torques, pitch, power, ``mesh_n<i>_n<j>_force_n``
    and ``bearing_n<k>_radial_n``, …, SI units in the names) and the
    loop's summary over t >= ``case.transient`` plus ``wall_s``."""
    # Imported here: a worker that only post-processes needs no FMU stack.
    from .plants import FmuPlant
    from .rosco_loop import run_closed_loop

    if not case.fmu:
        raise ValueError("load case fmu: no FMU given")
    own = workdir is None
    wd = tempfile.mkdtemp(prefix="drivetrain_case_") if own else workdir
    try:
        plant = FmuPlant(case.fmu, parameters=dict(case.fmu_parameters), all_bearings=True,
                         instance_name=case.case_id)
        t0 = time.perf_counter()
        ts, summary = run_closed_loop(plant, case.wind(), t_end=case.duration, dt=case.dt, workdir=wd,
                                      settle_from=case.transient, initial_wind=case.wind_speed,
                                      event=case.transient_event())
        summary["wall_s"] = time.perf_counter() - t0
        return ts, summary
    finally:
        if own:
            shutil.rmtree(wd, ignore_errors=True)


#: Column names this package writes (plants.py): an external mesh's force
#: ``mesh_n<i>_n<j>_force_n`` (or ``mesh_force_n``), a planet mesh's
#: ``[stage<s>_]planet_n<p>_<sun|ring>_mesh_force_n``, a bearing's radial
#: force ``[main_]bearing_n<k>_radial_n`` and a planet bearing's (pin)
#: force magnitude ``[stage<s>_]planet_n<p>_bearing_n``.
_MESH_FORCE = re.compile(r"^(mesh(_n\d+_n\d+)?|(stage\d+_)?planet_n\d+_(sun|ring)_mesh)_force_n$")
_BEARING_FORCE = re.compile(r"^((main_)?bearing_n\d+_radial_n|(stage\d+_)?planet_n\d+_bearing_n)$")


def is_mesh_force_column(col: str) -> bool:
    """A mesh's force at the communication points (external or planet mesh)."""
    return bool(_MESH_FORCE.match(col))


def is_bearing_force_column(col: str) -> bool:
    """A bearing's radial force, or a planet bearing's force magnitude."""
    return bool(_BEARING_FORCE.match(col))


def _column_order(col: str):
    # main bearings first, planets (the examples' first stage) before the
    # parallel stages, then by the numbers in the name (n2 before n10)
    return (not col.startswith("main_"), "planet_n" not in col,
            [int(x) if x.isdigit() else x for x in re.split(r"(\d+)", col)])


def bearing_columns(columns) -> list[str]:
    """The force columns of every bearing (radial) and planet bearing (pin
    force magnitude), main bearings first."""
    return sorted((c for c in columns if is_bearing_force_column(c)), key=_column_order)


def mesh_columns(columns) -> list[str]:
    """The mesh-force columns (force at the communication points) of every
    external and planet mesh."""
    return sorted((c for c in columns if is_mesh_force_column(c)), key=_column_order)


def tmp_path_next_to(path: str) -> str:
    """A temporary name in the folder of ``path`` (same file system, so
    ``os.replace`` onto ``path`` is atomic)."""
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".part-", suffix=".parquet", dir=d)
    os.close(fd)
    return tmp
