"""The whole turbine in standard FMI masters (issue 24): rotor, drivetrain and
ROSCO controller FMUs wired in an SSP (``python -m drivetrain_cosim turbine``),
run by ecos (ecospy, from the SSP) and by the FMU Manipulation Toolbox's
container (the three FMUs inside one FMU, run by fmpy), against the package's
own Python loop on the same FMUs, wind and communication step. The settled
generator speed, power and pitch must agree within 0.1 %; the RMS differences
of the traces (the masters order their calls differently, see
drivetrain_cosim.turbine) are reported in summary.json."""

import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from conftest import CONTROLLER_FMU_PATH, NREL5MW_TORQUE_FMU_PATH, PLANETARY_TORQUE_FMU_PATH, ROTOR_FMU_PATH

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
SETTLED = ("generator_speed_rad_s", "power_w", "pitch_deg")
TOLERANCE_PCT = 0.1  # SPEC §14


def turbine(tmp, drivetrain, wind, t_end, settle_from, *extra):
    out = os.path.join(tmp, "out")
    ssp = os.path.join(tmp, "turbine.ssp")
    r = subprocess.run([sys.executable, "-m", "drivetrain_cosim", "turbine", "--drivetrain", str(drivetrain),
                        "--rotor", str(ROTOR_FMU_PATH), "--controller", str(CONTROLLER_FMU_PATH), "--wind", wind,
                        "--t-end", str(t_end), "--settle-from", str(settle_from), "--ssp", ssp, "--out", out, *extra],
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    with open(os.path.join(out, "summary.json")) as fh:
        return ssp, out, json.load(fh)


@pytest.fixture(scope="module")
def step(tmp_path_factory):
    """The 10 -> 15 m/s step at 10 s, parallel drivetrain, 60 s."""
    return turbine(str(tmp_path_factory.mktemp("step")), NREL5MW_TORQUE_FMU_PATH, "step:10:15:10", 60, 40)


@pytest.fixture(scope="module")
def kaimal(tmp_path_factory):
    """120 s of IEC Kaimal turbulence at 15 m/s (seed 1), parallel drivetrain."""
    return turbine(str(tmp_path_factory.mktemp("kaimal")), NREL5MW_TORQUE_FMU_PATH, "kaimal:15:1", 120, 60)


@pytest.fixture(scope="module")
def planetary_step(tmp_path_factory):
    """The step on the planetary drivetrain (the SSP's variant)."""
    return turbine(str(tmp_path_factory.mktemp("planetary")), PLANETARY_TORQUE_FMU_PATH, "step:10:15:10", 60, 40)


def test_the_ssp_wires_the_three_fmus_and_carries_its_start_and_wind(step):
    ssp, _, _ = step
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
        root = ET.fromstring(z.read("SystemStructure.ssd"))
        with zipfile.ZipFile(z.open("resources/rotor.fmu")) as rotor:
            wind = np.loadtxt(rotor.open("resources/wind.csv"), delimiter=",", skiprows=1)
    assert {"SystemStructure.ssd", "resources/rotor.fmu", "resources/drivetrain.fmu",
            "resources/controller.fmu"} <= names
    assert root.get("version") == "1.0"
    comps = {c.get("name"): c for c in root.iter(SSD + "Component")}
    assert set(comps) == {"rotor", "drivetrain", "controller"}
    kinds = {(c, k.get("name")): k.get("kind") for c, e in comps.items() for k in e.iter(SSD + "Connector")}
    conns = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.iter(SSD + "Connection")]
    assert len(conns) == 7
    for a, pa, b, pb in conns:
        assert (kinds[(a, pa)], kinds[(b, pb)]) == ("output", "input"), (a, pa, b, pb)
    # every input of the loop is driven exactly once
    ends = [(b, pb) for _, _, b, pb in conns]
    assert len(ends) == len(set(ends))
    start = {c: {p.get("name"): next(iter(p)).get("value") for p in e.iter(SSV + "Parameter")} for c, e in comps.items()}
    assert start["rotor"]["wind_file"] == "wind.csv"
    # the start is the operating point of the first wind sample: the torque balances at ratio 97
    d = start["drivetrain"]
    assert float(d["rotor_torque"]) / float(d["generator_torque"]) == pytest.approx(97.0, rel=1e-12)
    assert float(start["controller"]["wind_speed"]) == wind[0, 1] == 10.0
    # the record is the step, sampled at the communication step
    assert np.allclose(np.diff(wind[:, 0]), 0.01) and wind[-1, 0] >= 60.0
    assert np.all(wind[wind[:, 0] < 9.995, 1] == 10.0) and np.all(wind[wind[:, 0] > 10.005, 1] == 15.0)


@pytest.mark.parametrize("case", ["step", "kaimal", "planetary_step"])
def test_ecos_and_the_container_settle_where_the_python_loop_does(case, request):
    _, _, summary = request.getfixturevalue(case)
    masters = summary["masters"]
    assert set(masters) == {"python", "ecos", "container"}
    for m in ("ecos", "container"):
        for k in SETTLED:
            d = masters[m]["settled_difference_pct"][k]
            assert abs(d) < TOLERANCE_PCT, f"{case}: {m} settled {k} differs by {d:+.4f} % from the Python loop"


def test_the_step_moves_the_turbine_to_rated_power_and_pitch(step):
    """What the agreement is about: above rated, at 15 m/s, ROSCO holds the
    rated generator speed and power with the blades pitched."""
    s = step[2]["masters"]["python"]["settled"]
    assert s["generator_speed_rad_s"] == pytest.approx(122.90967, rel=1e-3)
    assert s["power_w"] == pytest.approx(5.0e6, rel=1e-3)
    assert 8.0 < s["pitch_deg"] < 13.0


def test_the_gauss_seidel_container_follows_the_python_loop_closer_than_jacobi_ecos(step, kaimal):
    """The container (controller, rotor, drivetrain in turn) uses each
    command in the step it is computed for, as the Python loop does; ecos
    (Jacobi) applies it a step later: its traces differ more."""
    for _, _, summary in (step, kaimal):
        e, c = summary["masters"]["ecos"]["rms_difference"], summary["masters"]["container"]["rms_difference"]
        for k in ("generator_speed_rad_s", "pitch_deg"):
            assert 0.0 < c[k] < e[k], (k, c[k], e[k])


def test_each_master_writes_its_traces_and_the_figure(step):
    _, out, summary = step
    for m in ("python", "ecos", "container"):
        data = np.genfromtxt(os.path.join(out, f"{m}.csv"), delimiter=",", names=True)
        assert len(data) == 6001 and np.all(np.isfinite(data["generator_speed_rad_s"]))
        assert summary["masters"][m]["wall_s"] > 0.0
    assert os.path.getsize(os.path.join(out, "masters.png")) > 20000


def test_a_drivetrain_fmu_in_the_speed_drive_is_refused_by_name(tmp_path):
    speed_fmu = str(NREL5MW_TORQUE_FMU_PATH).replace("_Torque.fmu", ".fmu")
    r = subprocess.run([sys.executable, "-m", "drivetrain_cosim", "turbine", "--drivetrain", speed_fmu,
                        "--rotor", str(ROTOR_FMU_PATH), "--controller", str(CONTROLLER_FMU_PATH),
                        "--ssp", str(tmp_path / "x.ssp"), "--ssp-only"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 2
    assert "torque-drive" in r.stderr and speed_fmu in r.stderr


def test_the_python_loop_can_take_the_rotor_fmu_as_its_rotor(tmp_path):
    """``rosco --rotor-fmu``: the loop's aerodynamic torque is the rotor FMU's
    (the masters' rotor), not the package's rotor model it is sampled from."""
    import os as _os

    from drivetrain_cosim.rotor import RotorModel, discon_perf_file, rosco_nrel5mw_dir
    from drivetrain_cosim.turbine import FmuRotor

    out = tmp_path / "loop"
    r = subprocess.run([sys.executable, "-m", "drivetrain_cosim", "rosco", "--rigid", "--rotor-fmu", str(ROTOR_FMU_PATH),
                        "--wind", "kaimal:15:2", "--t-end", "10", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    d = np.genfromtxt(out / "rosco_closed_loop.csv", delimiter=",", names=True)
    fmu = FmuRotor(str(ROTOR_FMU_PATH))
    model = RotorModel(discon_perf_file(_os.path.join(rosco_nrel5mw_dir(), "DISCON.IN")))
    try:
        rows = range(0, len(d), 50)
        via_fmu = np.array([fmu.torque(d["rotor_speed_rad_s"][k], np.deg2rad(d["pitch_deg"][k]), d["wind_m_s"][k])
                            for k in rows])
        via_model = np.array([model.torque(d["rotor_speed_rad_s"][k], np.deg2rad(d["pitch_deg"][k]), d["wind_m_s"][k])
                              for k in rows])
    finally:
        fmu.close()
    logged = d["aero_torque_n_m"][list(rows)]
    # the CSV holds 10 significant digits; its inputs too
    np.testing.assert_allclose(via_fmu, logged, rtol=1e-8)
    assert np.max(np.abs(via_model / logged - 1.0)) > 1e-6
