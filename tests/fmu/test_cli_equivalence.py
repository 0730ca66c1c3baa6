"""The FMU against the command-line tool: `drivetrain simulate` (same integrator, same
default model) and `drivetrain static` (the equilibrium the FMU starts from)."""

import json

import numpy as np
import pytest

from conftest import BEARING_NODES, DT, GEAR_NODES, H, assert_close_columns, raises_error

T_END = 0.2
NODES = GEAR_NODES + BEARING_NODES


def _cli_args(speed, torque, bearings="roller", mesh="cai", dt=DT, model=None, modes=0, rho=1.0):
    args = []
    if model:
        args += ["--model", model]
    args += ["simulate", "--speed", repr(speed), "--torque", repr(torque), "--t-end", repr(T_END),
             "--dt", repr(dt), "--nodes", ",".join(map(str, NODES)), "--dofs", "x,y,theta_z",
             "--start", "steady", "--bearings", bearings, "--mesh", mesh]
    if modes:
        args += ["--modes", str(modes), "--check-time", "0.01"]
    if rho < 1.0:
        args += ["--integrator", f"generalized-alpha:{rho!r}"]
    return args


CASES = {
    # id: (speed, torque, bearing_model, mesh_stiffness_model, newmark_step, reduced_modes[, integrator_rho_inf])
    "roller-T0": (100.0, 0.0, 1, 1, DT, 0),
    "roller-T100": (100.0, 100.0, 1, 1, DT, 0),
    "journal-T100": (100.0, 100.0, 2, 1, DT, 0),
    "roller-T100-mean-mesh": (100.0, 100.0, 1, 2, DT, 0),
    "roller-T50-dt2e-5": (100.0, 50.0, 1, 1, 2e-5, 0),
    # the reduced integrator: the FMU's run must be the CLI's `simulate --modes 40`
    "roller-T100-reduced40": (100.0, 100.0, 1, 1, DT, 40),
    "journal-T100-reduced40": (100.0, 100.0, 2, 1, DT, 40),
    # generalized-alpha: the FMU's integrator_rho_inf is the CLI's --integrator
    "roller-T100-galpha0.8": (100.0, 100.0, 1, 1, DT, 0, 0.8),
    "journal-T100-galpha0.5-dt2e-5": (100.0, 100.0, 2, 1, 2e-5, 0, 0.5),
}


@pytest.mark.parametrize("case", list(CASES))
def test_outputs_equal_cli_simulate(case, fmu, run_cli):
    speed, torque, bearing_model, mesh_model, dt, modes, *rest = CASES[case]
    rho = rest[0] if rest else 1.0
    csv = run_cli(_cli_args(speed, torque, "roller" if bearing_model == 1 else "journal",
                            "cai" if mesh_model == 1 else "mean", dt, modes=modes, rho=rho))
    t_csv = csv["time_s"]
    assert t_csv[0] == pytest.approx(dt, rel=1e-12), "CLI's first row is at t = dt"

    params = {"bearing_model": bearing_model, "mesh_stiffness_model": mesh_model, "newmark_step": dt,
              "reduced_modes": modes, "integrator_rho_inf": rho}
    names = ([f"gear_n{n}.{q}" for n in GEAR_NODES for q in ("x", "y", "theta_z")]
             + [f"bearing_n{n}.{q}" for n in BEARING_NODES for q in ("x", "y")]
             + ["mesh.force", "mesh.force_max", "mesh.force_rms", "mesh.stiffness", "mesh.deflection"]
             + [f"bearing_n{n}.r_max" for n in BEARING_NODES])
    with fmu.new(params=params, inputs={"input_speed": speed, "input_torque": torque}) as inst:
        steps = int(round(T_END / H))
        ts, ys = inst.run((steps, H), names)
    col = {n: ys[:, i] for i, n in enumerate(names)}

    # rows of the CSV at the communication points t = k h, and the internal steps in (t-h, t]
    per = int(round(H / dt))
    assert len(t_csv) == steps * per
    idx = np.arange(1, steps + 1) * per - 1
    assert np.allclose(t_csv[idx], ts, rtol=1e-12, atol=0)

    fmu_cols, cli_cols = [], []
    for n in GEAR_NODES:
        for q, c in (("x", "x_m"), ("y", "y_m"), ("theta_z", "theta_z_rad")):
            fmu_cols.append(col[f"gear_n{n}.{q}"])
            cli_cols.append(csv[f"node{n}_{c}"][idx])
    for n in BEARING_NODES:
        for q, c in (("x", "x_m"), ("y", "y_m")):
            fmu_cols.append(col[f"bearing_n{n}.{q}"])
            cli_cols.append(csv[f"node{n}_{c}"][idx])
    fmu_cols.append(col["mesh.force"])
    cli_cols.append(csv["mesh_force_n"][idx])
    assert_close_columns(np.array(fmu_cols).T, np.array(cli_cols).T, 1e-9, f"{case}: FMU vs CLI at comm points")

    # statistics over the internal steps of each communication step
    F = csv["mesh_force_n"].reshape(steps, per)
    assert_close_columns(col["mesh.force_max"], F.max(axis=1), 1e-9, f"{case}: mesh.force_max")
    assert_close_columns(col["mesh.force_rms"], np.sqrt(np.mean(F ** 2, axis=1)), 1e-9, f"{case}: mesh.force_rms")
    for n in BEARING_NODES:
        r = np.hypot(csv[f"node{n}_x_m"], csv[f"node{n}_y_m"]).reshape(steps, per)
        assert_close_columns(col[f"bearing_n{n}.r_max"], r.max(axis=1), 1e-9, f"{case}: bearing_n{n}.r_max")

    # mesh.force = mesh.stiffness * mesh.deflection
    assert_close_columns(col["mesh.force"], col["mesh.stiffness"] * col["mesh.deflection"], 1e-12,
                         f"{case}: force = k * deflection")
    if mesh_model == 2:
        assert np.ptp(col["mesh.stiffness"]) == 0.0, "constant mean mesh stiffness must not vary"
    else:
        assert np.ptp(col["mesh.stiffness"]) > 0.01 * np.mean(col["mesh.stiffness"]), "Cai stiffness must vary"


@pytest.mark.parametrize("bearing_model,torque", [(1, 0.0), (1, 100.0), (2, 100.0)])
def test_initial_state_is_the_static_equilibrium(bearing_model, torque, fmu, cli_json):
    """Without unbalance the steady start is the static equilibrium: outputs at t0 equal
    `drivetrain static` (positions, bearing forces = reactions, mesh deflection)."""
    bearings = "roller" if bearing_model == 1 else "journal"
    st = cli_json(["--bearings", bearings, "--torque", repr(torque), "static", "--speed", "100"])
    # At 1e-5 s: the drift bound below is round-off summed over the steps of 0.1 s
    # (1.1e-9 to 1.6e-9 at the default 2.5e-6 s, four times the steps).
    params = {"bearing_model": bearing_model, "unbalance_disk_n1": 0.0, "unbalance_disk_n56": 0.0,
              "newmark_step": 1e-5}
    with fmu.new(params=params, inputs={"input_speed": 100.0, "input_torque": torque}) as inst:
        scale_x = max(max(abs(b["x_m"]), abs(b["y_m"])) for b in st["bearings"])
        scale_f = max(max(abs(b["reaction_x_n"]), abs(b["reaction_y_n"])) for b in st["bearings"])
        for b in st["bearings"]:
            n = b["node"]
            x, y, fx, fy = inst.get([f"bearing_n{n}.x", f"bearing_n{n}.y", f"bearing_n{n}.fx", f"bearing_n{n}.fy"])
            assert abs(x - b["x_m"]) <= 1e-6 * scale_x, (n, x, b["x_m"])
            assert abs(y - b["y_m"]) <= 1e-6 * scale_x, (n, y, b["y_m"])
            assert abs(fx - b["reaction_x_n"]) <= 1e-6 * scale_f, (n, fx, b["reaction_x_n"])
            assert abs(fy - b["reaction_y_n"]) <= 1e-6 * scale_f, (n, fy, b["reaction_y_n"])
        # the bearings carry the weight
        fy_sum = sum(inst.get1(f"bearing_n{n}.fy") for n in BEARING_NODES)
        assert fy_sum == pytest.approx(st["weight_n"], rel=1e-6)
        m = st["meshes"][0]
        d = inst.get1("mesh.deflection")
        assert abs(d - m["deflection_m"]) <= 1e-6 * max(abs(m["deflection_m"]), 1e-9)
        # with no excitation (no unbalance, constant-in-time loads) the state stays put
        # apart from the Cai stiffness variation; with the mean stiffness it stays exactly
    params["mesh_stiffness_model"] = 2
    with fmu.new(params=params, inputs={"input_speed": 100.0, "input_torque": torque}) as inst:
        names = [f"bearing_n{n}.{q}" for n in BEARING_NODES for q in ("x", "y")]
        y0 = inst.get(names)
        f0 = inst.get1("mesh.force")
        _, ys = inst.run((20, H), names + ["mesh.force"])
        # positions relative to the largest static displacement (a column that is zero
        # at equilibrium, e.g. x at zero torque, has only round-off)
        drift = np.max(np.abs(ys[:, :-1] - y0)) / np.max(np.abs(y0))
        assert drift <= 1e-9, f"equilibrium must be stationary: drift {drift:.2e}"
        assert np.max(np.abs(ys[:, -1] - f0)) <= 1e-9 * max(abs(m["force_n"]), st["weight_n"])
        assert inst.get1("mesh.force") == pytest.approx(m["force_n"], rel=1e-6, abs=1e-6)
        assert inst.get1("mesh.stiffness") == pytest.approx(m["stiffness_n_m"], rel=1e-9)


def test_start_from_rest(fmu):
    names = ([f"bearing_n{n}.{q}" for n in BEARING_NODES for q in ("x", "y", "fx", "fy")]
             + [f"gear_n{n}.{q}" for n in GEAR_NODES for q in ("x", "y", "theta_z")] + ["mesh.deflection", "mesh.force"])
    with fmu.new(params={"start_at_equilibrium": False}, inputs={"input_torque": 100.0}) as inst:
        assert np.all(inst.get(names) == 0.0), "rest start: zero displacements and forces at t0"
        _, ys = inst.run((10, H), names)
        assert np.all(np.isfinite(ys))
        # gravity pulls the shafts down from rest
        assert inst.get1("bearing_n3.y") < 0


def test_gravity_and_unbalance_parameters(fmu):
    """No gravity, no unbalance, no torque: nothing excites the system (the Cai stiffness
    acts on a zero deflection), so every displacement stays exactly zero."""
    params = {"gravity": 0.0, "unbalance_disk_n1": 0.0, "unbalance_disk_n56": 0.0}
    names = [f"bearing_n{n}.{q}" for n in BEARING_NODES for q in ("x", "y", "fx", "fy", "r_max")] + [
        "mesh.deflection", "mesh.force", "mesh.force_rms", "mesh.force_max"]
    with fmu.new(params=params) as inst:
        assert np.all(np.abs(inst.get(names)) <= 1e-20)
        _, ys = inst.run((10, H), names)
        assert np.all(np.abs(ys) <= 1e-20)
    # unbalance only: the response is at shaft speed and grows with the unbalance
    params = {"gravity": 0.0, "unbalance_disk_n1": 1e-3, "unbalance_disk_n56": 0.0}
    with fmu.new(params=params) as a, fmu.new(params={**params, "unbalance_disk_n1": 2e-3}) as b:
        _, ya = a.run((20, H), ["bearing_n3.r_max"])
        _, yb = b.run((20, H), ["bearing_n3.r_max"])
        assert np.all(ya > 0)
        # linear system, steady start: doubling the unbalance doubles the response
        assert np.allclose(yb, 2 * ya, rtol=1e-9)


def test_generator_parameters_change_the_torsional_response(fmu, cli_json):
    """Closed form: at the static start, with no unbalance, the output shaft carries
    T_out = T_in / |eta_out| and the generator spring twists by T_out / k_gen; the
    shaft between gear 34 and the generator twists by the same amount in both runs,
    so theta_34(k_a) - theta_34(k_b) = sgn(eta_out) T_out (1/k_a - 1/k_b)
    (the output turns the other way: eta_out = -2.5 from the CLI's model summary)."""
    shafts = {s["name"]: s["speed_ratio"] for s in cli_json(["model"])["shafts"]}
    eta = shafts["output"]
    t_in, k_a, k_b = 100.0, 1e5, 2e5
    p = {"unbalance_disk_n1": 0.0, "unbalance_disk_n56": 0.0}
    with fmu.new(params=p, inputs={"input_torque": t_in}) as a, \
            fmu.new(params={**p, "generator_stiffness": k_b}, inputs={"input_torque": t_in}) as b:
        d = a.get1("gear_n34.theta_z") - b.get1("gear_n34.theta_z")
    want = np.sign(eta) * (t_in / abs(eta)) * (1 / k_a - 1 / k_b)
    # a linear static solve: agreement to solver round-off (measured 5e-15)
    assert d == pytest.approx(want, rel=1e-10), f"delta theta_34 {d:e} rad, closed form {want:e} rad"


def test_model_file_parameter(fmu, cli, run_cli, tmp_path):
    import subprocess

    dump = subprocess.run([cli, "model", "--dump"], capture_output=True, text=True, check=True).stdout
    model = json.loads(dump)
    same = tmp_path / "default.json"
    same.write_text(dump)

    names = ["gear_n23.x", "gear_n34.y", "bearing_n3.x", "mesh.force"]
    with fmu.new() as ref, fmu.new(params={"model_file": str(same)}) as inst:
        _, y_ref = ref.run((20, H), names)
        _, y = inst.run((20, H), names)
        assert_close_columns(y, y_ref, 1e-12, "model_file = the default model")

    # a stiffer bearing 3: the FMU follows the file, as the CLI with --model does
    stiff = json.loads(dump)
    b3 = next(b for b in stiff["bearings"] if b["node"] == 3)
    b3["linear"]["kxx_n_m"] *= 2
    b3["linear"]["kyy_n_m"] *= 2
    f_stiff = tmp_path / "stiff.json"
    f_stiff.write_text(json.dumps(stiff))
    csv = run_cli(["--model", str(f_stiff), "simulate", "--speed", "100", "--torque", "0", "--t-end", "0.1",
                   "--dt", "1e-5", "--nodes", "3", "--dofs", "x,y", "--start", "steady"])
    with fmu.new(params={"model_file": str(f_stiff), "newmark_step": 1e-5}) as inst:
        _, y = inst.run((20, H), ["bearing_n3.x", "bearing_n3.y"])
    idx = np.arange(1, 21) * 500 - 1
    assert_close_columns(y, np.array([csv["node3_x_m"][idx], csv["node3_y_m"][idx]]).T, 1e-9, "stiff model file")
    # and it is not the default model's response
    assert np.max(np.abs(y[:, 0] - y_ref[:, 2])) > 1e-3 * np.max(np.abs(y_ref[:, 2]))

    # a file without the packaged bearing node 3: error at fmi2ExitInitializationMode
    moved = json.loads(dump)
    next(b for b in moved["bearings"] if b["node"] == 3)["node"] = 4
    f_moved = tmp_path / "moved.json"
    f_moved.write_text(json.dumps(moved))
    for bad in (str(f_moved), str(tmp_path / "does-not-exist.json")):
        inst = fmu.new(initialize=False)
        try:
            inst.slave.setupExperiment(startTime=0.0)
            inst.set({"model_file": bad})
            inst.slave.enterInitializationMode()
            raises_error(inst.slave.exitInitializationMode)
        finally:
            inst.free()
    # the process and the library are still fine
    with fmu.new() as ok:
        ok.run((2, H), names)
