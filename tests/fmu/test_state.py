"""FMU state: get/set rolls back, serialized states continue identically in a fresh
instance and in a new process, fmi2Reset reproduces the first run."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from conftest import H, OUTPUTS, assert_close_columns

EXACT = 1e-12  # "identical": same arithmetic, only allowing for nothing but round-off noise
INPUTS_T = {"input_speed": 100.0, "input_torque": 100.0}


def test_get_set_state_rolls_back_and_replays_identically(fmu):
    with fmu.new(inputs=INPUTS_T) as inst:
        inst.run((6, H))
        t1 = inst.t
        y1 = inst.get(OUTPUTS)
        s = inst.slave.getFMUstate()
        _, first = inst.run((10, H))
        # change the inputs before rolling back: the state carries the input values too
        inst.set({"input_speed": 130.0, "input_torque": -40.0})
        inst.run((3, H))
        inst.slave.setFMUstate(s)
        inst.t = t1
        assert np.array_equal(inst.get(OUTPUTS), y1), "outputs right after fmi2SetFMUstate"
        assert list(inst.get(["input_speed", "input_torque"])) == [100.0, 100.0]
        _, replay = inst.run((10, H))
        assert_close_columns(replay, first, EXACT, "replay after fmi2SetFMUstate")
        # the state can be set again (it was not consumed), and then freed
        inst.slave.setFMUstate(s)
        inst.t = t1
        _, again = inst.run((10, H))
        assert_close_columns(again, first, EXACT, "second replay")
        inst.slave.freeFMUstate(s)


def test_set_state_with_different_step_pattern(fmu):
    """A rolled-back instance can continue with other step sizes; 5 x 1 ms equals 1 x 5 ms
    (both are 2000 sub-steps of 2.5e-6 s)."""
    with fmu.new(inputs=INPUTS_T) as inst:
        inst.run((4, H))
        t1 = inst.t
        s = inst.slave.getFMUstate()
        inst.run((2, H))
        y_big = inst.get(OUTPUTS)
        inst.slave.setFMUstate(s)
        inst.t = t1
        inst.run((10, 0.001))
        y_small = inst.get(OUTPUTS)
        names = [n for n in OUTPUTS if not n.endswith(("r_max", "force_rms", "force_max"))]
        idx = [OUTPUTS.index(n) for n in names]
        assert_close_columns(y_small[idx], y_big[idx], EXACT, "after rollback: 10 x 1 ms vs 2 x 5 ms")
        inst.slave.freeFMUstate(s)


def _serialized_at(fmu, steps, with_outputs=False):
    with fmu.new(inputs=INPUTS_T) as inst:
        inst.run((steps, H))
        t1 = inst.t
        y1 = inst.get(OUTPUTS)
        s = inst.slave.getFMUstate()
        blob = inst.slave.serializeFMUstate(s)
        inst.slave.freeFMUstate(s)
        _, cont = inst.run((10, H))
    if with_outputs:
        return t1, blob, cont, y1
    return t1, blob, cont


def _assert_bitwise_outputs(got, want, what):
    diffs = [f"{n}: {w!r} -> {g!r}" for n, g, w in zip(OUTPUTS, got, want) if g != w]
    assert not diffs, f"{what}: outputs right after restoring differ (lossy state?):\n" + "\n".join(diffs)


def test_serialized_state_continues_in_fresh_instance(fmu):
    t1, blob, cont, y1 = _serialized_at(fmu, 7, with_outputs=True)
    assert isinstance(blob, bytes) and len(blob) > 0
    # the fresh instance is initialised at another operating point and with other
    # parameters; the restored state replaces all of it
    with fmu.new(params={"gravity": 0.0, "unbalance_disk_n1": 0.0},
                 inputs={"input_speed": 60.0, "input_torque": 10.0}) as other:
        other.run((3, H))
        s = other.slave.deSerializeFMUstate(blob)
        other.slave.setFMUstate(s)
        other.slave.freeFMUstate(s)
        other.t = t1
        _assert_bitwise_outputs(other.get(OUTPUTS), y1, "fresh initialised instance")
        assert list(other.get(["input_speed", "input_torque"])) == [100.0, 100.0]
        _, y = other.run((10, H))
    assert_close_columns(y, cont, EXACT, "deserialized into an initialised instance")


def test_serialized_state_restored_right_after_instantiation(fmu):
    """fmi2SetFMUstate is allowed in the Instantiated state (FMI 2.0 state table)."""
    t1, blob, cont, y1 = _serialized_at(fmu, 5, with_outputs=True)
    inst = fmu.new(initialize=False)
    try:
        s = inst.slave.deSerializeFMUstate(blob)
        inst.slave.setFMUstate(s)
        inst.slave.freeFMUstate(s)
        inst.t = t1
        _assert_bitwise_outputs(inst.get(OUTPUTS), y1, "instantiated instance")
        _, y = inst.run((10, H))
    finally:
        inst.free()
    assert_close_columns(y, cont, EXACT, "deserialized into an instantiated instance")


def test_serialized_state_is_deterministic_and_lossless(fmu):
    t1, blob1, _ = _serialized_at(fmu, 3)
    t2, blob2, _ = _serialized_at(fmu, 3)
    assert blob1 == blob2
    # serialize(deserialize(blob)) == blob: nothing is lost in the round trip
    with fmu.new() as inst:
        s = inst.slave.deSerializeFMUstate(blob1)
        blob3 = inst.slave.serializeFMUstate(s)
        inst.slave.freeFMUstate(s)
    assert blob3 == blob1, "a deserialized state serializes to different bytes"


def test_corrupt_serialized_state_is_rejected(fmu):
    from fmpy.fmi1 import FMICallException

    _, blob, _ = _serialized_at(fmu, 2)
    with fmu.new() as inst:
        for bad in (blob[: len(blob) // 2], b"\x00" * 16):
            with pytest.raises(FMICallException) as ei:
                s = inst.slave.deSerializeFMUstate(bad)
                inst.slave.setFMUstate(s)
            assert ei.value.status >= 3
        # the instance still works
        inst.run((2, H))


SUBPROCESS_SCRIPT = textwrap.dedent(
    """
    import json, sys
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    unzipdir, blob_path, t1, n, h = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
    names = json.loads(sys.argv[6])
    md = read_model_description(unzipdir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="other-process")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    state = s.deSerializeFMUstate(open(blob_path, "rb").read())
    s.setFMUstate(state)
    s.freeFMUstate(state)
    t = t1
    rows = []
    for k in range(n):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        rows.append([repr(x) for x in s.getReal([vr[m] for m in names])])
    s.terminate()
    s.freeInstance()
    print(json.dumps(rows))
    """
)


def test_serialized_state_continues_in_new_process(fmu, unzipdir, tmp_path):
    t1, blob, cont = _serialized_at(fmu, 9)
    p = tmp_path / "state.bin"
    p.write_bytes(blob)
    r = subprocess.run(
        [sys.executable, "-c", SUBPROCESS_SCRIPT, unzipdir, str(p), repr(t1), "10", repr(H), json.dumps(OUTPUTS)],
        capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 0, f"subprocess failed ({r.returncode}):\n{r.stdout}\n{r.stderr}"
    rows = json.loads(r.stdout.strip().splitlines()[-1])
    y = np.array([[float(x) for x in row] for row in rows])
    assert_close_columns(y, cont, EXACT, "deserialized in a new process")


def test_reset_then_reinitialisation_reproduces_first_run(fmu):
    params = {"bearing_model": 1, "mesh_stiffness_model": 1}
    inst = fmu.new(params=params, inputs=INPUTS_T)
    try:
        _, first = inst.run((12, H))
        inst.slave.terminate()
        inst.slave.reset()
        inst.initialize(params=params, inputs=INPUTS_T)
        _, second = inst.run((12, H))
        assert_close_columns(second, first, EXACT, "after terminate + reset")
        # reset straight from step mode (no terminate) as well
        inst.slave.reset()
        inst.initialize(params=params, inputs=INPUTS_T)
        _, third = inst.run((12, H))
        assert_close_columns(third, first, EXACT, "after reset from step mode")
    finally:
        inst.free()


def test_reset_restores_start_values(fmu):
    """fmi2Reset returns to the state after fmi2Instantiate: parameters and inputs set
    before are forgotten, so a run without setting anything is the default run."""
    with fmu.new() as ref:
        _, y_default = ref.run((8, H))
    inst = fmu.new(params={"gravity": 0.0, "bearing_model": 2, "newmark_step": 2e-5},
                   inputs={"input_speed": 120.0, "input_torque": 50.0})
    try:
        inst.run((3, H))
        inst.slave.reset()
        inst.initialize()
        assert list(inst.get(["input_speed", "input_torque"])) == [100.0, 0.0]
        _, y = inst.run((8, H))
        assert_close_columns(y, y_default, EXACT, "reset must restore the start values")
    finally:
        inst.free()
