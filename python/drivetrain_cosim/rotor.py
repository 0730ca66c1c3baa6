"""NREL-5MW rotor from ROSCO's rotor-performance table, and ROSCO's input files.

Aerodynamic torque on the low-speed shaft [N.m]:
    T_aero = 0.5 rho pi R^3 Cq(lambda, beta) v^2,   lambda = omega R / v
with the Cq surface of ``Cp_Ct_Cq.NREL5MW.txt`` (pitch axis in degrees in
the file; rosco's ``load_from_txt`` returns it in rad).
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RectBivariateSpline
from scipy.optimize import brentq

import rosco
from rosco.toolbox.utilities import load_from_txt, read_DISCON

#: NREL-5MW rotor radius [m] (= DISCON.IN WE_BladeRadius)
ROTOR_RADIUS_M = 63.0
#: air density [kg/m^3] (= DISCON.IN WE_RhoAir)
AIR_DENSITY_KG_M3 = 1.225


def rosco_nrel5mw_dir() -> str:
    """Folder of ROSCO's NREL-5MW test case shipped beside the installed
    ``rosco`` package (site-packages/Examples/Test_Cases/NREL-5MW)."""
    path = os.path.join(os.path.dirname(os.path.dirname(rosco.__file__)),
                        "Examples", "Test_Cases", "NREL-5MW")
    if not os.path.isfile(os.path.join(path, "DISCON.IN")):
        raise FileNotFoundError(f"ROSCO's NREL-5MW DISCON.IN not found in {path}")
    return path


def prepare_rosco_workdir(workdir: str, discon_src: str | None = None) -> str:
    """Copy DISCON.IN and the rotor-performance file it names into ``workdir``.

    DISCON.IN names the table relatively (ROSCO resolves it against the
    folder of DISCON.IN), so both travel together.  Returns the absolute path
    of the copied DISCON.IN.
    """
    src = discon_src or os.path.join(rosco_nrel5mw_dir(), "DISCON.IN")
    os.makedirs(workdir, exist_ok=True)
    dst = os.path.abspath(os.path.join(workdir, "DISCON.IN"))
    if os.path.abspath(src) != dst:
        shutil.copyfile(src, dst)
    perf = read_DISCON(src)["PerfFileName"]
    perf_src = perf if os.path.isabs(perf) else os.path.join(os.path.dirname(os.path.abspath(src)), perf)
    if not os.path.isabs(perf):
        perf_dst = os.path.join(workdir, perf)
        if os.path.abspath(perf_src) != os.path.abspath(perf_dst):
            os.makedirs(os.path.dirname(os.path.abspath(perf_dst)), exist_ok=True)
            shutil.copyfile(perf_src, perf_dst)
    return dst


def discon_perf_file(discon_path: str) -> str:
    """Absolute path of the rotor-performance file named in a DISCON.IN."""
    perf = read_DISCON(discon_path)["PerfFileName"]
    return perf if os.path.isabs(perf) else os.path.join(os.path.dirname(os.path.abspath(discon_path)), perf)


class RotorModel:
    """Quasi-steady rotor torque from a ROSCO Cp/Ct/Cq table.

    The Cq surface is interpolated with the same interpolant as rosco's
    ``turbine.RotorPerformance.interp_surface`` (a cubic
    ``RectBivariateSpline`` over pitch [rad] and TSR), built once here
    because rosco rebuilds it on every call.  Outside the table (TSR 2..14.5,
    pitch -5..30 deg for the NREL-5MW) the edge values are held rather than
    extrapolated.
    """

    def __init__(self, perf_file: str, radius: float = ROTOR_RADIUS_M, rho: float = AIR_DENSITY_KG_M3):
        self.perf_file = perf_file
        self.radius = float(radius)
        self.rho = float(rho)
        self.pitch_rad, self.tsr, self.cp_table, self.ct_table, self.cq_table = load_from_txt(perf_file)
        self._cq = RectBivariateSpline(self.pitch_rad, self.tsr, self.cq_table.T)
        self._pitch_lim = (float(self.pitch_rad[0]), float(self.pitch_rad[-1]))
        self._tsr_lim = (float(self.tsr[0]), float(self.tsr[-1]))
        self._k = 0.5 * self.rho * np.pi * self.radius**3  # T = k Cq v^2 [N.m per (m/s)^2]

    def cq(self, tsr: float, pitch_rad: float) -> float:
        """Torque coefficient at tip-speed ratio ``tsr`` and pitch [rad]."""
        p = min(max(pitch_rad, self._pitch_lim[0]), self._pitch_lim[1])
        lam = min(max(tsr, self._tsr_lim[0]), self._tsr_lim[1])
        return float(self._cq.ev(p, lam))

    def torque(self, rotor_speed: float, pitch_rad: float, wind: float) -> float:
        """Aerodynamic torque [N.m] at rotor speed [rad/s], pitch [rad], wind [m/s]."""
        if wind <= 0.0:
            return 0.0
        return self._k * self.cq(rotor_speed * self.radius / wind, pitch_rad) * wind * wind


@dataclass
class OperatingPoint:
    """Steady operating point of the rotor + ROSCO at one wind speed."""
    wind_m_s: float
    rotor_speed_rad_s: float
    generator_speed_rad_s: float
    pitch_rad: float
    aero_torque_n_m: float
    generator_torque_n_m: float
    region: str


def steady_operating_point(rotor: RotorModel, discon: dict, wind: float,
                           gearbox_ratio: float | None = None) -> OperatingPoint:
    """Steady state that ROSCO's NREL-5MW tuning aims at, in wind ``wind`` [m/s].

    Region 2: rotor at the optimal TSR (DISCON ``VS_TSRopt``), omega = TSR v/R,
    fine pitch, generator torque = T_aero / ratio (TSR tracking holds that
    balance).  If that speed exceeds rated (``PC_RefSpd``/ratio) the rotor is
    held at rated; if the power then exceeds rated (``VS_RtPwr``), region 3:
    constant-power torque P/(eff omega_g) and the pitch that balances it.
    """
    ratio = float(discon["WE_GearboxRatio"]) if gearbox_ratio is None else float(gearbox_ratio)
    eff = discon["VS_GenEff"] / 100.0
    rated_gen = float(discon["PC_RefSpd"])
    fine = float(discon["PC_FinePit"])
    min_rotor = float(discon["VS_MinOMSpd"]) / ratio
    omega = min(max(discon["VS_TSRopt"] * wind / rotor.radius, min_rotor), rated_gen / ratio)
    t_aero = rotor.torque(omega, fine, wind)
    region = "2" if omega < rated_gen / ratio else "2.5"
    if region == "2.5":
        rated_torque = discon["VS_RtPwr"] / (eff * rated_gen)
        if t_aero > ratio * rated_torque:
            region = "3"
            f = lambda beta: rotor.torque(omega, beta, wind) - ratio * rated_torque  # noqa: E731
            pitch = brentq(f, fine, rotor.pitch_rad[-1], xtol=1e-10)
            return OperatingPoint(wind, omega, omega * ratio, pitch, ratio * rated_torque, rated_torque, region)
    return OperatingPoint(wind, omega, omega * ratio, fine, t_aero, t_aero / ratio, region)


def load_discon(path: str) -> dict:
    """DISCON.IN as a dict (rosco's own reader)."""
    return read_DISCON(path)
