#!/usr/bin/env python3
"""Design calculation of models/nrel5mw_parallel.json (SPEC §11.5).

A stand-in for the NREL 5-MW reference turbine's drivetrain (Jonkman et al.,
NREL/TP-500-38060; ROSCO's NREL-5MW tuning uses the same numbers) built from
this model's parts: a main shaft (LSS) on two main bearings with the rotor as
a lumped inertia on the hub node, three parallel helical stages on two
intermediate shafts and the high-speed shaft (HSS), and the generator as a
lumped inertia at the HSS's far end. Real 5 MW gearboxes have a planetary
first stage; this model has parallel stages only.

The script chooses the teeth, sizes each stage with an ISO 6336-style
contact (and bending) stress estimate, lays out the shafts, estimates the
rotor-to-generator torsional stiffness referred to the LSS (a series sum of
shaft torsion and Cai mean mesh stiffness, and a static finite-element
estimate that adds the bearings' and shafts' lateral flexibility), sizes the
main shaft so that the latter hits ElastoDyn's DTTorSpr, sets the main
shaft's Rayleigh β for ElastoDyn's DTTorDmp and the Newmark step from the
highest mesh frequency, writes the model JSON and prints the design table.

Standard library only. Usage:

    python3 scripts/design_nrel5mw.py [--out models/nrel5mw_parallel.json]
                                      [--legacy-copy FILE]

`--legacy-copy FILE` also writes a copy for a binary that does not know the
SPEC §11 fields yet: each lumped inertia becomes a rigid annulus (disk) with
exactly the same m, Ip and Id, and `generator_node`,
`rated_input_speed_rad_s` and `newmark_step_s` are dropped.
"""

import argparse
import json
import math
import os
import sys
from math import asin, atan, cos, gcd, pi, radians, sin, sqrt, tan

# ---------------------------------------------------------------------------
# Targets (SPEC §11.5; NREL/TP-500-38060, ROSCO NREL-5MW, ElastoDyn)
# ---------------------------------------------------------------------------
WE_JTOT = 43_702_538.0          # ROSCO WE_Jtot [kg m²], rotor + generator·N² at the LSS
J_GEN = 534.116                 # generator inertia about the HSS [kg m²] (ElastoDyn GenIner)
RATIO_TARGET = 97.0             # gearbox ratio (ElastoDyn GBRatio)
J_ROTOR = 3.8677e7              # = WE_Jtot − J_GEN·97² [kg m²] (SPEC value)
M_ROTOR = 110_000.0             # rotor mass [kg]: hub 56,780 + 3 × 17,740 blades (TP-500-38060 Table 1-1)
T_LSS = 4.18e6                  # rated LSS torque [N m] (= 43,093.55 × 97)
DTTORSPR = 8.676e8              # ElastoDyn drivetrain torsional spring [N m/rad] at the LSS
DTTORDMP = 6.215e6              # ElastoDyn drivetrain torsional damper [N m s/rad] at the LSS
OMEGA_ROTOR = 1.2671            # rated rotor speed [rad/s] (12.1 rpm)
OMEGA_GEN = 122.91              # rated generator speed [rad/s]
T_GEN = 43_093.55               # rated generator torque [N m]
K_OPT_RPM = 0.0255764           # region-2 generator torque constant [N m/rpm²] (TP-500-38060 §7.3)

# Steel (as the default model): shafts 42CrMo4, gears case-hardened 18CrNiMo7-6
E_STEEL, NU_STEEL, RHO_STEEL = 2.1e11, 0.3, 7850.0
G_STEEL = E_STEEL / (2 * (1 + NU_STEEL))

ALPHA_N = radians(20.0)
HELIX_DEG = (10.0, 12.0, 14.0)   # stage 1 lowest: smallest axial load on the big LSS bearings

# ISO 6336-style rating factors (stated, not computed from a full rating)
Z_E = 189.8                      # elasticity factor, steel/steel [√MPa]
K_HBETA = 1.15                   # face load factor (helix-corrected, crowned teeth)
K_HALPHA = 1.10                  # transverse load factor (grade 6, ground teeth)
SIGMA_H_MAX_KA125 = 1500.0       # σ_H at K_A = 1.25 within σ_Hlim = 1500 MPa (case-hardened, ISO 6336-5 MQ)
SIGMA_F_MAX_KA125 = 625.0        # σ_FE 1000 MPa / S_F 1.6 [MPa]
BD_MAX = 0.8                     # face width over pinion pitch diameter
BH_MAX = 15.0                    # b / (2.25 m_n): inside Cai's fit range
MODULES_MM = sorted([1, 1.25, 1.5, 2, 2.5, 3, 4, 5, 6, 8, 10, 12, 16, 20, 25, 32, 40, 50,       # ISO 54 series I
                     1.125, 1.375, 1.75, 2.25, 2.75, 3.5, 4.5, 5.5, 7, 9, 11, 14, 18, 22, 28, 36, 45])  # series II

# Bearings (linear, isotropic): radial stiffness of multi-MW rolling bearings, 1e9–1e10 N/m
BEARING_DAMPING_TIME = 1.0e-5    # c = τ·k: ζ = π f τ, 1 % at 320 Hz (lightly damped rolling bearings)
MESH_DAMPING_RATIO = 0.05        # of each pair's own mesh mode (literature 0.03–0.17)

NEWMARK_CANDIDATES = (1e-4, 5e-5, 4e-5, 2.5e-5, 2e-5, 1e-5, 5e-6)
STEPS_PER_MESH_PERIOD_MIN = 50

# ---------------------------------------------------------------------------
# Gear geometry and Cai mesh stiffness: ports of src/elements/gear/geometry.rs
# and cai.rs (the FE model's own mean stiffness)
# ---------------------------------------------------------------------------


def pair_geometry(z1, d1, z2, d2, b, beta, an):
    """Driver 1, driven 2 (ISO 21771, x = 0), as PairGeometry::new."""
    mn = d1 * cos(beta) / z1
    mt = d1 / z1
    at = atan(tan(an) / cos(beta))
    bb = asin(sin(beta) * cos(an))
    r1, r2 = d1 / 2, d2 / 2
    rb1, rb2 = r1 * cos(at), r2 * cos(at)
    ra1, ra2 = r1 + mn, r2 + mn
    a = r1 + r2
    pbt = pi * mt * cos(at)
    ea = (sqrt(ra1 ** 2 - rb1 ** 2) + sqrt(ra2 ** 2 - rb2 ** 2) - a * sin(at)) / pbt
    eb = b * sin(beta) / (pi * mn)
    c3 = cos(beta) ** 3
    return dict(z1=z1, z2=z2, mn=mn, mt=mt, an=an, beta=beta, at=at, bb=bb, r1=r1, r2=r2, rb1=rb1, rb2=rb2,
                a=a, h=2.25 * mn, b=b, pbt=pbt, ea=ea, eb=eb, eg=ea + eb, zv1=z1 / c3, zv2=z2 / c3)


def min_backlash(a, mn):
    """Minimum total normal backlash j_bn,min [m] for centre distance a and
    normal module mn [m]: ISO/TR 10064-2:1996 (Annex A, the AGMA 2002
    rule for industrial drives), j_bn,min = (2/3)(0.06 + 0.0005 a + 0.03 m_n)
    with a, m_n and j in mm."""
    return 2.0 / 3.0 * (0.06 + 0.0005 * a * 1e3 + 0.03 * mn * 1e3) * 1e-3


C1, C2, C3, C4, C5 = -0.00854, -0.11654, 2.9784, -0.00635, 0.00529


def cai(g):
    beta_deg = math.degrees(g["beta"])
    bh = g["b"] / g["h"]
    c_a = 0.322 * (beta_deg - 5.0) + (0.23 * bh - 23.26)
    c0_den = (-0.166 * bh + 0.08) * (beta_deg - 5.0) + 44.5
    if c0_den <= 0 or c_a >= 0:
        raise ValueError(f"Cai fit outside its range: b/h = {bh:.2f}, beta = {beta_deg:.2f} deg")
    c0 = 2.25 / c0_den
    zv1, zv2 = g["zv1"], g["zv2"]
    denom = c0 + C1 * (1 / zv1 + 1 / zv2) + C3 * (1 / zv1 ** 2 + 1 / zv2 ** 2)
    k_peak = g["b"] * 1e3 / denom * 1e6
    return dict(k_peak=k_peak, c_a=c_a, p=g["pbt"], ea=g["ea"], eg=g["eg"], pairs=math.ceil(g["eg"]))


def cai_at(c, s):
    p, length = c["p"], c["eg"] * c["p"]
    tot = 0.0
    for i in range(c["pairs"]):
        xi = math.fmod(s, p) + (c["pairs"] - 1 - i) * p
        if 0.0 <= xi <= length:
            x = (xi - 0.5 * length) / (1.125 * c["ea"] * p)
            tot += c["k_peak"] * math.exp(c["c_a"] * abs(x) ** 3)
    return tot


def cai_stats(c, n=20_000):
    ks = [cai_at(c, c["p"] * i / n) for i in range(n)]
    return sum(ks) / n, min(ks), max(ks)


# ---------------------------------------------------------------------------
# ISO 6336-style rating estimate
# ---------------------------------------------------------------------------


def k_v(v, z1, u, ft_per_b):
    """ISO 6336-1:1996 method C form for helical gears, accuracy grade 6:
    K_v = 1 + (K1/(K_A F_t/b) + K2)·(z1 v/100)·sqrt(u²/(1+u²)), K1 = 13.3, K2 = 0.0087."""
    return 1.0 + (13.3 / max(ft_per_b, 100.0) + 0.0087) * (z1 * v / 100.0) * sqrt(u * u / (1 + u * u))


def rating(zp, zw, mn, b, beta, t_wheel, omega_pinion, ka):
    """σ_H, σ_F of the pinion [MPa] and the factors; lengths in m, torque N m."""
    mt = mn / cos(beta)
    d1, d2 = zp * mt, zw * mt
    g = pair_geometry(zp, d1, zw, d2, b, beta, ALPHA_N)
    u = zw / zp
    ft = 2.0 * t_wheel / d2                        # [N]
    v = omega_pinion * d1 / 2.0
    at, bb, ea, eb = g["at"], g["bb"], g["ea"], g["eb"]
    zh = sqrt(2.0 * cos(bb) / (cos(at) * sin(at)))
    if eb >= 1.0:
        zeps = sqrt(1.0 / ea)
    else:
        zeps = sqrt((4.0 - ea) / 3.0 * (1.0 - eb) + eb / ea)
    zbeta = 1.0 / sqrt(cos(beta))                   # ISO 6336-2:2019
    b_mm, d1_mm, mn_mm = b * 1e3, d1 * 1e3, mn * 1e3
    kv = k_v(v, zp, u, ka * ft / b_mm)
    k_h = ka * kv * K_HBETA * K_HALPHA
    sigma_h = zh * Z_E * zeps * zbeta * sqrt(ft / (d1_mm * b_mm) * (u + 1) / u) * sqrt(k_h)
    # Bending (pinion, optional estimate): Y_FS ≈ 3.95 + 9/z_v (x = 0, fitted to ISO 6336-3 values)
    zv = zp / cos(bb) ** 2 / cos(beta)
    y_fs = 3.95 + 9.0 / zv
    y_eps = 0.25 + 0.75 / (ea / cos(bb) ** 2)
    y_beta = max(1.0 - min(eb, 1.0) * math.degrees(beta) / 120.0, 0.75)
    bh = b / (2.25 * mn)
    n_f = bh ** 2 / (1 + bh + bh ** 2)
    k_fb = K_HBETA ** n_f
    sigma_f = ft / (b_mm * mn_mm) * y_fs * y_eps * y_beta * ka * kv * k_fb * K_HALPHA
    return dict(d1=d1, d2=d2, a=(d1 + d2) / 2, ft=ft, v=v, zh=zh, zeps=zeps, zbeta=zbeta, kv=kv,
                sigma_h=sigma_h, sigma_f=sigma_f, ea=ea, eb=eb, y_fs=y_fs)


def size_stage(zp, zw, beta, t_wheel, omega_pinion):
    """The smallest centre distance over standard modules and face widths
    (10 mm steps) that keeps σ_H and σ_F at K_A = 1.25 within their limits,
    b/d1 ≤ BD_MAX and b/h ≤ BH_MAX; returns (m_n, b, centre distance)."""
    best = None
    for mn_mm in MODULES_MM:
        mn = mn_mm * 1e-3
        d1 = zp * mn / cos(beta)
        a = d1 * (1 + zw / zp) / 2
        if best is not None and a >= best[2]:
            break
        b = 0.01 * math.ceil(0.2 * d1 / 0.01)
        while b <= BD_MAX * d1 + 1e-12 and b / (2.25 * mn) <= BH_MAX:
            r = rating(zp, zw, mn, b, beta, t_wheel, omega_pinion, 1.25)
            if r["sigma_h"] <= SIGMA_H_MAX_KA125 and r["sigma_f"] <= SIGMA_F_MAX_KA125:
                best = (mn, round(b, 3), a)
                break
            b = round(b + 0.01, 3)
    if best is None:
        raise RuntimeError(f"no module fits {zw}/{zp}")
    return best


# ---------------------------------------------------------------------------
# Teeth: three coprime (hunting-tooth) pairs, product as close to 97 as
# possible; among the exact ones, the least gear volume Σ b (d1² + d2²)
# ---------------------------------------------------------------------------

U_RANGE = (3.0, 6.0)
ZP_RANGE = ((19, 27), (19, 27), (19, 25))   # HSS pinion ≤ 25 keeps Δt = 40 µs at ≥ 50 steps


def stage_torques_speeds(us):
    t, eta, out = T_LSS, 1.0, []
    for u in us:
        out.append((t, OMEGA_ROTOR * eta * u))
        t /= u
        eta *= u
    return out


def choose_teeth():
    # stage torque depends on the upstream ratios; size each candidate at its
    # own torque: stage 1 at T_LSS, stage 2 at T_LSS/u1, stage 3 at T_LSS/(u1 u2)
    pairs = []
    for s in range(3):
        lo, hi = ZP_RANGE[s]
        pairs.append([(zp, zw) for zp in range(lo, hi + 1)
                      for zw in range(math.ceil(zp * U_RANGE[0]), math.floor(zp * U_RANGE[1]) + 1) if gcd(zp, zw) == 1])
    cache = {}

    def vol(s, zp, zw, t, w):
        key = (s, zp, zw, round(t, 3))
        if key not in cache:
            beta = radians(HELIX_DEG[s])
            mn, b, a = size_stage(zp, zw, beta, t, w)
            d1 = zp * mn / cos(beta)
            cache[key] = b * d1 * d1 * (1 + (zw / zp) ** 2)
        return cache[key]

    exact = []
    for p1 in pairs[0]:
        u1 = p1[1] / p1[0]
        for p2 in pairs[1]:
            u2 = p2[1] / p2[0]
            need = RATIO_TARGET / (u1 * u2)
            for p3 in pairs[2]:
                u3 = p3[1] / p3[0]
                dev = abs(u1 * u2 * u3 / RATIO_TARGET - 1)
                if dev < 1e-12 or (dev <= 0.005 and not exact):
                    exact.append((dev, p1, p2, p3))
    tol = min(e[0] for e in exact)
    exact = [e for e in exact if e[0] <= tol + 1e-12]
    best = None
    for dev, p1, p2, p3 in exact:
        us = (p1[1] / p1[0], p2[1] / p2[0], p3[1] / p3[0])
        ts = stage_torques_speeds(us)
        v = sum(vol(s, *p, *ts[s]) for s, p in enumerate((p1, p2, p3)))
        if best is None or v < best[0]:
            best = (v, (p1, p2, p3))
    return best[1]


# ---------------------------------------------------------------------------
# Small dense linear algebra (Cholesky) for the static FE estimate
# ---------------------------------------------------------------------------


def cholesky_solve(a, rhs):
    n = len(a)
    l = [row[:] for row in a]
    for j in range(n):
        lj = l[j]
        s = lj[j] - sum(lj[k] * lj[k] for k in range(j))
        if s <= 0:
            raise ValueError(f"matrix not positive definite at row {j}")
        d = sqrt(s)
        lj[j] = d
        for i in range(j + 1, n):
            li = l[i]
            li[j] = (li[j] - sum(li[k] * lj[k] for k in range(j))) / d
    y = [0.0] * n
    for i in range(n):
        y[i] = (rhs[i] - sum(l[i][k] * y[k] for k in range(i))) / l[i][i]
    x = [0.0] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(l[k][i] * x[k] for k in range(i + 1, n))) / l[i][i]
    return x


def beam_stiffness(length, do, di):
    """10×10 Timoshenko element stiffness, as src/elements/shaft.rs."""
    area = pi * (do * do - di * di) / 4
    inertia = pi * (do ** 4 - di ** 4) / 64
    m2 = (di / do) ** 2
    nu = NU_STEEL
    kappa = 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)
    l = length
    phi = 12 * E_STEEL * inertia / (kappa * G_STEEL * area * l * l)
    c = E_STEEL * inertia / (l ** 3 * (1 + phi))
    kb = [[12, 6 * l, -12, 6 * l],
          [6 * l, (4 + phi) * l * l, -6 * l, (2 - phi) * l * l],
          [-12, -6 * l, 12, -6 * l],
          [6 * l, (2 - phi) * l * l, -6 * l, (4 + phi) * l * l]]
    k = [[0.0] * 10 for _ in range(10)]
    xz, yz, sg = (0, 3, 5, 8), (1, 2, 6, 7), (1, -1, 1, -1)
    for a_ in range(4):
        for b_ in range(4):
            k[xz[a_]][xz[b_]] += c * kb[a_][b_]
            k[yz[a_]][yz[b_]] += sg[a_] * sg[b_] * c * kb[a_][b_]
    kt = G_STEEL * 2 * inertia / l
    k[4][4] = k[9][9] = kt
    k[4][9] = k[9][4] = -kt
    return k, kt


def mesh_vector(g, sigma, flank, hand):
    """Port of MeshVector::new: entries on driver and driven [x, y, θx, θy, θz]."""
    at, bb = g["at"], g["bb"]
    ec = (cos(sigma), sin(sigma), 0.0)
    ep = (-sin(sigma), cos(sigma), 0.0)
    s = flank
    n = [cos(bb) * (sin(at) * ec[k] + s * cos(at) * ep[k]) for k in range(3)]
    n[2] -= s * hand * sin(bb)
    pi_ = [g["rb1"] * (cos(at) * ec[k] - s * sin(at) * ep[k]) for k in range(3)]
    ratio = g["rb2"] / g["rb1"]
    pj = [-ratio * v for v in pi_]

    def cross(a, b):
        return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])

    mi, mj = cross(pi_, n), cross(pj, n)
    return [n[0], n[1], mi[0], mi[1], mi[2]], [-n[0], -n[1], -mj[0], -mj[1], -mj[2]]


# ---------------------------------------------------------------------------
# The design
# ---------------------------------------------------------------------------


def design(d_main):
    """Everything that follows from the main-shaft outer diameter `d_main`."""
    (p1, p2, p3) = TEETH
    stages = []
    eta_wheel = 1.0                                   # |speed ratio| of the wheel's shaft
    t_wheel = T_LSS
    for s, (zp, zw) in enumerate((p1, p2, p3)):
        beta = radians(HELIX_DEG[s])
        u = zw / zp
        omega_p = OMEGA_ROTOR * eta_wheel * u
        mn, b, _a = size_stage(zp, zw, beta, t_wheel, omega_p)
        r1 = rating(zp, zw, mn, b, beta, t_wheel, omega_p, 1.0)
        r125 = rating(zp, zw, mn, b, beta, t_wheel, omega_p, 1.25)
        d1, d2 = r1["d1"], r1["d2"]
        g = pair_geometry(zw, d2, zp, d1, b, beta, ALPHA_N)          # the wheel drives
        c = cai(g)
        kmean, kmin, kmax = cai_stats(c)
        stages.append(dict(zp=zp, zw=zw, u=u, beta=beta, mn=mn, b=b, d1=d1, d2=d2, a=(d1 + d2) / 2,
                           t_wheel=t_wheel, ft=r1["ft"], r1=r1, r125=r125, geom=g, k_mean=kmean,
                           k_min=kmin, k_max=kmax, eta_wheel=eta_wheel, eta_pinion=eta_wheel * u,
                           f_mesh=zw * OMEGA_ROTOR * eta_wheel / (2 * pi)))
        eta_wheel *= u
        t_wheel /= u
    ratio = eta_wheel

    # Shaft diameters: torsion τ = 16T/(πd³) ≤ 40 MPa (bending margin), 10 mm steps
    def d_torsion(t):
        return 0.01 * math.ceil((16 * t / (pi * 40e6)) ** (1 / 3) / 0.01)

    d_gb = d_main                                     # gearbox LSS section (wheel seat): same OD
    di_lss = 0.25                                     # LSS bore (pitch cables, hydraulics)
    d_ims1 = d_torsion(T_LSS / stages[0]["u"])
    d_ims2 = d_torsion(T_LSS / stages[0]["u"] / stages[1]["u"])
    d_hss = d_torsion(T_LSS / ratio)
    for st, dsh in zip(stages, (d_ims1, d_ims2, d_hss)):
        root = st["d1"] - 2.5 * st["mn"]
        assert dsh < root, "pinion root below its shaft"

    b1, b2, b3 = (st["b"] for st in stages)
    gap = 0.15                                        # between gear faces on a shaft
    # LSS: hub → MB1 → MB2 → (coupling) → GB1 → wheel 1 → GB2
    z_mb1, z_mb2 = 1.2, 3.0
    e_lss = b1 / 2 + 0.20
    z_s1 = z_mb2 + 1.2 + e_lss
    z_s2 = z_s1 + b1 / 2 + gap + b2 / 2
    z_s3 = z_s2 + b2 / 2 + gap + b3 / 2
    e1, e2, e3 = 0.15, 0.12, 0.10                     # gear face to bearing centre, beyond b/2

    # shaft axes: IMS1 beside the LSS (+X), IMS2 above IMS1, HSS back over the LSS
    a1, a2, a3 = (st["a"] for st in stages)
    axes = [(0.0, 0.0), (a1, 0.0), (a1, a2), (a1 - a3, a2)]

    # stations: (z, label, elements to the next station, OD, ID of that segment)
    shafts_def = [
        ("LSS (main shaft)", [
            (0.0, "hub", 2, d_main, di_lss),
            (z_mb1, "MB1", 4, d_main, di_lss),
            (z_mb2, "MB2", 3, d_main, di_lss),
            (z_s1 - e_lss, "GB1", 1, d_gb, di_lss),
            (z_s1, "wheel1", 1, d_gb, di_lss),
            (z_s1 + e_lss, "GB2", 0, None, None)]),
        ("IMS1", [
            (z_s1 - b1 / 2 - e1, "IMS1-A", 2, d_ims1, 0.0),
            (z_s1, "pinion1", 2, d_ims1, 0.0),
            (z_s2, "wheel2", 2, d_ims1, 0.0),
            (z_s2 + b2 / 2 + e1, "IMS1-B", 0, None, None)]),
        ("IMS2", [
            (z_s2 - b2 / 2 - e2, "IMS2-A", 2, d_ims2, 0.0),
            (z_s2, "pinion2", 2, d_ims2, 0.0),
            (z_s3, "wheel3", 2, d_ims2, 0.0),
            (z_s3 + b3 / 2 + e2, "IMS2-B", 0, None, None)]),
        ("HSS", [
            (z_s3 - b3 / 2 - e3, "HSS-A", 2, d_hss, 0.0),
            (z_s3, "pinion3", 2, d_hss, 0.0),
            (z_s3 + b3 / 2 + e3, "HSS-B", 4, d_hss, 0.0),
            (z_s3 + b3 / 2 + e3 + 1.6, "generator", 0, None, None)]),
    ]
    shafts, node_of, elems = [], {}, []          # elems: (node_a, OD, ID, L, shaft index)
    node = 0
    for si, (name, st_list) in enumerate(shafts_def):
        groups = []
        node += 1
        node_of[st_list[0][1]] = node
        for (z0, lab, n_el, do, di), (z1, lab1, *_rest) in zip(st_list[:-1], st_list[1:]):
            length = (z1 - z0) / n_el
            length = round(length, 12)                 # clean JSON; node z stays exact to 1e-12 m
            groups.append(dict(count=n_el, length_m=length, outer_diameter_m=do, inner_diameter_m=di))
            for _ in range(n_el):
                elems.append((node, do, di, length, si))
                node += 1
            node_of[lab1] = node
        shafts.append(dict(name=name, axis=axes[si], z_start=st_list[0][0], groups=groups,
                           first=node_of[st_list[0][1]], last=node, stations=st_list))
    n_nodes = node
    node_z = {}
    for sh in shafts:
        z = sh["z_start"]
        n = sh["first"]
        node_z[n] = z
        for gr in sh["groups"]:
            for _ in range(gr["count"]):
                z += gr["length_m"]
                n += 1
                node_z[n] = z
    shaft_of_node = {}
    for si, sh in enumerate(shafts):
        for n in range(sh["first"], sh["last"] + 1):
            shaft_of_node[n] = si
    eta_shaft = [1.0, -stages[0]["u"], stages[0]["u"] * stages[1]["u"], -ratio]

    # Bearings [N/m]
    bearing_k = {"MB1": 1.0e10, "MB2": 8.0e9, "GB1": 8.0e9, "GB2": 8.0e9, "IMS1-A": 6.0e9, "IMS1-B": 6.0e9,
                 "IMS2-A": 4.0e9, "IMS2-B": 4.0e9, "HSS-A": 2.0e9, "HSS-B": 2.0e9, "generator": 1.0e9}

    # Gear bodies: pinions solid (integral with their shafts), wheels webbed
    def j_annulus(ri, ro, w):
        return pi * RHO_STEEL * w * (ro ** 4 - ri ** 4) / 2

    def webbed(d_p, d_bore, b, mn):
        rp, rb = d_p / 2, d_bore / 2
        rim_in = rp - (1.25 + 3.0) * mn            # rim 3 m_n thick under the root
        r_hub = 1.6 * rb                            # hub 1.6 × bore
        if rim_in <= 1.15 * r_hub:
            return RHO_STEEL, 1.0, 1.0
        t_web = 0.3 * b
        j = j_annulus(rim_in, rp, b) + j_annulus(r_hub, rim_in, t_web) + j_annulus(rb, r_hub, b)
        m = pi * RHO_STEEL * (b * (rp ** 2 - rim_in ** 2) + t_web * (rim_in ** 2 - r_hub ** 2) + b * (r_hub ** 2 - rb ** 2))
        j_solid = j_annulus(rb, rp, b)
        m_solid = pi * RHO_STEEL * b * (rp ** 2 - rb ** 2)
        f = j / j_solid
        rho = 10 * round(RHO_STEEL * f / 10)
        return rho, f, m / m_solid

    hands = ("right", "left", "right")              # driver hands: IMS shafts carry equal hands (thrust cancels)
    gears, meshes = [], []
    bores = {"wheel1": d_gb, "pinion1": d_ims1, "wheel2": d_ims1, "pinion2": d_ims2, "wheel3": d_ims2, "pinion3": d_hss}
    for s, st in enumerate(stages):
        wl, pl = f"wheel{s + 1}", f"pinion{s + 1}"
        rho_w, fj, fm = webbed(st["d2"], bores[wl], st["b"], st["mn"])
        st["rho_wheel"], st["web_j_ratio"], st["web_m_ratio"] = rho_w, fj, fm
        for lab, z, d, rho in ((wl, st["zw"], st["d2"], rho_w), (pl, st["zp"], st["d1"], RHO_STEEL)):
            gears.append(dict(node=node_of[lab], teeth=z, pitch_diameter_m=d, face_width_m=st["b"],
                              normal_pressure_angle_rad=ALPHA_N, helix_angle_rad=st["beta"],
                              bore_diameter_m=bores[lab], density_kg_m3=float(rho)))
        # mesh damping: c = 2 ζ sqrt(k m_e), m_e from the two gear bodies
        jw = rho_w / RHO_STEEL * j_annulus(bores[wl] / 2, st["d2"] / 2, st["b"])
        jp = j_annulus(bores[pl] / 2, st["d1"] / 2, st["b"])
        g = st["geom"]
        m_e = 1.0 / (g["rb1"] ** 2 / jw + g["rb2"] ** 2 / jp)
        c_m = 2 * MESH_DAMPING_RATIO * sqrt(st["k_mean"] * m_e)
        c_m = float(f"{c_m:.2g}")
        st["j_wheel"], st["j_pinion"], st["m_e"], st["c_mesh"] = jw, jp, m_e, c_m
        # Backlash: the standard's minimum, rounded to 1 µm.
        st["backlash"] = round(min_backlash(g["a"], st["mn"]), 6)
        meshes.append(dict(driver_node=node_of[wl], driven_node=node_of[pl], driver_hand=hands[s], damping_n_s_m=c_m,
                           backlash_m=st["backlash"]))

    return dict(stages=stages, ratio=ratio, shafts=shafts, node_of=node_of, elems=elems, n_nodes=n_nodes,
                node_z=node_z, shaft_of_node=shaft_of_node, eta_shaft=eta_shaft, bearing_k=bearing_k,
                gears=gears, meshes=meshes, hands=hands, axes=axes, d_main=d_main, d_gb=d_gb, di_lss=di_lss,
                d_ims=(d_ims1, d_ims2, d_hss), z_planes=(z_s1, z_s2, z_s3))


def series_stiffness(D):
    """Torsion of the shaft segments on the torque path plus the Cai mean mesh
    stiffness (k r_b² cos²β_b at the wheel), each referred to the LSS by η²."""
    parts = []
    no = D["node_of"]
    paths = [(no["hub"], no["wheel1"]), (no["pinion1"], no["wheel2"]), (no["pinion2"], no["wheel3"]),
             (no["pinion3"], no["generator"])]
    for si, (na, nb) in enumerate(paths):
        lo, hi = min(na, nb), max(na, nb)
        c = 0.0
        for (n, do, di, l, s) in D["elems"]:
            if lo <= n < hi:
                c += l / (G_STEEL * pi * (do ** 4 - di ** 4) / 32)
        parts.append((D["shafts"][si]["name"] + " torsion", c / D["eta_shaft"][si] ** 2))
    for s, st in enumerate(D["stages"]):
        g = st["geom"]
        kt = st["k_mean"] * (g["rb1"] * cos(g["bb"])) ** 2
        parts.append((f"mesh {s + 1} (Cai mean)", 1.0 / kt / st["eta_wheel"] ** 2))
    total = sum(c for _, c in parts)
    return 1.0 / total, parts


def fe_static(D, flank_rule="physical", lateral=True):
    """Static FE estimate: unit torque on the hub θz, generator θz held;
    Timoshenko shafts, linear bearings, each mesh k_mean h hᵀ.
    flank_rule 'physical' (the default, as src/assembly.rs does since the flank
    fix): each mesh on flank sign(T)·sgn(η_driver); 'rust': the old rule, every mesh on flank +1;
    'physical': flank = sign(η of the driver's shaft)."""
    n = D["n_nodes"] * 5
    K = [[0.0] * n for _ in range(n)]
    ke_list = []
    for (na, do, di, l, s) in D["elems"]:
        ke, _ = beam_stiffness(l, do, di)
        dofs = [5 * (na - 1) + k for k in range(10)]
        ke_list.append((dofs, ke, s))
        for a in range(10):
            ra = K[dofs[a]]
            for b in range(10):
                ra[dofs[b]] += ke[a][b]
    for lab, k in D["bearing_k"].items():
        nd = D["node_of"][lab]
        K[5 * (nd - 1)][5 * (nd - 1)] += k
        K[5 * (nd - 1) + 1][5 * (nd - 1) + 1] += k
    for s, (st, m) in enumerate(zip(D["stages"], D["meshes"])):
        sa, sb = D["shaft_of_node"][m["driver_node"]], D["shaft_of_node"][m["driven_node"]]
        (xa, ya), (xb, yb) = D["axes"][sa], D["axes"][sb]
        sigma = math.atan2(yb - ya, xb - xa)
        flank = 1.0 if flank_rule == "rust" else math.copysign(1.0, D["eta_shaft"][sa])
        hand = 1.0 if m["driver_hand"] == "right" else -1.0
        hi, hj = mesh_vector(st["geom"], sigma, flank, hand)
        h = hi + hj
        dofs = [5 * (m["driver_node"] - 1) + k for k in range(5)] + [5 * (m["driven_node"] - 1) + k for k in range(5)]
        for a in range(10):
            for b in range(10):
                K[dofs[a]][dofs[b]] += st["k_mean"] * h[a] * h[b]
    fixed = {5 * (D["node_of"]["generator"] - 1) + 4}
    if not lateral:
        for nd in range(1, D["n_nodes"] + 1):
            for k in range(4):
                fixed.add(5 * (nd - 1) + k)
    free = [i for i in range(n) if i not in fixed]
    idx = {d: i for i, d in enumerate(free)}
    Kf = [[K[i][j] for j in free] for i in free]
    f = [0.0] * len(free)
    hub_tz = 5 * (D["node_of"]["hub"] - 1) + 4
    f[idx[hub_tz]] = 1.0
    qf = cholesky_solve(Kf, f)
    q = [0.0] * n
    for d, i in idx.items():
        q[d] = qf[i]
    theta = q[hub_tz]
    u_tot = 0.5 * theta
    u_shaft = [0.0] * 4
    for dofs, ke, s in ke_list:
        qe = [q[d] for d in dofs]
        u_shaft[s] += 0.5 * sum(qe[a] * ke[a][b] * qe[b] for a in range(10) for b in range(10))
    return 1.0 / theta, [u / u_tot for u in u_shaft]


def tune_main_shaft():
    """Main-shaft OD (1 mm steps) so that the static FE estimate (lateral
    flexibility included, the Rust flank rule) equals DTTorSpr."""
    def err(d):
        return fe_static(design(d))[0] / DTTORSPR - 1

    x0, x1 = 0.75, 0.95
    f0, f1 = err(x0), err(x1)
    for _ in range(8):
        x2 = x1 - f1 * (x1 - x0) / (f1 - f0)
        x0, f0, x1, f1 = x1, f1, x2, err(x2)
        if abs(f1) < 1e-4:
            break
    return round(x1, 3)


# ---------------------------------------------------------------------------
# Model JSON
# ---------------------------------------------------------------------------


def inertia_bodies(D):
    """Rotor and generator lumped inertias."""
    # rotor: Id = Ip/2 (planar three-bladed rotor; hub's own inertia is small)
    rotor = dict(node=D["node_of"]["hub"], mass_kg=M_ROTOR, polar_inertia_kg_m2=J_ROTOR,
                 diametral_inertia_kg_m2=J_ROTOR / 2)
    # generator rotor: a steel cylinder of mass 6 t with Ip = GenIner
    m_gen = 6000.0
    r_gen = sqrt(2 * J_GEN / m_gen)
    l_gen = m_gen / (RHO_STEEL * pi * r_gen ** 2)
    id_gen = m_gen * (3 * r_gen ** 2 + l_gen ** 2) / 12
    gen = dict(node=D["node_of"]["generator"], mass_kg=m_gen, polar_inertia_kg_m2=J_GEN,
               diametral_inertia_kg_m2=round(id_gen, 1))
    return [rotor, gen], (r_gen, l_gen)


def model_json(D, beta_s, dt, k_sup, c_sup):
    shafts = []
    for sh in D["shafts"]:
        s = dict(name=sh["name"], axis_x_m=sh["axis"][0], axis_y_m=sh["axis"][1], z_start_m=sh["z_start"],
                 material=dict(youngs_modulus_pa=E_STEEL, poisson_ratio=NU_STEEL, density_kg_m3=RHO_STEEL),
                 elements=sh["groups"])
        if sh["first"] == 1:
            s["rayleigh_damping"] = dict(alpha_1_s=0.0, beta_s=beta_s)
        shafts.append(s)
    bearings = []
    for lab, k in D["bearing_k"].items():
        c = BEARING_DAMPING_TIME * k
        bearings.append(dict(node=D["node_of"][lab], linear=dict(kxx_n_m=k, kxy_n_m=0.0, kyx_n_m=0.0, kyy_n_m=k,
                                                                  cxx_n_s_m=c, cxy_n_s_m=0.0, cyx_n_s_m=0.0, cyy_n_s_m=c)))
    bearings.sort(key=lambda b: b["node"])
    inertias, _ = inertia_bodies(D)
    return {
        "name": "NREL 5-MW stand-in: main shaft and three parallel helical stages, ratio 97 (SPEC section 11.5)",
        "gravity_m_s2": 9.81,
        "input_node": D["node_of"]["hub"],
        "shafts": shafts,
        "disks": [],
        "gears": D["gears"],
        "bearings": bearings,
        "torsional_supports": [dict(node=D["node_of"]["generator"], stiffness_n_m_rad=k_sup, damping_n_m_s_rad=c_sup)],
        "meshes": D["meshes"],
        "unbalances": [],
        "inertias": inertias,
        "generator_node": D["node_of"]["generator"],
        "rated_input_speed_rad_s": OMEGA_ROTOR,
        "newmark_step_s": dt,
    }


def legacy_copy(model):
    """The model for a binary without the SPEC §11 fields: each lumped inertia
    as an annulus with the same m, Ip, Id (bore = local shaft OD)."""
    m = json.loads(json.dumps(model))
    od_at = {}
    n = 0
    for sh in m["shafts"]:
        n += 1
        od_at[n] = sh["elements"][0]["outer_diameter_m"]
        for g in sh["elements"]:
            for _ in range(g["count"]):
                n += 1
                od_at[n] = g["outer_diameter_m"]
    for b in m.pop("inertias"):
        mass, ip, idm = b["mass_kg"], b["polar_inertia_kg_m2"], b["diametral_inertia_kg_m2"]
        di = od_at[b["node"]]
        w = sqrt(max(12 * (idm - ip / 2) / mass, 1e-6))
        do = sqrt(8 * ip / mass - di * di)
        rho = 4 * mass / (pi * w * (do * do - di * di))
        m["disks"].append(dict(node=b["node"], outer_diameter_m=do, bore_diameter_m=di, width_m=w, density_kg_m3=rho))
    for k in ("generator_node", "rated_input_speed_rad_s", "newmark_step_s"):
        m.pop(k)
    return m


# ---------------------------------------------------------------------------
# Checks
# ---------------------------------------------------------------------------


def check_model(D, model):
    """The validation rules of src/model/validate.rs that the design controls,
    and a clearance check of every gear against the other shafts."""
    problems = []
    gear_at = {g["node"]: g for g in model["gears"]}
    for i, m in enumerate(model["meshes"]):
        ga, gb = gear_at[m["driver_node"]], gear_at[m["driven_node"]]
        mna = ga["pitch_diameter_m"] * cos(ga["helix_angle_rad"]) / ga["teeth"]
        mnb = gb["pitch_diameter_m"] * cos(gb["helix_angle_rad"]) / gb["teeth"]
        if abs(mna - mnb) > 1e-6 * mna:
            problems.append(f"mesh {i}: module {mna} vs {mnb}")
        sa, sb = D["shaft_of_node"][m["driver_node"]], D["shaft_of_node"][m["driven_node"]]
        (xa, ya), (xb, yb) = D["axes"][sa], D["axes"][sb]
        dist = math.hypot(xb - xa, yb - ya)
        centre = (ga["pitch_diameter_m"] + gb["pitch_diameter_m"]) / 2
        if abs(dist - centre) > 1e-6 * max(centre, 1e-3):
            problems.append(f"mesh {i}: centre distance {dist} vs {centre}")
        if abs(D["node_z"][m["driver_node"]] - D["node_z"][m["driven_node"]]) > 0.5 * min(ga["face_width_m"], gb["face_width_m"]):
            problems.append(f"mesh {i}: gears do not face each other")
    partner = {}
    for m in model["meshes"]:
        partner[m["driver_node"]] = m["driven_node"]
        partner[m["driven_node"]] = m["driver_node"]

    def tip(h):
        return h["pitch_diameter_m"] / 2 + h["pitch_diameter_m"] * cos(h["helix_angle_rad"]) / h["teeth"]

    for g in model["gears"]:
        sa = D["shaft_of_node"][g["node"]]
        z, b = D["node_z"][g["node"]], g["face_width_m"]
        r_tip = tip(g)
        for sb, sh in enumerate(D["shafts"]):
            if sb == sa:
                continue
            z0, z1 = D["node_z"][sh["first"]], D["node_z"][sh["last"]]
            if z1 < z - b / 2 or z0 > z + b / 2:
                continue
            dist = math.hypot(D["axes"][sb][0] - D["axes"][sa][0], D["axes"][sb][1] - D["axes"][sa][1])
            r_shaft = max(gr["outer_diameter_m"] for gr in sh["groups"]) / 2
            if dist <= r_tip + r_shaft:
                problems.append(f"gear at node {g['node']} (tip radius {r_tip:.3f} m) reaches shaft {sh['name']} "
                                f"(radius {r_shaft:.3f} m) at {dist:.3f} m")
            for h in model["gears"]:
                if D["shaft_of_node"][h["node"]] != sb or partner.get(g["node"]) == h["node"]:
                    continue
                if abs(D["node_z"][h["node"]] - z) < (b + h["face_width_m"]) / 2 and dist <= r_tip + tip(h):
                    problems.append(f"gears at nodes {g['node']} and {h['node']} overlap")
    return problems


# ---------------------------------------------------------------------------


BETA_FE_TUNED = 0.01018


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=os.path.join(here, "..", "models", "nrel5mw_parallel.json"))
    ap.add_argument("--legacy-copy", default=None)
    args = ap.parse_args()

    global TEETH
    TEETH = choose_teeth()
    d_main = tune_main_shaft()
    D = design(d_main)
    st = D["stages"]
    ratio = D["ratio"]

    k_series, parts = series_stiffness(D)
    k_fe, u_frac = fe_static(D, "physical")
    k_fe_phys, u_frac_phys = fe_static(D, "physical")
    k_fe_tors, _ = fe_static(D, "physical", lateral=False)

    # Inertias referred to the LSS
    j_parts = {"rotor": J_ROTOR, "generator x ratio^2": J_GEN * ratio ** 2}
    j_shafts = 0.0
    for (n, do, di, l, s) in D["elems"]:
        j_shafts += RHO_STEEL * pi * (do ** 4 - di ** 4) / 32 * l * D["eta_shaft"][s] ** 2
    j_gears = 0.0
    gear_ip = {}
    for g in D["gears"]:
        s = D["shaft_of_node"][g["node"]]
        m = g["density_kg_m3"] * pi * g["face_width_m"] * (g["pitch_diameter_m"] ** 2 - g["bore_diameter_m"] ** 2) / 4
        ip = m * (g["pitch_diameter_m"] ** 2 + g["bore_diameter_m"] ** 2) / 8
        gear_ip[g["node"]] = ip
        j_gears += ip * D["eta_shaft"][s] ** 2
    j_parts["gear bodies"] = j_gears
    j_parts["shafts"] = j_shafts
    j_eq = sum(j_parts.values())
    # two-mass first torsional mode: rotor side = rotor + LSS, generator side = rest
    j_lss = J_ROTOR + sum(RHO_STEEL * pi * (do ** 4 - di ** 4) / 32 * l for (n, do, di, l, s) in D["elems"] if s == 0) \
        + sum(ip for n, ip in gear_ip.items() if D["shaft_of_node"][n] == 0)
    j_gen_side = j_eq - j_lss
    w1_model = sqrt(k_fe * (1 / j_lss + 1 / j_gen_side))

    # ElastoDyn two-mass damping and the main-shaft Rayleigh β
    j_gen_ref = J_GEN * RATIO_TARGET ** 2
    j_red = J_ROTOR * j_gen_ref / (J_ROTOR + j_gen_ref)
    zeta = DTTORDMP / (2 * sqrt(DTTORSPR * j_red))
    w1 = sqrt(DTTORSPR / j_red)
    beta0 = 2 * zeta / w1
    f_lss = u_frac[0]
    beta_est = float(f"{beta0 / f_lss:.4g}")
    # The value used: tuned with the FE model itself (`drivetrain --drive
    # torque modal --model models/nrel5mw_parallel.json --speed 1.2671`) so the
    # free-free torsional mode's ζ equals ElastoDyn's 0.0500; the estimate
    # β_0/(LSS strain share) ignores the bearing and mesh damping.
    beta_s = BETA_FE_TUNED

    # Newmark step from the highest mesh frequency (HSS pinion)
    f_mesh_max = st[2]["zp"] * OMEGA_ROTOR * ratio / (2 * pi)
    f_mesh_spec = st[2]["zp"] * OMEGA_GEN / (2 * pi)
    dt = next(d for d in NEWMARK_CANDIDATES if 1 / (max(f_mesh_max, f_mesh_spec) * d) >= STEPS_PER_MESH_PERIOD_MIN)

    # Speed-drive rig generator (ignored by the torque drive): a soft spring,
    # 1 % of DTTorSpr at the LSS, so its rigid-train mode lies ~30× below the
    # first drivetrain mode; a light damper (ζ ≈ 2 % of that mode) that adds
    # only ~0.006 to mode 1's damping ratio in the speed rig. (The region-2
    # generator law's slope 2·K_opt·ω_g = 573 N·m·s/rad would add ~0.034.)
    k_sup = 1000.0
    c_sup = 100.0
    k_opt = K_OPT_RPM * (30 / pi) ** 2                 # N m/(rad/s)²
    c_region2 = 2 * k_opt * OMEGA_GEN
    k_sup_lss, c_sup_lss = k_sup * ratio ** 2, c_sup * ratio ** 2
    w_rig = sqrt(k_sup_lss / j_eq)
    zeta_rig = c_sup_lss / (2 * sqrt(k_sup_lss * j_eq))
    # damping the rig's damper adds to the first drivetrain mode (two-mass, rotor free)
    phi_g = -J_ROTOR / j_gen_ref
    zeta_rig_add = c_sup_lss * phi_g ** 2 / (2 * w1 * (J_ROTOR + j_gen_ref * phi_g ** 2))

    model = model_json(D, beta_s, dt, k_sup, c_sup)
    problems = check_model(D, model)
    out = os.path.normpath(args.out)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as fh:
        json.dump(model, fh, indent=2)
        fh.write("\n")
    if args.legacy_copy:
        with open(args.legacy_copy, "w") as fh:
            json.dump(legacy_copy(model), fh, indent=2)
            fh.write("\n")

    # ------------------------------------------------------------------ report
    P = print
    P("# NREL 5-MW stand-in: three parallel helical stages (SPEC §11.5)\n")
    P(f"Model written to `{os.path.relpath(out, os.path.join(here, '..'))}`"
      f" ({D['n_nodes']} nodes, {5 * D['n_nodes']} DOF).\n")
    P("Rating: σ_H = Z_H Z_E Z_ε Z_β √(F_t/(d1 b)·(u+1)/u)·√(K_A K_v K_Hβ K_Hα), pinion; "
      f"Z_E = {Z_E} √MPa, Z_β = 1/√cos β, K_Hβ = {K_HBETA}, K_Hα = {K_HALPHA}, K_v ISO 6336-1 method C "
      f"(grade 6 helical), α_n = 20°, x = 0. Sized so that σ_H(K_A = 1.25) ≤ {SIGMA_H_MAX_KA125:.0f} MPa "
      f"(σ_Hlim case-hardened) and σ_F(K_A = 1.25) ≤ {SIGMA_F_MAX_KA125:.0f} MPa, b/d1 ≤ {BD_MAX}.\n")
    hdr = ["stage", "z_wheel/z_pinion", "ratio", "m_n [mm]", "helix [deg]", "face width [mm]",
           "pitch dia. wheel/pinion [mm]", "centre dist. [mm]", "wheel torque [kN·m]", "F_t [kN]",
           "σ_H K_A=1.0 [MPa]", "σ_H K_A=1.25 [MPa]", "σ_F K_A=1.25 [MPa]", "mesh freq. rated [Hz]"]
    P("| " + " | ".join(hdr) + " |")
    P("|" + "---|" * len(hdr))
    for i, s in enumerate(st):
        P(f"| {i + 1} | {s['zw']}/{s['zp']} | {s['u']:.4f} | {s['mn'] * 1e3:g} | {HELIX_DEG[i]:g} | {s['b'] * 1e3:.0f} | "
          f"{s['d2'] * 1e3:.1f} / {s['d1'] * 1e3:.1f} | {s['a'] * 1e3:.1f} | {s['t_wheel'] / 1e3:.1f} | {s['ft'] / 1e3:.0f} | "
          f"{s['r1']['sigma_h']:.0f} | {s['r125']['sigma_h']:.0f} | {s['r125']['sigma_f']:.0f} | {s['f_mesh']:.2f} |")
    P("")
    hdr2 = ["stage", "b/d1", "ε_α", "ε_β", "Z_H", "Z_ε", "K_v", "v pitch [m/s]", "k_mean Cai [N/m]",
            "k_min..k_max [N/m]", "k_mean/b [N/(mm·µm)]", "wheel ρ_eff [kg/m³]", "wheel J [kg·m²]", "mesh c [N·s/m]"]
    P("| " + " | ".join(hdr2) + " |")
    P("|" + "---|" * len(hdr2))
    for i, s in enumerate(st):
        r = s["r1"]
        P(f"| {i + 1} | {s['b'] / s['d1']:.2f} | {r['ea']:.3f} | {r['eb']:.3f} | {r['zh']:.3f} | {r['zeps']:.3f} | "
          f"{r['kv']:.3f} | {r['v']:.2f} | {s['k_mean']:.4g} | {s['k_min']:.3g}..{s['k_max']:.3g} | "
          f"{s['k_mean'] / (s['b'] * 1e3) / 1e6:.1f} | {s['rho_wheel']:.0f} | {s['j_wheel']:.4g} | {s['c_mesh']:.3g} |")
    P("")
    P(f"Overall ratio {ratio:.6f} (target 97, deviation {100 * (ratio / RATIO_TARGET - 1):+.4f} %); "
      "teeth " + " × ".join(f"{s['zw']}/{s['zp']}" for s in st) + ", every pair coprime (hunting tooth).")
    P(f"Rated speeds: rotor {OMEGA_ROTOR} rad/s, HSS {OMEGA_ROTOR * ratio:.3f} rad/s (spec 122.91); "
      f"torque at the generator {T_LSS / ratio:.1f} N·m (spec 43,093.55).\n")

    P("| quantity | value | reference |")
    P("|---|---|---|")
    for k, v in j_parts.items():
        P(f"| J {k} (at LSS) [kg·m²] | {v:.6g} | |")
    P(f"| J_eq referred to LSS [kg·m²] | {j_eq:.6g} | WE_Jtot {WE_JTOT:.8g} ({100 * (j_eq / WE_JTOT - 1):+.3f} %) |")
    for name, c in parts:
        P(f"| compliance share: {name} | {100 * c * k_series:.1f} % | |")
    P(f"| k_eq series (shaft torsion + Cai mean meshes) [N·m/rad] | {k_series:.4g} | DTTorSpr {DTTORSPR:.4g} ({100 * (k_series / DTTORSPR - 1):+.1f} %) |")
    P(f"| k_eq static FE, torsion only (check) [N·m/rad] | {k_fe_tors:.4g} | |")
    P(f"| k_eq static FE + lateral (bearings, bending), each mesh on its loaded flank sign(T)·sgn(η_driver) [N·m/rad] | {k_fe:.4g} | DTTorSpr ({100 * (k_fe / DTTORSPR - 1):+.2f} %) |")
    P(f"| strain energy in the LSS (main shaft) | {100 * f_lss:.1f} % | |")
    P(f"| first torsional mode, two-mass, model [Hz] | {w1_model / (2 * pi):.4f} | ElastoDyn two-mass {w1 / (2 * pi):.4f} |")
    P(f"| ElastoDyn ζ = DTTorDmp/(2√(DTTorSpr·J_red)) | {zeta:.5f} | J_red {j_red:.6g} kg·m² |")
    P(f"| ω_1 = √(DTTorSpr/J_red) [rad/s] | {w1:.4f} | {w1 / (2 * pi):.4f} Hz |")
    P(f"| β_0 = 2ζ/ω_1 (= DTTorDmp/DTTorSpr) [s] | {beta0:.5g} | |")
    P(f"| main-shaft Rayleigh β estimate = β_0 / LSS energy share [s] | {beta_est:.5g} | |")
    P(f"| main-shaft Rayleigh β used, tuned on the FE model's free-free mode [s] | {beta_s:.5g} | |")
    P(f"| highest mesh frequency (HSS pinion {st[2]['zp']} teeth) [Hz] | {f_mesh_max:.2f} | at 122.91 rad/s: {f_mesh_spec:.2f} |")
    P(f"| Newmark step [s] | {dt:g} | {1 / (f_mesh_max * dt):.1f} steps per mesh period |")
    P(f"| rig generator spring k / damper c at HSS | {k_sup:g} N·m/rad / {c_sup:g} N·m·s/rad | "
      f"at LSS {k_sup_lss:.3g} ({100 * k_sup_lss / DTTORSPR:.2f} % of DTTorSpr); rigid-train mode "
      f"{w_rig / (2 * pi):.3f} Hz (ζ {zeta_rig:.3f}), {w1 / w_rig:.0f}× below mode 1; the damper adds ζ ≈ {zeta_rig_add:.4f} "
      f"to mode 1 in the speed rig (region-2 slope 2·K_opt·ω_g = {c_region2:.0f} N·m·s/rad would add "
      f"{zeta_rig_add * c_region2 / c_sup:.3f}) |")
    P("")
    P("Shafts, nodes and supports:\n")
    P("| shaft | nodes | axis (x, y) [m] | z range [m] | OD [mm] | key nodes |")
    P("|---|---|---|---|---|---|")
    for si, sh in enumerate(D["shafts"]):
        keys = ", ".join(f"{lab} {D['node_of'][lab]} (z {z:.3f})" for (z, lab, *_r) in sh["stations"])
        ods = "/".join(sorted({f"{g['outer_diameter_m'] * 1e3:.0f}" for g in sh["groups"]}))
        P(f"| {sh['name']} | {sh['first']}–{sh['last']} | ({sh['axis'][0]:.4f}, {sh['axis'][1]:.4f}) | "
          f"{D['node_z'][sh['first']]:.3f}–{D['node_z'][sh['last']]:.3f} | {ods} | {keys} |")
    P("")
    P("| bearing | node | k [N/m] | c [N·s/m] |")
    P("|---|---|---|---|")
    for lab, k in D["bearing_k"].items():
        P(f"| {lab} | {D['node_of'][lab]} | {k:.3g} | {BEARING_DAMPING_TIME * k:.3g} |")
    P("")
    P("| mesh | driver (wheel) node | driver hand | damping [N·s/m] | a [mm] | m_n [mm] | backlash j_bn,min [mm] (ISO/TR 10064-2) |")
    P("|---|---|---|---|---|---|---|")
    for i, (m, s_) in enumerate(zip(D["meshes"], st)):
        P(f"| {i + 1} | {m['driver_node']} → {m['driven_node']} | {m['driver_hand']} | {m['damping_n_s_m']:g} | "
          f"{s_['geom']['a'] * 1e3:.1f} | {s_['mn'] * 1e3:g} | {m['backlash_m'] * 1e3:.3f} |")
    P("")
    inert, (r_gen, l_gen) = inertia_bodies(D)
    P(f"Lumped inertias: rotor on node {inert[0]['node']} (m {M_ROTOR:g} kg, Ip {J_ROTOR:g}, Id = Ip/2); generator on "
      f"node {inert[1]['node']} (m {inert[1]['mass_kg']:g} kg, Ip {J_GEN}, Id {inert[1]['diametral_inertia_kg_m2']:g}: "
      f"steel cylinder Ø{2 * r_gen:.3f} m × {l_gen:.3f} m).")
    P(f"Gear bodies: pinions solid; wheels webbed (rim 3 m_n under the root, web 0.3 b, hub 1.6 × bore): "
      + "; ".join(f"wheel {i + 1} ρ_eff {s['rho_wheel']:.0f} kg/m³ (J ratio {s['web_j_ratio']:.3f}, mass ratio {s['web_m_ratio']:.3f})"
                  for i, s in enumerate(st)) + ".")
    P(f"Main shaft OD {D['d_main'] * 1e3:.0f} mm, bore {D['di_lss'] * 1e3:.0f} mm (tuned: static FE k_eq = DTTorSpr); "
      f"gearbox LSS section OD {D['d_gb'] * 1e3:.0f} mm; IMS1/IMS2/HSS OD "
      + "/".join(f"{d * 1e3:.0f}" for d in D["d_ims"]) + " mm (τ ≤ 40 MPa at rated).")
    P("Geometry and clearance checks: " + ("all passed" if not problems else "; ".join(problems)))
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
