"""Closed-loop co-simulation of the geared-drivetrain FMU with NREL's ROSCO controller.

Entry point: ``python -m drivetrain_cosim rosco ...``; library:
:func:`run_closed_loop` with a :class:`RigidPlant` or :class:`FmuPlant`.
"""

from .events import FrictionBrake, ShutdownSettings, TransientEvent, parse_event
from .plants import FmuPlant, Plant, RigidPlant
from .rosco_loop import format_summary, run_closed_loop, write_csv
from .rotor import BladeElementRotor, RotorModel, steady_operating_point
from .wind import ConstantWind, KaimalWind, SampledWind, StepWind, kaimal_series, parse_wind

__version__ = "0.1.0"

__all__ = [
    "BladeElementRotor", "ConstantWind", "FmuPlant", "FrictionBrake", "KaimalWind", "Plant", "RigidPlant",
    "RotorModel", "SampledWind", "ShutdownSettings", "StepWind", "TransientEvent", "format_summary",
    "kaimal_series", "parse_event", "parse_wind", "run_closed_loop", "steady_operating_point", "write_csv",
]
