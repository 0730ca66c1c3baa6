"""NREL-5MW rotor from ROSCO's rotor-performance table, and ROSCO's input files.

Aerodynamic torque on the low-speed shaft [N.m]:
    T_aero = 0.5 rho pi R^3 Cq(lambda, beta) v^2,   lambda = omega R / v
with the Cq surface of ``Cp_Ct_Cq.NREL5MW.txt`` (pitch axis in degrees in
the file; rosco's ``load_from_txt`` returns it in rad) up to its last pitch
(30 deg), and beyond it, to feather (90 deg), a blade-element strip model of
the NREL 5-MW blade blended onto the table (:class:`BladeElementRotor`,
:meth:`RotorModel.cq`).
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


def _keyword_value(path: str, keyword: str) -> str:
    """The value of an OpenFAST input line ``VALUE  KEYWORD  - comment``."""
    with open(path) as fh:
        for line in fh:
            parts = line.split()
            if len(parts) >= 2 and parts[1] == keyword:
                return parts[0].strip('"')
    raise ValueError(f"{path}: no input line {keyword!r}")


def _numbers_after(lines, start: int, count: int, columns: int, path: str) -> np.ndarray:
    """``count`` rows of at least ``columns`` numbers from line ``start`` on,
    skipping blank and ``!`` comment lines."""
    rows, i = [], start
    while len(rows) < count and i < len(lines):
        text = lines[i].strip()
        i += 1
        if not text or text.startswith("!"):
            continue
        try:
            rows.append([float(x) for x in text.split()[:columns]])
        except ValueError:
            raise ValueError(f"{path}:{i}: expected {columns} numbers, got {text!r}") from None
    if len(rows) < count or any(len(r) < columns for r in rows):
        raise ValueError(f"{path}: expected {count} rows of {columns} numbers from line {start + 1}")
    return np.array(rows)


def read_airfoil_polar(path: str):
    """(alpha [deg], C_L, C_D) of the first table of an AeroDyn 15 airfoil file."""
    with open(path) as fh:
        lines = fh.read().splitlines()
    for i, line in enumerate(lines):
        parts = line.split()
        if len(parts) >= 2 and parts[1] == "NumAlf":
            table = _numbers_after(lines, i + 1, int(parts[0]), 3, path)
            alpha, cl, cd = table.T
            if np.any(np.diff(alpha) <= 0) or alpha[0] > -180.0 + 1e-9 or alpha[-1] < 180.0 - 1e-9:
                raise ValueError(f"{path}: the polar must cover -180..180 deg in ascending angle of attack")
            return alpha, cl, cd
    raise ValueError(f"{path}: no NumAlf line (not an AeroDyn 15 airfoil file)")


class BladeElementRotor:
    """Torque coefficient of a rotor from blade-element strips without induction.

    Each blade node at radius r (hub radius + span, AeroDyn 15 blade file)
    with chord c, aerodynamic twist theta_t and airfoil polar (C_L, C_D over
    -180..180 deg, linear in alpha as AeroDyn's default) sees the free wind
    v and the rotation omega r, with no axial or tangential induction:

        W^2 = v^2 + (omega r)^2,   phi = atan2(v, omega r),
        alpha = phi - theta_t - beta,
        dQ/dr = B 1/2 rho W^2 c (C_L sin phi - C_D cos phi) r,

    Q by the trapezoidal rule over the nodes, Cq = Q / (1/2 rho pi R^3 v^2).
    Cone and shaft tilt are left out (NREL 5-MW: 2.5 deg and 5 deg; cos
    2.5 deg = 0.999). Without induction the strips over-predict the torque
    of a loaded rotor (fine pitch: up to 3x the BEM table at high TSR), but
    a rotor pitched towards feather carries little load: at 30 deg the strip
    Cq is within 0.004 (lambda <= 5) to 13 % (lambda = 14.5) of the BEM table.

    :meth:`nrel5mw` builds it from the OpenFAST model of the NREL 5-MW that
    ROSCO ships beside its DISCON.IN (AeroDyn 15 blade of Jonkman et al.
    2009, Table 2-1, and its airfoils: DU and NACA 64 polars extended to
    +-180 deg with the Viterna method by Jonkman in AirfoilPrep).
    """

    def __init__(self, radius_m, chord_m, twist_deg, polars, blades: int = 3, tip_radius_m: float | None = None):
        self.r = np.asarray(radius_m, dtype=float)
        self.chord = np.asarray(chord_m, dtype=float)
        self.twist_deg = np.asarray(twist_deg, dtype=float)
        self.blades = int(blades)
        self.radius = float(tip_radius_m if tip_radius_m is not None else self.r[-1])
        if not (len(self.r) == len(self.chord) == len(self.twist_deg) == len(polars) >= 2):
            raise ValueError("blade-element rotor: radius, chord, twist and polars need one entry per node (>= 2)")
        if np.any(np.diff(self.r) < 0):
            raise ValueError("blade-element rotor: node radii must not decrease")
        # One angle grid for every node: the union of the polars' angles.
        # Each polar sampled there is the same piecewise-linear function,
        # so one searchsorted serves all nodes exactly.
        grid = np.unique(np.concatenate([np.asarray(p[0], dtype=float) for p in polars]))
        self._alpha = grid
        self._cl = np.array([np.interp(grid, a, cl) for a, cl, _ in polars])
        self._cd = np.array([np.interp(grid, a, cd) for a, _, cd in polars])
        self._rows = np.arange(len(self.r))
        # trapezoidal weights of the nodes
        w = np.zeros_like(self.r)
        dr = np.diff(self.r)
        w[:-1] += 0.5 * dr
        w[1:] += 0.5 * dr
        self._weights = w

    @classmethod
    def nrel5mw(cls, folder: str | None = None) -> "BladeElementRotor":
        """The NREL 5-MW blade from ROSCO's OpenFAST test case (``folder``:
        default Examples/Test_Cases/NREL-5MW beside the ``rosco`` package)."""
        folder = folder or rosco_nrel5mw_dir()
        fst = os.path.join(folder, "NREL-5MW.fst")
        ed = os.path.join(folder, _keyword_value(fst, "EDFile"))
        ad = os.path.join(folder, _keyword_value(fst, "AeroFile"))
        hub, tip = float(_keyword_value(ed, "HubRad")), float(_keyword_value(ed, "TipRad"))
        blades = int(_keyword_value(ed, "NumBl"))
        with open(ad) as fh:
            ad_lines = fh.read().splitlines()
        names = None
        for i, line in enumerate(ad_lines):
            parts = line.split()
            if len(parts) >= 2 and parts[1] == "NumAFfiles":
                n = int(parts[0])
                names = [ad_lines[i + 1 + k].split()[0].strip('"') for k in range(n)]
                break
        if not names:
            raise ValueError(f"{ad}: no NumAFfiles / AFNames list")
        blade_file = os.path.join(os.path.dirname(ad), _keyword_value(ad, "ADBlFile(1)"))
        with open(blade_file) as fh:
            bl_lines = fh.read().splitlines()
        for i, line in enumerate(bl_lines):
            parts = line.split()
            if len(parts) >= 2 and parts[1] == "NumBlNds":
                # two header lines (names, units) follow the count
                table = _numbers_after(bl_lines, i + 3, int(parts[0]), 7, blade_file)
                break
        else:
            raise ValueError(f"{blade_file}: no NumBlNds line")
        span, twist, chord, afid = table[:, 0], table[:, 4], table[:, 5], table[:, 6].astype(int)
        polars = {k: read_airfoil_polar(os.path.join(os.path.dirname(ad), names[k - 1])) for k in set(afid)}
        return cls(hub + span, chord, twist, [polars[k] for k in afid], blades=blades, tip_radius_m=tip)

    def _strips(self, tsr: float, pitch_rad: float):
        """Each node's local speed ratio u = omega r / v, inflow angle phi and
        (C_L, C_D) at tip-speed ratio ``tsr`` (any sign) and pitch [rad]."""
        # unit wind: the coefficients do not depend on v or rho without induction
        u = tsr * self.r / self.radius
        phi = np.arctan2(1.0, u)
        alpha = np.rad2deg(phi) - self.twist_deg - np.rad2deg(pitch_rad)
        alpha = (alpha + 180.0) % 360.0 - 180.0
        j = np.clip(np.searchsorted(self._alpha, alpha) - 1, 0, len(self._alpha) - 2)
        a0, a1 = self._alpha[j], self._alpha[j + 1]
        f = (alpha - a0) / (a1 - a0)
        cl = self._cl[self._rows, j] + f * (self._cl[self._rows, j + 1] - self._cl[self._rows, j])
        cd = self._cd[self._rows, j] + f * (self._cd[self._rows, j + 1] - self._cd[self._rows, j])
        return u, phi, cl, cd

    def cq(self, tsr: float, pitch_rad: float) -> float:
        """Torque coefficient at tip-speed ratio ``tsr`` (any sign) and pitch [rad]."""
        u, phi, cl, cd = self._strips(tsr, pitch_rad)
        ct = cl * np.sin(phi) - cd * np.cos(phi)
        dq = self.blades * (1.0 + u * u) * self.chord * ct * self.r  # / (1/2 rho v^2)
        return float(np.dot(self._weights, dq) / (np.pi * self.radius**3))

    def ct(self, tsr: float, pitch_rad: float) -> float:
        """Thrust coefficient at tip-speed ratio ``tsr`` and pitch [rad]: the same
        strips, dT/dr = B 1/2 rho W^2 c (C_L cos phi + C_D sin phi),
        Ct = T / (1/2 rho pi R^2 v^2)."""
        u, phi, cl, cd = self._strips(tsr, pitch_rad)
        cn = cl * np.cos(phi) + cd * np.sin(phi)
        dt = self.blades * (1.0 + u * u) * self.chord * cn
        return float(np.dot(self._weights, dt) / (np.pi * self.radius**2))


class RotorModel:
    """Quasi-steady rotor torque from a ROSCO Cp/Ct/Cq table, extended to feather.

    In the table (pitch -5..30 deg, TSR 2..14.5 for the NREL-5MW) the Cq
    surface is interpolated with the same interpolant as rosco's
    ``turbine.RotorPerformance.interp_surface`` (a cubic
    ``RectBivariateSpline`` over pitch [rad] and TSR), built once here
    because rosco rebuilds it on every call; outside its TSR range and below
    its first pitch the edge values are held.

    Above the table's last pitch beta_e (30 deg) up to feather and beyond,
    the strip model S of ``beyond_table`` (:class:`BladeElementRotor`;
    default the NREL 5-MW blade) takes over, blended continuously onto the
    table:

        Cq(lambda, beta) = S(lambda, beta) + w(beta) [Cq_table(lambda_c, beta_e) - S(lambda, beta_e)],
        w(beta) = max(0, (beta_f - beta) / (beta_f - beta_e)),   beta_f = 90 deg,

    lambda_c the TSR held inside the table as above. At beta_e this is the
    table's value (continuous for every TSR); the table's correction of
    the strips (their missing induction) fades out linearly to feather, where
    the strips alone hold. For TSR >= 1.5 the result falls monotonically
    with pitch from 30 to 90 deg and is negative (the rotor brakes) well
    before feather; for TSR < 1.5 (a rotor nearly stopped) the parked
    blades' post-stall lift makes it non-monotonic, as it is physically.
    ``beyond_table=None`` refuses pitches above the table instead.
    """

    def __init__(self, perf_file: str, radius: float = ROTOR_RADIUS_M, rho: float = AIR_DENSITY_KG_M3,
                 beyond_table: "BladeElementRotor | str | None" = "nrel5mw"):
        self.perf_file = perf_file
        self.radius = float(radius)
        self.rho = float(rho)
        self.pitch_rad, self.tsr, self.cp_table, self.ct_table, self.cq_table = load_from_txt(perf_file)
        self._cq = RectBivariateSpline(self.pitch_rad, self.tsr, self.cq_table.T)
        self._ct = RectBivariateSpline(self.pitch_rad, self.tsr, self.ct_table.T)
        self._pitch_lim = (float(self.pitch_rad[0]), float(self.pitch_rad[-1]))
        self._tsr_lim = (float(self.tsr[0]), float(self.tsr[-1]))
        self._k = 0.5 * self.rho * np.pi * self.radius**3  # T = k Cq v^2 [N.m per (m/s)^2]
        if isinstance(beyond_table, str):
            if beyond_table != "nrel5mw":
                raise ValueError(f"beyond_table = {beyond_table!r}: expected 'nrel5mw', a BladeElementRotor or None")
            beyond_table = BladeElementRotor.nrel5mw()
        if beyond_table is not None and abs(beyond_table.radius / self.radius - 1.0) > 1e-6:
            raise ValueError(f"beyond_table: strip-model rotor radius {beyond_table.radius:g} m differs from the "
                             f"table's rotor radius {self.radius:g} m")
        self.beyond_table = beyond_table
        #: Pitch [rad] at which the table's correction of the strips has faded out.
        self.feather_rad = float(np.deg2rad(90.0))

    def _table(self, spline, tsr: float, pitch_rad: float) -> float:
        p = min(max(pitch_rad, self._pitch_lim[0]), self._pitch_lim[1])
        lam = min(max(tsr, self._tsr_lim[0]), self._tsr_lim[1])
        return float(spline.ev(p, lam))

    def _extended(self, spline, strip, tsr: float, pitch_rad: float) -> float:
        """A table coefficient (``spline``) at (tsr, pitch), extended beyond the
        table's last pitch by the strips' (``strip``) as the class describes."""
        edge = self._pitch_lim[1]
        if pitch_rad <= edge:
            return self._table(spline, tsr, pitch_rad)
        if self.beyond_table is None:
            raise ValueError(f"pitch {np.rad2deg(pitch_rad):.6g} deg is beyond the rotor table "
                             f"{self.perf_file} (last pitch {np.rad2deg(edge):g} deg) and no model extends it")
        w = max(0.0, (self.feather_rad - pitch_rad) / (self.feather_rad - edge))
        correction = self._table(spline, tsr, edge) - strip(tsr, edge) if w > 0.0 else 0.0
        return strip(tsr, pitch_rad) + w * correction

    def cq(self, tsr: float, pitch_rad: float) -> float:
        """Torque coefficient at tip-speed ratio ``tsr`` and pitch [rad]."""
        return self._extended(self._cq, self.beyond_table.cq if self.beyond_table else None, tsr, pitch_rad)

    def ct(self, tsr: float, pitch_rad: float) -> float:
        """Thrust coefficient, interpolated and extended to feather as :meth:`cq`
        (the strips' thrust blended onto the table's at its last pitch)."""
        return self._extended(self._ct, self.beyond_table.ct if self.beyond_table else None, tsr, pitch_rad)

    def table_dict(self, tsr=None, pitch_rad=None) -> dict:
        """This rotor as the dense table the rotor FMU reads (``drivetrain fmu
        --rotor``; :func:`drivetrain::rotor::RotorTable` in the library): Cq
        and Ct of :meth:`cq` and :meth:`ct` (the table and its extension to
        feather) sampled on a grid the FMU interpolates bilinearly (its power
        coefficient is lambda Cq, the torque's). Default grid: tip-speed ratio 0-20 by 0.1, pitch
        -5-90 deg by 0.5 deg."""
        tsr = np.round(np.arange(0.0, 20.0 + 1e-9, 0.1), 10) if tsr is None else np.asarray(tsr, float)
        pitch_rad = np.deg2rad(np.arange(-5.0, 90.0 + 1e-9, 0.5)) if pitch_rad is None else np.asarray(pitch_rad, float)
        cq = np.array([[self.cq(lam, b) for b in pitch_rad] for lam in tsr])
        ct = np.array([[self.ct(lam, b) for b in pitch_rad] for lam in tsr])
        return {
            "name": "NREL 5-MW",
            "source": (f"{os.path.basename(self.perf_file)} (ROSCO) to {np.rad2deg(self._pitch_lim[1]):g} deg pitch, "
                       "blade-element strips blended to feather beyond (drivetrain_cosim.rotor.RotorModel), "
                       f"sampled on {len(tsr)} x {len(pitch_rad)} points"),
            "radius_m": self.radius,
            "air_density_kg_m3": self.rho,
            "tsr": tsr.tolist(),
            "pitch_rad": pitch_rad.tolist(),
            "ct": ct.ravel().tolist(),
            "cq": cq.ravel().tolist(),
        }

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
