"""The torque-drive FMU (GearedDrivetrainTorque.fmu, SPEC §11) through fmpy: its interface,
the §11.2 checks (balanced torques hold the speed, Ω' = ΔT/J_eq, equivalence with the speed
drive at a held speed), late inputs (§11.3), shaft torques, and bad input.

J_eq is computed here from the packaged model's geometry, independently of the FMU."""

import json
import math
import subprocess
import zipfile

import numpy as np
import pytest

import fmpy
from fmpy.validation import validate_fmu

from conftest import FMI2_ERROR, TORQUE_FMU_PATH, Logger, raises_error

H = 0.005


def packaged_model(path):
    with zipfile.ZipFile(path) as zf:
        return json.loads(zf.read("resources/model.json"))


def speed_ratios(m):
    """η of each shaft from the meshes (SPEC §1), independently of the library."""
    nodes, first = [], 1
    for s in m["shafts"]:
        n = 1 + sum(g["count"] for g in s["elements"])
        nodes.append((first, first + n - 1))
        first += n
    shaft_of = lambda node: next(i for i, (a, b) in enumerate(nodes) if a <= node <= b)
    teeth = {g["node"]: g["teeth"] for g in m["gears"]}
    eta = {shaft_of(m["input_node"]): 1.0}
    for _ in m["meshes"]:
        for me in m["meshes"]:
            a, b = shaft_of(me["driver_node"]), shaft_of(me["driven_node"])
            if a in eta and b not in eta:
                eta[b] = -eta[a] * teeth[me["driver_node"]] / teeth[me["driven_node"]]
            if b in eta and a not in eta:
                eta[a] = -eta[b] * teeth[me["driven_node"]] / teeth[me["driver_node"]]
    return eta, shaft_of


def train_inertia(m):
    """J_eq = Σ η² J: shafts ρ·πD⁴/32·L, annulus bodies m(D² + d²)/8, lumped Ip."""
    eta, shaft_of = speed_ratios(m)
    j = 0.0
    for s, sh in enumerate(m["shafts"]):
        for g in sh["elements"]:
            jp = math.pi / 32 * (g["outer_diameter_m"] ** 4 - g.get("inner_diameter_m", 0.0) ** 4)
            j += eta[s] ** 2 * sh["material"]["density_kg_m3"] * jp * g["length_m"] * g["count"]

    def annulus(d, b, w, rho):
        mass = rho * math.pi * w * (d * d - b * b) / 4
        return mass * (d * d + b * b) / 8

    for d in m.get("disks", []):
        j += eta[shaft_of(d["node"])] ** 2 * annulus(d["outer_diameter_m"], d["bore_diameter_m"], d["width_m"], d["density_kg_m3"])
    for g in m.get("gears", []):
        j += eta[shaft_of(g["node"])] ** 2 * annulus(g["pitch_diameter_m"], g["bore_diameter_m"], g["face_width_m"], g["density_kg_m3"])
    for b in m.get("inertias", []):
        j += eta[shaft_of(b["node"])] ** 2 * b["polar_inertia_kg_m2"]
    return j


def test_interface(torque_fmu):
    problems = validate_fmu(str(TORQUE_FMU_PATH))
    assert problems == [], "\n".join(problems)
    md = torque_fmu.md
    assert md.coSimulation.modelIdentifier == "GearedDrivetrainTorque"
    with zipfile.ZipFile(TORQUE_FMU_PATH) as zf:
        assert "binaries/linux64/GearedDrivetrainTorque.so" in zf.namelist()
    v = torque_fmu.vars
    inputs = [x.name for x in md.modelVariables if x.causality == "input"]
    assert inputs == ["rotor_torque", "generator_torque"]
    for name, unit in [("rotor_torque", "N.m"), ("generator_torque", "N.m"), ("initial_rotor_speed", "rad/s"),
                       ("rotor_speed", "rad/s"), ("rotor_azimuth", "rad"), ("generator_speed", "rad/s"),
                       ("input_shaft_torque", "N.m"), ("generator_shaft_torque", "N.m"), ("mesh.force_rms", "N")]:
        assert v[name].unit == unit, name
    for absent in ["generator_stiffness", "generator_damping", "input_speed", "input_torque"]:
        assert absent not in v
    # No output depends directly on an input within a step: masters find no algebraic loop.
    assert md.outputs and all(u.dependencies == [] for u in md.outputs)


def test_balanced_torques_hold_the_speed(torque_fmu):
    with torque_fmu.new(inputs={"rotor_torque": 100.0, "generator_torque": 40.0}) as inst:
        t, y = inst.run((100, H), names=["train_speed", "rotor_speed", "generator_speed", "rotor_azimuth"])
    print(f"train speed drift {np.max(np.abs(y[:, 0] - 100)):.2e} rad/s; rotor speed {y[:, 1].min():.4f}..{y[:, 1].max():.4f}")
    assert np.max(np.abs(y[:, 0] - 100.0)) < 1e-9 * 100
    assert abs(np.mean(y[:, 1]) - 100.0) < 0.01  # vibration about the held speed
    assert abs(np.mean(y[:, 2]) - 250.0) < 0.025  # generator: |η_g| = 2.5
    # The azimuth integrates the rotor speed (trapezoid of 5 ms samples, 0.5 s).
    az = np.concatenate([[0.0], np.cumsum(0.5 * H * (y[1:, 1] + y[:-1, 1]))]) + y[0, 3]
    assert np.max(np.abs(az - y[:, 3])) < 1e-3


def test_torque_imbalance_accelerates_at_dt_over_j(torque_fmu):
    j = train_inertia(packaged_model(TORQUE_FMU_PATH))
    t_rot, t_gen = 100.0, 30.0
    dtq = t_rot - 2.5 * t_gen
    with torque_fmu.new(inputs={"rotor_torque": t_rot, "generator_torque": t_gen}) as inst:
        w0 = inst.get1("train_speed")
        t, y = inst.run((100, H), names=["train_speed", "rotor_speed"])
    slope = (y[:, 0] - w0) / t
    err = np.max(np.abs(slope / (dtq / j) - 1))
    print(f"J_eq by hand {j:.9g} kg m2; Omega' = {slope[-1]:.9g} rad/s2 vs dT/J = {dtq / j:.9g}: worst rel. error {err:.2e}")
    assert err < 1e-6
    # The rotor node follows on average (it rings at the torsional modes about the trend).
    fit = np.polyfit(t, y[:, 1], 1)[0]
    assert abs(fit / (dtq / j) - 1) < 2e-3


def test_held_speed_equals_speed_drive(fmu, torque_fmu, tmp_path):
    """The same model with a huge inertia on the generator node (1e5 × the disk's Ip) in both
    FMUs (model_file): the node is held in both, so the lateral outputs agree (Rust test:
    2e-8 relative)."""
    m = packaged_model(TORQUE_FMU_PATH)
    disk = next(d for d in m["disks"] if d["node"] == 56)
    m["disks"].remove(disk)
    rho, d, b, w = disk["density_kg_m3"], disk["outer_diameter_m"], disk["bore_diameter_m"], disk["width_m"]
    mass = rho * math.pi * w * (d * d - b * b) / 4
    ip = mass * (d * d + b * b) / 8
    m["inertias"] = [{"node": 56, "mass_kg": mass, "polar_inertia_kg_m2": 1e5 * ip,
                      "diametral_inertia_kg_m2": ip / 2 + mass * w * w / 12}]
    path = tmp_path / "held.json"
    path.write_text(json.dumps(m))
    names = [f"bearing_n{n}.{q}" for n in (3, 27, 30, 54) for q in ("x", "y")]
    with fmu.new(params={"model_file": str(path)}, inputs={"input_speed": 100.0, "input_torque": 100.0}) as a:
        _, ya = a.run((40, H), names=names)
    with torque_fmu.new(params={"model_file": str(path), "initial_rotor_speed": 100.0},
                        inputs={"rotor_torque": 100.0, "generator_torque": 40.0}) as b:
        _, yb = b.run((40, H), names=names)
    rel = np.max(np.abs(ya - yb)) / np.max(np.abs(ya))
    print(f"held speed: max |speed - torque drive| / max |x| = {rel:.2e}")
    assert rel < 1e-6


@pytest.mark.parametrize("bearing_model", [1, 2])
def test_late_inputs_give_no_transient(torque_fmu, bearing_model):
    """SPEC §11.3: inputs set after fmi2ExitInitializationMode (as ecos does) recompute the
    start equilibrium: the run equals one whose inputs were set before initialization."""
    inputs = {"rotor_torque": 100.0, "generator_torque": 40.0}
    names = ["gear_n23.theta_z", "gear_n34.theta_z", "bearing_n27.y", "mesh.force_rms", "train_speed"]
    with torque_fmu.new(params={"bearing_model": bearing_model}, inputs=inputs) as early:
        _, ye = early.run((60, H), names=names)
    log = Logger()
    with torque_fmu.new(params={"bearing_model": bearing_model}, logger=log, logging_on=True) as late:
        late.set(inputs)
        _, yl = late.run((60, H), names=names)
    diff = np.max(np.abs(ye - yl), axis=0) / np.max(np.abs(ye), axis=0)
    print("late vs early inputs, relative difference per output:", diff)
    assert np.all(diff < 1e-9)
    assert any("start equilibrium recomputed" in msg for _, _, msg in log.messages)


def test_late_inputs_speed_drive(fmu):
    names = ["gear_n23.theta_z", "mesh.force_rms", "generator_torque"]
    with fmu.new(inputs={"input_torque": 100.0}) as early:
        _, ye = early.run((40, H), names=names)
    with fmu.new() as late:
        late.set({"input_torque": 100.0})
        _, yl = late.run((40, H), names=names)
    assert np.max(np.abs(ye - yl) / np.max(np.abs(ye), axis=0)) < 1e-9
    # The generator support reacts T·z2/z1 = 40 N.m on average.
    assert abs(np.mean(yl[:, 2]) - 40.0) < 0.05


def test_shaft_torques_carry_the_load(torque_fmu):
    with torque_fmu.new(inputs={"rotor_torque": 100.0, "generator_torque": 40.0}) as inst:
        _, y = inst.run((100, H), names=["input_shaft_torque", "generator_shaft_torque"])
    # Mean over 0.5 s of the vibrating shaft torques: the static 100 and 40 N.m.
    assert abs(np.mean(y[:, 0]) - 100.0) < 0.5
    assert abs(np.mean(y[:, 1]) - 40.0) < 0.2


def test_nan_torque_is_refused_and_state_kept(torque_fmu):
    inputs = {"rotor_torque": 100.0, "generator_torque": 40.0}
    with torque_fmu.new(inputs=inputs) as a, torque_fmu.new(inputs=inputs) as b:
        a.step(H)
        b.step(H)
        vr = torque_fmu.vr("rotor_torque")
        for bad in (float("nan"), float("inf")):
            raises_error(a.slave.setReal, [vr], [bad])
        assert a.get1("rotor_torque") == 100.0
        a.step(H)
        b.step(H)
        names = ["rotor_speed", "mesh.force", "bearing_n3.x"]
        assert np.array_equal(a.get(names), b.get(names))


def test_runaway_is_an_error_naming_the_speed(torque_fmu):
    log = Logger()
    with torque_fmu.new(inputs={"rotor_torque": 1000.0, "generator_torque": 0.0}, logger=log) as inst:
        status = None
        for _ in range(2000):
            try:
                inst.step(H)
            except Exception:
                status = FMI2_ERROR
                break
        assert status == FMI2_ERROR, "a 1000 N.m imbalance on 0.48 kg m2 must run away within 10 s"
        msgs = [m for s, _, m in log.messages if s == FMI2_ERROR]
        assert any("runs away" in m and "rad/s" in m for m in msgs), msgs
        speed = inst.get1("rotor_speed")  # the get functions still work in the Error state
        assert math.isfinite(speed)


def test_bad_models_are_refused_naming_the_field(torque_fmu, cli, tmp_path):
    m = packaged_model(TORQUE_FMU_PATH)
    # Rayleigh α would brake the free rotation: refused at fmi2ExitInitializationMode.
    alpha = json.loads(json.dumps(m))
    alpha["shafts"][0]["rayleigh_damping"] = {"alpha_1_s": 0.5, "beta_s": 0.0}
    p = tmp_path / "alpha.json"
    p.write_text(json.dumps(alpha))
    log = Logger()
    inst = torque_fmu.new(initialize=False, logger=log)
    try:
        inst.slave.setupExperiment(startTime=0.0)
        inst.set({"model_file": str(p)})
        inst.slave.enterInitializationMode()
        raises_error(inst.slave.exitInitializationMode)
    finally:
        inst.free()
    assert any("shafts[0].rayleigh_damping.alpha_1_s" in msg for _, _, msg in log.messages)
    # Packaging refuses a model without generator_node, or with a support elsewhere.
    for field, edit in [("generator_node", lambda x: x.pop("generator_node")),
                        ("torsional_supports[0].node", lambda x: x["torsional_supports"][0].update(node=28))]:
        bad = json.loads(json.dumps(m))
        edit(bad)
        p = tmp_path / "bad.json"
        p.write_text(json.dumps(bad))
        r = subprocess.run([cli, "--model", str(p), "--drive", "torque", "fmu", "--out", str(tmp_path / "x.fmu")],
                           capture_output=True, text=True)
        assert r.returncode == 2 and field in r.stderr, r.stderr


@pytest.mark.parametrize("bearing_model", [1, 2])
def test_serialized_state_continues_bit_for_bit(torque_fmu, bearing_model):
    """The serialized state carries the reference speed: an accelerating train restored
    into a fresh instance (started elsewhere) continues bit for bit."""
    names = ["rotor_speed", "train_speed", "rotor_azimuth", "generator_speed", "mesh.force", "bearing_n3.x",
             "input_shaft_torque", "mesh.force_rms"]
    inputs = {"rotor_torque": 100.0, "generator_torque": 30.0}
    with torque_fmu.new(params={"bearing_model": bearing_model}, inputs=inputs) as a:
        a.run((20, H), names=names)
        t1 = a.t
        s = a.slave.getFMUstate()
        blob = a.slave.serializeFMUstate(s)
        a.slave.freeFMUstate(s)
        y1 = a.get(names)
        _, cont = a.run((10, H), names=names)
    with torque_fmu.new(params={"bearing_model": bearing_model, "initial_rotor_speed": 60.0},
                        inputs={"rotor_torque": 5.0, "generator_torque": 1.0}) as b:
        b.run((3, H), names=names)
        s = b.slave.deSerializeFMUstate(blob)
        b.slave.setFMUstate(s)
        b.slave.freeFMUstate(s)
        b.t = t1
        assert np.array_equal(b.get(names), y1)
        _, y = b.run((10, H), names=names)
    assert np.array_equal(y, cont)
