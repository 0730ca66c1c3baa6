"""Drivetrain plants behind one small interface (SI units throughout).

Sign conventions (both plants): the rotor torque [N.m] is positive when it
drives the rotor; the generator torque [N.m] acts on the high-speed shaft and
is positive when it brakes; speeds [rad/s] are positive in normal operation.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
import warnings
import zipfile
from abc import ABC, abstractmethod

import numpy as np

#: NREL-5MW total drivetrain inertia about the LSS [kg m^2] (DISCON.IN WE_Jtot)
NREL5MW_J_TOT_KG_M2 = 43_702_538.0
#: NREL-5MW gearbox ratio [-] (DISCON.IN WE_GearboxRatio)
NREL5MW_GEARBOX_RATIO = 97.0


class Plant(ABC):
    """What the closed loop needs from a drivetrain."""

    @abstractmethod
    def initialize(self, rotor_speed: float, rotor_torque: float, generator_torque: float,
                   start_time: float = 0.0) -> None:
        """Start at rotor speed [rad/s] with the given torques [N.m] applied."""

    @abstractmethod
    def set_torques(self, rotor_torque: float, generator_torque: float) -> None:
        """Torques [N.m] held over the next :meth:`step`."""

    @abstractmethod
    def step(self, h: float) -> None:
        """Advance by h [s]."""

    @abstractmethod
    def rotor_speed(self) -> float:
        """Low-speed-shaft (rotor) speed [rad/s]."""

    @abstractmethod
    def generator_speed(self) -> float:
        """High-speed-shaft (generator) speed [rad/s]."""

    @abstractmethod
    def azimuth(self) -> float:
        """Rotor azimuth [rad], wrapped to [0, 2 pi)."""

    def extra_outputs(self) -> dict:
        """Further outputs at the current time, keyed by CSV column name with
        unit suffix: ``mesh_n<i>_n<j>_force_rms_n``,
        ``main_bearing_n<k>_fx_n``/``_fy_n``/``_radial_n``, ... ."""
        return {}

    def generator_drive_torque(self, rotor_torque: float) -> float:
        """Torque [N.m] driving the generator node now (positive in normal
        rotation), for the HSS brake's stick rule; ``rotor_torque`` [N.m] is
        the rotor torque about to be applied."""
        raise NotImplementedError(f"{type(self).__name__}: no generator drive torque for the HSS brake")

    def generator_inertia(self) -> float:
        """Inertia [kg m^2] the HSS brake acts on (about the HSS)."""
        raise NotImplementedError(f"{type(self).__name__}: no generator inertia for the HSS brake")

    def close(self) -> None:
        """Release resources (FMU instance, temporary files)."""

    def describe(self) -> str:
        return type(self).__name__


class RigidPlant(Plant):
    """Rigid drivetrain about the low-speed shaft:
    J domega/dt = T_rotor - ratio * T_gen, generator speed = ratio * omega.

    With the torques held over a step the acceleration is constant, so the
    update omega += a h, azimuth += omega h + a h^2/2 is the exact solution.
    """

    def __init__(self, inertia: float = NREL5MW_J_TOT_KG_M2, gearbox_ratio: float = NREL5MW_GEARBOX_RATIO):
        self.inertia = float(inertia)
        self.gearbox_ratio = float(gearbox_ratio)
        self._omega = 0.0
        self._theta = 0.0
        self._t_rotor = 0.0
        self._t_gen = 0.0

    def initialize(self, rotor_speed, rotor_torque, generator_torque, start_time=0.0):
        self._omega = float(rotor_speed)
        self._theta = 0.0
        self.set_torques(rotor_torque, generator_torque)

    def set_torques(self, rotor_torque, generator_torque):
        self._t_rotor = float(rotor_torque)
        self._t_gen = float(generator_torque)

    def step(self, h):
        acc = (self._t_rotor - self.gearbox_ratio * self._t_gen) / self.inertia
        self._theta = (self._theta + self._omega * h + 0.5 * acc * h * h) % (2.0 * np.pi)
        self._omega += acc * h

    def rotor_speed(self):
        return self._omega

    def generator_speed(self):
        return self.gearbox_ratio * self._omega

    def azimuth(self):
        return self._theta

    def generator_drive_torque(self, rotor_torque):
        # rigid: the whole train moves with the generator
        return float(rotor_torque) / self.gearbox_ratio

    def generator_inertia(self):
        return self.inertia / self.gearbox_ratio**2

    def describe(self):
        return f"rigid drivetrain, J = {self.inertia:.6g} kg m^2 (LSS), ratio {self.gearbox_ratio:g}"


_MESH_RE = re.compile(r"^mesh_n(\d+)_n(\d+)\.force_rms$")
_BEARING_RE = re.compile(r"^bearing_n(\d+)\.(fx|fy)$")
_PLANET_RE = re.compile(r"^((?:stage\d+_)?planet_n\d+)\.(sun_mesh_force|ring_mesh_force|bearing_radial_force|bearing_tangential_force)$")

#: Per-mesh contact outputs of a mesh that can separate (SPEC §13.3), as
#: (FMU quantity, column suffix with unit): ``<m>.contact`` (Integer: +1
#: drive flank, 0 separated, -1 back flank), ``<m>.force_min`` /
#: ``<m>.force_max`` [N] over the last communication step's internal steps,
#: the fractions of those steps separated and on the back flank, and
#: ``<m>.impacts`` (Integer: re-contacts in the step, from separation or the other flank).
CONTACT_QUANTITIES = (("contact", "_contact"), ("force_min", "_force_min_n"), ("force_max", "_force_max_n"),
                      ("separated_fraction", "_separated_fraction"),
                      ("back_flank_fraction", "_back_flank_fraction"), ("impacts", "_impacts"))


def _input_shaft_nodes(model: dict) -> set | None:
    """Node numbers of the shaft holding ``input_node`` in a drivetrain model
    JSON (nodes are numbered from 1, shaft after shaft in file order; a shaft
    of E elements has E + 1 nodes)."""
    try:
        first = 1
        for shaft in model["shafts"]:
            count = sum(int(group["count"]) for group in shaft["elements"])
            nodes = set(range(first, first + count + 1))
            if int(model["input_node"]) in nodes:
                return nodes
            first += count + 1
    except (KeyError, TypeError, ValueError):
        return None
    return None


class FmuPlant(Plant):
    """The geared drivetrain as an FMI 2.0 Co-Simulation FMU, driven by fmpy's FMU2Slave.

    Torque-drive interface expected from the FMU (names as in its
    modelDescription.xml):

    * inputs ``rotor_torque`` [N.m] (positive driving) and
      ``generator_torque`` [N.m] (positive braking, on the high-speed shaft);
    * outputs ``rotor_speed``, ``generator_speed`` [rad/s], ``rotor_azimuth``
      [rad]; optional ``input_shaft_torque``, ``generator_shaft_torque``
      [N.m], ``mesh_n<i>_n<j>.force_rms`` [N] (one per mesh; a lone
      ``mesh.force_rms`` is accepted too) and
      ``bearing_n<k>.fx``/``.fy`` [N], discovered from the model description;
    * optional parameter ``initial_rotor_speed`` [rad/s], set in
      initialization mode.

    Coupling is explicit: the torques are set before each ``doStep`` from
    the state at the start of the step and held over it.

    Main bearings are those on the shaft holding ``input_node`` of the FMU's
    ``resources/model.json`` (the rotor side of the gearbox) except the two
    that straddle each of its gears (gearbox bearings; if that leaves none,
    all of the shaft's bearings); without that file, the bearing with the
    lowest node number.  ``main_bearings`` (node
    numbers) overrides; ``all_bearings=True`` also reports the others as
    ``bearing_n<k>_...`` columns.

    If the FMU reports a generator speed of opposite sign to the rotor speed
    (an odd number of external meshes), :meth:`generator_speed` flips it so
    that ROSCO sees a positive speed; the raw ratio is ``signed_ratio``.
    """

    REQUIRED_INPUTS = ("rotor_torque", "generator_torque")
    REQUIRED_OUTPUTS = ("rotor_speed", "generator_speed", "rotor_azimuth")
    OPTIONAL_OUTPUTS = {"input_shaft_torque": "input_shaft_torque_n_m",
                        "generator_shaft_torque": "generator_shaft_torque_n_m"}

    def __init__(self, fmu_path: str, instance_name: str = "drivetrain", parameters: dict | None = None,
                 main_bearings=None, all_bearings: bool = False, slave_factory=None,
                 generator_inertia: float | None = None):
        from fmpy import read_model_description

        self.fmu_path = fmu_path
        self.md = read_model_description(fmu_path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self._variables = {v.name: v for v in self.md.modelVariables}
        missing = [n for n in self.REQUIRED_INPUTS + self.REQUIRED_OUTPUTS if n not in self.vr]
        if missing:
            raise ValueError(f"{fmu_path}: the FMU lacks the torque-drive variables {missing} "
                             f"(inputs {list(self.REQUIRED_INPUTS)}, outputs {list(self.REQUIRED_OUTPUTS)})")
        self.instance_name = instance_name
        self.parameters = dict(parameters or {})
        self._slave_factory = slave_factory
        self._slave = None
        self._unzipdir = None
        self._t = 0.0
        self._failed = False
        self.signed_ratio = float("nan")
        self._gen_sign = 1.0

        # meshes in node order (stage order for a gearbox numbered from the rotor side)
        meshes = sorted((tuple(map(int, m.groups())), name) for name in self.vr
                        if (m := _MESH_RE.match(name)))
        self.mesh_outputs = [(f"mesh_n{i}_n{j}_force_rms_n", name) for (i, j), name in meshes]
        if not meshes and "mesh.force_rms" in self.vr:  # single-mesh naming of the two-shaft FMU
            self.mesh_outputs = [("mesh_force_rms_n", "mesh.force_rms")]
        # The force at the communication point too: the load history that
        # fatigue counting reads (the RMS is over each step's internal steps).
        self.mesh_force_outputs = [(col.replace("_force_rms_n", "_force_n"), name.replace(".force_rms", ".force"))
                                   for col, name in self.mesh_outputs
                                   if name.replace(".force_rms", ".force") in self.vr]
        bearing_nodes = sorted({int(m.group(1)) for name in self.vr if (m := _BEARING_RE.match(name))})
        bearing_nodes = [k for k in bearing_nodes
                         if f"bearing_n{k}.fx" in self.vr and f"bearing_n{k}.fy" in self.vr]
        if main_bearings is not None:
            self.main_bearings = [int(k) for k in main_bearings]
            unknown = [k for k in self.main_bearings if k not in bearing_nodes]
            if unknown:
                raise ValueError(f"main bearings {unknown} not among the FMU's bearings {bearing_nodes}")
        else:
            self.main_bearings = self._find_main_bearings(bearing_nodes)
        self.other_bearings = [k for k in bearing_nodes if k not in self.main_bearings] if all_bearings else []

        # A planetary stage's per-planet forces (SPEC §12): the meshes and
        # the planet bearings, at the communication points.
        self.planet_outputs = sorted((f"{m.group(1)}_{m.group(2)}_n", name) for name in self.vr
                                     if (m := _PLANET_RE.match(name)))
        self.planets = sorted({name.split(".")[0] for _, name in self.planet_outputs
                               if name.endswith(".bearing_radial_force")}, key=lambda n: (len(n), n))

        # Every mesh as "<m>", the stem of its force column "<m>_force_n":
        # external meshes (mesh_n11_n15) and planet meshes (planet_n1_sun_mesh).
        self.mesh_ids = [col.removesuffix("_force_rms_n") for col, _ in self.mesh_outputs]
        planet_meshes = [col.removesuffix("_force_n") for col, name in self.planet_outputs if name.endswith("_mesh_force")]
        # planet by planet (n2 before n10), the sun mesh before the ring mesh
        natural = lambda m: [int(x) if x.isdigit() else x for x in re.split(r"(\d+)", m.rsplit("_", 2)[0])]  # noqa: E731
        self.mesh_ids += sorted(planet_meshes, key=lambda m: (natural(m), m.endswith("_ring_mesh")))
        self.contact_outputs = self._find_contact_outputs()

        names = list(self.REQUIRED_OUTPUTS)
        names += [n for n in self.OPTIONAL_OUTPUTS if n in self.vr]
        names += [name for _, name in self.mesh_outputs + self.mesh_force_outputs]
        names += [name for _, name in self.planet_outputs]
        for k in self.main_bearings + self.other_bearings:
            names += [f"bearing_n{k}.fx", f"bearing_n{k}.fy"]
        names += [name for _, name in self.contact_outputs if self._variables[name].type == "Real"]
        self._out_names = names
        self._out_vrs = [self.vr[n] for n in names]
        self._int_names = [name for _, name in self.contact_outputs if self._variables[name].type != "Real"]
        self._int_vrs = [self.vr[n] for n in self._int_names]
        self._values = dict.fromkeys(names + self._int_names, float("nan"))
        self._generator_inertia = None if generator_inertia is None else float(generator_inertia)

    def _find_contact_outputs(self):
        """(column, variable) of each mesh's contact outputs that the FMU
        has. An output is ``<m>.<quantity>`` or, for a planet mesh, also
        ``<planet>.<sun|ring>_mesh_<quantity>``: both read ``<m>_<quantity>``
        with the dot as an underscore, so one lookup serves both spellings.
        Only variables of causality output count; ``contact`` and
        ``impacts`` are read with their declared type."""
        outputs = {}
        for v in self.md.modelVariables:
            if v.causality == "output":
                outputs.setdefault(v.name.replace(".", "_"), v.name)
        found = []
        for m in self.mesh_ids:
            for quantity, suffix in CONTACT_QUANTITIES:
                name = outputs.get(f"{m}_{quantity}")
                if name is not None and self._variables[name].type in ("Real", "Integer", "Enumeration"):
                    found.append((f"{m}{suffix}", name))
        return found

    def _model_json(self):
        """The FMU's resources/model.json as a dict, or None."""
        if zipfile.is_zipfile(self.fmu_path):
            with zipfile.ZipFile(self.fmu_path) as zf:
                if "resources/model.json" in zf.namelist():
                    return json.loads(zf.read("resources/model.json"))
        elif os.path.isfile(os.path.join(str(self.fmu_path), "resources", "model.json")):
            with open(os.path.join(str(self.fmu_path), "resources", "model.json")) as fh:
                return json.load(fh)
        return None

    def _find_main_bearings(self, bearing_nodes):
        if not bearing_nodes:
            return []
        model = self._model_json()
        nodes = _input_shaft_nodes(model) if model else None
        main = [k for k in bearing_nodes if nodes and k in nodes]
        # The bearings that straddle a gear of the input shaft (the nearest one
        # on each side) belong to the gearbox; the main bearings are the rest.
        gears = [int(g["node"]) for g in (model or {}).get("gears", []) if nodes and int(g["node"]) in nodes]
        # a planetary carrier on the input shaft is its gear too
        gears += [int(st["carrier_node"]) for st in (model or {}).get("planetary_stages", [])
                  if nodes and int(st["carrier_node"]) in nodes]
        gearbox = set()
        for g in gears:
            below = [k for k in main if k < g]
            above = [k for k in main if k > g]
            gearbox |= {max(below)} if below else set()
            gearbox |= {min(above)} if above else set()
        rotor_side = [k for k in main if k not in gearbox]
        return rotor_side or main or bearing_nodes[:1]

    # -- FMI life cycle ---------------------------------------------------
    def initialize(self, rotor_speed, rotor_torque, generator_torque, start_time=0.0):
        if self._slave_factory is not None:
            self._slave = self._slave_factory(self.md, self.instance_name)
        else:
            from fmpy import extract
            from fmpy.fmi2 import FMU2Slave

            if os.path.isdir(str(self.fmu_path)):  # an already extracted FMU
                unzipdir = str(self.fmu_path)
            else:
                unzipdir = self._unzipdir = extract(self.fmu_path, tempfile.mkdtemp(prefix="drivetrain_fmu_"))
            self._slave = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                                    modelIdentifier=self.md.coSimulation.modelIdentifier,
                                    instanceName=self.instance_name)
        s = self._slave
        s.instantiate()
        s.setupExperiment(startTime=start_time)
        s.enterInitializationMode()
        if "initial_rotor_speed" in self.vr:
            s.setReal([self.vr["initial_rotor_speed"]], [float(rotor_speed)])
        else:
            warnings.warn(f"{self.fmu_path}: no parameter 'initial_rotor_speed'; the FMU starts at its own "
                          f"rotor speed, not the requested {rotor_speed:.4g} rad/s")
        for name, value in self.parameters.items():
            self._set(name, value)
        s.setReal([self.vr["rotor_torque"], self.vr["generator_torque"]],
                  [float(rotor_torque), float(generator_torque)])
        s.exitInitializationMode()
        self._t = float(start_time)
        self._read()
        w, wg = self._values["rotor_speed"], self._values["generator_speed"]
        self.signed_ratio = wg / w if w != 0.0 else float("nan")
        self._gen_sign = -1.0 if self.signed_ratio < 0.0 else 1.0

    def _set(self, name, value):
        if name not in self.vr:
            raise ValueError(f"{self.fmu_path}: no variable {name!r}")
        vtype = self._variables[name].type
        vr = [self.vr[name]]
        if vtype == "Real":
            self._slave.setReal(vr, [float(value)])
        elif vtype in ("Integer", "Enumeration"):
            self._slave.setInteger(vr, [int(value)])
        elif vtype == "Boolean":
            self._slave.setBoolean(vr, [bool(value)])
        else:
            self._slave.setString(vr, [str(value)])

    def _read(self):
        values = self._slave.getReal(self._out_vrs)
        self._values = dict(zip(self._out_names, values))
        if self._int_vrs:
            self._values.update(zip(self._int_names, self._slave.getInteger(self._int_vrs)))

    def set_torques(self, rotor_torque, generator_torque):
        self._slave.setReal([self.vr["rotor_torque"], self.vr["generator_torque"]],
                            [float(rotor_torque), float(generator_torque)])

    def step(self, h):
        try:
            self._slave.doStep(currentCommunicationPoint=self._t, communicationStepSize=h)
        except Exception as err:  # fmpy raises FMICallException on fmi2Error/fmi2Fatal
            self._failed = True
            raise RuntimeError(f"FMU doStep from t = {self._t:.6g} s by {h:g} s failed ({err}); "
                               f"the FMU's own message is in its log above") from err
        self._t += h
        self._read()

    def rotor_speed(self):
        return self._values["rotor_speed"]

    def generator_speed(self):
        return self._gen_sign * self._values["generator_speed"]

    def azimuth(self):
        return self._values["rotor_azimuth"] % (2.0 * np.pi)

    def extra_outputs(self):
        v = self._values
        out = {col: v[name] for name, col in self.OPTIONAL_OUTPUTS.items() if name in v}
        for col, name in self.mesh_outputs + self.mesh_force_outputs:
            out[col] = v[name]
        for col, name in self.planet_outputs:
            out[col] = v[name]
        for p in self.planets:
            out[f"{p}_bearing_n"] = float(np.hypot(v[f"{p}.bearing_radial_force"], v[f"{p}.bearing_tangential_force"]))
        for prefix, nodes in (("main_bearing", self.main_bearings), ("bearing", self.other_bearings)):
            for k in nodes:
                fx, fy = v[f"bearing_n{k}.fx"], v[f"bearing_n{k}.fy"]
                out[f"{prefix}_n{k}_fx_n"] = fx
                out[f"{prefix}_n{k}_fy_n"] = fy
                out[f"{prefix}_n{k}_radial_n"] = float(np.hypot(fx, fy))
        for col, name in self.contact_outputs:
            out[col] = float(v[name])
        return out

    def generator_drive_torque(self, rotor_torque):
        if "generator_shaft_torque" not in self.vr:
            raise ValueError(f"{self.fmu_path}: no output 'generator_shaft_torque'; the HSS brake's stick rule "
                             f"needs the torque driving the generator")
        return float(self._values["generator_shaft_torque"])

    def generator_inertia(self):
        """The generator node's polar inertia from the FMU's model.json
        (its ``inertias`` entry at ``generator_node``), unless given."""
        if self._generator_inertia is None:
            model = self._model_json() or {}
            g = model.get("generator_node")
            j = [float(b["polar_inertia_kg_m2"]) for b in model.get("inertias", []) if g is not None
                 and int(b["node"]) == int(g)]
            if not j or not j[0] > 0.0:
                raise ValueError(f"{self.fmu_path}: its resources/model.json gives no polar inertia at the generator "
                                 f"node; pass FmuPlant(generator_inertia=...) for the HSS brake")
            self._generator_inertia = j[0]
        return self._generator_inertia

    def close(self):
        if self._slave is not None:
            # fmi2Terminate is not allowed in the Error state; fmi2FreeInstance always is
            if not self._failed:
                try:
                    self._slave.terminate()
                except Exception:  # do not mask the error that ended the run
                    pass
            self._slave.freeInstance()
            self._slave = None
        if self._unzipdir is not None:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir = None

    def describe(self):
        planets = f", {len(self.planets)} planets" if self.planets else ""
        return (f"FMU {os.path.basename(str(self.fmu_path))} ({self.md.modelName}), "
                f"{len(self.mesh_outputs)} parallel meshes{planets}, main bearings {self.main_bearings}")
