"""`drivetrain fmu --model FILE` packages another model (SPEC §9): the variable table, the
XML and the GUID follow from the file's bearings, gears and meshes; with more than one
mesh the mesh outputs are named mesh_n<i>_n<j>.*."""

import copy
import json
import subprocess

import numpy as np
import pytest

import fmpy
from fmpy.validation import validate_fmu

from conftest import H, FmuFactory, assert_close_columns


@pytest.fixture(scope="module")
def three_shaft(cli, tmp_path_factory):
    """The default model plus a third shaft driven by gear 34 (gear at node 62, roller
    bearings at nodes 58 and 83), packaged as its own FMU."""
    d = tmp_path_factory.mktemp("three_shaft")
    model = json.loads(subprocess.run([cli, "model", "--dump"], capture_output=True, text=True, check=True).stdout)
    shaft = copy.deepcopy(model["shafts"][1])
    shaft["name"] = "third"
    shaft["axis_x_m"] = 0.105 + 0.03 + 0.03  # centre distance of two 60 mm gears
    model["shafts"].append(shaft)
    gear = copy.deepcopy(next(g for g in model["gears"] if g["node"] == 34))
    gear["node"] = 62
    model["gears"].append(gear)
    template = next(b for b in model["bearings"] if b["node"] == 30)
    for n in (58, 83):
        b = copy.deepcopy(template)
        b["node"] = n
        model["bearings"].append(b)
    model["meshes"].append({"driver_node": 34, "driven_node": 62, "driver_hand": "left", "damping_n_s_m": 0.0})
    model_file = d / "three_shaft.json"
    model_file.write_text(json.dumps(model, indent=1))
    fmu_file = d / "ThreeShaft.fmu"
    r = subprocess.run([cli, "fmu", "--model", str(model_file), "--out", str(fmu_file)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    unzip = d / "unzip"
    fmpy.extract(str(fmu_file), unzipdir=str(unzip))
    md = fmpy.read_model_description(str(fmu_file))
    return {"model": str(model_file), "fmu": str(fmu_file), "md": md, "factory": FmuFactory(md, str(unzip))}


def test_custom_fmu_validates_and_names_follow_the_model(three_shaft, md):
    assert validate_fmu(three_shaft["fmu"]) == []
    cmd = three_shaft["md"]
    assert cmd.guid != md.guid, "the GUID must follow the interface"
    outputs = {v.name for v in cmd.modelVariables if v.causality == "output"}
    expected = {f"bearing_n{n}.{q}" for n in (3, 27, 30, 54, 58, 83) for q in ("x", "y", "fx", "fy", "r_max")}
    expected |= {f"gear_n{n}.{q}" for n in (23, 34, 62) for q in ("x", "y", "theta_z")}
    expected |= {f"mesh_n{i}_n{j}.{q}" for i, j in ((23, 34), (34, 62))
                 for q in ("deflection", "force", "stiffness", "force_rms", "force_max")}
    expected |= {"output_speed", "input_shaft_torque", "generator_shaft_torque", "generator_torque"}
    assert outputs == expected


def test_custom_fmu_equals_cli_with_the_model(three_shaft, run_cli):
    f = three_shaft["factory"]
    n = 20
    csv = run_cli(["--model", three_shaft["model"], "simulate", "--speed", "100", "--torque", "100",
                   "--t-end", repr(n * H), "--dt", "1e-5", "--nodes", "62,58,34", "--dofs", "x,y,theta_z",
                   "--start", "steady"])
    names = ["gear_n62.x", "gear_n62.y", "gear_n62.theta_z", "bearing_n58.x", "bearing_n58.y",
             "gear_n34.theta_z", "mesh_n23_n34.force", "mesh_n34_n62.force"]
    # the CLI's --dt 1e-5 (the model carries the step rule's 2.5e-6 s)
    with f.new(params={"newmark_step": 1e-5}, inputs={"input_speed": 100.0, "input_torque": 100.0}) as inst:
        _, y = inst.run((n, H), names)
    idx = np.arange(1, n + 1) * 500 - 1
    cli_cols = np.array([csv["node62_x_m"][idx], csv["node62_y_m"][idx], csv["node62_theta_z_rad"][idx],
                         csv["node58_x_m"][idx], csv["node58_y_m"][idx], csv["node34_theta_z_rad"][idx]]).T
    assert_close_columns(y[:, :6], cli_cols, 1e-9, "three-shaft FMU vs CLI")
    # the CLI's mesh_force_n is the first mesh's force
    assert_close_columns(y[:, 6], csv["mesh_force_n"][idx], 1e-9, "first mesh force vs CLI")
    # torque balance of shaft 3, which has no load: its mesh transmits no mean torque,
    # so the second mesh's mean force is only what the gears' weight and vibration put
    # along its line of action (measured 4.0 N against 1636 N on the loaded mesh); a
    # mesh wrongly given the train's torque would carry about as much as the first
    assert abs(y[:, 7].mean()) < 0.01 * abs(y[:, 6].mean()), (y[:, 7].mean(), y[:, 6].mean())
    assert np.std(y[:, 7]) > 0, "the second mesh must still vibrate"


def test_two_fmus_in_one_process(three_shaft, fmu):
    """Two different FMUs (two copies of the library) side by side."""
    with three_shaft["factory"].new() as a, fmu.new() as b:
        a.run((3, H), ["gear_n62.x"])
        b.run((3, H), ["gear_n34.x"])
