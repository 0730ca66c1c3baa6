"""The clearance oscillator (docs/clearance_oscillator.md). The FE model of a backlash spur pair
(models/clearance_oscillator.json, through the CLI) against an independent
integration of its single-DOF equivalent (scripts/clearance_oscillator.py:
scipy solve_ivp with event location at the clamped law's switching surfaces),
below, inside (both branches) and above the jump region and on the back flank;
and a negative control (the same pair without backlash_m must not match).

The CLI is $DRIVETRAIN_BIN (default target/release/drivetrain). Tolerances and
where they come from: clearance_oscillator.tolerances() and
docs/clearance_oscillator.md.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import clearance_oscillator as co  # noqa: E402

BIN = os.environ.get("DRIVETRAIN_BIN", str(ROOT / "target" / "release" / "drivetrain"))
DTS = (co.DT, co.DT / 2)


def _case(name):
    pair = co.pair_from_model(co.MODEL, BIN)
    r = co.point_case(pair, name, dts=DTS, bin_path=BIN)
    # What crosses the process boundary: no raw series.
    r.pop("fe_raw")
    sd = r.pop("sdof_raw")
    r["sdof_n_events"] = sd.n_events
    return r


@pytest.fixture(scope="module")
def pair():
    if not Path(BIN).is_file():
        pytest.fail(f"no drivetrain CLI at {BIN} (set DRIVETRAIN_BIN)")
    return co.pair_from_model(co.MODEL, BIN)


@pytest.fixture(scope="module")
def cases(pair):
    """Every point case, FE at Δt and Δt/2 and the SDOF reference, the SDOF
    integrations spread over two processes."""
    with ProcessPoolExecutor(max_workers=2) as ex:
        return dict(zip(co.CASES, ex.map(_case, co.CASES)))


def test_model_is_the_single_dof_oscillator(pair):
    o = pair.oscillator(co.T1, co.A_RIPPLE)
    # J1 + J2 η² equals the CLI's train inertia (checked in pair_from_model);
    # the gears are spur, the stiffness constant, the shafts turn 1 : −1/2.
    spec = json.loads(co.MODEL.read_text())
    assert all(g["helix_angle_rad"] == 0 for g in spec["gears"])
    assert pair.detail["speed_ratio"] == (1.0, -0.5)
    assert pair.b == 1e-4 and pair.k == 2e8 and pair.c == 2000.0
    # The FE model's own mean force is T1/r_b1 (the statics, then a step-free run).
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "static.csv"
        co.run_cli(
            ["--model", str(co.MODEL), "--drive", "torque", "--torque", "1000", "simulate", "--speed", "10",
             "--t-end", "0.002", "--nodes", "1,3", "--dofs", "theta_z", "--out", str(out)],
            BIN,
        )
        s = co.read_csv(out)
    F = s["mesh_n1_n3_force_n"]
    assert np.all(s["mesh_n1_n3_contact"] == 1)
    assert np.max(np.abs(F / (co.T1 / pair.r1) - 1)) < 1e-9, F[:3]
    assert abs(o.F_m / (co.T1 / pair.r1) - 1) < 1e-12
    # Its linear natural frequency and damping are the oscillator's: the FE's
    # torsional mode sits 7.1e-5 below sqrt(k/m_e) (shaft torsion, bearings).
    modes = json.loads(
        co.run_cli(["--model", str(co.MODEL), "--drive", "torque", "--torque", "1000", "--format", "json",
                    "modal", "--speed", "10", "--modes", "4"], BIN)
    )["modes"]
    m = next(m for m in modes if m["whirl"] == "torsional")
    assert abs(m["natural_frequency_hz"] / o.f_n - 1) < 1.5e-4, (m["natural_frequency_hz"], o.f_n)
    assert abs(m["damping_ratio"] / o.zeta - 1) < 5e-4, (m["damping_ratio"], o.zeta)


def test_reference_integrator_is_exact_in_contact():
    """The solve_ivp reference against the closed-form linear response where
    contact is never lost (700 Hz), and against itself at rtol 1e-12."""
    pair = co.pair_from_model(co.MODEL, BIN)
    case = co.CASES["below"]
    o = pair.oscillator(co.T1, case.A)
    sched = case.schedule()
    t_end = sched.edges[-1]
    dt = 1e-6
    ts = co.sample_grid(sched, dt)
    ts = ts[ts > t_end - 2 * co.N_WIN / case.f]
    sd = co.sdof_simulate(o, sched, o.F_m / o.k, 0.0, ts)
    m, _ = co.steady(sd.t, sd.x, sd.F, sd.state, case.f, t_end, co.N_WIN, sd)
    assert sd.n_events == 0 and m["sep"] == 0
    pp = co.linear_pp(o, case.f)
    sampling = (2 * math.pi * case.f * dt) ** 2 / 8  # the sampled peaks
    assert abs(m["x_pp"] / pp - 1) < sampling + 1e-6, (m["x_pp"], pp)
    assert abs(m["x_mean"] / (o.F_m / o.k) - 1) < 1e-6


@pytest.mark.parametrize("name", list(co.CASES))
def test_fe_matches_the_single_dof_reference(cases, name):
    r = cases[name]
    o = r["osc"]
    # The reference is settled and period-1; the FE settled.
    dt0 = DTS[0]
    assert abs(r["sdof"][dt0]["x_pp"] / r["sdof_prev"][dt0]["x_pp"] - 1) < 1e-5
    assert r["sdof_periodicity"] < 1e-3
    for dt in DTS:
        assert abs(r["fe"][dt]["x_pp"] / r["fe_prev"][dt]["x_pp"] - 1) < 2e-3, (dt, r["fe"][dt], r["fe_prev"][dt])
    # The regime is the intended one.
    ref = r["sdof"][dt0]
    if name in ("below", "jump_contact", "above"):
        assert ref["sep"] == 0 and ref["F_min"] > 0.3 * o.F_m
    elif name in ("jump_separated", "separated"):
        assert 0.2 < ref["sep"] < 0.6 and ref["back"] == 0
    elif name == "back":
        assert ref["back"] > 0.3 and ref["F_min"] < -3 * o.F_m
    report = []
    for dt in DTS:
        d = co.compare(r["fe"][dt], r["sdof"][dt], o)
        tol = co.tolerances(r, dt)
        report.append(f"{name} Δt={dt:g}: " + ", ".join(f"{q} {d[q]:+.2e} (tol {tol[q]:.1e})" for q in co.QUANTITIES))
        bad = [q for q in co.QUANTITIES if not abs(d[q]) <= tol[q]]
        assert not bad, "\n".join(report)
    print("\n".join(report))


def test_two_branches_coexist_inside_the_jump(cases):
    """975 Hz from the static state keeps contact; continued from 1100 Hz it
    separates: in the FE model as in the reference."""
    a, b = cases["jump_contact"], cases["jump_separated"]
    xs = a["osc"].F_m / a["osc"].k
    for run in ("sdof", "fe"):
        lo, hi = a[run][DTS[0]], b[run][DTS[0]]
        assert lo["sep"] == 0 and hi["sep"] > 0.3
        assert hi["x_pp"] - lo["x_pp"] > 2 * xs


def test_negative_control_linear_mesh(pair, cases):
    """The same pair without backlash_m (a mesh that pulls) must not match the
    clearance reference where contact is lost (1100 Hz), and must match the
    closed-form linear response there."""
    r = cases["separated"]
    case = co.CASES["separated"]
    o = r["osc"]
    with tempfile.TemporaryDirectory() as d:
        lin = co.without_backlash(co.MODEL, Path(d) / "linear.json")
        fe = co.fe_simulate(pair, case.schedule(), case.A, model=lin, dt=DTS[0], bin_path=BIN)
    t_end = case.schedule().edges[-1]
    m, _ = co.steady(fe.t, fe.x, fe.F, fe.state, case.f, t_end, co.N_WIN)
    d = co.compare(m, r["sdof"][DTS[0]], o)
    tol = co.tolerances(r, DTS[0])
    worst = max(abs(d[q]) / tol[q] for q in co.QUANTITIES if tol[q] > 0)
    assert worst > 10, d
    assert m["F_min"] < -0.5 * o.F_m  # it pulls
    # The linear response itself: Newmark's closed form at Δt, to the FE's
    # modelling difference (its f_n 7.1e-5 low: 6e-4 in x_pp this close to
    # resonance) and the sampled peaks ((ωΔt)²/8).
    expect = co.linear_pp(o, case.f, DTS[0])
    sampling = (2 * math.pi * case.f * DTS[0]) ** 2 / 8
    assert abs(m["x_pp"] / expect - 1) < 1e-3 + sampling, (m["x_pp"], expect)
