"""The whole turbine as three FMUs -- rotor, drivetrain, controller -- in an
SSP, and the masters that run it: ecos (from the SSP), the FMU Manipulation
Toolbox's container (the three FMUs routed inside one FMU, run by fmpy), and
this package's own loop (:func:`drivetrain_cosim.rosco_loop.run_closed_loop`)
with the rotor FMU as its rotor, so that all three use one rotor table.

The wiring (SSP ``SystemStructure.ssd``)::

    rotor.aero_torque          -> drivetrain.rotor_torque
    drivetrain.rotor_speed     -> rotor.rotor_speed, controller.rotor_speed
    drivetrain.generator_speed -> controller.generator_speed
    controller.generator_torque-> drivetrain.generator_torque
    controller.blade_pitch     -> rotor.blade_pitch
    rotor.wind_speed_hub       -> controller.wind_speed

The wind is a ``time_s,wind_m_s`` record packed into the SSP's copy of the
rotor FMU (``resources/wind.csv``, its ``wind_file``), so the SSP carries
everything it needs. The start (parameter set ``initial``) is the steady
operating point of the initial wind, as the Python loop starts.

What each master does in one communication step [t, t + h]:

- **Python loop**: rotor torque from the speed and pitch at t and v(t);
  drivetrain step; ROSCO at t + h on the new speeds; its commands act from
  t + h. No delay.
- **ecos** (fixed step, Jacobi, the instances stepped in parallel): every FMU
  steps on the inputs transferred at t, then all outputs are transferred. The
  rotor (algebraic) so sees the speed and pitch of the previous exchange, and
  the controller's commands (computed from the inputs at t, one step of
  computation delay) reach the drivetrain at t + h: two steps behind the
  Python loop in the speed -> command path.
- **FMU container** (``sequential``, Gauss-Seidel in the order controller,
  rotor, drivetrain): the controller steps on the measurements at t and its
  commands go to the rotor and drivetrain in the same step; the rotor's torque
  uses the speed at t, the new pitch and the wind at t + h; then the
  drivetrain steps.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import time
import zipfile
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

#: the wiring: (from component, output, to component, input)
CONNECTIONS = [
    ("rotor", "aero_torque", "drivetrain", "rotor_torque"),
    ("drivetrain", "rotor_speed", "rotor", "rotor_speed"),
    ("drivetrain", "rotor_speed", "controller", "rotor_speed"),
    ("drivetrain", "generator_speed", "controller", "generator_speed"),
    ("controller", "generator_torque", "drivetrain", "generator_torque"),
    ("controller", "blade_pitch", "rotor", "blade_pitch"),
    ("rotor", "wind_speed_hub", "controller", "wind_speed"),
]

#: what the masters record (component, variable) and its column in the result
RECORDED = {
    "generator_speed_rad_s": ("drivetrain", "generator_speed"),
    "rotor_speed_rad_s": ("drivetrain", "rotor_speed"),
    "generator_torque_n_m": ("controller", "generator_torque"),
    "pitch_rad": ("controller", "blade_pitch"),
    "aero_torque_n_m": ("rotor", "aero_torque"),
    "wind_m_s": ("rotor", "wind_speed_hub"),
}


def recorded(drivetrain_fmu: str) -> dict:
    """:data:`RECORDED` and the first main bearing's force components
    (``main_bearing_fx_n``, ``main_bearing_fy_n``, the bearing on the
    drivetrain's input shaft nearest the rotor)."""
    from .plants import FmuPlant
    k = FmuPlant(drivetrain_fmu).main_bearings[0]
    return {**RECORDED, "main_bearing_fx_n": ("drivetrain", f"bearing_n{k}.fx"),
            "main_bearing_fy_n": ("drivetrain", f"bearing_n{k}.fy")}

COMPONENTS = ("rotor", "drivetrain", "controller")
PARAMETER_SET = "initial"
WIND_RESOURCE = "wind.csv"


class FmuRotor:
    """The rotor FMU as the Python loop's rotor: ``torque(omega, pitch, v)``
    is the FMU's ``aero_torque`` (direct feedthrough: set the inputs, read
    the output), so the loop and the FMU masters use one rotor table.

    >>> r = FmuRotor("NREL5MW_Rotor.fmu")  # doctest: +SKIP
    >>> round(r.torque(1.2671, 0.0, 11.4) / 1e6, 3)  # doctest: +SKIP
    4.179
    """

    def __init__(self, fmu_path: str):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(fmu_path)
        if self.md.coSimulation.modelIdentifier != "TurbineRotor":
            raise ValueError(f"{fmu_path}: not a rotor FMU (modelIdentifier {self.md.coSimulation.modelIdentifier})")
        self._dir = extract(fmu_path, tempfile.mkdtemp(prefix="rotor_fmu_"))
        with open(os.path.join(self._dir, "resources", "rotor.json")) as fh:
            table = json.load(fh)
        self.pitch_rad = np.asarray(table["pitch_rad"])
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.radius = float(next(v.start for v in self.md.modelVariables if v.name == "rotor_radius"))
        self._s = FMU2Slave(guid=self.md.guid, unzipDirectory=self._dir, modelIdentifier="TurbineRotor",
                            instanceName="rotor")
        self._s.instantiate()
        self._s.setupExperiment(startTime=0.0)
        self._s.enterInitializationMode()
        self._s.exitInitializationMode()
        self._in = [self.vr[n] for n in ("wind_speed", "rotor_speed", "blade_pitch")]
        self._out = [self.vr["aero_torque"]]

    def torque(self, rotor_speed: float, pitch_rad: float, wind: float) -> float:
        self._s.setReal(self._in, [float(wind), float(rotor_speed), float(pitch_rad)])
        return self._s.getReal(self._out)[0]

    def close(self):
        if self._s is not None:
            self._s.terminate()
            self._s.freeInstance()
            self._s = None
            shutil.rmtree(self._dir, ignore_errors=True)


@dataclass
class Start:
    """The start of a run: the steady operating point of ``wind`` [m/s] and
    the generator torque that balances the rotor torque at the drivetrain's
    own ratio (zero initial acceleration), as the Python loop starts."""
    wind: float
    rotor_speed: float
    generator_speed: float
    pitch: float
    aero_torque: float
    generator_torque: float

    def parameters(self) -> dict:
        """Start values per component (the SSP's parameter set)."""
        return {
            "drivetrain": {"initial_rotor_speed": self.rotor_speed, "rotor_torque": self.aero_torque,
                           "generator_torque": self.generator_torque},
            "rotor": {"wind_file": WIND_RESOURCE, "rotor_speed": self.rotor_speed, "blade_pitch": self.pitch},
            "controller": {"generator_speed": self.generator_speed, "rotor_speed": self.rotor_speed,
                           "wind_speed": self.wind, "measured_pitch": self.pitch,
                           "generator_torque_feedback": self.generator_torque},
        }


def start_point(drivetrain_fmu: str, rotor: FmuRotor, wind: float) -> Start:
    """The start at the steady operating point of ``wind`` [m/s]."""
    from .plants import FmuPlant
    from .rotor import load_discon, rosco_nrel5mw_dir, steady_operating_point

    discon = load_discon(os.path.join(rosco_nrel5mw_dir(), "DISCON.IN"))
    op = steady_operating_point(rotor, discon, wind)
    plant = FmuPlant(drivetrain_fmu)
    try:
        plant.initialize(op.rotor_speed_rad_s, op.aero_torque_n_m, op.generator_torque_n_m, 0.0)
        omega, omega_g = plant.rotor_speed(), plant.generator_speed()
    finally:
        plant.close()
    t_aero = rotor.torque(omega, op.pitch_rad, wind)
    return Start(wind, omega, omega_g, op.pitch_rad, t_aero, t_aero / (omega_g / omega))


def wind_record(wind, t_end: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``wind`` (a callable v(t) [m/s]) sampled at k dt, k = 0 .. N + 1: the
    rotor FMU interpolates linearly, exact at the samples."""
    n = int(round(t_end / dt)) + 2
    t = np.arange(n) * dt
    return t, np.array([float(wind(x)) for x in t])


def rotor_with_wind(rotor_fmu: str, out: str, t: np.ndarray, v: np.ndarray) -> None:
    """A copy of the rotor FMU with the wind record as resources/wind.csv."""
    with zipfile.ZipFile(rotor_fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if item.filename != f"resources/{WIND_RESOURCE}":
                dst.writestr(item, src.read(item.filename))
        dst.writestr(f"resources/{WIND_RESOURCE}",
                     "time_s,wind_m_s\n" + "".join(f"{a:.10g},{b:.17g}\n" for a, b in zip(t, v)))


def _fmu_variables(path: str) -> dict:
    from fmpy import read_model_description
    return {v.name: v for v in read_model_description(path).modelVariables}


def _ssv_value(v, value) -> str:
    kind = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}[v.type]
    text = str(value).lower() if kind == "Boolean" else (repr(float(value)) if kind == "Real" else str(value))
    return f'<ssv:{kind} value={quoteattr(text)}/>'


def system_structure(fmus: dict, start: Start, t_end: float, dt: float, name: str) -> str:
    """SystemStructure.ssd (SSP 1.0) for ``fmus`` = {component: FMU path}
    (each packaged as resources/<component>.fmu), the wiring and the start."""
    variables = {c: _fmu_variables(p) for c, p in fmus.items()}
    params = start.parameters()
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<ssd:SystemStructureDescription version="1.0" name=' + quoteattr(name),
             '  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"',
             '  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"',
             '  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">',
             '  <ssd:System name="turbine">', '    <ssd:Elements>']
    for comp in COMPONENTS:
        v = variables[comp]
        used = {p for c, p, _, _ in CONNECTIONS if c == comp} | {p for _, _, c, p in CONNECTIONS if c == comp}
        lines.append(f'      <ssd:Component name="{comp}" type="application/x-fmu-sharedlibrary" '
                     f'source="resources/{comp}.fmu">')
        lines.append('        <ssd:Connectors>')
        for port in sorted(used, key=lambda p: v[p].valueReference):
            kind = v[port].causality
            lines.append(f'          <ssd:Connector name="{port}" kind="{kind}"><ssc:Real/></ssd:Connector>')
        lines.append('        </ssd:Connectors>')
        lines.append('        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>')
        lines.append(f'          <ssv:ParameterSet version="1.0" name="{PARAMETER_SET}"><ssv:Parameters>')
        for p, value in params[comp].items():
            lines.append(f'            <ssv:Parameter name="{p}">{_ssv_value(v[p], value)}</ssv:Parameter>')
        lines.append('          </ssv:Parameters></ssv:ParameterSet>')
        lines.append('        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')
        lines.append('      </ssd:Component>')
    lines.append('    </ssd:Elements>')
    lines.append('    <ssd:Connections>')
    for a, pa, b, pb in CONNECTIONS:
        lines.append(f'      <ssd:Connection startElement="{a}" startConnector="{pa}" endElement="{b}" endConnector="{pb}"/>')
    lines += ['    </ssd:Connections>', '  </ssd:System>',
              f'  <ssd:DefaultExperiment startTime="0" stopTime="{float(t_end)!r}"/>',
              '</ssd:SystemStructureDescription>', '']
    return "\n".join(lines)


def write_ssp(out: str, drivetrain_fmu: str, rotor_fmu: str, controller_fmu: str, wind, t_end: float,
              dt: float = 0.01, initial_wind: float | None = None) -> Start:
    """Writes the turbine SSP ``out``: SystemStructure.ssd, the three FMUs
    (the rotor's with the wind record), the start as parameter set
    ``initial``. Returns the start."""
    t, v = wind_record(wind, t_end, dt)
    rotor = FmuRotor(rotor_fmu)
    try:
        start = start_point(drivetrain_fmu, rotor, float(v[0]) if initial_wind is None else float(initial_wind))
    finally:
        rotor.close()
    with tempfile.TemporaryDirectory() as tmp:
        rotor_copy = os.path.join(tmp, "rotor.fmu")
        rotor_with_wind(rotor_fmu, rotor_copy, t, v)
        fmus = {"rotor": rotor_copy, "drivetrain": drivetrain_fmu, "controller": controller_fmu}
        ssd = system_structure(fmus, start, t_end, dt, os.path.splitext(os.path.basename(out))[0])
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ssd)
            for comp, path in fmus.items():
                z.write(path, f"resources/{comp}.fmu")
    return start


def _ssp_members(ssp: str, folder: str) -> dict:
    with zipfile.ZipFile(ssp) as z:
        z.extractall(folder)
    return {c: os.path.join(folder, "resources", f"{c}.fmu") for c in COMPONENTS}


def _start_from_ssp(ssp: str) -> dict:
    """The parameter set of the SSP as {component: {variable: text}}."""
    import xml.etree.ElementTree as ET
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    out = {}
    for comp in root.iter(f"{{{ns['ssd']}}}Component"):
        vals = {}
        for p in comp.iter(f"{{{ns['ssv']}}}Parameter"):
            vals[p.get("name")] = next(iter(p)).get("value")
        out[comp.get("name")] = vals
    return out


def run_ecos(ssp: str, t_end: float, dt: float = 0.01) -> tuple[dict, float]:
    """Runs the SSP with ecos (ecospy): returns the recorded columns at
    t_k = k dt and the wall time [s] of the steps."""
    from ecospy import EcosSimulation

    n = int(round(t_end / dt))
    with tempfile.TemporaryDirectory() as tmp:
        rec = recorded(_ssp_members(ssp, tmp)["drivetrain"])
    cols = {k: np.empty(n + 1) for k in rec}
    ids = {k: f"{c}::{p}" for k, (c, p) in rec.items()}
    sim = EcosSimulation(step_size=dt, ssp_path=os.path.abspath(ssp))
    try:
        if not sim.init(0, PARAMETER_SET):
            raise RuntimeError("ecos: the simulation did not initialise")
        for k_, ident in ids.items():
            cols[k_][0] = sim.get_real(ident)
        wall0 = time.perf_counter()
        for i in range(1, n + 1):
            sim.step(1)
            for k_, ident in ids.items():
                cols[k_][i] = sim.get_real(ident)
        wall = time.perf_counter() - wall0
        sim.terminate()
    finally:
        sim.free()
    cols["time_s"] = np.arange(n + 1) * dt
    return cols, wall


def container_fmu(ssp: str, out: str, dt: float = 0.01) -> str:
    """The SSP's three FMUs routed inside one FMU by the FMU Manipulation
    Toolbox (sequential: Gauss-Seidel, in the order controller, rotor,
    drivetrain), with the SSP's start values and every recorded signal as
    an output. Returns the container's path."""
    from pathlib import Path

    from fmu_manipulation_toolbox.assembly import Assembly

    work = tempfile.mkdtemp(prefix="turbine_container_")
    try:
        fmus = _ssp_members(ssp, work)
        folder = os.path.join(work, "resources")
        start = _start_from_ssp(ssp)
        order = ("controller", "rotor", "drivetrain")
        rows = ["rule;from_fmu;from_port;to_fmu;to_port"]
        rows += [f"FMU;{c}.fmu;;;" for c in order]
        rows += [f"LINK;{a}.fmu;{pa};{b}.fmu;{pb}" for a, pa, b, pb in CONNECTIONS]
        rows += [f"OUTPUT;{c}.fmu;{p};;{col}" for col, (c, p) in recorded(fmus["drivetrain"]).items()]
        for c in order:
            rows += [f"START;{c}.fmu;{p};{value};" for p, value in start[c].items()]
        csv = os.path.join(folder, "turbine.csv")
        with open(csv, "w") as fh:
            fh.write("\n".join(rows) + "\n")
        assembly = Assembly("turbine.csv", fmu_directory=Path(folder), default_step_size=dt, default_sequential=True,
                            default_auto_link=False, default_auto_input=False, default_auto_output=False)
        assembly.make_fmu()
        shutil.copy(os.path.join(folder, "turbine.fmu"), out)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out


def run_container(container: str, t_end: float, dt: float = 0.01) -> tuple[dict, float]:
    """Runs the container FMU with fmpy: the recorded columns at k dt and
    the wall time [s]."""
    from fmpy import simulate_fmu

    from fmpy import read_model_description
    names = [v.name for v in read_model_description(container).modelVariables if v.causality == "output"]
    wall0 = time.perf_counter()
    res = simulate_fmu(container, start_time=0.0, stop_time=t_end, step_size=dt, output_interval=dt,
                       output=names, fmi_type="CoSimulation")
    wall = time.perf_counter() - wall0
    cols = {k: np.asarray(res[k], dtype=float) for k in names}
    cols["time_s"] = np.asarray(res["time"], dtype=float)
    return cols, wall


def run_python(ssp: str, t_end: float, dt: float = 0.01, workdir: str | None = None) -> tuple[dict, float]:
    """The package's own loop on the SSP's drivetrain and rotor FMUs and the
    same wind record (ROSCO through its Python interface)."""
    from .plants import FmuPlant
    from .rosco_loop import run_closed_loop
    from .wind import SampledWind

    work = tempfile.mkdtemp(prefix="turbine_python_")
    try:
        fmus = _ssp_members(ssp, work)
        with zipfile.ZipFile(fmus["rotor"]) as z:
            rec = np.loadtxt(z.open(f"resources/{WIND_RESOURCE}"), delimiter=",", skiprows=1)
        wind = SampledWind(rec[:, 0], rec[:, 1], label="the SSP's wind record")
        start = _start_from_ssp(ssp)
        rotor = FmuRotor(fmus["rotor"])
        plant = FmuPlant(fmus["drivetrain"])
        k = plant.main_bearings[0]
        try:
            ts, summary = run_closed_loop(plant, wind, t_end=t_end, dt=dt,
                                          workdir=workdir or os.path.join(work, "rosco"), rotor=rotor,
                                          initial_wind=float(start["controller"]["wind_speed"]))
        finally:
            rotor.close()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    cols = {"time_s": ts["time_s"], "generator_speed_rad_s": ts["generator_speed_rad_s"],
            "rotor_speed_rad_s": ts["rotor_speed_rad_s"], "generator_torque_n_m": ts["generator_torque_n_m"],
            "pitch_rad": np.deg2rad(ts["pitch_deg"]), "aero_torque_n_m": ts["aero_torque_n_m"],
            "wind_m_s": ts["wind_m_s"], "main_bearing_fx_n": ts[f"main_bearing_n{k}_fx_n"],
            "main_bearing_fy_n": ts[f"main_bearing_n{k}_fy_n"]}
    return cols, summary["wall_s"]


def settled(cols: dict, settle_from: float, efficiency: float = 0.944) -> dict:
    """Means over t >= settle_from [s]: generator speed [rad/s], electrical
    power [W] (efficiency x generator torque x generator speed), pitch [deg]."""
    w = cols["time_s"] >= settle_from - 1e-9
    power = efficiency * cols["generator_torque_n_m"] * cols["generator_speed_rad_s"]
    return {"generator_speed_rad_s": float(np.mean(cols["generator_speed_rad_s"][w])),
            "power_w": float(np.mean(power[w])),
            "pitch_deg": float(np.rad2deg(np.mean(cols["pitch_rad"][w])))}


def rms_difference(a: dict, b: dict, key: str) -> float:
    """RMS of a[key] - b[key] over the common samples from t_1 on. The t = 0
    sample is left out: it is what each master read at the end of its own
    initialisation (ecos and the container read the drivetrain's outputs
    before its start equilibrium is final), not a state of the run."""
    n = min(len(a[key]), len(b[key]))
    return float(np.sqrt(np.mean((np.asarray(a[key][1:n]) - np.asarray(b[key][1:n])) ** 2)))


MASTERS = ("python", "ecos", "container")
#: the compared quantities: column, label, unit, scale
PANELS = [("generator_speed_rad_s", "generator speed", "rad/s", 1.0),
          ("power_w", "electrical power", "MW", 1e-6),
          ("pitch_deg", "blade pitch", "deg", 1.0),
          ("main_bearing_radial_n", "main-bearing radial force", "kN", 1e-3)]


def _derived(cols: dict, efficiency: float = 0.944) -> dict:
    out = dict(cols)
    out["power_w"] = efficiency * cols["generator_torque_n_m"] * cols["generator_speed_rad_s"]
    out["pitch_deg"] = np.rad2deg(cols["pitch_rad"])
    out["main_bearing_radial_n"] = np.hypot(cols["main_bearing_fx_n"], cols["main_bearing_fy_n"])
    return out


def run_masters(ssp: str, t_end: float, dt: float = 0.01, settle_from: float | None = None,
                out: str | None = None, masters=MASTERS) -> dict:
    """Runs the SSP in each of ``masters`` and compares them with the Python
    loop: the settled means (t >= settle_from, default t_end / 2) and their
    relative differences [%], the RMS differences of the traces over the
    whole run, and each master's wall time against real time. With ``out``
    (a folder) also writes <master>.csv, summary.json and masters.png."""
    settle_from = 0.5 * t_end if settle_from is None else float(settle_from)
    runs = {}
    for m in masters:
        if m == "python":
            cols, wall = run_python(ssp, t_end, dt)
        elif m == "ecos":
            cols, wall = run_ecos(ssp, t_end, dt)
        elif m == "container":
            with tempfile.TemporaryDirectory() as tmp:
                c = container_fmu(ssp, os.path.join(tmp, "turbine.fmu"), dt)
                cols, wall = run_container(c, t_end, dt)
        else:
            raise ValueError(f"unknown master {m!r}: one of {MASTERS}")
        runs[m] = (_derived(cols), wall)
    ref = runs["python"][0] if "python" in runs else None
    summary = {"ssp": os.path.abspath(ssp), "t_end_s": t_end, "dt_s": dt, "settle_from_s": settle_from, "masters": {}}
    for m, (cols, wall) in runs.items():
        n = len(cols["time_s"])
        if n != int(round(t_end / dt)) + 1:
            raise RuntimeError(f"{m}: {n} samples for {t_end} s at {dt} s")
        w = cols["time_s"] >= settle_from - 1e-9
        entry = {"wall_s": wall, "real_time_factor": t_end / wall if wall > 0 else float("inf"),
                 "settled": {k: float(np.mean(cols[k][w])) for k, *_ in PANELS}}
        if ref is not None and m != "python":
            entry["settled_difference_pct"] = {k: 100.0 * (entry["settled"][k] / summary["masters"]["python"]["settled"][k] - 1.0)
                                               for k, *_ in PANELS}
            entry["rms_difference"] = {k: rms_difference(cols, ref, k) for k, *_ in PANELS}
        summary["masters"][m] = entry
    if out:
        os.makedirs(out, exist_ok=True)
        for m, (cols, _) in runs.items():
            names = ["time_s"] + sorted(k for k in cols if k != "time_s")
            np.savetxt(os.path.join(out, f"{m}.csv"), np.column_stack([cols[k] for k in names]), delimiter=",",
                       header=",".join(names), comments="", fmt="%.10g")
        with open(os.path.join(out, "summary.json"), "w") as fh:
            json.dump(summary, fh, indent=2)
        plot_masters({m: c for m, (c, _) in runs.items()}, os.path.join(out, "masters.png"),
                     title=os.path.basename(ssp))
    return summary


def plot_masters(runs: dict, path: str, title: str = "") -> None:
    """Generator speed, power, pitch and main-bearing force of each master over time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    style = {"python": dict(color="k", lw=1.6, label="Python loop (drivetrain_cosim)"),
             "ecos": dict(color="tab:red", lw=1.0, ls="--", label="ecos (SSP, Jacobi)"),
             "container": dict(color="tab:blue", lw=1.0, ls=":", label="fmucontainer + fmpy (Gauss-Seidel)")}
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(9, 10), sharex=True)
    for ax, (key, label, unit, scale) in zip(axes, PANELS):
        for m, cols in runs.items():
            # from t_1: the t = 0 sample is each master's initialisation read (see rms_difference)
            ax.plot(cols["time_s"][1:], cols[key][1:] * scale, **style.get(m, dict(label=m)))
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"NREL 5-MW turbine as three FMUs, three masters: {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def format_masters(summary: dict) -> str:
    lines = [f"{summary['ssp']}: {summary['t_end_s']:g} s at {summary['dt_s']:g} s, settled from {summary['settle_from_s']:g} s"]
    for m, e in summary["masters"].items():
        s = e["settled"]
        line = (f"  {m:9s} gen speed {s['generator_speed_rad_s']:.4f} rad/s, power {s['power_w'] / 1e6:.5f} MW, "
                f"pitch {s['pitch_deg']:.4f} deg, main bearing {s['main_bearing_radial_n'] / 1e3:.2f} kN; "
                f"wall {e['wall_s']:.2f} s ({e['real_time_factor']:.1f}x real time)")
        lines.append(line)
        if "settled_difference_pct" in e:
            d, r = e["settled_difference_pct"], e["rms_difference"]
            lines.append(f"  {'':9s} vs Python: settled {d['generator_speed_rad_s']:+.4f} % / {d['power_w']:+.4f} % / "
                         f"{d['pitch_deg']:+.4f} % / {d['main_bearing_radial_n']:+.4f} %; RMS of the traces "
                         f"{r['generator_speed_rad_s']:.4f} rad/s, {r['power_w'] / 1e3:.2f} kW, {r['pitch_deg']:.4f} deg, "
                         f"{r['main_bearing_radial_n'] / 1e3:.3f} kN")
    return "\n".join(lines)
