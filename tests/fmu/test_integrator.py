"""The FMU's internal integrator (issue 22): `integrator_rho_inf` (1 = Newmark
average acceleration, below 1 generalized-alpha) is a declared parameter; a
dissipative run differs from Newmark's only in what the step cannot resolve;
a saved state continues bit for bit; bad values are refused by name. (The
FMU against `drivetrain simulate --integrator` is in test_cli_equivalence.)"""

import numpy as np

from conftest import H, Logger, raises_error


def test_integrator_rho_inf_is_a_parameter_defaulting_to_newmark(fmu, torque_fmu):
    for f in (fmu, torque_fmu):
        v = f.vars["integrator_rho_inf"]
        assert (v.causality, v.variability, v.type, float(v.start)) == ("parameter", "fixed", "Real", 1.0)
    with fmu.new() as inst:
        assert inst.get1("integrator_rho_inf") == 1.0


def _mesh_force(fmu, rho, steps=40):
    with fmu.new(params={"integrator_rho_inf": rho}, inputs={"input_speed": 100.0, "input_torque": 100.0}) as inst:
        _, y = inst.run((steps, H), ["mesh.force", "gear_n23.theta_z"])
    return y


def test_generalized_alpha_changes_only_the_unresolved_part(fmu):
    """At the communication points (200 Hz, far below the modes the default
    1e-5 s step resolves) rho_inf = 0.8 and Newmark agree to 0.5 % of the
    mesh force and the twist; they are not the same run (1e-6 or more apart),
    so the parameter reaches the integrator."""
    newmark, alpha = _mesh_force(fmu, 1.0), _mesh_force(fmu, 0.8)
    assert np.all(np.isfinite(alpha))
    for j, what in enumerate(("mesh.force", "gear_n23.theta_z")):
        scale = np.abs(newmark[:, j]).max()
        d = np.abs(alpha[:, j] - newmark[:, j]).max() / scale
        assert 1e-6 < d < 5e-3, (what, d)


def test_a_saved_state_continues_bit_for_bit_under_generalized_alpha(fmu):
    names = ["mesh.force", "gear_n23.x", "bearing_n3.fy"]
    with fmu.new(params={"integrator_rho_inf": 0.6}, inputs={"input_speed": 100.0, "input_torque": 100.0}) as inst:
        inst.run((5, H), names)
        state = inst.slave.getFMUstate()
        blob = inst.slave.serializeFMUstate(state)
        t_save = inst.t
        _, ref = inst.run((10, H), names)
        inst.slave.setFMUstate(inst.slave.deSerializeFMUstate(blob))
        inst.t = t_save
        _, again = inst.run((10, H), names)
        inst.slave.freeFMUstate(state)
    assert np.array_equal(ref, again)


def test_bad_rho_inf_and_reduced_order_are_refused_by_name(fmu):
    for bad in (1.5, -0.1):
        log = Logger()
        inst = fmu.new(initialize=False, logger=log, logging_on=True)
        inst.slave.setupExperiment(startTime=0.0)
        raises_error(inst.set, {"integrator_rho_inf": bad})
        assert any(f"integrator_rho_inf = {bad}" in m for _, _, m in log.messages), log.messages
        inst.free()
    log = Logger()
    inst = fmu.new(initialize=False, logger=log, logging_on=True)
    inst.slave.setupExperiment(startTime=0.0)
    inst.set({"integrator_rho_inf": 0.8, "reduced_modes": 20})
    inst.slave.enterInitializationMode()
    raises_error(inst.slave.exitInitializationMode)
    assert any("integrator_rho_inf = 0.8" in m and "reduced_modes = 20" in m for _, _, m in log.messages), log.messages
    inst.free()
