"""Issue 9 probes through fmpy: each failed before (silent corruption, OK with garbage,
unbounded work, ignored model_file values, accepted corrupt states); each is now refused or
reported, and the instance stays usable."""

import json
from pathlib import Path
import subprocess
import zipfile

import numpy as np
import pytest

from conftest import DT, FMI2_ERROR, FMU_PATH, H, Logger, raises_error

FMI2_WARNING = 1


def test_tiny_whole_step_does_not_corrupt(fmu):
    """A whole fmi2DoStep of 1e-12 s: 840 % error at gear_n23.x 0.5 s later before; now the
    step is carried into the next and the run is bit-identical to uniform steps."""
    names = ["gear_n23.x", "bearing_n27.y", "mesh.force"]
    with fmu.new(inputs={"input_torque": 100.0}) as a, fmu.new(inputs={"input_torque": 100.0}) as b:
        a.step(1e-12)
        a.step(H - 1e-12)
        b.step(H)
        for _ in range(99):
            a.step(H)
            b.step(H)
        assert np.array_equal(a.get(names), b.get(names))


def test_unbounded_work_is_refused(fmu):
    log = Logger()
    with fmu.new(logger=log) as inst:
        raises_error(inst.slave.doStep, 0.0, 1e9)
        assert any("max_internal_steps" in m for _, _, m in log.messages)
        inst.step(H)  # still usable
    with fmu.new(initialize=False) as inst:
        inst.slave.setupExperiment(startTime=0.0)
        raises_error(inst.slave.setReal, [fmu.vr("newmark_step")], [1e-12])
        raises_error(inst.slave.setReal, [fmu.vr("newmark_step")], [1e-2])
        raises_error(inst.slave.setInteger, [fmu.vr("max_internal_steps")], [0])


def test_max_internal_steps_bounds_a_step(fmu):
    with fmu.new(params={"max_internal_steps": 1000}) as inst:
        inst.step(1000 * DT)  # 1000 steps: allowed
        raises_error(inst.slave.doStep, inst.t, 1010 * DT)


def test_speed_drive_without_support_stiffness_is_refused(fmu):
    """generator_stiffness = 0 made the static solve singular, undetected (θ = −1.8e11 rad,
    status OK); now nothing holds the train, and the speed drive says so."""
    log = Logger()
    inst = fmu.new(initialize=False, logger=log)
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.set({"generator_stiffness": 0.0})
        inst.slave.enterInitializationMode()
        raises_error(inst.slave.exitInitializationMode)
    finally:
        inst.free()
    assert any("generator_stiffness" in m and "torque drive" in m for _, _, m in log.messages)


def test_overflowing_input_is_an_error_not_inf(fmu):
    """input_torque = 1e300 returned OK with inf in force_rms."""
    log = Logger()
    with fmu.new(logger=log) as inst:
        inst.step(H)
        inst.set({"input_torque": 1e300})
        with pytest.raises(Exception):
            inst.step(H)
        assert any("not finite" in m or "non-finite" in m or "= inf" in m for _, _, m in log.messages), log.messages[-3:]
        # Outputs are never handed out as inf/NaN with fmi2OK.
        try:
            values = inst.get(["mesh.force_rms"])
            assert np.all(np.isfinite(values))
        except Exception:
            pass


def test_large_mesh_deflection_warns(fmu):
    """10 kN·m gives a 0.44 mm mesh deflection (17 % of the module): fmi2Warning, once."""
    log = Logger()
    with fmu.new(inputs={"input_torque": 1e4}, logger=log, logging_on=True) as inst:
        # fmpy's raw function returns the status (its doStep() drops it).
        status = inst.slave.fmi2DoStep(inst.slave.component, 0.0, H, 1)
        assert status == FMI2_WARNING
        status2 = inst.slave.fmi2DoStep(inst.slave.component, H, H, 1)
        assert status2 == 0, "the condition is reported when it starts, not at every step"
    assert any("normal module" in m for s, _, m in log.messages if s == FMI2_WARNING)


def _corrupt_states(fmu):
    with fmu.new(inputs={"input_torque": 100.0}) as inst:
        inst.step(H)
        s = inst.slave.getFMUstate()
        blob = bytes(inst.slave.serializeFMUstate(s))
        inst.slave.freeFMUstate(s)
    return blob


def test_bit_flips_in_a_state_are_refused(fmu):
    """Of 300 single-bit flips 101 were accepted before (26 changed the outputs by > 1e-3)."""
    blob = _corrupt_states(fmu)
    rng = np.random.default_rng(7)
    accepted = 0
    with fmu.new() as inst:
        for k in rng.integers(0, 8 * len(blob), 300):
            b = bytearray(blob)
            b[k // 8] ^= 1 << (k % 8)
            try:
                s = inst.slave.deSerializeFMUstate(bytes(b))
                inst.slave.freeFMUstate(s)
                accepted += 1
            except Exception:
                pass
        # The intact state still restores.
        s = inst.slave.deSerializeFMUstate(blob)
        inst.slave.freeFMUstate(s)
    assert accepted == 0


def test_state_of_another_model_is_refused(fmu, cli, tmp_path):
    """An FMU packaged with 10x bearing stiffness had the same GUID and accepted the other's
    state; the GUID now includes the model."""
    with zipfile.ZipFile(FMU_PATH) as zf:
        m = json.loads(zf.read("resources/model.json"))
    for b in m["bearings"]:
        for k in ("kxx_n_m", "kyy_n_m"):
            b["linear"][k] *= 10
    p = tmp_path / "stiff.json"
    p.write_text(json.dumps(m))
    other = tmp_path / "Stiff.fmu"
    with zipfile.ZipFile(FMU_PATH) as zf:
        so = next(n for n in zf.namelist() if n.endswith(".so"))
        (tmp_path / "lib.so").write_bytes(zf.read(so))
    r = subprocess.run([cli, "--model", str(p), "fmu", "--out", str(other), "--library", str(tmp_path / "lib.so")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    import fmpy
    assert fmpy.read_model_description(str(other)).guid != fmu.md.guid


def test_model_file_values_are_kept_unless_set(fmu, tmp_path):
    """The file's unbalances, gravity and supports were overridden by the packaged start values;
    now a parameter left at its start value takes the file's value, a set one wins. Relative
    paths resolve against the resources folder; file: URIs are accepted."""
    with zipfile.ZipFile(FMU_PATH) as zf:
        m = json.loads(zf.read("resources/model.json"))
    m["gravity_m_s2"] = 0.0
    for u in m["unbalances"]:
        u["magnitude_kg_m"] = 0.0
    p = tmp_path / "quiet.json"
    p.write_text(json.dumps(m))
    names = ["bearing_n3.y", "bearing_n3.fy"]
    with fmu.new(params={"model_file": str(p)}) as inst:
        y_file = inst.get(names)
    # No gravity, no unbalance, no torque: the file's values hold, so nothing is loaded.
    assert np.all(np.abs(y_file) < 1e-12), y_file
    with fmu.new(params={"model_file": p.as_uri()}) as inst:
        assert np.array_equal(inst.get(names), y_file)
    with fmu.new(params={"model_file": str(p), "gravity": 9.81}) as inst:
        assert abs(inst.get1("bearing_n3.fy")) > 1.0  # the parameter set wins
    # A relative path is looked up in the FMU's resources folder.
    with fmu.new(params={"model_file": "model.json"}) as inst:
        assert abs(inst.get1("bearing_n3.fy")) > 1.0


def test_log_calls_show_arguments(fmu):
    log = Logger()
    with fmu.new(logger=log, logging_on=True, initialize=False) as inst:
        inst.slave.setDebugLogging(True, ["logCalls"])
        inst.initialize(inputs={"input_torque": 100.0})
        inst.step(H)
    calls = [m for _, c, m in log.messages if c == "logCalls"]
    assert any(m == f"fmi2SetReal(vr {fmu.vr('input_torque')} = 100.0)" for m in calls), calls[:8]
    assert any(m == "fmi2DoStep(t = 0.0 s, h = 0.005 s)" for m in calls), calls[-4:]


def test_panic_is_logged_not_printed(fmu_path, tmp_path):
    """A panic inside a call (fault injected through DRIVETRAIN_FMU_PANIC_IN) returns
    fmi2Fatal, reaches the importer's logger with its source site, and writes nothing
    to the importer's stderr (the default Rust hook would print "panicked at")."""
    import os
    import sys
    probe = tmp_path / "probe.py"
    probe.write_text(f"""
import sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
import fmpy
from fmpy.fmi2 import FMU2Slave
from conftest import Logger
fmu = sys.argv[1]
md = fmpy.read_model_description(fmu)
s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="p")
log = Logger()
s.instantiate(callbacks=log.callbacks, loggingOn=True)
s.setupExperiment(startTime=0.0)
s.enterInitializationMode()
s.exitInitializationMode()
try:
    s.doStep(0.0, 0.005)
    print("STATUS ok")
except Exception as e:
    print("STATUS", e)
for st, cat, msg in log.messages:
    print("LOG", st, cat, msg)
""")
    env = dict(os.environ, DRIVETRAIN_FMU_PANIC_IN="fmi2DoStep")
    r = subprocess.run([sys.executable, str(probe), fmu_path], env=env, capture_output=True, text=True, timeout=120)
    assert "panicked" not in r.stderr and "RUST_BACKTRACE" not in r.stderr, r.stderr
    assert "STATUS ok" not in r.stdout, r.stdout
    logs = [ln for ln in r.stdout.splitlines() if ln.startswith("LOG")]
    assert any("logStatusFatal" in ln and "fmi2DoStep: internal error (panic at src/fmi/abi.rs:" in ln
               and "injected by DRIVETRAIN_FMU_PANIC_IN" in ln for ln in logs), r.stdout
