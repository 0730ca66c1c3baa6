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


def test_generalized_alpha_keeps_the_load_and_differs_from_newmark(fmu):
    """rho_inf = 0.8 against Newmark over 0.2 s: the mean mesh force (the
    transmitted load) and the twist agree to 1e-3; the instantaneous values
    differ by 1e-6 or more (the parameter reaches the integrator) and by no
    more than the unresolved band allows (a few % of the mesh force:
    docs/time_step.md, which the CLI comparison pins exactly)."""
    newmark, alpha = _mesh_force(fmu, 1.0), _mesh_force(fmu, 0.8)
    assert np.all(np.isfinite(alpha))
    for j, what in enumerate(("mesh.force", "gear_n23.theta_z")):
        mean = abs(newmark[:, j].mean())
        assert abs(alpha[:, j].mean() - newmark[:, j].mean()) < 1e-3 * mean, what
        d = np.abs(alpha[:, j] - newmark[:, j]).max() / np.abs(newmark[:, j]).max()
        assert 1e-6 < d < 0.05, (what, d)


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


def _cli_check_row(run_cli_text, name):
    """change_below_% of `name` in `simulate --check-dt`'s band table."""
    for line in run_cli_text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0] == name:
            return float(cells[3])
    raise AssertionError(f"{name} not in the check's table:\n{run_cli_text}")


def _fmu_check_row(messages, name):
    for _, _, m in messages:
        if "time-step check over the first" in m:
            return _cli_check_row(m, name)
    raise AssertionError(f"no time-step check in the log: {messages}")


def test_check_dt_logs_the_cli_checks_figures_and_warns(fmu, cli):
    """check_dt = 0.2 on the paper's operating point: the FMU's own check of
    its first 0.2 s (logEvents) gives the figures of `drivetrain simulate
    --check-dt` on the same 0.2 s (the same runs: 1e-9), flags the mesh
    force (7 % change below the split, docs/time_step.md) with a Warning,
    at newmark_step = 1e-5 s (the paper's step), and stays silent at the
    default, the step rule's 2.5e-6 s."""
    import subprocess
    out = subprocess.run([str(cli), "--torque", "100", "--bearings", "roller", "simulate", "--speed", "100",
                          "--t-end", "0.2", "--nodes", "3,27,30,54", "--dofs", "x,y", "--check-dt", "--out", "/dev/null"],
                         check=True, capture_output=True, text=True).stdout
    log = Logger()
    with fmu.new(params={"check_dt": 0.2, "newmark_step": 1e-5}, inputs={"input_speed": 100.0, "input_torque": 100.0},
                 logger=log, logging_on=True) as inst:
        inst.run((40, H), ["mesh.force"])
    for fmu_name, cli_name in (("mesh.force", "mesh_force_n"), ("bearing_n30.y", "node30_y_m"),
                               ("generator_shaft_torque", "generator_shaft_torque_n_m")):
        a, b = _fmu_check_row(log.messages, fmu_name), _cli_check_row(out, cli_name)
        assert abs(a - b) <= 0.01 + 1e-6 * b, (fmu_name, a, b)
    assert _fmu_check_row(log.messages, "mesh.force") > 1.0
    warnings = [m for s, _, m in log.messages if s == 1 and m.startswith("WARNING: mesh.force")]
    assert warnings, log.messages

    log = Logger()
    with fmu.new(params={"check_dt": 0.2}, inputs={"input_speed": 100.0, "input_torque": 100.0},
                 logger=log, logging_on=True) as inst:
        inst.run((40, H), ["mesh.force"])
    assert _fmu_check_row(log.messages, "mesh.force") < 1.0
    assert not [m for s, _, m in log.messages if m.startswith("WARNING:")], log.messages


def test_check_dt_refusals_name_the_value(fmu):
    for params, needle in (({"check_dt": 0.05}, "check_dt = 0.05"),
                           ({"check_dt": 0.2, "reduced_modes": 20}, "check_dt = 0.2 with reduced_modes = 20"),
                           ({"check_dt": 100.0}, "check_dt = 100")):
        log = Logger()
        inst = fmu.new(initialize=False, logger=log, logging_on=True)
        inst.slave.setupExperiment(startTime=0.0)
        inst.set(params)
        inst.slave.enterInitializationMode()
        raises_error(inst.slave.exitInitializationMode)
        assert any(needle in m for _, _, m in log.messages), (needle, log.messages)
        inst.free()
