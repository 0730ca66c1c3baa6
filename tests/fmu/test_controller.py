"""The turbine controller FMU (issue 24, ROSCO_Controller.fmu): ROSCO's compiled
DISCON behind the same FMI layer, called through avrSWAP. Its commands against
ROSCO's own Python ControllerInterface on the same measurements (bit for bit:
the same library, the same single-precision records), the sample-time rule,
the per-instance copy of the library, the working folder's life, and the
refusals."""

import math
import os
import re
import shutil

import numpy as np
import pytest
from fmpy import read_model_description

from conftest import CONTROLLER_FMU_PATH, FMI2_ERROR, Logger, raises_error

DT = 0.01
CMDS = ["generator_torque", "blade_pitch"]


def measurements(n, seed=3):
    """A varied but plausible measurement record around rated: generator speed
    [rad/s], rotor speed [rad/s], wind [m/s] at t_k = k DT, k = 0..n."""
    rng = np.random.default_rng(seed)
    t = np.arange(n + 1) * DT
    gen = 122.9 * (1.0 + 0.03 * np.sin(0.7 * t) + 0.004 * rng.standard_normal(n + 1))
    wind = 12.0 + 3.0 * np.sin(0.25 * t) + 0.2 * rng.standard_normal(n + 1)
    return t, gen, gen / 97.0, wind


def python_reference(discon_in, t, gen, rot, wind, torque0, pitch0, eff):
    """ROSCO through rosco.toolbox's ControllerInterface, as the Python master
    calls it (the bumpless first call of drivetrain_cosim.rosco_loop): the
    commands after the calls at t_1 .. t_n. The first call (status 0) sees
    the measurements at t_1, as the FMU's does (it is made in its first step)."""
    import rosco
    from drivetrain_cosim.rosco_loop import AVR_SIZE, _AVR_GEN_SPEED, _AVR_GEN_TQ, _AVR_MEAS_PWR, _AVR_ROT_SPEED, \
        _AVR_WIND, _Discon
    ci = _Discon(rosco.discon_lib_path, param_filename=discon_in, DT=DT, pitch=np.rad2deg(pitch0),
                 sim_name=os.path.join(os.path.dirname(discon_in), "ref"), avr_size=AVR_SIZE,
                 initial_avr={_AVR_GEN_SPEED: gen[1], _AVR_ROT_SPEED: rot[1], _AVR_GEN_TQ: torque0,
                              _AVR_WIND: wind[1], _AVR_MEAS_PWR: eff * torque0 * gen[1]})
    assert ci.aviFAIL.value >= 0
    tq, pc = torque0, pitch0
    out = []
    try:
        for k in range(1, len(t)):
            state = {"iStatus": 1, "t": t[k], "dt": DT, "bld_pitch": pc, "gen_torque": tq, "gen_speed": gen[k],
                     "gen_eff": eff, "rot_speed": rot[k], "ws": wind[k], "Y_MeasErr": 0.0, "Yaw_fromNorth": 0.0}
            tq, pc, _ = ci.call_controller(state)
            tq, pc = float(tq), float(pc)
            out.append((tq, pc))
    finally:
        ci.kill_discon()
    return np.array(out)


def run_fmu(controller_fmu, gen, rot, wind, torque0, pitch0, inst=None, logger=None):
    """The FMU on the same record: inputs k+1 before the step from t_k (the
    FMU samples at the step's start, so its call k+1 sees what ROSCO's call
    at t_k+1 sees); the commands after every step."""
    inst = inst or controller_fmu.new(inputs={"generator_speed": gen[0], "rotor_speed": rot[0], "wind_speed": wind[0],
                                              "measured_pitch": pitch0, "generator_torque_feedback": torque0},
                                      logger=logger, logging_on=logger is not None)
    out = []
    for k in range(1, len(gen)):
        inst.set({"generator_speed": gen[k], "rotor_speed": rot[k], "wind_speed": wind[k]})
        inst.step(DT)
        out.append(inst.get(CMDS))
    return inst, np.array(out)


@pytest.fixture(scope="module")
def discon_copy(controller_fmu, tmp_path_factory):
    """The FMU's own DISCON.IN and table, copied (ROSCO's reference instance writes beside them)."""
    d = tmp_path_factory.mktemp("discon")
    for f in ("DISCON.IN", "Cp_Ct_Cq.NREL5MW.txt"):
        shutil.copy(os.path.join(controller_fmu.unzipdir, "resources", f), d / f)
    return str(d / "DISCON.IN")


def test_the_interface():
    md = read_model_description(str(CONTROLLER_FMU_PATH))
    assert md.coSimulation.modelIdentifier == "TurbineController"
    assert not md.coSimulation.canGetAndSetFMUstate and not md.coSimulation.canSerializeFMUstate
    v = {x.name: x for x in md.modelVariables}
    for name, causality, unit in [("generator_speed", "input", "rad/s"), ("rotor_speed", "input", "rad/s"),
                                  ("wind_speed", "input", "m/s"), ("measured_pitch", "input", "rad"),
                                  ("generator_torque_feedback", "input", "N.m"),
                                  ("generator_torque", "output", "N.m"), ("blade_pitch", "output", "rad"),
                                  ("controller_dt", "parameter", "s")]:
        assert (v[name].causality, v[name].unit) == (causality, unit), name
    assert float(v["controller_dt"].start) == DT
    # VS_GenEff of the packaged DISCON.IN (94.4 %)
    assert float(v["generator_efficiency"].start) == pytest.approx(0.944, abs=1e-12)
    # a step of computation delay: no output depends directly on an input
    for u in md.outputs:
        assert u.dependencies == [], u.variable.name


def test_commands_are_roscos_own_bit_for_bit(controller_fmu, discon_copy):
    t, gen, rot, wind = measurements(3000)
    torque0, pitch0, eff = 43093.55, 0.02, 0.944
    ref = python_reference(discon_copy, t, gen, rot, wind, torque0, pitch0, eff)
    inst, got = run_fmu(controller_fmu, gen, rot, wind, torque0, pitch0)
    inst.free()
    # the record moves the controller through its range: both regions and pitch action
    assert np.ptp(ref[:, 1]) > np.deg2rad(2.0) and np.ptp(ref[:, 0]) > 1e3
    np.testing.assert_array_equal(got, ref)


def test_before_the_first_step_the_commands_are_the_measured_values(controller_fmu):
    with controller_fmu.new(inputs={"measured_pitch": 0.05, "generator_torque_feedback": 40000.0}) as inst:
        assert list(inst.get(CMDS)) == [40000.0, 0.05]
        # the run's controller starts in the first step: its first call, then the regular one
        assert inst.slave.getInteger([controller_fmu.vr("controller_calls")]) == [0]
        inst.step(DT)
        assert inst.slave.getInteger([controller_fmu.vr("controller_calls")]) == [2]


def test_a_step_of_several_sample_times_calls_the_controller_once_per_sample(controller_fmu):
    t, gen, rot, wind = measurements(40)
    with controller_fmu.new(inputs={"generator_speed": gen[0], "rotor_speed": rot[0], "wind_speed": wind[0]}) as a, \
            controller_fmu.new(inputs={"generator_speed": gen[0], "rotor_speed": rot[0], "wind_speed": wind[0]}) as b:
        for k in range(0, 40, 4):
            a.step(4 * DT)  # one step, inputs held over four calls
            for _ in range(4):
                b.step(DT)
            np.testing.assert_array_equal(a.get(CMDS), b.get(CMDS))
        calls = controller_fmu.vr("controller_calls")
        assert a.slave.getInteger([calls]) == b.slave.getInteger([calls]) == [41]


def test_a_step_that_is_not_a_multiple_of_dt_is_refused_and_the_instance_goes_on(controller_fmu):
    log = Logger()
    with controller_fmu.new(logger=log, logging_on=True) as inst:
        e = raises_error(inst.slave.doStep, 0.0, 0.015)
        assert e.status == FMI2_ERROR
        assert any("0.015" in m and "controller_dt = 0.01" in m for _, _, m in log.messages)
        inst.step(DT)
        assert np.all(np.isfinite(inst.get(CMDS)))


def test_two_instances_in_one_process_do_not_share_the_controllers_state(controller_fmu):
    t, gen, rot, wind = measurements(500, seed=5)
    alone, ref = run_fmu(controller_fmu, gen, rot, wind, 43093.55, 0.0)
    alone.free()
    # the same record, interleaved with another instance on another record
    _, g2, r2, w2 = measurements(500, seed=9)
    a = controller_fmu.new(inputs={"generator_speed": gen[0], "rotor_speed": rot[0], "wind_speed": wind[0],
                                   "generator_torque_feedback": 43093.55})
    b = controller_fmu.new(inputs={"generator_speed": g2[0], "rotor_speed": r2[0], "wind_speed": w2[0]})
    got = []
    for k in range(1, len(gen)):
        a.set({"generator_speed": gen[k], "rotor_speed": rot[k], "wind_speed": wind[k]})
        b.set({"generator_speed": g2[k], "rotor_speed": r2[k], "wind_speed": w2[k]})
        a.step(DT)
        b.step(DT)
        got.append(a.get(CMDS))
    other = b.get(CMDS)
    a.free()
    b.free()
    np.testing.assert_array_equal(np.array(got), ref)
    assert not np.array_equal(other, ref[-1])


def test_the_working_folder_holds_the_controllers_files_and_goes_with_the_instance(controller_fmu):
    log = Logger()
    inst = controller_fmu.new(logger=log, logging_on=True)
    folders = [m.group(1) for _, _, msg in log.messages if (m := re.search(r"working folder (\S+)", msg))]
    assert folders, "the initialisation logs its working folder"
    folder = folders[-1]
    inst.step(DT)
    files = os.listdir(folder)
    assert any(f.endswith(".dbg") for f in files), files
    # the library's copies are unlinked once mapped
    assert not any(f.startswith("libdiscon") for f in files), files
    inst.slave.terminate()
    inst.free()
    assert not os.path.exists(folder)


def test_reset_starts_a_fresh_controller(controller_fmu):
    t, gen, rot, wind = measurements(200, seed=11)
    inst, first = run_fmu(controller_fmu, gen, rot, wind, 43093.55, 0.0)
    inst.slave.reset()
    inst.t = 0.0
    inst.initialize(inputs={"generator_speed": gen[0], "rotor_speed": rot[0], "wind_speed": wind[0],
                            "measured_pitch": 0.0, "generator_torque_feedback": 43093.55})
    _, again = run_fmu(controller_fmu, gen, rot, wind, 43093.55, 0.0, inst=inst)
    inst.free()
    np.testing.assert_array_equal(again, first)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_wind_speed_that_is_not_finite_is_refused(controller_fmu, value):
    log = Logger()
    with controller_fmu.new(logger=log, logging_on=True) as inst:
        raises_error(inst.slave.setReal, [controller_fmu.vr("wind_speed")], [value])
        assert any(m.startswith("fmi2SetReal: wind_speed") for _, _, m in log.messages)
        inst.step(DT)
        assert inst.slave.getReal([controller_fmu.vr("wind_speed")])[0] == 11.4


@pytest.mark.parametrize("value", [0.0, -3.0])
def test_a_step_on_a_wind_speed_that_is_not_positive_is_refused(controller_fmu, value):
    """Settable (a master may park an input at 0 while it initialises), but
    no step runs on it; the instance goes on once the wind is valid."""
    log = Logger()
    with controller_fmu.new(logger=log, logging_on=True) as inst:
        inst.set({"wind_speed": value})
        raises_error(inst.slave.doStep, 0.0, DT)
        assert any(f"wind_speed = {value:g} m/s: must be > 0" in m for _, _, m in log.messages)
        inst.set({"wind_speed": 11.4})
        inst.step(DT)
        assert np.all(np.isfinite(inst.get(CMDS)))


def test_the_controller_starts_from_the_inputs_of_the_first_step(controller_fmu):
    """A master may set inputs to anything during initialisation (an FMU
    container sets those it cannot order yet to 0): the run's controller
    starts at the first step, so only the inputs then count."""
    t, gen, rot, wind = measurements(300, seed=13)
    ref, first = run_fmu(controller_fmu, gen, rot, wind, 43093.55, 0.0)
    ref.free()
    inst = controller_fmu.new(inputs={"generator_speed": 0.0, "rotor_speed": 0.0, "wind_speed": 3.0,
                                      "measured_pitch": 0.0, "generator_torque_feedback": 43093.55})
    _, got = run_fmu(controller_fmu, gen, rot, wind, 43093.55, 0.0, inst=inst)
    inst.free()
    np.testing.assert_array_equal(got, first)


def test_a_missing_discon_file_is_named_and_a_good_one_then_initialises(controller_fmu, tmp_path):
    log = Logger()
    inst = controller_fmu.new(initialize=False, logger=log, logging_on=True)
    inst.slave.setupExperiment(startTime=0.0)
    missing = str(tmp_path / "nothere" / "DISCON.IN")
    inst.set({"discon_file": missing})
    inst.slave.enterInitializationMode()
    raises_error(inst.slave.exitInitializationMode)
    assert any("discon_file" in m and missing in m for _, _, m in log.messages)
    inst.set({"discon_file": "DISCON.IN"})
    inst.slave.exitInitializationMode()
    inst.step(DT)
    inst.free()


def test_a_controller_that_fails_is_an_error_with_its_message(controller_fmu, discon_copy, tmp_path):
    bad = tmp_path / "DISCON.IN"
    text = open(discon_copy).read()
    text, n = re.subn(r"^\d+(\s+! VS_ControlMode)", r"9\1", text, flags=re.M)
    assert n == 1
    bad.write_text(text)
    shutil.copy(os.path.join(os.path.dirname(discon_copy), "Cp_Ct_Cq.NREL5MW.txt"), tmp_path)
    log = Logger()
    inst = controller_fmu.new(initialize=False, logger=log, logging_on=True)
    inst.slave.setupExperiment(startTime=0.0)
    inst.set({"discon_file": str(bad)})
    inst.slave.enterInitializationMode()
    raises_error(inst.slave.exitInitializationMode)
    assert any("aviFAIL = -1" in m and "VS_ControlMode must be between 0 and 4" in m for _, _, m in log.messages)
    # usable after a reset, with the packaged file
    inst.slave.reset()
    inst.initialize()
    inst.step(DT)
    assert np.all(np.isfinite(inst.get(CMDS)))
    inst.free()


def test_fmu_states_are_refused(controller_fmu):
    with controller_fmu.new() as inst:
        raises_error(inst.slave.getFMUstate)
        inst.step(DT)


def test_instantiate_free_cycles_leave_no_folder_and_bounded_memory(controller_fmu):
    """120 cycles of instantiate, initialise, 10 steps, terminate, free: no
    working folder stays behind, no copy of the library stays mapped, and the
    resident set grows only by what the DISCON library allocates and never
    frees when a copy is unloaded (ROSCO's parameter and table arrays):
    measured 60 kB per cycle (two loads: the initialisation's check and the
    run's copy). Medians over 20-cycle windows: single RSS samples are noisy."""
    import glob
    import tempfile

    def rss_mb():
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6

    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "turbine-controller-*")))
    samples = []
    for i in range(120):
        with controller_fmu.new() as inst:
            for _ in range(10):
                inst.step(DT)
            inst.slave.terminate()
        samples.append(rss_mb())
    after = set(glob.glob(os.path.join(tempfile.gettempdir(), "turbine-controller-*")))
    assert after <= before, after - before
    with open("/proc/self/maps") as fh:
        assert not any("libdiscon" in line for line in fh)
    growth_per_cycle = (np.median(samples[90:]) - np.median(samples[10:40])) / 80.0
    assert growth_per_cycle < 0.1, f"{growth_per_cycle * 1e3:.1f} kB per cycle"
