"""The reduced-order integrator behind the FMU (parameter reduced_modes, issue 10).

That the FMU's reduced run is the library's (`drivetrain simulate --modes 40`, to
1e-9) is checked in test_cli_equivalence.py, and the library reports that run's
error against the full order output by output (`reduction_error`, checked in
tests/time_response.rs): it differs from output to output (0.1-2 % of the
fluctuation at the gears' x and y, about 20 % at the stiffly held bearings, more
than 100 % for the mesh force), so no single budget is asserted here beyond the
static load path: the mean mesh force to 1e-3."""

import numpy as np

from conftest import H, Logger, raises_error

OUTS = ["gear_n23.x", "gear_n23.y", "gear_n34.x", "bearing_n3.x", "mesh.force", "mesh.force_rms"]
INPUTS = {"input_speed": 100.0, "input_torque": 100.0}


def _run(fmu, modes, steps=100, logger=None):
    with fmu.new(params={"reduced_modes": modes}, inputs=INPUTS, logger=logger, logging_on=logger is not None) as inst:
        _, y = inst.run((steps, H), OUTS)
    return y


def test_reduced_modes_is_a_parameter_of_both_drives_defaulting_to_full_order(fmu, torque_fmu):
    v = fmu.vars["reduced_modes"]
    assert (v.causality, v.variability, v.type, int(v.start)) == ("parameter", "fixed", "Integer", 0)
    assert int(v.min) == 0
    # the torque drive has it too: the train's rigid rotation is a basis vector
    t = torque_fmu.vars["reduced_modes"]
    assert (t.causality, t.variability, t.type, int(t.start)) == ("parameter", "fixed", "Integer", 0)


def test_reduced_run_logs_its_cut_off_and_keeps_the_static_load_path(fmu):
    log = Logger()
    full = _run(fmu, 0)
    red = _run(fmu, 40, logger=log)
    lines = [m for _, c, m in log.messages if c == "logEvents" and m.startswith("reduced order:")]
    assert lines and "40 modes (cut-off 2272.1 Hz) + 8 static vectors = 48 DOFs of 280" in lines[0], lines
    # the mean mesh force (the static load path) is kept; its fluctuation is not (see module doc)
    k = OUTS.index("mesh.force")
    assert abs(red[20:, k].mean() - full[20:, k].mean()) <= 1e-3 * abs(full[20:, k].mean())


def test_reduced_state_serializes_and_continues(fmu):
    with fmu.new(params={"reduced_modes": 40}, inputs=INPUTS) as inst:
        inst.run((7, H), OUTS)
        s = inst.slave.getFMUstate()
        blob = inst.slave.serializeFMUstate(s)
        inst.slave.freeFMUstate(s)
        t1 = inst.t
        _, cont = inst.run((10, H), OUTS)
    with fmu.new(params={"reduced_modes": 40}, inputs=INPUTS) as other:
        s = other.slave.deSerializeFMUstate(blob)
        other.slave.setFMUstate(s)
        other.slave.freeFMUstate(s)
        other.t = t1
        _, y = other.run((10, H), OUTS)
    # the saved full state lies in the basis, so its projection recovers the
    # reduced state to rounding: the continuation agrees to 1e-9 of each output
    scale = np.max(np.abs(cont), axis=0)
    assert np.all(np.abs(y - cont) <= 1e-9 * scale), np.max(np.abs(y - cont) / scale, axis=0)


def test_reduced_modes_out_of_range_is_refused(fmu):
    with fmu.new(initialize=False) as inst:
        raises_error(inst.set, {"reduced_modes": -1})
        inst.set({"reduced_modes": 280})
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        raises_error(inst.slave.exitInitializationMode)
