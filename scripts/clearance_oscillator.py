#!/usr/bin/env python3
"""The clearance oscillator (docs/clearance_oscillator.md): the FE model's backlash mesh against
an independent integration of the single-DOF equation.

    m_e x'' + F_c(x, x') = F(t),   x = r_b1 θ1 − r_b2 θ2 (base radii),

with the clamped contact law of docs/contact.md (damping only in contact, a tooth
never pulls):

    F_c = max(0, k x + c x')        x > 0        (drive flank, state +1)
    F_c = 0                         −b ≤ x ≤ 0   (separated,   state  0)
    F_c = min(0, k (x + b) + c x')  x < −b       (back flank,  state −1)

The law is a function of the state (x, x') only, so the phase plane splits into
three regions with a smooth right-hand side each,
    D = {min(x, kx + cx') > 0},  B = {max(x + b, k(x + b) + cx') < 0},  S = rest,
and the integration (scipy solve_ivp, DOP853, rtol 1e-10) stops at every
crossing of h_D = min(x, kx + cx') or h_B = max(x + b, k(x + b) + cx') (event
location), then restarts in the new region. The contact-state time fractions
come from these exact switching times.

m_e = J1 J2 / (J1 r_b2² + J2 r_b1²), F(t) = m_e (r_b1 T1(t)/J1 + r_b2 T2/J2):
J1, J2 are the whole polar inertias of each shaft's rigid rotation, the gear's
(from `drivetrain --format json model`, "bodies") plus the shaft elements'
ρ π (d_o⁴ − d_i⁴)/32 L (from the model file); their sum referred to the input,
J1 + J2 η_g², is checked against the CLI's "train_inertia_kg_m2".

    python scripts/clearance_oscillator.py --out DIR

writes DIR/clearance_oscillator_frf.png (the stepped sweeps up and down, FE
and SDOF, next to the linear mesh), DIR/clearance_oscillator_frf.csv and .md
(the sweeps), DIR/clearance_oscillator_points.md (the test's cases at Δt,
Δt/2, Δt/4) and, with --convergence, DIR/clearance_oscillator_convergence.md.
See docs/clearance_oscillator.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "clearance_oscillator.json"
BIN = os.environ.get("DRIVETRAIN_BIN", str(ROOT / "target" / "release" / "drivetrain"))

# The operating point of the check: input torque T1 [N·m], the generator torque
# balancing it (T1/|η_g|), the input speed [rad/s] (irrelevant to a constant
# mesh stiffness) and the Newmark step [s].
T1 = 1000.0
SPEED = 10.0
DT = 1e-5


# ----------------------------------------------------------------------------
# The single-DOF equivalent of the model
# ----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Oscillator:
    """m_e x'' + F_c(x, x') = F_m + F_a sin(phase(t)); SI units."""

    m_e: float  # kg
    k: float  # N/m
    c: float  # N·s/m
    b: float  # m
    F_m: float  # N
    F_a: float  # N

    @property
    def omega_n(self) -> float:
        return math.sqrt(self.k / self.m_e)

    @property
    def f_n(self) -> float:
        return self.omega_n / (2 * math.pi)

    @property
    def zeta(self) -> float:
        return self.c / (2 * math.sqrt(self.k * self.m_e))

    def with_(self, **kw) -> "Oscillator":
        return dataclasses.replace(self, **kw)


@dataclasses.dataclass(frozen=True)
class Pair:
    """The gear pair as the model file and the CLI give it."""

    J1: float  # whole polar inertia of the pinion shaft's rigid rotation [kg m²]
    J2: float  # the same of the wheel shaft
    r1: float  # base radii [m]
    r2: float
    k: float
    c: float
    b: float
    eta_g: float  # generator shaft speed ratio
    detail: dict

    @property
    def m_e(self) -> float:
        return self.J1 * self.J2 / (self.J1 * self.r2**2 + self.J2 * self.r1**2)

    def oscillator(self, T1: float, A: float, T2: float | None = None) -> Oscillator:
        """F_m from the torques (T2 balancing by default), F_a from a ripple A on T1."""
        if T2 is None:
            T2 = T1 / abs(self.eta_g)
        m = self.m_e
        F_m = m * (self.r1 * T1 / self.J1 + self.r2 * T2 / self.J2)
        F_a = m * self.r1 * A / self.J1
        return Oscillator(m_e=m, k=self.k, c=self.c, b=self.b, F_m=F_m, F_a=F_a)


def num(v: float) -> str:
    return repr(float(v))


def run_cli(args: list[str], bin_path: str = BIN) -> str:
    r = subprocess.run([bin_path, *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{bin_path} {' '.join(args)} failed ({r.returncode}):\n{r.stderr}")
    return r.stdout


def shaft_polar_inertia(shaft: dict) -> float:
    rho = shaft["material"]["density_kg_m3"]
    J = 0.0
    for e in shaft["elements"]:
        do, di = e["outer_diameter_m"], e.get("inner_diameter_m", 0.0)
        J += e.get("count", 1) * rho * math.pi * (do**4 - di**4) / 32 * e["length_m"]
    return J


def pair_from_model(model: Path | str = MODEL, bin_path: str = BIN) -> Pair:
    """J1, J2, base radii, k, c, b of the model's one mesh (gear inertias from
    the CLI's JSON model summary, shaft inertias from the model file)."""
    spec = json.loads(Path(model).read_text())
    summary = json.loads(run_cli(["--model", str(model), "--format", "json", "model"], bin_path))
    (mesh,) = spec["meshes"]
    n1, n2 = mesh["driver_node"], mesh["driven_node"]
    gears = {g["node"]: g for g in spec["gears"]}
    bodies = {b["node"]: b for b in summary["bodies"]}
    for g in (gears[n1], gears[n2]):
        if abs(g.get("helix_angle_rad", 0.0)) > 0:
            raise ValueError("the clearance oscillator needs helix angle 0")
    # Shafts by node range (the CLI numbers nodes shaft after shaft).
    shafts, s_sum = [], summary["shafts"]
    for s_spec, s in zip(spec["shafts"], s_sum):
        shafts.append((s["first_node"], s["last_node"], s["speed_ratio"], shaft_polar_inertia(s_spec)))

    def shaft_of(node):
        for i, (first, last, eta, J) in enumerate(shafts):
            if first <= node <= last:
                return i, eta, J
        raise ValueError(f"node {node} on no shaft")

    # Every rigid body on the shaft counts (here one gear each).
    def whole_J(node):
        i, eta, J_shaft = shaft_of(node)
        J_bodies = sum(b["polar_inertia_kg_m2"] for b in summary["bodies"] if shaft_of(b["node"])[0] == i)
        return eta, J_shaft, J_bodies

    eta1, Js1, Jb1 = whole_J(n1)
    eta2, Js2, Jb2 = whole_J(n2)
    J1, J2 = Js1 + Jb1, Js2 + Jb2
    _, eta_g, _ = shaft_of(spec["generator_node"])
    J_train = J1 * eta1**2 + J2 * eta2**2
    J_train_cli = summary["train_inertia_kg_m2"]
    if abs(J_train - J_train_cli) > 1e-9 * J_train_cli:
        raise ValueError(f"J1 η1² + J2 η2² = {J_train} but the CLI's train inertia is {J_train_cli}")
    r = {n: gears[n]["pitch_diameter_m"] / 2 * math.cos(gears[n]["normal_pressure_angle_rad"]) for n in (n1, n2)}
    k = mesh["constant_stiffness_n_m"]
    return Pair(
        J1=J1,
        J2=J2,
        r1=r[n1],
        r2=r[n2],
        k=k,
        c=mesh["damping_n_s_m"],
        b=mesh.get("backlash_m", 0.0),
        eta_g=eta_g,
        detail=dict(
            J_gear1=bodies[n1]["polar_inertia_kg_m2"],
            J_shaft1=Js1,
            J_gear2=bodies[n2]["polar_inertia_kg_m2"],
            J_shaft2=Js2,
            J_train=J_train,
            J_train_cli=J_train_cli,
            speed_ratio=(eta1, eta2),
        ),
    )


# ----------------------------------------------------------------------------
# Independent integration of the single-DOF equation
# ----------------------------------------------------------------------------


@dataclasses.dataclass
class Schedule:
    """A phase-continuous stepped-frequency excitation: segment i runs
    n_periods[i] whole periods at freqs[i] [Hz] (so every segment starts at
    phase 0)."""

    freqs: np.ndarray
    n_periods: np.ndarray

    @property
    def edges(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(self.n_periods / self.freqs)])

    def phase(self, t: np.ndarray) -> np.ndarray:
        e = self.edges
        i = np.clip(np.searchsorted(e, t, side="right") - 1, 0, len(self.freqs) - 1)
        return 2 * np.pi * self.freqs[i] * (t - e[i])

    @staticmethod
    def single(f: float, n: int) -> "Schedule":
        return Schedule(np.array([float(f)]), np.array([float(n)]))


def contact_force(o: Oscillator, x, v):
    """Signed contact force and state (+1, 0, −1) of the clamped law."""
    x, v = np.asarray(x, float), np.asarray(v, float)
    fd = o.k * x + o.c * v
    fb = o.k * (x + o.b) + o.c * v
    drive = (x > 0) & (fd > 0)
    back = (x < -o.b) & (fb < 0)
    F = np.where(drive, fd, np.where(back, fb, 0.0))
    s = np.where(drive, 1, np.where(back, -1, 0))
    return F, s


@dataclasses.dataclass
class SdofResult:
    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    F: np.ndarray
    state: np.ndarray
    switch_t: np.ndarray  # times of the region changes
    switch_s: np.ndarray  # the state entered there
    s0: int
    n_events: int

    def time_fractions(self, t0: float, t1: float) -> dict:
        """Exact fractions of [t0, t1] in each contact state."""
        ts = np.concatenate([[-np.inf], self.switch_t, [np.inf]])
        ss = np.concatenate([[self.s0], self.switch_s])
        frac = {1: 0.0, 0: 0.0, -1: 0.0}
        for a, b, s in zip(ts[:-1], ts[1:], ss):
            lo, hi = max(a, t0), min(b, t1)
            if hi > lo:
                frac[int(s)] += hi - lo
        return {s: f / (t1 - t0) for s, f in frac.items()}


def sdof_simulate(
    o: Oscillator,
    sched: Schedule,
    x0: float,
    v0: float,
    t_samples: np.ndarray,
    rtol: float = 1e-10,
    max_events: int = 2_000_000,
) -> SdofResult:
    """Integrates the single-DOF clearance oscillator from (x0, v0) at t = 0
    over the schedule, returning the state at t_samples (which must lie in
    (0, end of schedule]).

    Each region (+1 drive, 0 separated, −1 back flank) has a smooth
    right-hand side; solve_ivp (DOP853) stops at the crossing of the
    region's boundary (terminal events on h_D = min(x, kx + cx') and
    h_B = max(x + b, k(x + b) + cx')), and the integration restarts in the
    region entered. A boundary touched without crossing (a contact force
    that falls to zero and rises again, the grazing at the onset of
    separation) is told from a crossing by a second-order Taylor probe of the
    new region's flow 1e-9 s ahead; and the new region's own events start
    with the sign that region implies, so a re-contact right after a
    separation is never lost to the sign test at the segment's first step."""
    m, k, c, b = o.m_e, o.k, o.c, o.b
    edges = sched.edges
    t_end = edges[-1]
    x_scale = max(b, o.F_m / k)
    atol = np.array([1e-12 * x_scale, 1e-12 * x_scale * o.omega_n])

    # Both in metres: x and the contact force over k.
    def h_D(y):
        return min(y[0], y[0] + c / k * y[1])

    def h_B(y):
        return max(y[0] + b, y[0] + b + c / k * y[1])

    def Fc(s, y):
        if s == 1:
            return k * y[0] + c * y[1]
        if s == -1:
            return k * (y[0] + b) + c * y[1]
        return 0.0

    # Region s: its events as (crossing function, direction, region entered).
    exits = {1: [(h_D, -1, 0)], 0: [(h_D, +1, 1), (h_B, -1, -1)], -1: [(h_B, +1, 0)]}

    def forcing(fr, e0):
        w = 2 * np.pi * fr
        return lambda t: o.F_m + o.F_a * math.sin(w * (t - e0))

    def probe(s, F, t, y, tau=1e-9):
        """The state tau after (t, y) along region s's flow (Taylor, order 2)."""
        a = (F(t) - Fc(s, y)) / m
        # d/dt of the contact force along the flow: k x' + c x''.
        jerk = (F(t + tau) - F(t)) / tau / m
        if s == 1:
            jerk -= (k * y[1] + c * a) / m
        elif s == -1:
            jerk -= (k * y[1] + c * a) / m
        return np.array([y[0] + tau * y[1] + 0.5 * tau**2 * a, y[1] + tau * a + 0.5 * tau**2 * jerk])

    def region_of(y):
        if h_D(y) > 0:
            return 1
        if h_B(y) < 0:
            return -1
        return 0

    s = region_of((x0, v0))
    s0 = s
    y = np.array([x0, v0], float)
    t = 0.0
    t_samples = np.asarray(t_samples, float)
    out = np.full((len(t_samples), 2), np.nan)
    sw_t, sw_s = [], []
    n_ev = 0
    seg = 0
    while t < t_end * (1 - 1e-15):
        while edges[seg + 1] <= t:
            seg += 1
        t_stop = edges[seg + 1]
        F = forcing(sched.freqs[seg], edges[seg])
        t_start = t

        def rhs(tt, yy, s=s, F=F):
            return [yy[1], (F(tt) - Fc(s, yy)) / m]

        evs = []
        for fn, direction, _ in exits[s]:
            # Before the first step the event has the sign of region s.
            def e(tt, yy, fn=fn, direction=direction):
                return fn(yy) if tt > t_start else -direction * 1.0

            e.terminal, e.direction = True, direction
            evs.append(e)
        sel = np.nonzero((t_samples > t) & (t_samples <= t_stop))[0]
        t_eval = t_samples[sel]
        if not len(sel) or t_eval[-1] < t_stop:
            t_eval = np.concatenate([t_eval, [t_stop]])
        sol = solve_ivp(rhs, (t, t_stop), y, method="DOP853", t_eval=t_eval, events=evs, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(sol.message)
        ys = np.asarray(sol.y, float).reshape(2, -1)
        n_got = min(ys.shape[1], len(sel))
        out[sel[:n_got]] = ys[:, :n_got].T
        if sol.status == 1:  # an event
            i = next(i for i, te in enumerate(sol.t_events) if len(te))
            t = float(sol.t_events[i][0])
            y = sol.y_events[i][0].copy()
            fn, direction, s_new = exits[s][i]
            # A crossing only if the new region's flow leaves the old one.
            if direction * fn(probe(s_new, F, t, y)) > 0:
                s = s_new
                sw_t.append(t)
                sw_s.append(s)
            n_ev += 1
            if n_ev > max_events:
                raise RuntimeError("too many contact events")
        else:
            t = t_stop
            y = ys[:, -1].copy()
        margin = 1e-9 * x_scale
        lost = (s != 1 and h_D(y) > margin) or (s != -1 and h_B(y) < -margin) or (s == 1 and h_D(y) < -margin)
        if lost or (s == -1 and h_B(y) > margin):
            raise RuntimeError(f"SDOF integration lost its contact region at t = {t}: state {y}, region {s}")
    Fo, st = contact_force(o, out[:, 0], out[:, 1])
    return SdofResult(
        t=t_samples,
        x=out[:, 0],
        v=out[:, 1],
        F=Fo,
        state=st,
        switch_t=np.array(sw_t),
        switch_s=np.array(sw_s, int),
        s0=s0,
        n_events=n_ev,
    )


def sample_grid(sched: Schedule, dt: float) -> np.ndarray:
    """The FE's output times k·dt, 1 ≤ k, k·dt ≤ the schedule's end."""
    n = int(math.floor(sched.edges[-1] / dt * (1 + 1e-12)))
    t = dt * np.arange(1, n + 1)
    t[-1] = min(t[-1], sched.edges[-1])  # k·dt rounded past the end
    return t


# ----------------------------------------------------------------------------
# The FE model through the CLI
# ----------------------------------------------------------------------------


@dataclasses.dataclass
class FeResult:
    t: np.ndarray
    x: np.ndarray
    F: np.ndarray
    state: np.ndarray
    F_linear_col: np.ndarray
    stderr: str


def read_csv(path: Path) -> dict:
    with open(path) as fh:
        names = fh.readline().strip().split(",")
    try:
        import pandas as pd

        a = pd.read_csv(path, dtype=float, engine="c").to_numpy()
    except ImportError:  # pragma: no cover
        a = np.loadtxt(path, delimiter=",", skiprows=1)
    return {n: a[:, i] for i, n in enumerate(names)}


def fe_simulate(
    pair: Pair,
    sched: Schedule,
    A: float,
    model: Path | str = MODEL,
    T1: float = T1,
    dt: float = DT,
    bin_path: str = BIN,
    keep_last: float | None = None,
    workdir: Path | None = None,
) -> FeResult:
    """The FE model in torque drive with T1 + A sin(phase(t)) on the input
    and the balancing T1/|η_g| on the generator; a single-frequency schedule
    uses --torque-ripple, a stepped one a --torque-profile tabulated at every
    step (so Newmark sees the exact sine at its step times)."""
    spec = json.loads(Path(model).read_text())
    n1, n2 = spec["meshes"][0]["driver_node"], spec["meshes"][0]["driven_node"]
    T2 = T1 / abs(pair.eta_g)
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        out = Path(tmp) / "fe.csv"
        t_end = sched.edges[-1]
        # (--torque-profile replaces --torque, which must then be left out;
        # the generator torque is given: its default balances --torque.)
        args = ["--model", str(model), "--drive", "torque", "--generator-torque", num(T2)]
        if len(sched.freqs) == 1:
            args += ["--torque", num(T1)]
        args += ["simulate", "--speed", num(SPEED), "--t-end", num(t_end), "--dt", num(dt)]
        args += ["--nodes", f"{n1},{n2}", "--dofs", "theta_z", "--out", str(out)]
        if keep_last is not None:
            args += ["--keep-last", num(keep_last)]
        if len(sched.freqs) == 1:
            args += ["--torque-ripple", f"{num(A)}@{num(sched.freqs[0])}"]
        else:
            tt = np.concatenate([[0.0], sample_grid(sched, dt)])
            prof = Path(tmp) / "torque.csv"
            T = T1 + A * np.sin(sched.phase(tt))
            np.savetxt(prof, np.column_stack([tt, T]), delimiter=",", header="time_s,torque_n_m", comments="", fmt="%.17g")
            args += ["--torque-profile", str(prof)]
        r = subprocess.run([bin_path, *args], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{bin_path} {' '.join(args)} failed:\n{r.stderr}")
        d = read_csv(out)
    # θ2 positive in the wheel's driven sense = −θz (external pair).
    x = pair.r1 * d[f"node{n1}_theta_z_rad"] + pair.r2 * d[f"node{n2}_theta_z_rad"]
    key = f"mesh_n{n1}_n{n2}"
    if f"{key}_force_n" in d:
        F, st = d[f"{key}_force_n"], d[f"{key}_contact"].astype(int)
    else:  # the linear mesh (no backlash_m): it pulls
        F, st = d["mesh_force_n"], np.ones(len(x), int)
    return FeResult(t=d["time_s"], x=x, F=F, state=st, F_linear_col=d["mesh_force_n"], stderr=r.stderr)


def without_backlash(model: Path | str, dst: Path) -> Path:
    spec = json.loads(Path(model).read_text())
    for m in spec["meshes"]:
        m.pop("backlash_m", None)
    spec["name"] = spec["name"] + " — linear mesh (backlash_m removed)"
    dst.write_text(json.dumps(spec, indent=2))
    return dst


# ----------------------------------------------------------------------------
# Steady-state measures
# ----------------------------------------------------------------------------


def window_metrics(t, x, F, state, t0, t1, fractions=None) -> dict:
    """Max/min force, mean and peak-to-peak of x and the state fractions over
    the samples with t0 < t ≤ t1 (fractions of samples, or exact ones if given)."""
    m = (t > t0 + 1e-12) & (t <= t1 + 1e-12)
    # The time mean over exactly [t0, t1] (trapezoid, the ends interpolated):
    # a plain sample mean over a window that is not a whole number of steps
    # is off by up to amplitude/(samples in the window).
    tt = np.concatenate([[t0], t[m], [t1]])
    xx = np.concatenate([[np.interp(t0, t, x)], x[m], [np.interp(t1, t, x)]])
    x_mean = float(np.sum(0.5 * (xx[1:] + xx[:-1]) * np.diff(tt)) / (t1 - t0))
    if fractions is None:
        n = m.sum()
        fractions = {s: float(np.count_nonzero(state[m] == s)) / n for s in (1, 0, -1)}
    return dict(
        F_max=float(F[m].max()),
        F_min=float(F[m].min()),
        x_mean=x_mean,
        x_pp=float(x[m].max() - x[m].min()),
        sep=fractions[0],
        back=fractions[-1],
    )


def steady(t, x, F, state, f: float, t_end: float, n_win: int, sdof: SdofResult | None = None) -> tuple[dict, dict]:
    """Measures over the last n_win periods and over the n_win before (the
    settling check)."""
    T = n_win / f
    last = (t_end - T, t_end)
    prev = (t_end - 2 * T, t_end - T)
    fr = (lambda w: sdof.time_fractions(*w)) if sdof is not None else (lambda w: None)
    return window_metrics(t, x, F, state, *last, fr(last)), window_metrics(t, x, F, state, *prev, fr(prev))


def periodicity(t, x, f, t_end, n_win) -> float:
    """The spread of the per-period maxima and minima of x over the last
    n_win periods, relative to the peak-to-peak: ~0 (sampling) for a
    period-1 response, O(1) for a subharmonic or chaotic one."""
    T = 1 / f
    mx, mn = [], []
    for j in range(n_win):
        m = (t > t_end - (j + 1) * T + 1e-12) & (t <= t_end - j * T + 1e-12)
        mx.append(x[m].max())
        mn.append(x[m].min())
    m = t > t_end - n_win * T + 1e-12
    pp = x[m].max() - x[m].min()
    return float(max(np.ptp(mx), np.ptp(mn)) / pp)


def linear_pp(o: Oscillator, f, dt: float | None = None) -> np.ndarray:
    """Closed-form peak-to-peak of x of the linear mesh (it pulls); with dt,
    that of Newmark's average-acceleration rule at step dt (the trapezoidal
    rule, whose steady response at ω is the continuous one at
    Ω = (2/Δt) tan(ωΔt/2))."""
    w = 2 * np.pi * np.asarray(f, float)
    if dt is not None:
        w = 2 / dt * np.tan(w * dt / 2)
    return 2 * o.F_a / np.sqrt((o.k - o.m_e * w**2) ** 2 + (o.c * w) ** 2)


# ----------------------------------------------------------------------------
# The check's cases (shared with tests/reference/test_clearance_oscillator.py)
# ----------------------------------------------------------------------------

# Ripple amplitude on T1 [N·m] and the frequencies [Hz] of the point checks,
# each run from the model's static state (CLI --start steady: x = F_m/k,
# x' = 0) with --torque-ripple for N_PERIODS periods, measured over the last
# N_WIN.
A_RIPPLE = 200.0


@dataclasses.dataclass(frozen=True)
class Case:
    """A point check: ripple A [N·m] over a phase-continuous schedule of
    (frequency Hz, periods) from the static state, measured over the last
    N_WIN periods of the last segment."""

    A: float
    segments: tuple
    what: str

    @property
    def f(self) -> float:
        return self.segments[-1][0]

    def schedule(self) -> Schedule:
        return Schedule(np.array([s[0] for s in self.segments], float), np.array([s[1] for s in self.segments], float))


CASES = {
    "below": Case(A_RIPPLE, ((700.0, 120),), "below the jump region: contact kept"),
    "jump_contact": Case(A_RIPPLE, ((975.0, 120),), "inside the jump region, from the static state: the contact branch"),
    "jump_separated": Case(
        A_RIPPLE, ((1100.0, 110), (975.0, 120)), "inside the jump region, continued from 1100 Hz: the separated branch"
    ),
    "separated": Case(A_RIPPLE, ((1100.0, 200),), "between the jump up and the end of the separated branch: the one steady state separates"),
    "above": Case(A_RIPPLE, ((1400.0, 160),), "above the jump region: contact kept"),
    "back": Case(2 * A_RIPPLE, ((1000.0, 120),), "a ripple twice as large: the back flank is hit (state −1)"),
}
N_WIN = 20


def point_case(pair: Pair, name: str, dts=(DT, DT / 2), model=MODEL, bin_path=BIN, n_win=N_WIN, sdof=True):
    """The case with the FE model at each step of dts (each a whole fraction
    of the finest) and the SDOF reference once, sampled on the finest grid
    and measured on each FE grid."""
    case = CASES[name]
    f, A = case.f, case.A
    o = pair.oscillator(T1, A)
    sched = case.schedule()
    t_end = sched.edges[-1]
    keep = 2 * n_win / f + 2 * max(dts)
    r = dict(name=name, f=f, A=A, osc=o, dts=tuple(dts), fe={}, fe_prev={}, fe_periodicity={}, fe_raw={}, sdof={}, sdof_prev={})
    for dt in dts:
        fe = fe_simulate(pair, sched, A, model=model, dt=dt, bin_path=bin_path, keep_last=keep)
        r["fe_raw"][dt] = fe
        r["fe"][dt], r["fe_prev"][dt] = steady(fe.t, fe.x, fe.F, fe.state, f, t_end, n_win)
        r["fe_periodicity"][dt] = periodicity(fe.t, fe.x, f, t_end, n_win)
    if sdof:
        dt_min = min(dts)
        ts = sample_grid(sched, dt_min)
        idx = np.nonzero(ts > t_end - keep)[0]
        sd = sdof_simulate(o, sched, o.F_m / o.k, 0.0, ts[idx])
        r["sdof_raw"] = sd
        for dt in dts:
            step = int(round(dt / dt_min))
            m = (idx + 1) % step == 0  # the samples at k·dt
            m[-1] = True  # the end (k·dt rounded past it: see sample_grid)
            r["sdof"][dt], r["sdof_prev"][dt] = steady(sd.t[m], sd.x[m], sd.F[m], sd.state[m], f, t_end, n_win, sd)
        r["sdof_periodicity"] = periodicity(sd.t, sd.x, f, t_end, n_win)
        w = (t_end - n_win / f, t_end)
        r["transitions_per_period"] = int(np.count_nonzero((sd.switch_t > w[0]) & (sd.switch_t <= w[1]))) / n_win
    return r


def impacting(r: dict) -> bool:
    """A case whose reference loses contact (the FE then integrates impacts)."""
    return r["sdof"][r["dts"][0]]["sep"] > 0


def tolerances(r: dict, dt: float) -> dict:
    """The bounds on |FE − SDOF| (units of compare()) at step dt; see
    docs/clearance_oscillator.md for where each number comes from.

    Contact kept (the response is linear): Newmark's period error,
    (ω_n Δt)²/12 = 4.1e-4 at Δt = 1e-5, is second order; at the most
    resonant case (975 Hz) the measured F_max error is 1.43e-3 / 5.2e-4 /
    2.9e-4 F_m at Δt, Δt/2, Δt/4 over a floor of 2.2e-4 F_m from the FE's own
    modelling differences (its linear f_n is 7.1e-5 below √(k/m_e)/2π: shaft
    torsion and the 1e13 N/m bearings). Bound: 2.5e-3 (Δt/1e-5)² + 5e-4 F_m.
    x_pp = 2 × the force amplitude in units of x_s; x_mean: the bearings'
    series compliance makes the torsional x 2k/k_b = 4e-5 x_s larger than δ.

    Contact lost (impacts): the active set switches a flank on at the step's
    end, so the contact and damper force of an impact step is off by up to
    c·v·Δt/2: first order, ζ ω_n Δt = 2.4e-3 of the impact velocity at
    Δt = 1e-5, with the sign set by where the impact falls in its step.
    Measured (`--convergence`, Δt = 1e-5 … 6.25e-7): |F error| ≤ 2.5e-2 F_m ·
    Δt/1e-5 (the light-shaft variant, where it halves cleanly with Δt) plus
    ≤ 3.8e-3 F_m at the finest steps, from shaft torsion (the undamped
    44.6/49.9 kHz shaft modes, rung by the impacts) and the f_n shift, which
    the impacting response amplifies (the SDOF with m_e·(1 + 1.4e-4): +1.9e-3
    F_m). Bound: 1.5 × (2.5e-2 Δt/1e-5 + 4e-3) F_m; x_pp twice that; x_mean
    measured ≤ 1.3e-3 x_s · Δt/1e-5 + 3e-4: bound 1.5× that.

    State fractions: the FE's are fractions of steps, each of the n state
    changes per period resolved to a step: ± n/2 · Δt·f."""
    s = dt / 1e-5
    frac = max(r.get("transitions_per_period", 0), 1) / 2 * dt * r["f"]
    if not impacting(r):
        F = 2.5e-3 * s**2 + 5e-4
        return dict(F_max=F, F_min=F, x_mean=1e-4, x_pp=2 * F, sep=0.0, back=0.0)
    F = 1.5 * (2.5e-2 * s + 4e-3)
    return dict(F_max=F, F_min=F, x_mean=1.5 * (1.3e-3 * s + 3e-4), x_pp=2 * F, sep=frac, back=frac)


def compare(a: dict, b: dict, o: Oscillator) -> dict:
    """The differences the test bounds: forces relative to F_m, x relative to
    the static deflection x_s = F_m/k, fractions absolute."""
    xs = o.F_m / o.k
    return dict(
        F_max=(a["F_max"] - b["F_max"]) / o.F_m,
        F_min=(a["F_min"] - b["F_min"]) / o.F_m,
        x_mean=(a["x_mean"] - b["x_mean"]) / xs,
        x_pp=(a["x_pp"] - b["x_pp"]) / xs,
        sep=a["sep"] - b["sep"],
        back=a["back"] - b["back"],
    )


# ----------------------------------------------------------------------------
# Frequency sweeps
# ----------------------------------------------------------------------------

# Hz: 25 Hz steps, 10 Hz through the jump region.
SWEEP_F = np.concatenate([np.arange(600.0, 850.0, 25.0), np.arange(850.0, 1250.0, 10.0), np.arange(1250.0, 1500.1, 25.0)])
SWEEP_STEP_S = 0.1  # at least this long per step (whole periods)
SWEEP_WIN = 10  # periods measured at the end of each step (and the 10 before: settling)


def sweep_schedule(freqs) -> Schedule:
    freqs = np.asarray(freqs, float)
    return Schedule(freqs, np.ceil(SWEEP_STEP_S * freqs))


def sweep_measures(t, x, F, state, sched: Schedule, n_win: int = SWEEP_WIN, sdof: SdofResult | None = None):
    """Per step: the measures over its last n_win periods, and 'settle', the
    relative change of x_pp from the n_win periods before."""
    rows = []
    e = sched.edges
    for i, f in enumerate(sched.freqs):
        t1 = e[i + 1]
        t0 = t1 - n_win / f
        tp = t0 - n_win / f
        m = window_metrics(t, x, F, state, t0, t1, sdof.time_fractions(t0, t1) if sdof is not None else None)
        mp = window_metrics(t, x, F, state, tp, t0, sdof.time_fractions(tp, t0) if sdof is not None else None)
        m["settle"] = abs(m["x_pp"] - mp["x_pp"]) / max(m["x_pp"], 1e-30)
        m["f"] = float(f)
        rows.append(m)
    return rows


def sweep_samples(sched: Schedule, dt: float) -> np.ndarray:
    """The FE grid's samples in each step's last 2·SWEEP_WIN periods."""
    ts = sample_grid(sched, dt)
    e = sched.edges
    keep = np.zeros(len(ts), bool)
    for i, f in enumerate(sched.freqs):
        keep |= (ts > e[i + 1] - 2 * SWEEP_WIN / f - dt) & (ts <= e[i + 1] + 1e-12)
    return ts[keep]


def _sdof_sweep(args):
    o, freqs, dt = args
    sched = sweep_schedule(freqs)
    sd = sdof_simulate(o, sched, o.F_m / o.k, 0.0, sweep_samples(sched, dt))
    return sweep_measures(sd.t, sd.x, sd.F, sd.state, sched, SWEEP_WIN, sd)


def run_sweeps(pair: Pair, A: float, dt: float = DT, model=MODEL, bin_path=BIN, processes: int = 2):
    """Stepped sweeps up and down (each step SWEEP_STEP_S long, continuing
    from the previous step's state): the SDOF reference (the two directions
    in parallel), the FE model through --torque-profile, and the FE model
    without backlash_m (up only: it is linear)."""
    from multiprocessing import get_context

    o = pair.oscillator(T1, A)
    dirs = (("up", SWEEP_F), ("down", SWEEP_F[::-1]))
    with get_context("fork").Pool(processes) as pool:
        sd_rows = pool.map(_sdof_sweep, [(o, fs, dt) for _, fs in dirs])
    res = {}
    for (direction, fs), rows in zip(dirs, sd_rows):
        res[("sdof", direction)] = rows
        sched = sweep_schedule(fs)
        fe = fe_simulate(pair, sched, A, model=model, dt=dt, bin_path=bin_path)
        res[("fe", direction)] = sweep_measures(fe.t, fe.x, fe.F, fe.state, sched)
    with tempfile.TemporaryDirectory() as d:
        lin = without_backlash(model, Path(d) / "linear.json")
        sched = sweep_schedule(SWEEP_F)
        fe = fe_simulate(pair, sched, A, model=lin, dt=dt, bin_path=bin_path)
        res[("fe_linear", "up")] = sweep_measures(fe.t, fe.x, fe.F, fe.state, sched)
    return o, res


def jump_frequencies(rows, key="sep") -> list[tuple[float, float]]:
    """Consecutive sweep steps between which the response switches between
    'contact kept' and 'separates' (frequencies in sweep order)."""
    return [(a["f"], b["f"]) for a, b in zip(rows[:-1], rows[1:]) if (a[key] > 0) != (b[key] > 0)]


# ----------------------------------------------------------------------------
# main: the figure and the tables
# ----------------------------------------------------------------------------

QUANTITIES = ("F_max", "F_min", "x_mean", "x_pp", "sep", "back")


def describe(pair: Pair, o: Oscillator) -> list[str]:
    d = pair.detail
    return [
        f"J1 = {d['J_gear1']:.6e} (gear) + {d['J_shaft1']:.6e} (shaft) = {pair.J1:.6e} kg m^2; "
        f"J2 = {d['J_gear2']:.6e} + {d['J_shaft2']:.6e} = {pair.J2:.6e} kg m^2",
        f"J1 + J2 eta_g^2 = {d['J_train']:.9e} kg m^2 = the CLI's train inertia {d['J_train_cli']:.9e}",
        f"r_b1 = {pair.r1:.7f} m, r_b2 = {pair.r2:.7f} m, m_e = {pair.m_e:.6f} kg",
        f"k = {o.k:.4g} N/m, c = {o.c:.4g} N s/m, b = {o.b:.4g} m, f_n = {o.f_n:.3f} Hz, zeta = {o.zeta:.5f}",
        f"T1 = {T1:g} N m, T2 = T1/|eta_g| = {T1 / abs(pair.eta_g):g} N m: F_m = {o.F_m:.3f} N (= T1/r_b1 = {T1 / pair.r1:.3f} N), "
        f"x_s = F_m/k = {o.F_m / o.k:.4e} m, b/x_s = {o.b / (o.F_m / o.k):.4f}",
        f"A = {A_RIPPLE:g} N m: F_a = m_e r_b1 A/J1 = {o.F_a:.3f} N, F_a/F_m = {o.F_a / o.F_m:.4f}",
    ]


def case_table(points: list[dict]) -> str:
    """FE vs SDOF per case and step; forces / F_m, x / x_s."""
    out = [
        "| case | f Hz | A N·m | run | F_max/F_m | F_min/F_m | x_mean/x_s | x_pp/x_s | separated | back flank | settle | period-1 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in points:
        o = r["osc"]
        xs = o.F_m / o.k

        def row(label, m, prev, per):
            settle = abs(m["x_pp"] - prev["x_pp"]) / m["x_pp"]
            return (
                f"| {r['name']} | {r['f']:g} | {r['A']:g} | {label} | {m['F_max'] / o.F_m:.5f} | {m['F_min'] / o.F_m:.5f} | "
                f"{m['x_mean'] / xs:.5f} | {m['x_pp'] / xs:.5f} | {m['sep']:.5f} | {m['back']:.5f} | {settle:.1e} | {per:.1e} |"
            )

        dt0 = r["dts"][0]
        out.append(row("SDOF", r["sdof"][dt0], r["sdof_prev"][dt0], r["sdof_periodicity"]))
        for dt in r["dts"]:
            out.append(row(f"FE Δt={dt:g}", r["fe"][dt], r["fe_prev"][dt], r["fe_periodicity"][dt]))
    return "\n".join(out) + "\n"


def diff_table(points: list[dict]) -> str:
    out = [
        "| case | Δt s | ΔF_max/F_m | ΔF_min/F_m | Δx_mean/x_s | Δx_pp/x_s | Δsep | Δback | worst |diff|/tolerance |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in points:
        for dt in r["dts"]:
            d = compare(r["fe"][dt], r["sdof"][dt], r["osc"])
            tol = tolerances(r, dt)
            ratio = max(abs(d[q]) / tol[q] if tol[q] > 0 else (0.0 if d[q] == 0 else math.inf) for q in QUANTITIES)
            out.append(f"| {r['name']} | {dt:g} | " + " | ".join(f"{d[q]:+.2e}" for q in QUANTITIES) + f" | {ratio:.2f} |")
    return "\n".join(out) + "\n"


def light_shaft_variant(model: Path | str, dst: Path, factor: float = 1e-3) -> Path:
    """The model with its shafts' density times factor: (almost) no shaft
    inertia, so no shaft torsion modes."""
    spec = json.loads(Path(model).read_text())
    for sh in spec["shafts"]:
        sh["material"]["density_kg_m3"] *= factor
    spec["name"] += f" — shaft density x {factor:g}"
    dst.write_text(json.dumps(spec, indent=2))
    return dst


def convergence(model=MODEL, bin_path=BIN, dts=(1e-5, 5e-6, 2.5e-6, 1.25e-6, 6.25e-7)) -> str:
    """The back-flank case at ever smaller Δt, for the model and for its
    light-shaft variant (the same case scaled to it: f/f_n and F_a/F_m kept),
    as a markdown table of FE − SDOF."""
    pair = pair_from_model(model, bin_path)
    base = CASES["back"]
    o = pair.oscillator(T1, base.A)
    lines = [
        "| model | f Hz | A N·m | Δt s | ΔF_max/F_m | ΔF_min/F_m | Δx_mean/x_s | Δx_pp/x_s | Δsep | Δback | FE period-1 |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as d:
        light = light_shaft_variant(model, Path(d) / "light.json")
        for label, m in (("steel shafts", model), ("shaft density /1000", light)):
            p = pair_from_model(m, bin_path)
            ol = p.oscillator(T1, base.A)
            f = base.f * ol.f_n / o.f_n
            A = base.A * (o.F_a / o.F_m) / (ol.F_a / ol.F_m)
            n = int(round(base.segments[0][1] * f / base.f))
            CASES["_conv"] = Case(A, ((f, n),), "convergence")
            try:
                r = point_case(p, "_conv", dts=dts, model=m, bin_path=bin_path)
            finally:
                del CASES["_conv"]
            for dt in dts:
                dd = compare(r["fe"][dt], r["sdof"][dt], r["osc"])
                lines.append(
                    f"| {label} | {f:.1f} | {A:.1f} | {dt:g} | " + " | ".join(f"{dd[q]:+.2e}" for q in QUANTITIES)
                    + f" | {r['fe_periodicity'][dt]:.1e} |"
                )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="output directory")
    ap.add_argument("--model", type=Path, default=MODEL)
    ap.add_argument("--bin", default=BIN, help="the drivetrain CLI (default $DRIVETRAIN_BIN or target/release/drivetrain)")
    ap.add_argument("--no-sweeps", action="store_true", help="only the point cases")
    ap.add_argument(
        "--convergence", action="store_true",
        help="also the back-flank case at Δt = 1e-5 … 6.25e-7 s, with and without shaft inertia (clearance_oscillator_convergence.md)",
    )
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t_start = time.time()

    pair = pair_from_model(args.model, args.bin)
    o = pair.oscillator(T1, A_RIPPLE)
    info = describe(pair, o)
    print("\n".join(info))

    points = [point_case(pair, name, dts=(DT, DT / 2, DT / 4), model=args.model, bin_path=args.bin) for name in CASES]
    cases = "\n".join(f"- `{n}`: {c.what}; A = {c.A:g} N·m, schedule {list(c.segments)} (Hz, periods)" for n, c in CASES.items())
    text = (
        "# Clearance oscillator: FE model vs single-DOF reference\n\n"
        + "\n".join(f"- {s}" for s in info)
        + "\n\nCases (from the static state, CLI `--start steady`):\n\n"
        + cases
        + f"\n\nMeasured over the last {N_WIN} periods; forces / F_m, x / x_s; 'separated', 'back flank': fractions of "
        "time (SDOF: exact, from the switching times; FE: fractions of steps); 'settle': relative change of x_pp from "
        f"the {N_WIN} periods before; 'period-1': spread of the per-period extrema of x / x_pp.\n\n"
        + case_table(points)
        + "\nFE − SDOF (the test bounds these at Δt and Δt/2; tolerances in `tolerances()`):\n\n"
        + diff_table(points)
    )
    (args.out / "clearance_oscillator_points.md").write_text(text)
    print(text)
    if args.convergence:
        conv = convergence(args.model, args.bin)
        (args.out / "clearance_oscillator_convergence.md").write_text(
            "# Clearance oscillator: the back-flank case as Δt falls\n\nFE − SDOF (forces / F_m, x / x_s); the light-shaft "
            "variant has the case scaled to keep f/f_n and F_a/F_m.\n\n" + conv
        )
        print(conv)
    if args.no_sweeps:
        return 0

    o, res = run_sweeps(pair, A_RIPPLE, model=args.model, bin_path=args.bin)
    xs = o.F_m / o.k
    lines = ["f_hz,sweep,run,F_max_n,F_min_n,x_mean_m,x_pp_m,separated_fraction,back_flank_fraction,settle"]
    for (run, direction), rows in res.items():
        for r in rows:
            lines.append(
                f"{r['f']:g},{direction},{run},{r['F_max']:.6e},{r['F_min']:.6e},{r['x_mean']:.6e},{r['x_pp']:.6e},"
                f"{r['sep']:.6f},{r['back']:.6f},{r['settle']:.2e}"
            )
    (args.out / "clearance_oscillator_frf.csv").write_text("\n".join(lines) + "\n")
    md = ["# Clearance oscillator: stepped-frequency sweeps", "", *[f"- {s}" for s in info]]
    md.append(f"- steps of {SWEEP_STEP_S:g} s (whole periods), each continuing from the previous; measured over the last {SWEEP_WIN} periods")
    for key in (("sdof", "up"), ("fe", "up"), ("sdof", "down"), ("fe", "down")):
        md.append(f"- contact lost/regained between steps ({key[0]}, sweep {key[1]}): {jump_frequencies(res[key])} Hz")
    for k in ("up", "down"):
        dF = [abs(a["F_max"] - b["F_max"]) / o.F_m for a, b in zip(res[("fe", k)], res[("sdof", k)])]
        dx = [abs(a["x_pp"] - b["x_pp"]) / xs for a, b in zip(res[("fe", k)], res[("sdof", k)])]
        i, j = int(np.argmax(dF)), int(np.argmax(dx))
        md.append(
            f"- sweep {k}: largest |FE − SDOF| F_max {dF[i]:.2e} F_m (at {res[('fe', k)][i]['f']:g} Hz), "
            f"x_pp {dx[j]:.2e} x_s (at {res[('fe', k)][j]['f']:g} Hz)"
        )
    settle = {k: max(r["settle"] for r in res[k]) for k in res}
    md.append(f"- largest settle (x_pp change over the last {SWEEP_WIN} periods): " + ", ".join(f"{k[0]} {k[1]} {v:.1e}" for k, v in settle.items()))
    md += ["", "| f Hz | SDOF up x_pp/x_s | FE up | SDOF down | FE down | FE linear | linear closed form | SDOF up sep | SDOF down sep | SDOF down back | FE down back |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for i, f in enumerate(SWEEP_F):
        su, fu = res[("sdof", "up")][i], res[("fe", "up")][i]
        sdn, fdn = res[("sdof", "down")][-1 - i], res[("fe", "down")][-1 - i]
        fl = res[("fe_linear", "up")][i]
        md.append(
            f"| {f:g} | {su['x_pp'] / xs:.4f} | {fu['x_pp'] / xs:.4f} | {sdn['x_pp'] / xs:.4f} | {fdn['x_pp'] / xs:.4f} | "
            f"{fl['x_pp'] / xs:.4f} | {linear_pp(o, f) / xs:.4f} | {su['sep']:.3f} | {sdn['sep']:.3f} | {sdn['back']:.3f} | {fdn['back']:.3f} |"
        )
    (args.out / "clearance_oscillator_frf.md").write_text("\n".join(md) + "\n")
    print("\n".join(md[len(info) + 2 : len(info) + 11]))
    plot_frf(o, res, args.out / "clearance_oscillator_frf.png")
    print(f"wrote {args.out}/clearance_oscillator_frf.png, _frf.csv, _frf.md, _points.md in {time.time() - t_start:.0f} s")
    return 0


def plot_frf(o: Oscillator, res: dict, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs = o.F_m / o.k
    fig, axs = plt.subplots(2, 1, figsize=(10, 10), sharex=True, gridspec_kw=dict(height_ratios=[3, 2]))
    ff = np.linspace(SWEEP_F[0], SWEEP_F[-1], 800)
    sty = {"up": ("C0", "^"), "down": ("C3", "v")}
    fl = res[("fe_linear", "up")]
    back = [r["f"] for r in res[("sdof", "down")] if r["back"] > 0]

    ax = axs[0]
    ax.plot(ff, linear_pp(o, ff) * 1e6, color="0.6", lw=1.5, label="no backlash (linear mesh): closed form")
    ax.plot([r["f"] for r in fl], [r["x_pp"] * 1e6 for r in fl], "x", color="0.3", ms=6, label="no backlash (linear mesh): FE model")
    for direction in ("up", "down"):
        col, mk = sty[direction]
        sd, fe = res[("sdof", direction)], res[("fe", direction)]
        ax.plot([r["f"] for r in sd], [r["x_pp"] * 1e6 for r in sd], "-", color=col, lw=1.5, label=f"backlash: SDOF reference, sweep {direction}")
        ax.plot([r["f"] for r in fe], [r["x_pp"] * 1e6 for r in fe], mk, color=col, mfc="none", ms=7, label=f"backlash: FE model, sweep {direction}")
        # The jump of this sweep: where contact is lost going up, regained going down.
        for fa, fb in jump_frequencies(sd):
            ra = next(r for r in sd if r["f"] == fa)
            rb = next(r for r in sd if r["f"] == fb)
            if abs(rb["x_pp"] - ra["x_pp"]) > 0.5 * xs:
                ax.annotate(
                    "", xy=(fb, rb["x_pp"] * 1e6), xytext=(fa, ra["x_pp"] * 1e6),
                    arrowprops=dict(arrowstyle="->", color=col, lw=1.5, shrinkA=4, shrinkB=4),
                )
                ax.text(min(fa, fb) - 8, 0.5 * (ra["x_pp"] + rb["x_pp"]) * 1e6 - (20 if direction == "up" else 0),
                        f"jump, sweep {direction}\n{fa:g} → {fb:g} Hz", color=col, fontsize=8, ha="right", va="center")
    ax.axhline(2 * xs * 1e6, color="k", ls=":", lw=1)
    ax.text(SWEEP_F[0] + 5, 2 * xs * 1e6, "x_pp = 2 F_m/k: a linear mesh would lose contact above", va="bottom", fontsize=8)
    ax.set_ylim(0, None)
    ax.axvline(o.f_n, color="k", ls="--", lw=0.8)
    ax.text(o.f_n, ax.get_ylim()[1] * 0.98, f" f_n = √(k/m_e)/2π = {o.f_n:.1f} Hz", va="top", fontsize=8)
    ax.set_ylabel("steady peak-to-peak of x = r_b1 θ1 − r_b2 θ2  [µm]")
    ax.grid(alpha=0.3)
    ax.set_title(
        "Clearance oscillator, models/clearance_oscillator.json: 30/60 spur pair, k = %.0e N/m, ζ = %.3f, "
        "b = %.0f µm\nT1 = %.0f N·m + %.0f N·m·sin 2πft (F_a/F_m = %.3f), T2 = %.0f N·m; stepped sweeps, %.1f s per step, "
        "Δt = %.0e s" % (o.k, o.zeta, o.b * 1e6, T1, A_RIPPLE, o.F_a / o.F_m, 2 * T1, SWEEP_STEP_S, DT),
        fontsize=9.5,
    )

    ax = axs[1]
    w = 2 * np.pi * ff
    amp = o.F_a * np.abs(o.k + 1j * o.c * w) / np.abs(o.k - o.m_e * w**2 + 1j * o.c * w)
    ax.plot(ff, 1 + amp / o.F_m, color="0.6", lw=1.2, label="no backlash: closed form")
    ax.plot(ff, 1 - amp / o.F_m, color="0.6", lw=1.2)
    ax.plot([r["f"] for r in fl], [r["F_max"] / o.F_m for r in fl], "x", color="0.3", ms=5, label="no backlash: FE (it pulls)")
    ax.plot([r["f"] for r in fl], [r["F_min"] / o.F_m for r in fl], "x", color="0.3", ms=5)
    for direction in ("up", "down"):
        col, mk = sty[direction]
        sd, fe = res[("sdof", direction)], res[("fe", direction)]
        for key, ls in (("F_max", "-"), ("F_min", "--")):
            ax.plot([r["f"] for r in sd], [r[key] / o.F_m for r in sd], ls, color=col, lw=1.3,
                    label=f"SDOF, sweep {direction}: {'max' if key == 'F_max' else 'min'}")
        ax.plot([r["f"] for r in fe], [r["F_max"] / o.F_m for r in fe], mk, color=col, mfc="none", ms=5, label=f"FE, sweep {direction}")
        ax.plot([r["f"] for r in fe], [r["F_min"] / o.F_m for r in fe], mk, color=col, mfc="none", ms=5)
    if back:
        for a_ in axs:
            a_.axvspan(min(back) - 5, max(back) + 5, color="C3", alpha=0.08, lw=0)
        ax.text(min(back) - 10, -0.8, "back flank hit\n(sweep down, shaded)", color="C3", fontsize=8, ha="right", va="center")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("excitation frequency f [Hz]")
    ax.set_ylabel("max and min mesh force / F_m  [–]\n(F_m = T1/r_b1 = %.0f N)" % o.F_m)
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
