"""Shared fixtures and helpers for the fmpy tests of GearedDrivetrain.fmu (SPEC §9).

The FMU is taken from $DRIVETRAIN_FMU, else <repo>/GearedDrivetrain.fmu (built by
scripts/build-fmu); the command-line tool from $DRIVETRAIN_BIN, else
<repo>/target/release/drivetrain.  A missing FMU or CLI is a test error, not a skip:
CI must not pass silently without them.
"""

import csv
import ctypes
import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

REPO = Path(__file__).resolve().parents[2]
FMU_PATH = Path(os.environ.get("DRIVETRAIN_FMU", REPO / "GearedDrivetrain.fmu"))
TORQUE_FMU_PATH = Path(os.environ.get("DRIVETRAIN_TORQUE_FMU", REPO / "GearedDrivetrainTorque.fmu"))
NREL5MW_TORQUE_FMU_PATH = Path(os.environ.get("DRIVETRAIN_NREL5MW_TORQUE_FMU", REPO / "NREL5MW_parallel_Torque.fmu"))
PLANETARY_FMU_PATH = Path(os.environ.get("DRIVETRAIN_PLANETARY_FMU", REPO / "NREL5MW_planetary.fmu"))
PLANETARY_TORQUE_FMU_PATH = Path(os.environ.get("DRIVETRAIN_PLANETARY_TORQUE_FMU", REPO / "NREL5MW_planetary_Torque.fmu"))
ROTOR_FMU_PATH = Path(os.environ.get("DRIVETRAIN_ROTOR_FMU", REPO / "NREL5MW_Rotor.fmu"))
CONTROLLER_FMU_PATH = Path(os.environ.get("DRIVETRAIN_CONTROLLER_FMU", REPO / "ROSCO_Controller.fmu"))
BIN_PATH = Path(os.environ.get("DRIVETRAIN_BIN", REPO / "target" / "release" / "drivetrain"))

FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = range(5)

# SPEC §8/§9: the default model's bearing and gear nodes.
BEARING_NODES = (3, 27, 30, 54)
GEAR_NODES = (23, 34)
DT = 2.5e-6  # default newmark_step (the step rule's, docs/time_step.md)
H = 0.005  # default communication step

BEARING_OUTPUTS = [f"bearing_n{n}.{q}" for n in BEARING_NODES for q in ("x", "y", "fx", "fy", "r_max")]
GEAR_OUTPUTS = [f"gear_n{n}.{q}" for n in GEAR_NODES for q in ("x", "y", "theta_z")]
MESH_OUTPUTS = [f"mesh.{q}" for q in ("deflection", "force", "stiffness", "force_rms", "force_max")]
# SPEC §11.1: the shaft torques and the generator support's reaction.
TORQUE_OUTPUTS = ["input_shaft_torque", "generator_shaft_torque", "generator_torque"]
OUTPUTS = BEARING_OUTPUTS + GEAR_OUTPUTS + MESH_OUTPUTS + ["output_speed"] + TORQUE_OUTPUTS
INPUTS = ["input_speed", "input_torque"]


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: longer-running test (still part of the suite)")


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="session")
def fmu_path():
    if not FMU_PATH.is_file():
        pytest.fail(f"FMU not found at {FMU_PATH} (build it with scripts/build-fmu or set DRIVETRAIN_FMU)")
    return str(FMU_PATH)


@pytest.fixture(scope="session")
def cli():
    if not BIN_PATH.is_file():
        pytest.fail(f"drivetrain CLI not found at {BIN_PATH} (cargo build --release or set DRIVETRAIN_BIN)")
    return str(BIN_PATH)


@pytest.fixture(scope="session")
def md(fmu_path):
    return fmpy.read_model_description(fmu_path)


@pytest.fixture(scope="session")
def unzipdir(fmu_path, tmp_path_factory):
    d = tmp_path_factory.mktemp("fmu")
    fmpy.extract(fmu_path, unzipdir=str(d))
    return str(d)


@pytest.fixture(scope="session")
def _library_keeper(unzipdir, md):
    """Keep one reference to the shared library for the whole session, so that fmpy's
    freeInstance (which dlcloses) never unloads and reloads it between tests."""
    so = Path(unzipdir, "binaries", "linux64", md.coSimulation.modelIdentifier + ".so")
    lib = ctypes.CDLL(str(so))
    yield lib


@pytest.fixture(scope="session")
def fmu(md, unzipdir, _library_keeper):
    """Factory for instances: fmu.new(...)."""
    return FmuFactory(md, unzipdir)


def _factory(path, tmp_path_factory, keep):
    if not path.is_file():
        pytest.fail(f"FMU not found at {path} (build it with scripts/build-fmu)")
    md = fmpy.read_model_description(str(path))
    d = tmp_path_factory.mktemp(path.stem)
    fmpy.extract(str(path), unzipdir=str(d))
    # Keep the library loaded for the session (see _library_keeper).
    keep.append(ctypes.CDLL(str(Path(d, "binaries", "linux64", md.coSimulation.modelIdentifier + ".so"))))
    return FmuFactory(md, str(d))


_KEPT = []


@pytest.fixture(scope="session")
def torque_fmu(tmp_path_factory):
    """Factory for instances of the torque-drive FMU of the default model (SPEC §11)."""
    return _factory(TORQUE_FMU_PATH, tmp_path_factory, _KEPT)


@pytest.fixture(scope="session")
def planetary_fmu(tmp_path_factory):
    """Factory for the speed-drive FMU of models/nrel5mw_planetary.json (issue 13)."""
    return _factory(PLANETARY_FMU_PATH, tmp_path_factory, _KEPT)


@pytest.fixture(scope="session")
def planetary_torque_fmu(tmp_path_factory):
    """Factory for the torque-drive FMU of models/nrel5mw_planetary.json (issue 13)."""
    return _factory(PLANETARY_TORQUE_FMU_PATH, tmp_path_factory, _KEPT)


@pytest.fixture(scope="session")
def rotor_fmu(tmp_path_factory):
    """Factory for the turbine rotor FMU (issue 24)."""
    return _factory(ROTOR_FMU_PATH, tmp_path_factory, _KEPT)


@pytest.fixture(scope="session")
def controller_fmu(tmp_path_factory):
    """Factory for the turbine controller FMU (ROSCO's DISCON, issue 24)."""
    return _factory(CONTROLLER_FMU_PATH, tmp_path_factory, _KEPT)


@pytest.fixture(scope="session")
def nrel5mw_torque_fmu_path():
    if not NREL5MW_TORQUE_FMU_PATH.is_file():
        pytest.fail(f"FMU not found at {NREL5MW_TORQUE_FMU_PATH} (build it with scripts/build-fmu)")
    return str(NREL5MW_TORQUE_FMU_PATH)


@pytest.fixture(scope="session")
def run_cli(cli, tmp_path_factory):
    """Run `drivetrain simulate ...` (cached) and return a dict column -> np.array."""
    cache = {}
    d = tmp_path_factory.mktemp("cli")

    def run(args):
        key = tuple(args)
        if key not in cache:
            out = d / f"sim{len(cache)}.csv"
            cmd = [cli] + list(args) + ["--out", str(out)]
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
            assert r.returncode == 0, f"{cmd} failed: {r.stderr}"
            cache[key] = read_csv(out)
        return cache[key]

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    cache = {}

    def run(args):
        key = tuple(args)
        if key not in cache:
            cmd = [cli] + list(args) + ["--format", "json"]
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
            assert r.returncode == 0, f"{cmd} failed: {r.stderr}"
            cache[key] = json.loads(r.stdout)
        return cache[key]

    return run


# --------------------------------------------------------------------------- helpers


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    return {name: data[:, i] for i, name in enumerate(header)}


def raises_error(fn, *args, status=FMI2_ERROR):
    """Call fn(*args) and assert fmpy raised FMICallException with the given status."""
    with pytest.raises(FMICallException) as ei:
        fn(*args)
    assert ei.value.status == status, f"{ei.value.function} returned status {ei.value.status}, expected {status}"
    return ei.value


def assert_close_columns(a, b, rtol, what=""):
    """a, b: arrays (steps x columns). Each column compared relative to its max abs value."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"{what}: shapes {a.shape} vs {b.shape}"
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b)), f"{what}: non-finite values"
    if a.ndim == 1:
        a = a[:, None]
        b = b[:, None]
    scale = np.maximum(np.max(np.abs(b), axis=0), np.max(np.abs(a), axis=0))
    scale = np.where(scale > 0, scale, 1.0)
    err = np.max(np.abs(a - b), axis=0) / scale
    worst = int(np.argmax(err))
    assert err[worst] <= rtol, f"{what}: column {worst} relative error {err[worst]:.3e} > {rtol:.1e}"
    return err


_LOGGERS = []  # see Logger: kept alive for the whole session


class Logger:
    """fmi2CallbackFunctions whose logger records (status, category, message).

    fmpy's addLoggerProxy (needed to format the variadic message) keeps the Python
    callback in a *global* of its native helper library, so the latest Logger receives
    the messages of every instance from then on, and a Logger must never be garbage
    collected (a dangling callback would crash the next FMU that logs). Hence _LOGGERS.
    Tests only check for messages of their own instance's activity."""

    def __init__(self):
        _LOGGERS.append(self)
        from fmpy.fmi2 import (
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
        )
        from fmpy import calloc, free

        self.messages = []

        def log(env, instance, status, category, message):
            self.messages.append(
                (status, (category or b"").decode("utf-8", "replace"), (message or b"").decode("utf-8", "replace"))
            )

        self._log = fmi2CallbackLoggerTYPE(log)
        cb = fmi2CallbackFunctions()
        cb.logger = self._log
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # Without the proxy the variadic messages arrive unformatted: a test
        # reading them would pass or fail for the wrong reason, so no fallback.
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
        self.callbacks = cb


class FmuFactory:
    def __init__(self, md, unzipdir):
        self.md = md
        self.unzipdir = unzipdir
        self.vars = {v.name: v for v in md.modelVariables}
        self.counter = 0

    def vr(self, name):
        return self.vars[name].valueReference

    def slave(self, name=None):
        self.counter += 1
        return FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name or f"inst{self.counter}",
        )

    def new(self, params=None, inputs=None, start_time=0.0, name=None, initialize=True, logger=None,
            logging_on=False):
        inst = Instance(self, self.slave(name))
        inst.slave.instantiate(callbacks=logger.callbacks if logger else None, loggingOn=logging_on)
        inst.alive = True
        if initialize:
            inst.initialize(params=params, inputs=inputs, start_time=start_time)
        return inst


class Instance:
    """A thin stateful wrapper around FMU2Slave: tracks time, sets values by name."""

    def __init__(self, factory, slave):
        self.f = factory
        self.slave = slave
        self.t = 0.0
        self.alive = False

    # values by name -------------------------------------------------------
    def set(self, values):
        for name, value in values.items():
            v = self.f.vars[name]
            vr = [v.valueReference]
            if v.type == "Real":
                self.slave.setReal(vr, [float(value)])
            elif v.type in ("Integer", "Enumeration"):
                self.slave.setInteger(vr, [int(value)])
            elif v.type == "Boolean":
                self.slave.setBoolean(vr, [bool(value)])
            elif v.type == "String":
                self.slave.setString(vr, [str(value)])
            else:
                raise ValueError(v.type)

    def get(self, names):
        vrs = [self.f.vr(n) for n in names]
        return np.array(self.slave.getReal(vrs))

    def get1(self, name):
        return self.get([name])[0]

    # lifecycle ------------------------------------------------------------
    def initialize(self, params=None, inputs=None, start_time=0.0):
        self.slave.setupExperiment(startTime=start_time)
        self.set(params or {})
        self.set(inputs or {})
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.t = start_time

    def step(self, h, t=None):
        self.slave.doStep(currentCommunicationPoint=self.t if t is None else t, communicationStepSize=h)
        self.t = self.t + h

    def run(self, steps, names=OUTPUTS):
        """steps: list of step sizes (or (count, h)); returns (times, array steps x names)."""
        if isinstance(steps, tuple):
            steps = [steps[1]] * steps[0]
        ts, ys = [], []
        for h in steps:
            self.step(h)
            ts.append(self.t)
            ys.append(self.get(names))
        return np.array(ts), np.array(ys)

    def free(self):
        if self.alive:
            self.alive = False
            self.slave.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()
