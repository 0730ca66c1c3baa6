"""The turbine rotor FMU (issue 24, SPEC §14): a second slave of the same FMI
layer and library. Its outputs against the co-simulation package's rotor model
(the source of its table: ROSCO's Cq/Ct surface and the extension to feather),
the closed forms that tie them together, the direct feedthrough it declares, the
wind file, and the refusals.

The FMU interpolates the dense table (tip-speed ratio by 0.1, pitch by 0.5 deg)
bilinearly; the Python model is a cubic spline on ROSCO's table and the strip
model beyond 30 deg. Measured over 2000 random points of lambda 2-14 and pitch
-5-90 deg: Cq differs by at most 2.3e-4 (0.35 % of the rated 0.066), 1.5e-5 in
the median; at the table's nodes by rounding only."""

import math
import os

import numpy as np
import pytest
from fmpy import read_model_description

from conftest import ROTOR_FMU_PATH, Logger, raises_error

T_RATED = 4.18e6  # N.m, NREL 5-MW rated low-speed shaft torque
OUTS = ["aero_torque", "thrust", "tip_speed_ratio", "power_coefficient", "wind_speed_hub"]


@pytest.fixture(scope="module")
def model():
    from drivetrain_cosim.rotor import RotorModel, discon_perf_file, rosco_nrel5mw_dir
    return RotorModel(discon_perf_file(os.path.join(rosco_nrel5mw_dir(), "DISCON.IN")))


def outputs(rotor_fmu, wind, speed, pitch):
    with rotor_fmu.new(inputs={"wind_speed": wind, "rotor_speed": speed, "blade_pitch": pitch}) as inst:
        inst.step(0.01)
        return dict(zip(OUTS, inst.get(OUTS)))


def test_the_interface_declares_inputs_outputs_and_direct_feedthrough():
    md = read_model_description(str(ROTOR_FMU_PATH))
    assert md.coSimulation.modelIdentifier == "TurbineRotor"
    v = {x.name: x for x in md.modelVariables}
    for name, causality, unit in [("wind_speed", "input", "m/s"), ("rotor_speed", "input", "rad/s"),
                                  ("blade_pitch", "input", "rad"), ("aero_torque", "output", "N.m"),
                                  ("thrust", "output", "N"), ("wind_speed_hub", "output", "m/s"),
                                  ("rotor_radius", "parameter", "m"), ("air_density", "parameter", "kg/m3")]:
        assert (v[name].causality, v[name].unit) == (causality, unit), name
    assert float(v["rotor_radius"].start) == 63.0 and float(v["air_density"].start) == 1.225
    inputs = {v[n] for n in ("wind_speed", "rotor_speed", "blade_pitch")}
    for u in md.outputs:
        assert set(u.dependencies) == inputs, u.variable.name


def test_the_loads_are_the_python_rotor_models(rotor_fmu, model):
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(400):
        lam, pitch, wind = rng.uniform(2.0, 14.0), np.deg2rad(rng.uniform(-5.0, 90.0)), rng.uniform(4.0, 25.0)
        speed = lam * wind / 63.0
        y = outputs(rotor_fmu, wind, speed, pitch)
        k = 0.5 * 1.225 * math.pi * 63.0**3 * wind**2  # torque per unit Cq
        worst = max(worst, abs(y["aero_torque"] - model.torque(speed, pitch, wind)) / k)
        assert abs(y["tip_speed_ratio"] - lam) <= 1e-12 * lam
    print(f"rotor FMU vs RotorModel: Cq within {worst:.2e} over 400 random points (rated Cq 0.066)")
    # The bilinear grid's error against the spline (measured 2.3e-4 at most
    # over 2000 points, 1.5e-5 median; largest at lambda 12-14, pitch 19 deg).
    assert worst <= 1e-3, worst


def test_at_the_table_nodes_the_loads_are_the_models_to_rounding(rotor_fmu, model):
    # lambda = 7.0 and pitch 0 and 45 deg are nodes of the FMU's grid.
    for pitch_deg in (0.0, 45.0):
        wind, pitch = 11.0, math.radians(pitch_deg)
        speed = 7.0 * wind / 63.0
        y = outputs(rotor_fmu, wind, speed, pitch)
        k = 0.5 * 1.225 * math.pi * 63.0**2 * wind**2
        assert abs(y["aero_torque"] - k * 63.0 * model.cq(7.0, pitch)) <= 1e-9 * T_RATED
        assert abs(y["thrust"] - k * model.ct(7.0, pitch)) <= 1e-9 * abs(k * model.ct(7.0, pitch))


def test_power_is_torque_times_speed_and_torque_turns_negative_towards_feather(rotor_fmu):
    wind = 15.0
    speed = 1.2671
    torques = []
    for pitch_deg in range(0, 91, 5):
        y = outputs(rotor_fmu, wind, speed, math.radians(pitch_deg))
        p_aero = y["power_coefficient"] * 0.5 * 1.225 * math.pi * 63.0**2 * wind**3
        assert abs(y["aero_torque"] * speed - p_aero) <= 1e-9 * abs(p_aero) + 1e-3
        torques.append(y["aero_torque"])
    t = np.array(torques)
    # SPEC §13.6: torque falls as the blades pitch to feather and turns negative.
    assert t[0] > 0 and t[-1] < 0 and np.all(np.diff(t[6:]) < 0), t


def test_a_wind_file_replaces_the_input_at_the_communication_time(rotor_fmu, tmp_path):
    f = tmp_path / "wind folder é" / "ramp.csv"
    f.parent.mkdir()
    f.write_text("time_s,wind_m_s\n0,10\n1,15\n")
    with rotor_fmu.new(params={"wind_file": str(f)}, inputs={"wind_speed": 7.0, "rotor_speed": 1.0}) as inst:
        assert inst.get1("wind_speed_hub") == 10.0
        for k in range(1, 121):
            inst.step(0.01)
            want = 10.0 + 5.0 * min(k * 0.01, 1.0)
            assert abs(inst.get1("wind_speed_hub") - want) <= 1e-12 * want, k


def test_points_outside_the_table_are_counted_and_warned_once(rotor_fmu):
    log = Logger()
    with rotor_fmu.new(inputs={"wind_speed": 3.0, "rotor_speed": 1.2671, "blade_pitch": 0.0}, logger=log,
                       logging_on=True) as inst:
        vr = [rotor_fmu.vr("clamped_samples")]
        for _ in range(3):
            inst.step(0.01)  # lambda = 26.6: beyond the grid's 20
        assert inst.slave.getInteger(vr) == [3]
        inst.set({"wind_speed": 10.0})
        inst.step(0.01)
        assert inst.slave.getInteger(vr) == [3]
    warnings = [m for _, s, m in log.messages if "outside the rotor table" in m]
    assert len(warnings) == 1, log.messages


def test_bad_inputs_and_files_are_refused_by_name_and_the_instance_stays_usable(rotor_fmu, tmp_path):
    log = Logger()
    with rotor_fmu.new(logger=log, logging_on=True) as inst:
        for name, value in [("wind_speed", 0.0), ("wind_speed", -3.0), ("wind_speed", float("nan")),
                            ("rotor_speed", float("inf")), ("blade_pitch", float("nan"))]:
            raises_error(inst.set, {name: value})
            assert any(name in m for _, _, m in log.messages[-1:]), (name, log.messages[-1:])
        inst.step(0.01)
        assert math.isfinite(inst.get1("aero_torque"))
        raises_error(inst.set, {"rotor_radius": 70.0})  # a fixed parameter after initialisation
    for text, what in [(None, "No such file"), ("t,v\n0,1\n", "header"), ("time_s,wind_m_s\n0,-2\n", "must be > 0")]:
        f = tmp_path / "w.csv"
        if text is None:
            f = tmp_path / "missing.csv"
        else:
            f.write_text(text)
        log = Logger()
        with rotor_fmu.new(initialize=False, logger=log, logging_on=True) as inst:
            inst.slave.setupExperiment(startTime=0.0)
            inst.set({"wind_file": str(f)})
            inst.slave.enterInitializationMode()
            raises_error(inst.slave.exitInitializationMode)
            assert any("wind_file" in m or "wind file" in m for _, _, m in log.messages) and \
                any(what in m for _, _, m in log.messages), (what, log.messages)


def test_a_state_restores_and_serializes(rotor_fmu, tmp_path):
    f = tmp_path / "w.csv"
    f.write_text("time_s,wind_m_s\n0,8\n2,14\n")
    with rotor_fmu.new(params={"wind_file": str(f)}, inputs={"rotor_speed": 1.1, "blade_pitch": 0.05}) as inst:
        for _ in range(30):
            inst.step(0.01)
        s = inst.slave.getFMUstate()
        blob = inst.slave.serializeFMUstate(s)
        t0 = inst.t
        _, a = inst.run((20, 0.01), OUTS)
        inst.slave.setFMUstate(inst.slave.deSerializeFMUstate(blob))
        inst.t = t0
        _, b = inst.run((20, 0.01), OUTS)
        inst.slave.freeFMUstate(s)
    assert np.array_equal(a, b)
