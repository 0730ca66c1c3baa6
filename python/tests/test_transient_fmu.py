"""Transient load cases on the drivetrain FMUs (issue 21, SPEC §13.6): an
emergency stop on the planetary 5 MW torque FMU, a grid loss and a DLC 5.1
sweep with its extreme table on the parallel one; and the discovery of the
per-mesh contact outputs (SPEC §13.3) from a model description that has
them."""

import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from drivetrain_cosim import ConstantWind, FmuPlant, run_closed_loop
from drivetrain_cosim.events import TransientEvent

REPO = Path(__file__).resolve().parents[2]
PLANETARY = Path(os.environ.get("DRIVETRAIN_PLANETARY_TORQUE_FMU", REPO / "NREL5MW_planetary_Torque.fmu"))
PARALLEL = Path(os.environ.get("DRIVETRAIN_NREL5MW_TORQUE_FMU", REPO / "NREL5MW_parallel_Torque.fmu"))
T_BRAKE, RAMP, RATE, DT = 28_116.2, 0.6, 8.0, 0.01
RATED_GEN_SPEED = 122.90967  # rad/s, DISCON.IN PC_RefSpd


def _need(fmu):
    if not fmu.is_file():
        pytest.fail(f"{fmu} not found: build it with scripts/build-fmu")


def _generator_inertia(fmu):
    """The generator node's polar inertia, read here from the FMU's model file."""
    with zipfile.ZipFile(fmu) as zf:
        model = json.loads(zf.read("resources/model.json"))
    (j,) = [b["polar_inertia_kg_m2"] for b in model["inertias"] if b["node"] == model["generator_node"]]
    return j


def _check_brake_law(ts, event_time, brake_start, j_gen):
    """The generator-torque input after the event is the brake alone: its
    capacity while slipping, the Karnopp hold (shaft torque + J omega/dt,
    clipped) while it sticks; never more than the capacity."""
    t = ts["time_s"]
    cap = T_BRAKE * np.clip((t - brake_start) / RAMP, 0.0, 1.0)
    assert ts["brake_capacity_n_m"] == pytest.approx(cap, rel=1e-12, abs=1e-9)
    tq, w = ts["generator_torque_n_m"], ts["generator_speed_rad_s"]
    on = cap > 0
    slip, stick = on & (ts["brake_stick"] == 0), on & (ts["brake_stick"] == 1)
    hold = np.clip(ts["generator_shaft_torque_n_m"] + j_gen * w / DT, -cap, cap)
    # slipping against the rotation (speeds stay positive here) ...
    assert tq[slip] == pytest.approx(cap[slip] * np.sign(w[slip]), rel=1e-12)
    # ... or holding: the Karnopp torque, recomputed from the recorded columns
    assert tq[stick] == pytest.approx(hold[stick], rel=1e-9, abs=1e-6)
    after = t >= event_time - 1e-9
    assert np.all(np.abs(tq[after]) <= cap[after] + 1e-9)
    return slip, stick


@pytest.fixture(scope="module")
def estop(tmp_path_factory):
    """Emergency stop at 5 s in steady 12 m/s (rated-ish, region 3) on the planetary 5 MW example, 25 s."""
    _need(PLANETARY)
    wd = tmp_path_factory.mktemp("estop_planetary")
    ts, s = run_closed_loop(FmuPlant(str(PLANETARY)), ConstantWind(12.0), t_end=25.0, dt=DT, workdir=str(wd),
                            event=TransientEvent("estop", 5.0))
    return ts, s


def test_estop_pitch_and_torques(estop):
    ts, s = estop
    t, after = ts["time_s"], ts["time_s"] >= 5.0 - 1e-9
    beta_e = ts["pitch_deg"][int(round(4.99 / DT))]
    assert ts["pitch_deg"][after] == pytest.approx(np.minimum(90.0, beta_e + RATE * (t[after] - 5.0)), abs=1e-9)
    assert s["max_pitch_rate_deg_s"] == pytest.approx(RATE, rel=1e-9) and ts["pitch_deg"][-1] == 90.0
    assert np.all(ts["electrical_torque_n_m"][after] == 0.0)
    # before the event ROSCO's torque was applied; after it ROSCO still runs, overridden
    assert np.all(ts["generator_torque_n_m"][~after] == ts["rosco_generator_torque_n_m"][~after])
    assert np.any(ts["rosco_generator_torque_n_m"][after] > 1e3)
    slip, stick = _check_brake_law(ts, 5.0, 5.0, _generator_inertia(PLANETARY))
    assert slip.sum() > 500 and stick.sum() > 500  # it slips for seconds, then holds for seconds


def _hold_bound(ts, window, j_gen):
    """The speed an explicit hold can leave on the generator [rad/s]: the
    torque it applies is fixed for the step while the shaft's changes, by
    up to max |dT_shaft| per step, so |omega| <= dt max|dT_shaft| / J."""
    return DT * np.max(np.abs(np.diff(ts["generator_shaft_torque_n_m"][window]))) / j_gen


def test_estop_stops_and_holds_without_turning_back(estop):
    """The generator stops and is held; it never turns backwards beyond the
    explicit hold's bound (_hold_bound; here ~0.08 rad/s, 0.07 % of rated
    speed, set by sudden changes of the shaft torque during the hold: a
    linear-mesh FMU switches its meshes' loaded flank when the rotor torque
    changes sign, a backlash FMU's teeth re-contact), and once the rotor torque has stopped
    reversing it stays within the bound of that phase (~2 mrad/s with
    linear meshes, ~8 mrad/s with backlash, whose teeth rattle while the
    train rings), turning < 5 mrad in all."""
    ts, s = estop
    j_gen = _generator_inertia(PLANETARY)
    t, w, rot = ts["time_s"], ts["generator_speed_rad_s"], ts["rotor_speed_rad_s"]
    assert w[0] == pytest.approx(122.91, rel=2e-3) and s["gearbox_ratio"] == pytest.approx(97.0, rel=1e-6)
    assert 10.0 < s["brake_hold_time_s"] < 20.0
    held = t >= s["brake_hold_time_s"]
    bound = _hold_bound(ts, held, j_gen)
    late = t >= 20.0
    late_bound = _hold_bound(ts, late, j_gen)
    print(f"brake holds from {s['brake_hold_time_s']:.2f} s; min generator speed {w.min():.3e} rad/s "
          f"(bound {bound:.3e}); late max |speed| {np.abs(w[late]).max():.2e} (bound {late_bound:.2e}); "
          f"peak {s['peak_generator_speed_rad_s']:.3f} rad/s at {s['peak_generator_speed_time_s']:.2f} s")
    # small (1e-3 and 1e-4 of rated speed): the bounds cannot make the test pass vacuously
    assert bound < 1e-3 * RATED_GEN_SPEED and late_bound < 1e-4 * RATED_GEN_SPEED
    assert w.min() > -bound, "the brake drove the generator backwards"
    assert np.all(np.abs(w[held]) <= bound)
    assert np.all(ts["brake_stick"][held] == 1)  # held throughout: the rotor torque is within capacity
    assert np.all(np.abs(ts["aero_torque_n_m"][held]) / 97.0 < T_BRAKE)
    # the speeds fall: 1 s means decrease from the peak to the stop
    k_peak = int(np.argmax(w))
    means = [np.mean(w[k:k + 100]) for k in range(k_peak, int(s["brake_hold_time_s"] / DT) - 100, 100)]
    assert len(means) > 5 and np.all(np.diff(means) < 0.0)
    # stopped and staying stopped under the feathered rotor's torque (below the brake's capacity)
    assert np.all(np.abs(w[late]) <= late_bound)
    assert abs(np.trapezoid(w[held], t[held])) < 5e-3
    assert np.all(np.abs(rot[late]) < 5e-3)


def test_estop_planet_loads_recorded(estop):
    ts, s = estop
    for p in (1, 2, 3):
        sun = ts[f"planet_n{p}_sun_mesh_force_n"]
        assert np.all(np.isfinite(sun)) and sun[0] > 1e5
    # the shutdown reverses the drive: the aerodynamic torque goes negative
    assert s["min_aero_torque_n_m"] < -1e6 and s["min_input_shaft_torque_n_m"] < 0.0


def test_grid_loss_with_a_brake_delay(tmp_path):
    """Grid loss at 3 s on the parallel 5 MW example: no generator torque at
    all until the brake, deployed 2 s later; the overspeed, then the stop."""
    _need(PARALLEL)
    ts, s = run_closed_loop(FmuPlant(str(PARALLEL)), ConstantWind(12.0), t_end=12.0, dt=DT, workdir=str(tmp_path),
                            event=TransientEvent("grid_loss", 3.0, brake_delay=2.0))
    t = ts["time_s"]
    gap = (t >= 3.0 - 1e-9) & (t < 5.0 - 1e-9)
    assert np.all(ts["generator_torque_n_m"][gap] == 0.0) and s["brake_start_s"] == 5.0
    _check_brake_law(ts, 3.0, 5.0, _generator_inertia(PARALLEL))
    assert s["peak_generator_speed_rad_s"] > ts["generator_speed_rad_s"][int(3.0 / DT)] + 1.0
    assert 3.0 < s["peak_generator_speed_time_s"] < 6.0
    w = ts["generator_speed_rad_s"]
    print(f"grid loss: peak {s['peak_generator_speed_rad_s']:.3f} rad/s at {s['peak_generator_speed_time_s']:.2f} s, "
          f"brake holds from {s['brake_hold_time_s']}, final {w[-1]:.3e} rad/s")
    assert w.min() > -_hold_bound(ts, t >= 5.0, _generator_inertia(PARALLEL))


def test_dlc51_sweep_and_its_extreme_table(tmp_path, capsys):
    """`sweep --dlc51` at one wind speed, short: the case runs as an
    emergency stop, `post` writes the extreme table with every mesh and
    bearing, and no lifetime DELs (no normal production)."""
    from drivetrain_cosim.cli import main
    from drivetrain_cosim.sweep import read_case

    _need(PARALLEL)
    out = tmp_path / "out"
    assert main(["sweep", "--fmu", str(PARALLEL), "--dlc51", "--event-speeds", "12", "--seeds", "1", "--duration",
                 "6", "--event-time", "2", "--transient", "0", "--workers", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "1 cases: 1 run" in text and "no lifetime DELs" in text
    (path,) = list((out / "cases").glob("*.parquet"))
    df, meta = read_case(str(path))
    assert (meta["case"]["event"], meta["case"]["event_time"], meta["case"]["brake_delay"]) == ("estop", 2.0, None)
    assert np.all(df["electrical_torque_n_m"][df["time_s"] >= 2.0 - 1e-9] == 0.0)
    ex = pd.read_csv(out / "extremes.csv")
    meshes = sorted(c for c in df.columns if c.startswith("mesh_n") and c.endswith("_force_n")
                    and not c.endswith(("_rms_n", "_max_n", "_min_n")))
    assert len(meshes) == 3
    bearings = sorted(c for c in df.columns if c.endswith("_radial_n"))
    assert sorted(ex["component"]) == sorted(meshes + bearings)
    for _, r in ex.iterrows():
        x = df[r["component"]].to_numpy()
        assert (r["min_n"], r["max_n"]) == (x.min(), x.max())
        assert df["time_s"].to_numpy()[np.argmax(x)] == r["t_max_s"]
    assert not (out / "del.md").exists()
    assert (out / "extremes.md").stat().st_size > 0


# -- contact outputs of a mesh that can separate (the FMU will have them) -------------------------------------

def _fake_md(folder):
    """A model description with the torque-drive interface, one external
    mesh and two planets, and the contact outputs of SPEC §13.3 in both
    spellings a planet mesh may take (planet_n1_sun_mesh.contact and
    planet_n2.sun_mesh_contact)."""
    real_out = ["rotor_speed", "generator_speed", "rotor_azimuth", "generator_shaft_torque",
                "mesh_n5_n14.force", "mesh_n5_n14.force_rms", "mesh_n5_n14.force_max", "mesh_n5_n14.force_min",
                "mesh_n5_n14.separated_fraction", "mesh_n5_n14.back_flank_fraction"]
    int_out = ["mesh_n5_n14.contact", "mesh_n5_n14.impacts", "planet_n1_sun_mesh.contact",
               "planet_n1_sun_mesh.impacts", "planet_n2.sun_mesh_contact"]
    for p in (1, 2):
        real_out += [f"planet_n{p}.{q}" for q in ("sun_mesh_force", "ring_mesh_force", "bearing_radial_force",
                                                  "bearing_tangential_force")]
    real_out += ["planet_n1_sun_mesh.force_min", "planet_n2.sun_mesh_separated_fraction"]
    xml, vr = [], 0
    for name in ("rotor_torque", "generator_torque"):
        xml.append(f'<ScalarVariable name="{name}" valueReference="{vr}" causality="input" variability="continuous">'
                   f'<Real start="0"/></ScalarVariable>')
        vr += 1
    # a parameter spelled like a contact output is not one
    xml.append(f'<ScalarVariable name="planet_n2.ring_mesh_contact" valueReference="{vr}" causality="parameter" '
               f'variability="fixed" initial="exact"><Integer start="0"/></ScalarVariable>')
    vr += 1
    for name in real_out:
        xml.append(f'<ScalarVariable name="{name}" valueReference="{vr}" causality="output" variability="continuous">'
                   f'<Real/></ScalarVariable>')
        vr += 1
    for name in int_out:
        xml.append(f'<ScalarVariable name="{name}" valueReference="{vr}" causality="output" variability="discrete">'
                   f'<Integer/></ScalarVariable>')
        vr += 1
    n = len(xml)
    unknowns = "".join(f'<Unknown index="{i}"/>' for i in range(4, n + 1))
    (folder / "modelDescription.xml").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" modelName="Fake" '
        'guid="{fake}" variableNamingConvention="structured"><CoSimulation modelIdentifier="Fake"/>'
        f'<ModelVariables>{"".join(xml)}</ModelVariables><ModelStructure><Outputs>{unknowns}</Outputs>'
        f'<InitialUnknowns>{unknowns}</InitialUnknowns></ModelStructure></fmiModelDescription>')


class _Reader:
    """Just enough of FMU2Slave for FmuPlant._read: each variable's value is
    its value reference (Real as float, Integer as int)."""

    def __init__(self):
        self.int_calls = 0

    def getReal(self, vrs):
        return [float(v) + 0.5 for v in vrs]

    def getInteger(self, vrs):
        self.int_calls += 1
        return [int(v) for v in vrs]


def test_contact_outputs_are_found_from_the_model_description(tmp_path):
    _fake_md(tmp_path)
    plant = FmuPlant(str(tmp_path))
    found = dict(plant.contact_outputs)
    assert plant.mesh_ids == ["mesh_n5_n14", "planet_n1_sun_mesh", "planet_n1_ring_mesh", "planet_n2_sun_mesh",
                              "planet_n2_ring_mesh"]
    assert found == {
        "mesh_n5_n14_contact": "mesh_n5_n14.contact", "mesh_n5_n14_force_min_n": "mesh_n5_n14.force_min",
        "mesh_n5_n14_force_max_n": "mesh_n5_n14.force_max",
        "mesh_n5_n14_separated_fraction": "mesh_n5_n14.separated_fraction",
        "mesh_n5_n14_back_flank_fraction": "mesh_n5_n14.back_flank_fraction",
        "mesh_n5_n14_impacts": "mesh_n5_n14.impacts",
        "planet_n1_sun_mesh_contact": "planet_n1_sun_mesh.contact",
        "planet_n1_sun_mesh_force_min_n": "planet_n1_sun_mesh.force_min",
        "planet_n1_sun_mesh_impacts": "planet_n1_sun_mesh.impacts",
        "planet_n2_sun_mesh_contact": "planet_n2.sun_mesh_contact",
        "planet_n2_sun_mesh_separated_fraction": "planet_n2.sun_mesh_separated_fraction",
    }
    # read with their declared types: Integer outputs through getInteger
    plant._slave = reader = _Reader()
    plant._read()
    out = plant.extra_outputs()
    vr = {v.name: v.valueReference for v in plant.md.modelVariables}
    assert reader.int_calls == 1
    assert out["mesh_n5_n14_contact"] == float(vr["mesh_n5_n14.contact"])  # an Integer: no + 0.5
    assert out["planet_n2_sun_mesh_contact"] == float(vr["planet_n2.sun_mesh_contact"])
    assert out["planet_n1_sun_mesh_force_min_n"] == vr["planet_n1_sun_mesh.force_min"] + 0.5
    assert out["planet_n1_sun_mesh_force_n"] == vr["planet_n1.sun_mesh_force"] + 0.5
    plant._slave = None


def test_contact_outputs_of_the_planetary_fmu():
    """Every contact output the FMU declares is recorded, and nothing else:
    all of them with a model whose meshes have backlash, none (skipped
    cleanly: only today's force_max of the external meshes) with linear ones."""
    from fmpy import read_model_description

    _need(PLANETARY)
    plant = FmuPlant(str(PLANETARY))
    assert plant.mesh_ids == ["mesh_n17_n22", "mesh_n24_n29", "planet_n1_sun_mesh", "planet_n1_ring_mesh",
                              "planet_n2_sun_mesh", "planet_n2_ring_mesh", "planet_n3_sun_mesh",
                              "planet_n3_ring_mesh"]
    columns = {"contact": "_contact", "force_min": "_force_min_n", "force_max": "_force_max_n",
               "separated_fraction": "_separated_fraction", "back_flank_fraction": "_back_flank_fraction",
               "impacts": "_impacts"}
    expected = {}
    for v in read_model_description(str(PLANETARY)).modelVariables:
        stem, _, q = v.name.rpartition(".")
        for quantity, column in columns.items():
            # "<m>.<quantity>" (external meshes) or "planet_n<p>.<sun|ring>_mesh_<quantity>"
            if v.causality == "output" and (q == quantity or q.endswith("_mesh_" + quantity)):
                mesh = stem if q == quantity else f"{stem}_{q[: -len(quantity) - 1]}"
                expected[mesh + column] = v.name
                if quantity in ("contact", "impacts"):
                    assert v.type == "Integer", v.name
    assert dict(plant.contact_outputs) == expected
    print(f"{len(expected)} contact outputs: {sorted(expected)[:6]} ...")
