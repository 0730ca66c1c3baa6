"""Tooth contact in the FMU (issue 21): the 5 MW planetary example's meshes
have backlash (ISO/TR 10064-2 minimum), so each gets the contact outputs;
a torque reversal separates the teeth and lands them on the back flank;
a saved state continues bit for bit through a rattle; a bad backlash in a
model file is refused at fmi2ExitInitializationMode, naming the field."""

import json

import numpy as np

from conftest import REPO, Logger, raises_error

PLANETS = (1, 2, 3)
CONTACT = ("contact", "force_min", "separated_fraction", "back_flank_fraction", "impacts")
EXTERNAL = ("mesh_n17_n22", "mesh_n24_n29")
T_RATED, W_RATED, ETA_G = 4.18e6, 1.2671, 97.0


def contact_names():
    ext = [f"{m}.{k}" for m in EXTERNAL for k in CONTACT]
    planets = [f"planet_n{p}.{w}_{k}" for p in PLANETS for w in ("sun_mesh", "ring_mesh") for k in CONTACT]
    return ext + planets


def get_int(inst, names):
    return np.array(inst.slave.getInteger([inst.f.vr(n) for n in names]))


def test_contact_outputs_are_declared_for_meshes_with_backlash(planetary_torque_fmu, fmu):
    for name in contact_names():
        v = planetary_torque_fmu.vars[name]
        kind = name.rsplit(".", 1)[1].rsplit("_", 1)[-1] if "planet" in name else name.rsplit(".", 1)[1]
        want = "Integer" if name.endswith(("contact", "impacts")) else "Real"
        assert (v.causality, v.type) == ("output", want), (name, v.causality, v.type, kind)
        assert v.variability == ("discrete" if want == "Integer" else "continuous"), name
    # The default model's mesh is linear: no contact outputs.
    assert not [n for n in fmu.vars if n.endswith((".contact", "_contact"))]


def reversal(inst, names, int_names, steps=150, h=0.01):
    """Rated torque for 0.5 s, then the rotor torque at −20 % and the generator
    released: the teeth unload, swing through the backlash and reverse."""
    rows, irows = [], []
    for k in range(steps):
        if k == 50:
            inst.set({"rotor_torque": -0.2 * T_RATED, "generator_torque": 0.0})
        inst.step(h)
        rows.append(inst.get(names))
        irows.append(get_int(inst, int_names))
    return np.array(rows), np.array(irows)


def test_a_torque_reversal_separates_and_reverses_the_teeth(planetary_torque_fmu):
    real = [n for n in contact_names() if not n.endswith(("contact", "impacts"))]
    ints = [n for n in contact_names() if n.endswith(("contact", "impacts"))]
    forces = [f"planet_n{p}.sun_mesh_force" for p in PLANETS] + ["mesh_n24_n29.force"]
    log = Logger()
    with planetary_torque_fmu.new(params={"initial_rotor_speed": W_RATED}, logger=log, logging_on=True,
                                  inputs={"rotor_torque": T_RATED, "generator_torque": T_RATED / ETA_G}) as inst:
        y, yi = reversal(inst, real + forces, ints)
    r = {n: y[:, i] for i, n in enumerate(real + forces)}
    c = {n: yi[:, i] for i, n in enumerate(ints)}
    assert np.all(np.isfinite(y))
    before = slice(0, 50)
    for p in PLANETS:
        m = f"planet_n{p}.sun_mesh"
        # Loaded on the drive flank before the reversal, nothing separated.
        assert np.all(c[f"{m}_contact"][before] == 1) and np.all(r[f"{m}_separated_fraction"][before] == 0)
        # After it: separated steps, back-flank steps and impacts.
        assert r[f"{m}_separated_fraction"].max() > 0, m
        assert r[f"{m}_back_flank_fraction"].max() > 0, m
        assert c[f"{m}_impacts"].sum() >= 1, m
        assert set(np.unique(c[f"{m}_contact"])) <= {-1, 0, 1} and -1 in c[f"{m}_contact"], m
        # The force at the communication point has the sign of its flank;
        # a back-flank step has a negative minimum; fractions are fractions.
        f = r[f"planet_n{p}.sun_mesh_force"]
        assert np.all(f[c[f"{m}_contact"] == 1] > 0) and np.all(f[c[f"{m}_contact"] == -1] < 0)
        assert np.all(f[c[f"{m}_contact"] == 0] == 0)
        assert np.all(r[f"{m}_force_min"][r[f"{m}_back_flank_fraction"] > 0] < 0)
        assert np.all(r[f"{m}_force_min"] <= f + 1e-9 * np.abs(f).max())
        frac = r[f"{m}_separated_fraction"] + r[f"{m}_back_flank_fraction"]
        assert np.all((frac >= 0) & (frac <= 1))
    # Never a tensile tooth force anywhere (the linear mesh gave −0.9 MN).
    assert all(np.all(r[f"planet_n{p}.sun_mesh_force"][c[f"planet_n{p}.sun_mesh_contact"] >= 0] >= 0) for p in PLANETS)
    first = [m for (_, _, m) in log.messages if "separates for the first time" in m]
    assert any("planet_n1_sun_mesh" in m for m in first), first
    assert len(first) == len(set(first)), "one line per mesh"


def test_a_saved_state_continues_bit_for_bit_through_a_rattle(planetary_torque_fmu):
    names = [n for n in contact_names() if not n.endswith(("contact", "impacts"))] + ["rotor_speed", "generator_speed"]
    ints = [n for n in contact_names() if n.endswith(("contact", "impacts"))]
    with planetary_torque_fmu.new(params={"initial_rotor_speed": W_RATED},
                                  inputs={"rotor_torque": T_RATED, "generator_torque": T_RATED / ETA_G}) as inst:
        reversal(inst, names, ints, steps=62)  # 0.12 s after the reversal: the teeth are moving
        blob = inst.slave.serializeFMUstate(inst.slave.getFMUstate())
        t0 = inst.t
        a, ai = reversal(inst, names, ints, steps=40)
        inst.slave.setFMUstate(inst.slave.deSerializeFMUstate(blob))
        inst.t = t0
        b, bi = reversal(inst, names, ints, steps=40)
    assert np.array_equal(a, b) and np.array_equal(ai, bi)
    assert len(np.unique(ai)) > 1, "the window rattles"


def test_a_bad_backlash_in_a_model_file_is_refused_naming_the_field(planetary_torque_fmu, tmp_path):
    model = json.loads((REPO / "models" / "nrel5mw_planetary.json").read_text())
    for field, value in (("meshes", -1e-4), ("planetary_stages", 0.02)):
        m = json.loads(json.dumps(model))
        m[field][0]["backlash_m"] = value
        path = tmp_path / f"bad_{field}.json"
        path.write_text(json.dumps(m))
        log = Logger()
        inst = planetary_torque_fmu.new(initialize=False, logger=log, logging_on=True)
        try:
            inst.slave.setupExperiment(startTime=0.0)
            inst.set({"model_file": str(path)})
            inst.slave.enterInitializationMode()
            raises_error(inst.slave.exitInitializationMode)
        finally:
            inst.free()
        assert any(f"{field}[0].backlash_m" in msg and str(value) in msg for (_, _, msg) in log.messages), log.messages[-3:]


def test_the_reduced_integrator_follows_the_full_orders_reversal(planetary_torque_fmu):
    """reduced_modes = 80 on the shipped planetary torque FMU (its meshes have
    backlash): the same reversal gives the sun meshes' flanks at every
    communication point and their forces to the library's measured closeness
    (tests/reduced_contact.rs: the same flank at ≥ 99.99 % of 4e-5 s steps)."""
    forces = [f"planet_n{p}.sun_mesh_force" for p in PLANETS]
    ints = [f"planet_n{p}.sun_mesh_contact" for p in PLANETS]
    runs = {}
    for modes in (0, 80):
        log = Logger()
        with planetary_torque_fmu.new(params={"initial_rotor_speed": W_RATED, "reduced_modes": modes},
                                      logger=log, logging_on=True,
                                      inputs={"rotor_torque": T_RATED, "generator_torque": T_RATED / ETA_G}) as inst:
            runs[modes] = reversal(inst, forces, ints)
        if modes:
            assert any(m.startswith("reduced order:") for (_, _, m) in log.messages), log.messages
    (yf, cf), (yr, cr) = runs[0], runs[80]
    same = np.mean(cf == cr)
    # Measured: every point on the same flank, the forces within 4.9e-4 of the peak.
    assert same >= 0.995, f"{same:.4f} of the sun meshes' communication points on the same flank"
    assert -1 in cr and 0 in cr, "the reduced run separates and reverses too"
    # The forces where both are on the same flank, against the peak force.
    err = np.abs(yr - yf)[cf == cr].max() / np.abs(yf).max()
    print(f"reduced vs full reversal: same flank {100 * same:.2f} % of points, force off by {err:.2e} of its peak")
    assert err <= 5e-3, err
