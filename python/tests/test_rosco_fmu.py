"""ROSCO in closed loop with the torque-drive FMU of the 5 MW example
(NREL5MW_parallel_Torque.fmu, built by scripts/build-fmu): issue 8's acceptance run.

A 10 -> 15 m/s wind step at t = 10 s, 60 s simulated: after settling (t >= 40 s) the
generator speed is within 3 % of ROSCO's rated 122.91 rad/s, the electrical power is
5 MW +- 5 %, and the blades are pitched (region 3)."""

import os
from pathlib import Path

import numpy as np
import pytest

from drivetrain_cosim import FmuPlant, StepWind, run_closed_loop

REPO = Path(__file__).resolve().parents[2]
FMU = Path(os.environ.get("DRIVETRAIN_NREL5MW_TORQUE_FMU", REPO / "NREL5MW_parallel_Torque.fmu"))
RATED_GEN_SPEED = 122.90967  # rad/s, DISCON.IN PC_RefSpd


@pytest.fixture(scope="module")
def step_run(tmp_path_factory):
    if not FMU.is_file():
        pytest.fail(f"{FMU} not found: build it with scripts/build-fmu")
    wd = tmp_path_factory.mktemp("rosco_fmu")
    plant = FmuPlant(str(FMU))
    try:
        return run_closed_loop(plant, StepWind(10.0, 15.0, 10.0), t_end=60.0, dt=0.01, workdir=str(wd), settle_from=40.0)
    finally:
        plant.close()


def test_region3_regulation(step_run):
    ts, s = step_run
    print({k: s[k] for k in ("max_abs_speed_error_pct", "mean_power_w", "max_abs_power_error_pct", "mean_pitch_deg",
                             "speedup")})
    assert s["max_abs_speed_error_pct"] < 3.0
    assert abs(s["mean_power_w"] / 5.0e6 - 1.0) < 0.05 and s["max_abs_power_error_pct"] < 5.0
    assert s["min_pitch_deg"] > 1.0
    t = ts["time_s"]
    # Region 2 before the step: no pitch, the 10 m/s operating point.
    assert np.all(ts["pitch_deg"][t < 10.0] < 0.5)
    # The FMU's speeds, not an assumed ratio: generator/rotor = 97 (the model's teeth).
    ratio = ts["generator_speed_rad_s"][-1] / ts["rotor_speed_rad_s"][-1]
    assert abs(ratio / 97.0 - 1.0) < 0.01


def test_gearbox_loads_follow_the_torque(step_run):
    """Stage-1 mesh force RMS rises with the rotor torque from region 2 to region 3; every
    mesh force column is finite and positive (the meshes carry the drive in compression)."""
    ts, _ = step_run
    t = ts["time_s"]
    mesh_cols = [c for c in ts if c.startswith("mesh_") and c.endswith("_force_rms_n")]
    assert len(mesh_cols) == 3, mesh_cols
    for c in mesh_cols:
        assert np.all(np.isfinite(ts[c])) and np.all(ts[c] > 0)
    before = np.mean(ts[mesh_cols[0]][(t > 5) & (t < 10)])
    after = np.mean(ts[mesh_cols[0]][t > 40])
    torque_ratio = np.mean(ts["aero_torque_n_m"][t > 40]) / np.mean(ts["aero_torque_n_m"][(t > 5) & (t < 10)])
    assert after / before == pytest.approx(torque_ratio, rel=0.05)
