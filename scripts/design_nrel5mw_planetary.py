#!/usr/bin/env python3
"""Design of models/nrel5mw_planetary.json (issue 13, SPEC §12): the 5 MW
example with a planetary first stage.

It starts from models/nrel5mw_parallel.json (SPEC §11.5: rotor, main shaft,
bearings, stages 2 and 3, HSS and generator unchanged) and replaces stage 1,
the 69/19 parallel wheel, by a planetary stage with the ring held and three
planets of the same ratio: 1 + z_r/z_s = 1 + 100/38 = 69/19 exactly, so the
overall ratio stays 97.0000. The carrier sits on the main shaft's wheel node,
the sun on the first intermediate shaft's pinion node, that shaft moved onto
the main shaft's axis (stages 2 and 3 keep their centre distances).

Sizing: the sun–planet mesh (the planet is the pinion, 31 teeth, against the
38-tooth sun) by the same ISO 6336-style estimate and limits as the parallel
stages (`design_nrel5mw.size_stage`), at the sun torque over three planets
times the mesh load factor K_γ = 1.10 (IEC 61400-4 for three planets); the
ring–planet contact (concave–convex) is less stressed and not sized.

Standard library only. Usage:

    python3 scripts/design_nrel5mw_planetary.py [--out models/nrel5mw_planetary.json]
"""

import argparse
import importlib.util
import json
import os
from math import cos, pi, radians

HERE = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("design_nrel5mw", os.path.join(HERE, "design_nrel5mw.py"))
par = importlib.util.module_from_spec(spec)
spec.loader.exec_module(par)

Z_SUN, Z_PLANET, Z_RING, N_PLANETS = 38, 31, 100, 3
HELIX_DEG = 10.0
K_GAMMA = 1.10
PLANET_BEARING_K = 4.0e9        # two-row planet bearing, radial and tangential [N/m]
PLANET_BORE_RATIO = 0.45        # pin bore over planet pitch diameter
CARRIER_NODE, SUN_NODE = 11, 15
RHO = 7850.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--parallel", default=os.path.join(HERE, "..", "models", "nrel5mw_parallel.json"))
    ap.add_argument("--out", default=os.path.join(HERE, "..", "models", "nrel5mw_planetary.json"))
    a = ap.parse_args()
    m = json.load(open(a.parallel))

    assert Z_RING == Z_SUN + 2 * Z_PLANET and (Z_SUN + Z_RING) % N_PLANETS == 0
    u1 = 1 + Z_RING / Z_SUN
    beta = radians(HELIX_DEG)
    t_sun = par.T_LSS / u1
    omega_planet_rel = par.OMEGA_ROTOR * Z_RING / Z_PLANET       # planet spin relative to the carrier
    t_per_mesh_on_sun = K_GAMMA * t_sun / N_PLANETS
    mn, b, _ = par.size_stage(Z_PLANET, Z_SUN, beta, t_per_mesh_on_sun, omega_planet_rel)
    r1 = par.rating(Z_PLANET, Z_SUN, mn, b, beta, t_per_mesh_on_sun, omega_planet_rel, 1.0)
    r125 = par.rating(Z_PLANET, Z_SUN, mn, b, beta, t_per_mesh_on_sun, omega_planet_rel, 1.25)
    mt = mn / cos(beta)
    d_sun, d_planet, d_ring = Z_SUN * mt, Z_PLANET * mt, Z_RING * mt
    r_carrier = (d_sun + d_planet) / 2

    # Bodies: planets as annuli on their pins, the sun as an annulus on its
    # shaft, the carrier as two steel plates of the ring's pitch diameter
    # (each 0.12 m thick, 0.4 of the area cut away) plus three pins.
    d_pin = PLANET_BORE_RATIO * d_planet
    m_planet = RHO * pi / 4 * (d_planet ** 2 - d_pin ** 2) * b
    i_planet = m_planet * (d_planet ** 2 + d_pin ** 2) / 8
    ims1 = next(s for s in m["shafts"] if s["name"] == "IMS1")
    d_sun_bore = ims1["elements"][0]["outer_diameter_m"]
    plate_t, cut = 0.12, 0.4
    r_plate = 0.5 * (d_sun + 2 * d_planet)          # out to the planets' outer edge
    m_plates = 2 * RHO * pi * r_plate ** 2 * plate_t * (1 - cut)
    m_pins = N_PLANETS * RHO * pi / 4 * d_pin ** 2 * (b + 2 * plate_t)
    m_carrier = m_plates + m_pins
    ip_carrier = m_plates * r_plate ** 2 / 2 + m_pins * r_carrier ** 2
    id_carrier = m_plates * r_plate ** 2 / 4 + m_pins * r_carrier ** 2 / 2

    # The first intermediate shaft onto the main shaft's axis; the others
    # follow so every parallel centre distance is kept.
    dx, dy = ims1["axis_x_m"], ims1["axis_y_m"]
    for s in m["shafts"]:
        if s["name"] != "LSS (main shaft)":
            s["axis_x_m"] -= dx
            s["axis_y_m"] -= dy
    ims1["name"] = "sun shaft (IMS1)"
    m["gears"] = [g for g in m["gears"] if g["node"] not in (CARRIER_NODE, SUN_NODE)]
    m["meshes"] = [x for x in m["meshes"] if x["driver_node"] != CARRIER_NODE]
    m["inertias"].append(dict(node=CARRIER_NODE, mass_kg=round(m_carrier, 1), polar_inertia_kg_m2=round(ip_carrier, 1),
                              diametral_inertia_kg_m2=round(id_carrier, 1)))
    m["disks"] = [dict(node=SUN_NODE, outer_diameter_m=d_sun, bore_diameter_m=d_sun_bore, width_m=b, density_kg_m3=RHO)]
    # Mesh damping as the parallel stage 1 had, per mesh (5 % of a pair's mode).
    c_mesh = 290000.0 / N_PLANETS
    m["planetary_stages"] = [dict(
        name="planetary stage", sun_node=SUN_NODE, carrier_node=CARRIER_NODE, planets=N_PLANETS,
        sun_teeth=Z_SUN, planet_teeth=Z_PLANET, ring_teeth=Z_RING, normal_module_m=mn,
        normal_pressure_angle_rad=par.ALPHA_N, helix_angle_rad=beta, face_width_m=b,
        planet_mass_kg=round(m_planet, 2), planet_polar_inertia_kg_m2=round(i_planet, 3),
        planet_bearing_stiffness_n_m=PLANET_BEARING_K, planet_bearing_damping_n_s_m=par.BEARING_DAMPING_TIME * PLANET_BEARING_K,
        mesh_damping_n_s_m=c_mesh, backlash_m=round(par.min_backlash(r_carrier, mn), 6))]
    m["name"] = "NREL 5-MW stand-in with a planetary stage, ratio 97 (issue 13, SPEC section 12)"
    with open(a.out, "w") as f:
        json.dump(m, f, indent=2)
        f.write("\n")

    ratio = u1 * (97 / 21) * (133 / 23)
    print(f"wrote {os.path.relpath(a.out)}\n")
    print("| quantity | value |\n|---|---|")
    rows = [
        ("teeth sun / planet / ring, planets", f"{Z_SUN} / {Z_PLANET} / {Z_RING}, {N_PLANETS} equally spaced ((z_s + z_r)/N = {(Z_SUN + Z_RING) // N_PLANETS})"),
        ("stage ratio 1 + z_r/z_s", f"{u1:.5f} (= 69/19, the parallel stage 1's)"),
        ("overall ratio", f"{ratio:.4f} (target 97 ± 0.5 %)"),
        ("normal module, helix, face width", f"{mn * 1e3:.0f} mm, {HELIX_DEG}°, {b * 1e3:.0f} mm"),
        ("pitch diameters sun / planet / ring", f"{d_sun * 1e3:.1f} / {d_planet * 1e3:.1f} / {d_ring * 1e3:.1f} mm; planet circle radius {r_carrier * 1e3:.1f} mm"),
        ("sun torque, per mesh with K_γ", f"{t_sun / 1e3:.1f} kN·m, {t_per_mesh_on_sun / 1e3:.1f} kN·m"),
        ("sun–planet F_t per mesh (with K_γ)", f"{r1['ft'] / 1e3:.0f} kN"),
        ("σ_H at K_A = 1 / 1.25 (planet)", f"{r1['sigma_h']:.0f} / {r125['sigma_h']:.0f} MPa (limit 1500 at 1.25)"),
        ("σ_F at K_A = 1.25 (planet)", f"{r125['sigma_f']:.0f} MPa (limit 625)"),
        ("mesh frequency at rated", f"{Z_RING * par.OMEGA_ROTOR / (2 * pi):.3f} Hz (z_r ω_c / 2π)"),
        ("planet mass, polar inertia", f"{m_planet:.1f} kg, {i_planet:.2f} kg·m²"),
        ("carrier mass, polar inertia", f"{m_carrier:.0f} kg, {ip_carrier:.0f} kg·m²"),
        ("planet bearing stiffness", f"{PLANET_BEARING_K:.2e} N/m radial and tangential, c = {par.BEARING_DAMPING_TIME * PLANET_BEARING_K:.2e} N·s/m"),
        ("backlash, sun–planet and ring–planet", f"{par.min_backlash(r_carrier, mn) * 1e3:.3f} mm: ISO/TR 10064-2 j_bn,min = (2/3)(0.06 + 0.0005 a + 0.03 m_n) mm at a = {r_carrier * 1e3:.1f} mm, m_n = {mn * 1e3:.0f} mm"),
    ]
    for k, v in rows:
        print(f"| {k} | {v} |")


if __name__ == "__main__":
    main()
