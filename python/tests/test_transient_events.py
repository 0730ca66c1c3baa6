"""Transient load cases (issue 21, SPEC §13.6) without an FMU: the event
fields and their refusals, the rotor table extended to feather, the HSS
brake's stick-slip rule, and the shutdown in the closed loop on the rigid
drivetrain."""

import hashlib
import json
import os

import numpy as np
import pytest
from scipy.interpolate import RectBivariateSpline

from drivetrain_cosim import ConstantWind, RigidPlant, run_closed_loop
from drivetrain_cosim.events import (FrictionBrake, ShutdownSettings, TransientEvent, brake_capacity, parse_event,
                                     shutdown_pitch_deg)
from drivetrain_cosim.loadcase import LoadCase
from drivetrain_cosim.rotor import RotorModel, read_airfoil_polar, rosco_nrel5mw_dir
from drivetrain_cosim.sweep import dlc23_cases, dlc51_cases, read_cases_csv

PERF = os.path.join(rosco_nrel5mw_dir(), "Cp_Ct_Cq.NREL5MW.txt")
RATED_ROTOR_SPEED = 1.2671  # rad/s, 12.1 rpm
T_BRAKE, RAMP, RATE = 28_116.2, 0.6, 8.0  # N m, s, deg/s (NREL 5-MW ServoDyn, Jonkman et al. 2009)


# -- event fields ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("fields, message", [
    (dict(event="crash", event_time=3.0), r"load case event = 'crash': unknown event"),
    (dict(event="estop"), r"load case event_time = None s: event 'estop' needs a finite event time"),
    (dict(event="estop", event_time=60.0), r"load case event_time = 60.0 s: outside the case"),
    (dict(event="grid_loss", event_time=75.0), r"load case event_time = 75.0 s: outside the case"),
    (dict(event="estop", event_time=0.0), r"load case event_time = 0.0 s: outside the case"),
    (dict(event="estop", event_time=-1.0), r"load case event_time = -1.0 s: outside the case"),
    (dict(event="estop", event_time=float("inf")), r"load case event_time = inf s"),
    (dict(event="grid_loss", event_time=10.0, brake_delay=-0.5), r"load case brake_delay = -0.5 s: must be finite and >= 0"),
    (dict(event="grid_loss", event_time=10.0, brake_delay=float("nan")), r"load case brake_delay = nan s"),
    (dict(event_time=5.0), r"load case event_time = 5.0 s given without an event"),
    (dict(brake_delay=1.0), r"load case brake_delay = 1.0 s given without an event"),
    (dict(event="estop", event_time="soon"), r"load case event_time = 'soon': not a number"),
])
def test_event_fields_are_refused_naming_field_and_value(fields, message):
    with pytest.raises(ValueError, match=message):
        LoadCase(12.0, 1, duration=60.0, fmu="x.fmu", **fields)


def test_event_refusals_outside_a_load_case(tmp_path):
    with pytest.raises(ValueError, match=r"--event 'stop@3': expected estop@T or grid_loss@T"):
        parse_event("stop@3")
    with pytest.raises(ValueError, match=r"--event 'estop@x': event time 'x'"):
        parse_event("estop@x")
    with pytest.raises(ValueError, match=r"brake_delay = -1.0 s"):
        parse_event("grid_loss@3", -1.0)
    with pytest.raises(ValueError, match=r"--brake-delay 0.5 s given without --event"):
        parse_event("none", 0.5)
    with pytest.raises(ValueError, match=r"event_time = 40.0 s: outside the case \(need 0 < event_time < duration 20.0 s\)"):
        run_closed_loop(RigidPlant(), ConstantWind(12.0), t_end=20.0, workdir=str(tmp_path),
                        event=TransientEvent("estop", 40.0))
    table = tmp_path / "cases.csv"
    table.write_text("wind_speed,seed,event,event_time,brake_delay\n12,1,estop,30,\n12,1,grid_loss,30,-2\n")
    with pytest.raises(ValueError, match=r"cases.csv:3: load case brake_delay = -2.0 s"):
        read_cases_csv(str(table), {"duration": 60.0, "fmu": "x.fmu"})
    from drivetrain_cosim.cli import main
    assert main(["rosco", "--rigid", "--t-end", "10", "--event", "estop@12", "--out", str(tmp_path / "r")]) == 2


def test_a_normal_case_keeps_its_identity_and_events_get_their_own():
    case = LoadCase(8.0, 1, duration=3.0, transient=1.0, fmu="x.fmu")
    # the digest of the fields a case had before the event fields existed
    old = {"wind_speed": 8.0, "seed": 1, "duration": 3.0, "i_ref": 0.14, "dt": 0.01, "transient": 1.0,
           "fmu": "x.fmu", "fmu_parameters": {}}
    digest = hashlib.sha256(json.dumps(old, sort_keys=True).encode()).hexdigest()[:12]
    assert case.case_id == f"v08.00_s1_{digest}" == "v08.00_s1_a86bbf690414"
    estop = LoadCase(8.0, 1, duration=60.0, fmu="x.fmu", event="estop", event_time=30.0)
    late = LoadCase(8.0, 1, duration=60.0, fmu="x.fmu", event="estop", event_time=30.0, brake_delay=0.5)
    grid = LoadCase(8.0, 1, duration=60.0, fmu="x.fmu", event="grid_loss", event_time=30.0)
    assert len({estop.case_id, late.case_id, grid.case_id}) == 3
    assert estop.case_id.startswith("v08.00_s1_estop30_")
    assert LoadCase.from_dict(late.as_dict()) == late and LoadCase.from_dict(late.as_dict()).case_id == late.case_id
    assert estop.transient_event().brake_start == 30.0 and late.transient_event().brake_start == 30.5
    assert grid.transient_event().brake_start is None


def test_case_table_and_dlc_tables_carry_the_events(tmp_path):
    table = tmp_path / "cases.csv"
    table.write_text("wind_speed,seed,event,event_time,brake_delay\n12,1,,,\n12,1,estop,30,\n25,2,grid_loss,20,1.5\n")
    a, b, c = read_cases_csv(str(table), {"duration": 60.0, "fmu": "x.fmu"})
    assert (a.event, a.event_time, a.brake_delay) == ("none", None, None)
    assert (b.event, b.event_time, b.brake_delay) == ("estop", 30.0, None)
    assert (c.event, c.event_time, c.brake_delay) == ("grid_loss", 20.0, 1.5)
    for cases, event in ((dlc23_cases("x.fmu", seeds=(1,)), "grid_loss"), (dlc51_cases("x.fmu", seeds=(1, 2)), "estop")):
        assert sorted({c.wind_speed for c in cases}) == [9.4, 13.4, 25.0]  # V_r -+ 2 m/s (V_r 11.4) and V_out
        fields = {(c.event, c.event_time, c.brake_delay, c.duration, c.transient) for c in cases}
        assert fields == {(event, 30.0, None, 60.0, 10.0)}


# -- rotor beyond the table -----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def rotor():
    return RotorModel(PERF)


def test_the_table_region_is_unchanged(rotor):
    from rosco.toolbox.utilities import load_from_txt

    pitch, tsr, _, _, cq = load_from_txt(PERF)
    spline = RectBivariateSpline(pitch, tsr, cq.T)  # the interpolant of the table before the extension
    rng = np.random.default_rng(3)
    for p, lam in zip(rng.uniform(pitch[0], pitch[-1], 400), rng.uniform(tsr[0], tsr[-1], 400)):
        assert rotor.cq(lam, p) == float(spline.ev(p, lam))
    for i in range(0, len(pitch), 7):
        for j in range(0, len(tsr), 5):
            assert rotor.cq(tsr[j], pitch[i]) == float(spline.ev(pitch[i], tsr[j]))
            assert rotor.cq(tsr[j], pitch[i]) == pytest.approx(cq[j, i], abs=1e-12)
    assert np.rad2deg(pitch[-1]) == pytest.approx(30.0)


def test_the_blade_is_jonkmans(rotor):
    """The strips are the NREL 5-MW blade of Jonkman et al. 2009, Table 2-1
    (RNodes from the rotor centre, AeroTwst, Chord), plus root and tip."""
    rnodes = [2.8667, 5.6000, 8.3333, 11.7500, 15.8500, 19.9500, 24.0500, 28.1500, 32.2500, 36.3500, 40.4500,
              44.5500, 48.6500, 52.7500, 56.1667, 58.9000, 61.6333]
    twist = [13.308, 13.308, 13.308, 13.308, 11.480, 10.162, 9.011, 7.795, 6.544, 5.361, 4.188, 3.125, 2.319,
             1.526, 0.863, 0.370, 0.106]
    chord = [3.542, 3.854, 4.167, 4.557, 4.652, 4.458, 4.249, 4.007, 3.748, 3.502, 3.256, 3.010, 2.764, 2.518,
             2.313, 2.086, 1.419]
    s = rotor.beyond_table
    assert s.blades == 3 and s.radius == 63.0
    assert s.r[1:-1] == pytest.approx(rnodes, abs=1e-4)
    assert s.twist_deg[1:-1] == pytest.approx(twist, abs=1e-9)
    assert s.chord[1:-1] == pytest.approx(chord, abs=1e-9)
    assert s.r[0] == 1.5 and s.r[-1] == pytest.approx(63.0, abs=1e-3)


def _strip_cq(s, tsr, pitch_deg):
    """The no-induction strip torque coefficient computed plainly: each
    node's own polar by np.interp, Simpson-free trapezoid by np.trapezoid."""
    folder = os.path.join(rosco_nrel5mw_dir(), "Airfoils")
    files = ["Cylinder1", "Cylinder1", "Cylinder1", "Cylinder2", "DU40_A17", "DU35_A17", "DU35_A17", "DU30_A17",
             "DU25_A17", "DU25_A17", "DU21_A17", "DU21_A17"] + ["NACA64_A17"] * 7
    v = 1.0
    omega = tsr * v / 63.0
    dq = []
    for r, c, tw, name in zip(s.r, s.chord, s.twist_deg, files):
        a, cl, cd = read_airfoil_polar(os.path.join(folder, f"{name}.dat"))
        phi = np.arctan2(v, omega * r)
        alpha = np.rad2deg(phi) - tw - pitch_deg
        alpha = (alpha + 180.0) % 360.0 - 180.0
        w2 = v * v + (omega * r) ** 2
        ct = np.interp(alpha, a, cl) * np.sin(phi) - np.interp(alpha, a, cd) * np.cos(phi)
        dq.append(3 * 0.5 * 1.225 * w2 * c * ct * r)
    return np.trapezoid(dq, s.r) / (0.5 * 1.225 * np.pi * 63.0**3 * v * v)


@pytest.mark.parametrize("tsr, pitch", [(7.0, 90.0), (3.0, 55.0), (12.0, 40.0), (0.0, 75.0)])
def test_the_strip_model_is_the_plain_computation(rotor, tsr, pitch):
    assert rotor.beyond_table.cq(tsr, np.deg2rad(pitch)) == pytest.approx(_strip_cq(rotor.beyond_table, tsr, pitch),
                                                                        rel=1e-12, abs=1e-15)
    # at feather the table's correction has faded out: the strips alone
    assert rotor.cq(7.0, np.deg2rad(90.0)) == rotor.beyond_table.cq(7.0, np.deg2rad(90.0))


@pytest.mark.parametrize("tsr", [0.0, 1.0, 2.0, 3.0, 7.0, 14.5, 16.0])
def test_continuous_at_the_table_edge(rotor, tsr):
    edge = float(rotor.pitch_rad[-1])
    at, above = rotor.cq(tsr, edge), rotor.cq(tsr, edge + 1e-9)
    slope = (rotor.cq(tsr, edge + 1e-3) - at) / 1e-3  # per rad, so the step is slope-sized, not a jump
    assert abs(above - at) <= 2e-9 * max(1.0, abs(slope))


@pytest.mark.parametrize("wind", [6.0, 9.0, 11.4, 15.0, 20.0, 25.0])
def test_torque_falls_with_pitch_and_turns_negative(rotor, wind):
    """At rated rotor speed (lambda 13.3 ... 3.2) the torque falls
    monotonically from the table's last pitch to feather and is negative
    before 90 deg; the same at a slow rotor whose table-edge torque is
    positive (lambda = 2)."""
    pitch = np.deg2rad(np.arange(30.0, 90.001, 0.25))
    for omega in (RATED_ROTOR_SPEED, 2.0 * wind / 63.0):
        torque = np.array([rotor.torque(omega, p, wind) for p in pitch])
        assert np.all(np.diff(torque) < 0.0), f"not falling at {wind} m/s, {omega:.3f} rad/s"
        assert torque[pitch < np.deg2rad(89.0)].min() < 0.0
    t30 = rotor.torque(2.0 * wind / 63.0, pitch[0], wind)
    assert t30 > 0.0  # lambda = 2 at 30 deg still drives: the sign change is the strips'
    # below the table edge nothing clamps any more: 35 deg is not 30 deg
    assert rotor.torque(RATED_ROTOR_SPEED, np.deg2rad(35.0), wind) < rotor.torque(RATED_ROTOR_SPEED, np.deg2rad(30.0), wind)


def test_pitch_beyond_the_table_without_a_model_is_refused():
    with pytest.raises(ValueError, match=r"pitch 35 deg is beyond the rotor table"):
        RotorModel(PERF, beyond_table=None).cq(7.0, np.deg2rad(35.0))
    with pytest.raises(ValueError, match=r"strip-model rotor radius 63 m differs from the table's rotor radius 70 m"):
        RotorModel(PERF, radius=70.0)


# -- the brake ------------------------------------------------------------------------------------------------

def test_brake_law_and_shutdown_pitch():
    t = np.array([9.0, 10.0, 10.15, 10.3, 10.6, 11.0])
    # rel 1e-13: 10.15 - 10 is not exact in binary
    assert brake_capacity(t, 10.0) == pytest.approx([0.0, 0.0, T_BRAKE / 4, T_BRAKE / 2, T_BRAKE, T_BRAKE], rel=1e-13)
    assert np.all(brake_capacity(t, None) == 0.0)
    p = shutdown_pitch_deg(np.array([5.0, 6.0, 15.0, 20.0]), 5.0, 12.0)
    assert p == pytest.approx([12.0, 20.0, 90.0, 90.0], rel=1e-15)
    with pytest.raises(ValueError, match=r"shutdown pitch_rate_deg_s = -8.0: must be finite and > 0"):
        ShutdownSettings(pitch_rate_deg_s=-8.0)


def test_friction_brake_rule():
    b = FrictionBrake()
    j, dt = 534.116, 0.01
    # slipping: full capacity against the rotation, either way
    assert b.torque(2.0e4, 50.0, 3.0e3, j, dt) == (2.0e4, False)
    assert b.torque(2.0e4, -50.0, 3.0e3, j, dt) == (-2.0e4, False)
    # the speed would cross zero within the step: the torque that stops it
    omega = 0.2  # 0.2 + 0.01 (3e3 - 2e4)/534 < 0
    assert b.torque(2.0e4, omega, 3.0e3, j, dt) == (pytest.approx(3.0e3 + j * omega / dt, rel=1e-15), True)
    # stopped: it holds a drive below capacity in either direction ...
    assert b.torque(2.0e4, 0.0, -7.5e3, j, dt) == (-7.5e3, True)
    # ... and slips, opposing the drive, above it
    assert b.torque(2.0e4, 0.0, 2.5e4, j, dt) == (2.0e4, False)
    assert b.torque(0.0, 10.0, 2.5e4, j, dt) == (0.0, False)


def test_the_brake_stops_a_rigid_train_and_holds_it():
    """The rule alone on the rigid NREL-5MW train (J = 43,702,538 kg m^2
    about the LSS, ratio 97): under a constant rotor torque below the
    brake's capacity the generator decelerates at (T_b - T_r/97)/J_hss,
    stops within one step of the analytic time, and stays stopped; above
    capacity the brake slips, decelerating only its share."""
    plant, brake, dt = RigidPlant(), FrictionBrake(), 0.01
    j_hss = 43_702_538.0 / 97.0**2
    for t_rotor in (0.8e6, -1.2e6):  # both well below 97 T_b = 2.727 MN m
        plant.initialize(20.0 / 97.0, t_rotor, 0.0)
        omega0 = plant.generator_speed()
        speeds, torques = [], []
        for k in range(3000):
            tq, _ = brake.torque(T_BRAKE, plant.generator_speed(), plant.generator_drive_torque(t_rotor),
                                 plant.generator_inertia(), dt)
            plant.set_torques(t_rotor, tq)
            plant.step(dt)
            speeds.append(plant.generator_speed())
            torques.append(tq)
        speeds = np.array(speeds)
        t_stop = j_hss * omega0 / (T_BRAKE - t_rotor / 97.0)
        k_stop = int(np.argmax(np.abs(speeds) < 1e-12))
        assert abs((k_stop + 1) * dt - t_stop) <= dt
        assert speeds.min() >= -1e-12, "the brake drove the train backwards"
        assert np.all(np.abs(speeds[k_stop:]) < 1e-12), "the stopped train moved"
        assert np.all(np.array(torques[k_stop + 1:]) == pytest.approx(t_rotor / 97.0, rel=1e-12))
    # above capacity it slips at capacity
    plant.initialize(0.0, 3.5e6, 0.0)
    for _ in range(100):
        tq, stuck = brake.torque(T_BRAKE, plant.generator_speed(), plant.generator_drive_torque(3.5e6),
                                 plant.generator_inertia(), dt)
        plant.set_torques(3.5e6, tq)
        plant.step(dt)
    assert tq == T_BRAKE and not stuck
    assert plant.generator_speed() == pytest.approx(1.0 * (3.5e6 / 97.0 - T_BRAKE) / j_hss, rel=1e-9)


# -- the shutdown in the closed loop (rigid drivetrain) -------------------------------------------------------

@pytest.fixture(scope="module")
def rigid_estop(tmp_path_factory):
    wd = tmp_path_factory.mktemp("rigid_estop")
    return run_closed_loop(RigidPlant(), ConstantWind(12.0), t_end=25.0, dt=0.01, workdir=str(wd),
                           event=TransientEvent("estop", 5.0))


def test_rigid_emergency_stop(rigid_estop):
    ts, s = rigid_estop
    t, after = ts["time_s"], ts["time_s"] >= 5.0 - 1e-9
    beta_e = ts["pitch_deg"][after][0]
    assert beta_e == ts["pitch_deg"][int(round(4.99 / 0.01))]  # the pitch in force at the event
    assert ts["pitch_deg"][after] == pytest.approx(np.minimum(90.0, beta_e + RATE * (t[after] - 5.0)), abs=1e-9)
    assert s["max_pitch_rate_deg_s"] == pytest.approx(RATE, rel=1e-9)
    assert s["feather_time_s"] == pytest.approx(5.0 + np.ceil((90.0 - beta_e) / RATE / 0.01) * 0.01, abs=1e-9)
    assert np.all(ts["electrical_torque_n_m"][after] == 0.0) and np.all(ts["electrical_power_w"][after] == 0.0)
    assert np.all(ts["electrical_torque_n_m"][~after] == ts["rosco_generator_torque_n_m"][~after])
    cap = T_BRAKE * np.clip((t - 5.0) / RAMP, 0.0, 1.0)
    assert ts["brake_capacity_n_m"] == pytest.approx(cap, rel=1e-12, abs=1e-9)
    slip = ts["brake_stick"] == 0
    assert ts["generator_torque_n_m"][after & slip] == pytest.approx(cap[after & slip], rel=1e-12, abs=1e-9)
    assert np.all(np.abs(ts["generator_torque_n_m"][after]) <= cap[after] + 1e-9)
    assert s["brake_hold_time_s"] is not None and s["brake_hold_time_s"] < 20.0
    held = t >= s["brake_hold_time_s"] + 0.01
    assert np.all(np.abs(ts["generator_speed_rad_s"][held]) < 1e-9)
    assert ts["generator_speed_rad_s"].min() > -1e-9
    # the held torque balances the rotor's (rigid train at rest)
    assert ts["generator_torque_n_m"][held] == pytest.approx(ts["aero_torque_n_m"][held] / 97.0, rel=1e-9)


def test_rigid_grid_loss_with_and_without_brake(tmp_path):
    ts, s = run_closed_loop(RigidPlant(), ConstantWind(12.0), t_end=12.0, dt=0.01, workdir=str(tmp_path / "a"),
                            event=TransientEvent("grid_loss", 4.0))
    assert np.all(ts["brake_torque_n_m"] == 0.0) and s["brake_start_s"] is None
    after = ts["time_s"] >= 4.0 - 1e-9
    assert np.all(ts["generator_torque_n_m"][after] == 0.0)
    # no generator torque: the rotor first speeds up (the overspeed of a grid loss)
    assert s["peak_generator_speed_rad_s"] > ts["generator_speed_rad_s"][after][0] + 1.0
    ts2, s2 = run_closed_loop(RigidPlant(), ConstantWind(12.0), t_end=12.0, dt=0.01, workdir=str(tmp_path / "b"),
                              event=TransientEvent("grid_loss", 4.0, brake_delay=2.5))
    t = ts2["time_s"]
    assert s2["brake_start_s"] == 6.5
    assert np.all(ts2["brake_torque_n_m"][t < 6.5 + 1e-9] == 0.0)
    assert ts2["brake_torque_n_m"][t >= 6.5 + RAMP - 1e-9] == pytest.approx(T_BRAKE, rel=1e-12)
    assert np.all(ts2["generator_torque_n_m"][t < 6.5] == ts["generator_torque_n_m"][t < 6.5])
    assert ts2["generator_speed_rad_s"][-1] < ts["generator_speed_rad_s"][-1]
