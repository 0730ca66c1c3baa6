"""Illegal call sequences and arguments (SPEC §9): each returns fmi2Error (fmpy raises
FMICallException with status 3), logs a message, leaves the instance's state unchanged and
the process alive; a failure inside fmi2DoStep enters the Error state."""

import numpy as np
import pytest

from fmpy.fmi1 import FMICallException

from conftest import FMI2_ERROR, H, OUTPUTS, Logger, assert_close_columns, raises_error

EXACT = 1e-12
INPUTS_T = {"input_speed": 100.0, "input_torque": 100.0}


def _reference(fmu, n, inputs=INPUTS_T):
    with fmu.new(inputs=inputs) as ref:
        _, y = ref.run((n, H))
    return y


def _logged_error(log, md=None):
    errors = [m for m in log.messages if m[0] >= FMI2_ERROR]
    if md is not None:
        declared = {c.name if hasattr(c, "name") else c for c in (md.logCategories or [])}
        for status, cat, msg in errors:
            assert cat in declared, f"error logged in undeclared category {cat!r}: {msg}"
            assert msg.strip(), "empty error message"
    return errors


def test_fmpy_exception_class():
    # the suite relies on fmpy raising this class, with the status, for status > warning
    e = FMICallException("fmi2DoStep", FMI2_ERROR)
    assert e.status == FMI2_ERROR and e.function == "fmi2DoStep"


def test_do_step_before_initialisation(fmu, md):
    log = Logger()
    inst = fmu.new(initialize=False, logger=log, logging_on=True)
    try:
        raises_error(inst.slave.doStep, 0.0, H)
        assert _logged_error(log, md), "the error must be logged"
        inst.slave.setupExperiment(startTime=0.0)
        inst.set(INPUTS_T)
        inst.slave.enterInitializationMode()
        raises_error(inst.slave.doStep, 0.0, H)  # in initialisation mode: still illegal
        inst.slave.exitInitializationMode()
        _, y = inst.run((6, H))
    finally:
        inst.free()
    assert_close_columns(y, _reference(fmu, 6), EXACT, "run after the rejected doSteps")


def test_get_and_set_with_unknown_value_reference(fmu, md):
    max_vr = max(v.valueReference for v in md.modelVariables)
    unknown = max_vr + 1000
    log = Logger()
    inst = fmu.new(logger=log, logging_on=True, inputs=INPUTS_T)
    try:
        inst.run((2, H))
        raises_error(inst.slave.getReal, [unknown])
        raises_error(inst.slave.getReal, [fmu.vr("output_speed"), unknown])
        raises_error(inst.slave.setReal, [unknown], [1.0])
        raises_error(inst.slave.getInteger, [0xFFFFFFF0])
        raises_error(inst.slave.getBoolean, [0xFFFFFFF0])
        assert _logged_error(log, md), "the errors must be logged"
        # known references still work, the state is unchanged
        assert np.all(np.isfinite(inst.get(OUTPUTS)))
        _, y = inst.run((4, H))
    finally:
        inst.free()
    assert_close_columns(y, _reference(fmu, 6)[2:], EXACT, "run after the rejected get/set")


def test_set_real_nan_and_infinite(fmu):
    inst = fmu.new(inputs=INPUTS_T)
    try:
        inst.run((2, H))
        for bad in (float("nan"), float("inf"), float("-inf")):
            raises_error(inst.slave.setReal, [fmu.vr("input_speed")], [bad])
            raises_error(inst.slave.setReal, [fmu.vr("input_torque")], [bad])
        # unchanged: also with a good value in the same call (no partial update)
        raises_error(inst.slave.setReal, [fmu.vr("input_torque"), fmu.vr("input_speed")], [50.0, float("nan")])
        assert list(inst.get(["input_speed", "input_torque"])) == [100.0, 100.0]
        _, y = inst.run((4, H))
    finally:
        inst.free()
    assert_close_columns(y, _reference(fmu, 6)[2:], EXACT, "run after the rejected setReal")


def test_nan_parameter_is_rejected(fmu):
    inst = fmu.new(initialize=False)
    try:
        inst.slave.setupExperiment(startTime=0.0)
        raises_error(inst.slave.setReal, [fmu.vr("newmark_step")], [float("nan")])
        raises_error(inst.slave.setReal, [fmu.vr("gravity")], [float("inf")])
        inst.slave.enterInitializationMode()
        inst.slave.exitInitializationMode()
        _, y = inst.run((3, H))
    finally:
        inst.free()
    assert_close_columns(y, _reference(fmu, 3, inputs={}), EXACT, "parameters unchanged")


def test_parameter_change_after_initialisation_is_rejected(fmu):
    """Parameters are settable until fmi2ExitInitializationMode only."""
    inst = fmu.new(inputs=INPUTS_T)
    try:
        inst.run((2, H))
        raises_error(inst.slave.setReal, [fmu.vr("newmark_step")], [2e-5])
        raises_error(inst.slave.setInteger, [fmu.vr("bearing_model")], [2])
        raises_error(inst.slave.setReal, [fmu.vr("output_speed")], [1.0])  # an output
        _, y = inst.run((4, H))
    finally:
        inst.free()
    assert_close_columns(y, _reference(fmu, 6)[2:], EXACT, "run after the rejected parameter changes")


def test_negative_and_zero_step(fmu, md):
    log = Logger()
    inst = fmu.new(logger=log, logging_on=True, inputs=INPUTS_T)
    try:
        inst.run((2, H))
        raises_error(inst.slave.doStep, inst.t, -H)
        raises_error(inst.slave.doStep, inst.t, 0.0)
        raises_error(inst.slave.doStep, inst.t, float("nan"))
        raises_error(inst.slave.doStep, inst.t, float("inf"))
        assert _logged_error(log, md)
        _, y = inst.run((4, H))
    finally:
        inst.free()
    assert_close_columns(y, _reference(fmu, 6)[2:], EXACT, "run after the rejected steps")


def test_terminate_twice(fmu):
    inst = fmu.new(inputs=INPUTS_T)
    try:
        _, first = inst.run((5, H))
        inst.slave.terminate()
        raises_error(inst.slave.terminate)
        # Terminated: the Get functions still work, doStep does not
        assert np.array_equal(inst.get(OUTPUTS), first[-1])
        raises_error(inst.slave.doStep, inst.t, H)
        # reset and a new run reproduce the first
        inst.slave.reset()
        inst.initialize(inputs=INPUTS_T)
        _, again = inst.run((5, H))
        inst.slave.terminate()
    finally:
        inst.free()
    assert_close_columns(again, first, EXACT, "after terminate twice and reset")


def test_out_of_sequence_calls_in_other_states(fmu):
    inst = fmu.new(initialize=False)
    try:
        raises_error(inst.slave.exitInitializationMode)  # not in initialisation mode
        raises_error(inst.slave.terminate)  # nothing to terminate yet
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        raises_error(inst.slave.enterInitializationMode)
        raises_error(inst.slave.setupExperiment, None, 0.0, None)
        inst.slave.exitInitializationMode()
        raises_error(inst.slave.exitInitializationMode)
        raises_error(inst.slave.enterInitializationMode)
        _, y = inst.run((3, H))
    finally:
        inst.free()
    assert_close_columns(y, _reference(fmu, 3, inputs={}), EXACT, "run after the rejected calls")


def test_wrong_guid_is_refused(fmu, md):
    from fmpy.fmi2 import FMU2Slave

    s = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=fmu.unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bad-guid")
    with pytest.raises(Exception, match="instantiate"):
        s.instantiate()
    s.freeLibrary()
    with fmu.new() as ok:
        ok.run((2, H))


def test_failure_inside_do_step_enters_the_error_state(fmu):
    """Journal bearings overloaded by a huge torque (eccentricity > 0.95 at the new
    operating point) fail inside fmi2DoStep: fmi2Error, then the Error state, where only
    the Get functions, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance are accepted."""
    params = {"bearing_model": 2}
    inputs = {"input_speed": 100.0, "input_torque": 100.0}
    with fmu.new(params=params, inputs=inputs) as ref:
        _, y_ref = ref.run((8, H))
    log = Logger()
    inst = fmu.new(params=params, inputs=inputs, logger=log, logging_on=True)
    try:
        inst.run((4, H))
        t4 = inst.t
        saved = inst.slave.getFMUstate()
        y4 = inst.get(OUTPUTS)
        inst.set({"input_torque": 10000.0})  # accepted: a finite value
        n_before = len(_logged_error(log))
        raises_error(inst.slave.doStep, t4, H)
        assert len(_logged_error(log)) > n_before, "the failure must be logged"
        # Error state
        raises_error(inst.slave.doStep, t4, H)
        raises_error(inst.slave.setReal, [fmu.vr("input_torque")], [100.0])
        out = inst.get(OUTPUTS)  # Get functions work
        assert np.array_equal(out, y4), "a failed step leaves the outputs of the last good step"
        s2 = inst.slave.getFMUstate()
        inst.slave.freeFMUstate(s2)
        # roll back and continue as if nothing happened
        inst.slave.setFMUstate(saved)
        inst.t = t4
        _, y = inst.run((4, H))
        assert_close_columns(y, y_ref[4:], EXACT, "after rolling back out of the Error state")
        # fmi2Reset from the Error state
        inst.set({"input_torque": 10000.0})
        raises_error(inst.slave.doStep, inst.t, H)
        inst.slave.reset()
        inst.initialize(params=params, inputs=inputs)
        _, y2 = inst.run((8, H))
        assert_close_columns(y2, y_ref, EXACT, "after reset out of the Error state")
        inst.slave.freeFMUstate(saved)
    finally:
        inst.free()
