"""Variable communication step sizes (SPEC §9): a step h is n = round(h/dt) sub-steps when
|h - n dt| <= 1e-9 dt, else floor(h/dt) sub-steps plus one exact remainder sub-step."""

import numpy as np
import pytest

from conftest import DT, H, OUTPUTS, assert_close_columns, raises_error

EXACT = 1e-12
STATE = [n for n in OUTPUTS if not n.endswith(("r_max", "force_rms", "force_max"))]
INPUTS_T = {"input_speed": 100.0, "input_torque": 100.0}


def test_one_5ms_step_equals_five_1ms_steps(fmu):
    """Both are 2000 sub-steps of 2.5e-6 s: identical, including the statistics, which
    combine: max of maxima, rms from the mean of squares of equal-length pieces."""
    with fmu.new(inputs=INPUTS_T) as big, fmu.new(inputs=INPUTS_T) as small:
        for k in range(8):
            big.step(H)
            yb = big.get(OUTPUTS)
            _, ys = small.run((5, 0.001))
            o = {n: i for i, n in enumerate(OUTPUTS)}
            assert_close_columns(ys[-1][[o[n] for n in STATE]], yb[[o[n] for n in STATE]], EXACT,
                                 f"state after {k + 1} x 5 ms")
            assert yb[o["mesh.force_max"]] == pytest.approx(ys[:, o["mesh.force_max"]].max(), rel=EXACT)
            rms = np.sqrt(np.mean(ys[:, o["mesh.force_rms"]] ** 2))
            assert yb[o["mesh.force_rms"]] == pytest.approx(rms, rel=1e-10)
            for n in (3, 27, 30, 54):
                i = o[f"bearing_n{n}.r_max"]
                assert yb[i] == pytest.approx(ys[:, i].max(), rel=EXACT)


def test_near_multiples_are_rounded_within_1e_minus_9_dt(fmu):
    """h = 0.005 + 0.4e-9 dt differs from 2000 dt by 0.4e-9 dt: 2000 sub-steps, no
    remainder, so the run is identical to steps of exactly 0.005 s."""
    eps = 0.4e-9 * DT
    with fmu.new(inputs=INPUTS_T) as exact, fmu.new(inputs=INPUTS_T) as near:
        _, ye = exact.run((10, H))
        _, yn = near.run((10, H + eps))
        _, yn2 = near.run((10, H - eps))
        _, ye2 = exact.run((10, H))
    assert_close_columns(yn, ye, EXACT, "h = 0.005 + 0.4e-9 dt")
    assert_close_columns(yn2, ye2, EXACT, "h = 0.005 - 0.4e-9 dt")


def test_steps_that_are_not_multiples_of_newmark_step(fmu):
    """Steps of 250.25 dt (250 sub-steps + 0.25 dt) and of 500.5 dt (500 + 0.5 dt) reach the
    same times t = 2k * 250.25 dt. The mesh phase integrates the speed exactly, so the
    Cai stiffness there must agree however the steps were split (a rounded sub-step count
    would shift it); the states differ only by the Newmark error of the short sub-steps
    (second order, small at 503 steps per mesh period)."""
    # At 1e-5 s, not the default 2.5e-6 s: 2 x 250.25 x 2.5e-6 s = 1.251 ms lies within
    # 0.4 % of the 1.2566 ms mesh period, so those sample points barely see the
    # stiffness vary; at 1e-5 s they are 5.005 ms apart, 3.98 periods.
    dt = 1e-5
    h1 = 250.25 * dt
    h2 = 500.5 * dt
    names = ["mesh.stiffness"] + STATE
    p = {"newmark_step": dt}
    with fmu.new(params=p, inputs=INPUTS_T) as a, fmu.new(params=p, inputs=INPUTS_T) as b, \
            fmu.new(params=p, inputs=INPUTS_T) as ref:
        ya, yb = [], []
        for k in range(20):
            a.step(h1)
            a.step(h1)
            ya.append(a.get(names))
            b.step(h2)
            yb.append(b.get(names))
        ya, yb = np.array(ya), np.array(yb)
        t_ab = a.t
        assert a.t == pytest.approx(20 * h2, rel=1e-14)
        # the time really advanced by the unrounded steps: the next point is accepted
        a.step(H)
        b.step(H)
        # a run of plain 5 ms steps for the size of the splitting error
        _, yr = ref.run((20, H), names)
    assert np.all(np.isfinite(ya)) and np.all(np.isfinite(yb))
    k_a, k_b = ya[:, 0], yb[:, 0]
    assert np.max(np.abs(k_a - k_b)) <= 1e-9 * np.max(np.abs(k_b)), "Cai stiffness at the same times must agree"
    # the stiffness really varies between these points (else the check above is empty)
    assert np.ptp(k_b) > 0.01 * np.mean(k_b)
    # states: equal up to the (small) time-discretisation difference of the splits
    assert_close_columns(ya[:, 1:], yb[:, 1:], 5e-3, "250.25 dt x 2 vs 500.5 dt")
    # the remainders were not dropped: the time is k * 5.005 ms, so the Cai stiffness
    # differs from the plain 5 ms run's at the same step count
    assert t_ab == pytest.approx(0.1001, rel=1e-12)
    k_r = yr[:, names.index("mesh.stiffness")]
    assert np.max(np.abs(k_b - k_r)) > 1e-3 * np.max(np.abs(k_r))


def test_remainder_sequence_matches_its_exact_split(fmu):
    """2.5 dt then 0.5 dt: sub-steps dt, dt, 0.5 dt, 0.5 dt (3 dt in all). The same
    sequence of sub-steps written as four communication steps must give the same state."""
    with fmu.new(inputs=INPUTS_T) as a, fmu.new(inputs=INPUTS_T) as b:
        a.run((3, H))
        b.run((3, H))
        for _ in range(50):
            a.step(2.5 * DT)
            a.step(0.5 * DT)
            for h in (DT, DT, 0.5 * DT, 0.5 * DT):
                b.step(h)
        ya = a.get(STATE)
        yb = b.get(STATE)
        assert a.t == pytest.approx(b.t, rel=1e-14)
        # and both continue from the same time
        a.step(H)
        b.step(H)
        assert_close_columns(a.get(STATE), b.get(STATE), EXACT, "after continuing")
    assert_close_columns(ya, yb, EXACT, "2.5 dt + 0.5 dt vs dt, dt, 0.5 dt, 0.5 dt")


def test_tiny_and_large_steps(fmu):
    """A step much shorter than dt (only a remainder sub-step) and one long step (0.1 s =
    10000 sub-steps) both work and give finite outputs."""
    with fmu.new(inputs=INPUTS_T) as inst:
        inst.step(0.3 * DT)
        inst.step(1e-9)
        y = inst.get(OUTPUTS)
        assert np.all(np.isfinite(y))
        inst.step(0.1)
        y = inst.get(OUTPUTS)
        assert np.all(np.isfinite(y))
        assert inst.get1("output_speed") == pytest.approx(-250.0, rel=0.05)


def test_communication_point_tolerance(fmu):
    """currentCommunicationPoint within 1e-9 max(1, |t|) of the FMU's time is accepted;
    a point far from it is an error that leaves the instance unchanged."""
    with fmu.new(inputs=INPUTS_T) as inst, fmu.new(inputs=INPUTS_T) as ref:
        inst.run((2, H))
        ref.run((2, H))
        raises_error(inst.slave.doStep, inst.t + 1e-6, H)
        raises_error(inst.slave.doStep, inst.t - H, H)
        inst.step(H, t=inst.t + 3e-10)
        ref.step(H)
        assert_close_columns(inst.get(STATE), ref.get(STATE), EXACT, "after the tolerated point")
