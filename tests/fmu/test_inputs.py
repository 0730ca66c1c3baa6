"""Inputs changed mid-run (speed, torque) and journal bearings started from 0 rad/s."""

import numpy as np
import pytest

from conftest import BEARING_NODES, H, OUTPUTS, Logger, assert_close_columns

ETA2 = -2.5  # output shaft ratio (SPEC §8)
CLEARANCE = 100e-6  # Table 3 radial clearance


def test_speed_input_changed_mid_run(fmu):
    """output_speed = eta2 * input_speed + theta_z' at node 56: on average it follows
    -2.5 x the input (theta_z is bounded, so its derivative averages out)."""
    with fmu.new(inputs={"input_speed": 100.0, "input_torque": 50.0}) as inst:
        _, y0 = inst.run((40, H), ["output_speed"])
        for k in range(10):  # ramp 100 -> 150 rad/s over 50 ms
            inst.set({"input_speed": 100.0 + 5.0 * (k + 1)})
            inst.step(H)
            assert np.all(np.isfinite(inst.get(OUTPUTS)))
        _, y1 = inst.run((60, H), ["output_speed", "mesh.force", "bearing_n3.r_max"])
        # a step change as well
        inst.set({"input_speed": 80.0})
        _, y2 = inst.run((60, H), ["output_speed"])
    assert np.mean(y0[:, 0]) == pytest.approx(ETA2 * 100.0, rel=1e-3)
    assert np.mean(y1[:, 0]) == pytest.approx(ETA2 * 150.0, rel=1e-3)
    assert np.mean(y2[:, 0]) == pytest.approx(ETA2 * 80.0, rel=1e-3)
    assert np.all(np.isfinite(y1)) and np.all(np.isfinite(y2))


def test_speed_change_matches_a_run_started_at_the_new_speed_in_mean(fmu):
    """After a speed change the unbalance response scales with the new speed: the bearing
    orbit radius at 150 rad/s (no gravity, no torque: unbalance only) approaches that of a
    run initialised at 150 rad/s."""
    params = {"gravity": 0.0}
    with fmu.new(params=params, inputs={"input_speed": 100.0}) as a, \
            fmu.new(params=params, inputs={"input_speed": 150.0}) as b:
        _, ra100 = a.run((20, H), ["bearing_n3.r_max"])
        a.set({"input_speed": 150.0})
        _, ra = a.run((100, H), ["bearing_n3.r_max"])
        _, rb = b.run((100, H), ["bearing_n3.r_max"])
    # unbalance force ~ speed^2: the orbit grows after the change
    assert np.max(ra[50:]) > 1.5 * np.max(ra100)
    # Budget: the step starts a free vibration of up to the jump in the steady
    # response, (150^2 - 100^2)/150^2 = 56 % of the new one, and the modes barely
    # decay (log decrements 1e-5..5e-3, SPEC §8: over 0.25 s about 15 % at most),
    # so the per-step orbit maxima of the two runs can differ by tens of percent;
    # 20 % holds the mean over the last 0.25 s (measured 10.1 %).
    assert np.mean(ra[50:]) == pytest.approx(np.mean(rb[50:]), rel=0.2)


def test_torque_input_changed_mid_run(fmu, cli_json):
    """The mean mesh force transmits the torque: T / (r_b1 cos beta_b), the static mesh
    force of `drivetrain static --torque T`. The torque is ramped over 100 ms, well over
    the 27 ms period of the lowest (torsional) mode, so the transient stays small; the mean
    is taken over 1 ms samples (the 5 ms communication step nearly aliases the 796 Hz mesh
    frequency to DC)."""
    f100 = cli_json(["--torque", "100", "static"])["meshes"][0]["force_n"]
    f40 = cli_json(["--torque", "40", "static"])["meshes"][0]["force_n"]
    assert f100 == pytest.approx(16.384 * 100, rel=1e-3)
    h = 0.001
    with fmu.new(inputs={"input_speed": 100.0, "input_torque": 0.0}) as inst:
        _, y0 = inst.run((100, h), ["mesh.force"])
        for k in range(20):
            inst.set({"input_torque": 5.0 * (k + 1)})
            inst.run((5, h), ["mesh.force"])
        _, y1 = inst.run((300, h), ["mesh.force", "mesh.force_rms", "mesh.force_max"])
        inst.set({"input_torque": 40.0})  # and a step down
        _, y2 = inst.run((300, h), ["mesh.force"])
    assert abs(np.mean(y0[:, 0])) < 0.02 * f100, "no torque, no mean mesh force"
    assert np.mean(y1[:, 0]) == pytest.approx(f100, rel=0.01)
    assert np.mean(y2[:, 0]) == pytest.approx(f40, rel=0.03)
    # statistics consistent with the signal
    assert np.all(y1[:, 2] >= y1[:, 0] - 1e-9 * f100)
    # Each step's RMS over its internal samples exceeds that step's mean by half the
    # squared relative fluctuation: about 25 N RMS on 1638 N (issue 10's error
    # table), 1.2e-4, below 1e-3 for a fluctuation under 4.5 %. The steps' means
    # themselves sit within the 1 % of the mean check above (ramp transient).
    assert np.mean(y1[:, 1]) == pytest.approx(f100, rel=0.01 + 1e-3)
    assert np.mean(y1[:, 1]) >= np.mean(y1[:, 0]) * (1 - 0.01)


def test_journal_start_from_zero_speed_and_ramp_up(fmu, cli_json):
    """Journal bearings (bearing_model = 2) initialised at 0 rad/s: below journal_min_speed
    the coefficients of 10 rad/s are held, so initialisation and the ramp to 100 rad/s
    work; the journals stay inside their clearance and settle near the static eccentricity
    of 100 rad/s."""
    names = [f"bearing_n{n}.{q}" for n in BEARING_NODES for q in ("x", "y", "r_max")]
    with fmu.new(params={"bearing_model": 2}, inputs={"input_speed": 0.0, "input_torque": 0.0}) as inst:
        y = inst.get(OUTPUTS)
        assert np.all(np.isfinite(y))
        inst.run((4, H))  # a few steps at standstill
        for k in range(40):  # ramp 0 -> 100 rad/s in 200 ms
            inst.set({"input_speed": 2.5 * (k + 1)})
            inst.step(H)
            y = inst.get(names)
            assert np.all(np.isfinite(y)), f"non-finite outputs at {inst.t} s"
            r_max = y[2::3]
            assert np.all(r_max < CLEARANCE), f"journal outside its clearance at {inst.t} s: {r_max}"
        _, yh = inst.run((60, H), names)
        assert np.mean(inst.get(["output_speed"])) == pytest.approx(-250.0, rel=0.01)
    st = cli_json(["--bearings", "journal", "--torque", "0", "static", "--speed", "100"])
    assert np.all(yh[:, 2::3] < CLEARANCE)
    for i, b in enumerate(st["bearings"]):
        xm, ym = np.mean(yh[-40:, 3 * i]), np.mean(yh[-40:, 3 * i + 1])
        assert np.hypot(xm - b["x_m"], ym - b["y_m"]) < 0.01 * CLEARANCE, (b["node"], xm, ym, b["x_m"], b["y_m"])


def _journal_initial(fmu, speed, params=None):
    p = {"bearing_model": 2, "unbalance_disk_n1": 0.0, "unbalance_disk_n56": 0.0, "mesh_stiffness_model": 2}
    p.update(params or {})
    names = [f"bearing_n{n}.{q}" for n in BEARING_NODES for q in ("x", "y", "fx", "fy")]
    with fmu.new(params=p, inputs={"input_speed": speed, "input_torque": 0.0}) as inst:
        return inst.get(names)


def test_journal_min_speed_holds_the_coefficients(fmu, cli_json):
    """Input 3 rad/s (output shaft -7.5 rad/s): both shafts below journal_min_speed, so the
    coefficients of 10 rad/s are held on each: the static equilibrium is that of
    `drivetrain static` at input 10 rad/s for shaft 1 and at input 4 rad/s (output shaft
    -10 rad/s) for shaft 2 (at zero torque the shafts are statically decoupled)."""
    y3 = _journal_initial(fmu, 3.0)
    y2 = _journal_initial(fmu, 2.0)
    assert np.max(np.abs(y2 - y3)[0::4]) <= 1e-9 * CLEARANCE, "held: input 2 and 3 rad/s give the same equilibrium"
    y20 = _journal_initial(fmu, 20.0)
    assert np.max(np.abs(y20 - y3)) > 1e-7, "above journal_min_speed the equilibrium depends on speed"
    st10 = cli_json(["--bearings", "journal", "--torque", "0", "static", "--speed", "10"])
    st4 = cli_json(["--bearings", "journal", "--torque", "0", "static", "--speed", "4"])
    ref = {b["node"]: b for b in st10["bearings"] if b["node"] in (3, 27)}
    ref.update({b["node"]: b for b in st4["bearings"] if b["node"] in (30, 54)})
    for i, n in enumerate(BEARING_NODES):
        x, y, fx, fy = y3[4 * i: 4 * i + 4]
        b = ref[n]
        assert np.hypot(x - b["x_m"], y - b["y_m"]) <= 1e-6 * CLEARANCE, (n, x, y, b["x_m"], b["y_m"])
        assert fy == pytest.approx(b["reaction_y_n"], rel=1e-6)
    # a lower journal_min_speed changes what is held
    y3_2 = _journal_initial(fmu, 3.0, {"journal_min_speed": 2.0})
    assert np.max(np.abs(y3_2 - y3)) > 1e-7


def test_journal_held_coefficients_at_standstill(fmu):
    """At input 0 rad/s the coefficients held are those below journal_min_speed as at any
    other speed below it: the same as at input 3 rad/s. In particular the output shaft
    (eta = -2.5) keeps its clockwise spin direction (the cross terms and the attitude
    mirrored, SPEC §4 step 2); otherwise the equilibrium jumps by ~2 x 40 um, most of
    the 100 um clearance, at the first speed change of a start-up."""
    y0 = _journal_initial(fmu, 0.0)
    y3 = _journal_initial(fmu, 3.0)
    names = [f"bearing_n{n}.{q}" for n in BEARING_NODES for q in ("x", "y", "fx", "fy")]
    scale = np.array([CLEARANCE, CLEARANCE, 1000.0, 1000.0] * len(BEARING_NODES))
    bad = [f"{n}: {a:.6e} (input 0) vs {b:.6e} (input 3)" for n, a, b, s in zip(names, y0, y3, scale)
           if abs(a - b) > 1e-9 * s]
    assert not bad, "coefficients below journal_min_speed must be held (same at input 0 and 3 rad/s):\n" + "\n".join(bad)


def test_journal_below_min_speed_logs_a_warning(fmu, md):
    log = Logger()
    inst = fmu.new(initialize=False, logger=log, logging_on=True)
    try:
        cats = [c.name if hasattr(c, "name") else c for c in (md.logCategories or [])]
        if cats:
            inst.slave.setDebugLogging(True, cats)
        inst.initialize(params={"bearing_model": 2}, inputs={"input_speed": 0.0})
        inst.run((2, H))
    finally:
        inst.free()
    warnings = [m for m in log.messages if m[0] == 1]
    assert warnings, f"no warning logged for journal coefficients held below journal_min_speed; got {log.messages}"
    for _, cat, _ in log.messages:
        assert cat in cats, f"log category {cat!r} not declared in modelDescription ({cats})"


def test_mesh_phase_integrates_the_speed(fmu):
    """The mesh phase is the integral of the speed: after 50 ms at 100 rad/s and then
    150 rad/s, the driver has turned as far at time t as a run at a constant 150 rad/s
    has at t' = t - 50 ms + 5/150 s; the Cai stiffness (a function of the contact
    position only) must agree there. The 150 rad/s run reaches t' with a first step of
    1/30 s, which is not a multiple of newmark_step."""
    names = ["mesh.stiffness"]
    inputs = {"input_speed": 100.0, "input_torque": 100.0}
    with fmu.new(inputs=inputs) as a, fmu.new(inputs={**inputs, "input_speed": 150.0}) as b:
        a.run((10, H), names)
        a.set({"input_speed": 150.0})
        _, ka = a.run((20, H), names)
        b.step(5.0 / 150.0)
        _, kb = b.run((19, H), names)
    # a: t = 50 ms + 5 ms (j+1), phase 5 + 150 * 5 ms (j+1); b: the same phase at its j-th point
    ka, kb = ka[:19, 0], kb[:, 0]
    assert np.max(np.abs(ka - kb)) <= 1e-9 * np.max(ka), np.column_stack([ka, kb])
    assert np.ptp(ka) > 0.01 * np.mean(ka)
