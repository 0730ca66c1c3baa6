"""The FMU archive and its modelDescription against SPEC §9; fmpy validation and simulate_fmu."""

import zipfile
from pathlib import Path

import numpy as np
import pytest

import fmpy
from fmpy.validation import validate_fmu

from conftest import BEARING_NODES, GEAR_NODES, INPUTS, OUTPUTS, REPO


def test_fmpy_validation_reports_no_problems(fmu_path):
    problems = validate_fmu(fmu_path)
    assert problems == [], "fmpy validation problems:\n" + "\n".join(problems)


def test_archive_layout(fmu_path, md):
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
        assert "modelDescription.xml" in names
        assert "binaries/linux64/GearedDrivetrain.so" in names
        assert "documentation/index.html" in names
        resources = [n for n in names if n.startswith("resources/") and not n.endswith("/")]
        assert resources, "the default model must be packaged under resources/"
        doc = zf.read("documentation/index.html").decode("utf-8")
        xml_in_fmu = zf.read("modelDescription.xml")
    # the documentation names the variables
    for name in INPUTS + ["output_speed", "mesh.force", "bearing_n3.x", "newmark_step"]:
        assert name in doc, f"documentation/index.html does not mention {name}"
    # modelDescription/ in the repository is the generated copy of the packaged XML
    repo_xml = REPO / "modelDescription" / "modelDescription.xml"
    assert repo_xml.is_file(), f"{repo_xml} is missing (scripts/build-fmu writes it)"
    assert repo_xml.read_bytes() == xml_in_fmu, "modelDescription/modelDescription.xml differs from the FMU's"


def test_model_description_header(md):
    assert md.fmiVersion == "2.0"
    assert md.modelExchange is None, "the FMU is Co-Simulation only"
    cs = md.coSimulation
    assert cs is not None
    assert cs.modelIdentifier == "GearedDrivetrain"
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate
    assert cs.canSerializeFMUstate
    assert not cs.needsExecutionTool
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    de = md.defaultExperiment
    assert de is not None
    assert float(de.startTime) == 0.0
    assert float(de.stopTime) == 1.0
    assert float(de.stepSize) == 0.005
    assert md.guid and len(md.guid) >= 8


EXPECTED_UNITS = {
    "input_speed": "rad/s",
    "input_torque": "N.m",
    "output_speed": "rad/s",
    "input_shaft_torque": "N.m",
    "generator_shaft_torque": "N.m",
    "generator_torque": "N.m",
    "mesh.deflection": "m",
    "mesh.force": "N",
    "mesh.stiffness": "N/m",
    "mesh.force_rms": "N",
    "mesh.force_max": "N",
    "newmark_step": "s",
    "unbalance_disk_n1": "kg.m",
    "unbalance_disk_n56": "kg.m",
    "gravity": "m/s2",
    "generator_stiffness": "N.m/rad",
    "generator_damping": "N.m.s/rad",
    "journal_min_speed": "rad/s",
}
for n in BEARING_NODES:
    EXPECTED_UNITS.update({f"bearing_n{n}.x": "m", f"bearing_n{n}.y": "m", f"bearing_n{n}.fx": "N",
                           f"bearing_n{n}.fy": "N", f"bearing_n{n}.r_max": "m"})
for n in GEAR_NODES:
    EXPECTED_UNITS.update({f"gear_n{n}.x": "m", f"gear_n{n}.y": "m", f"gear_n{n}.theta_z": "rad"})

EXPECTED_PARAMETERS = {
    # name: (type, start)
    "bearing_model": ("Integer", 1),
    "mesh_stiffness_model": ("Integer", 1),
    "newmark_step": ("Real", 2.5e-6),
    "integrator_rho_inf": ("Real", 1.0),
    "check_dt": ("Real", 0.0),
    "unbalance_disk_n1": ("Real", 1.0e-3),
    "unbalance_disk_n56": ("Real", 2.5e-4),
    "gravity": ("Real", 9.81),
    "generator_stiffness": ("Real", 1e5),
    "generator_damping": ("Real", 50.0),
    "start_at_equilibrium": ("Boolean", True),
    "journal_min_speed": ("Real", 10.0),
    "max_internal_steps": ("Integer", 1000000),
    "reduced_modes": ("Integer", 0),
    "model_file": ("String", ""),
}


def _unit(v):
    if v.unit:
        return v.unit
    if v.declaredType is not None and getattr(v.declaredType, "unit", None):
        return v.declaredType.unit
    return None


def _start(v):
    s = v.start
    if v.type == "Real":
        return float(s)
    if v.type == "Integer":
        return int(s)
    if v.type == "Boolean":
        return s in (True, "true", "1", 1)
    return "" if s is None else s


def test_variables_match_spec(md):
    by_name = {v.name: v for v in md.modelVariables}
    assert md.variableNamingConvention == "structured"

    outputs = sorted(v.name for v in md.modelVariables if v.causality == "output")
    assert outputs == sorted(OUTPUTS)
    inputs = sorted(v.name for v in md.modelVariables if v.causality == "input")
    assert inputs == sorted(INPUTS)
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    assert set(params) == set(EXPECTED_PARAMETERS)

    for name in OUTPUTS + INPUTS:
        v = by_name[name]
        assert v.type == "Real" and v.variability == "continuous", name
    assert float(by_name["input_speed"].start) == 100.0
    assert float(by_name["input_torque"].start) == 0.0

    for name, (typ, start) in EXPECTED_PARAMETERS.items():
        v = params[name]
        assert v.type == typ, f"{name}: type {v.type}, expected {typ}"
        assert v.variability == "fixed", f"{name}: variability {v.variability} (SPEC: fixed parameters)"
        got = _start(v)
        if typ == "Real":
            assert got == pytest.approx(start, rel=1e-12), f"{name} start {got}"
        else:
            assert got == start, f"{name} start {got!r}"

    # every variable described, every Real with a unit; the SPEC's units where stated
    for v in md.modelVariables:
        assert v.description and v.description.strip(), f"{v.name} has no description"
        if v.type == "Real":
            assert _unit(v), f"{v.name} has no unit"
    for name, unit in EXPECTED_UNITS.items():
        assert _unit(by_name[name]) == unit, f"{name}: unit {_unit(by_name[name])!r}, expected {unit!r}"

    # value references unique per type
    seen = set()
    for v in md.modelVariables:
        key = (v.type, v.valueReference)
        assert key not in seen, f"duplicate value reference {key}"
        seen.add(key)

    # ModelStructure: exactly the outputs
    ms_outputs = sorted(u.variable.name for u in md.outputs)
    assert ms_outputs == sorted(OUTPUTS)
    # initial unknowns: the outputs (all calculated at initialisation), nothing else
    assert sorted(u.variable.name for u in md.initialUnknowns) == sorted(OUTPUTS)


def test_simulate_fmu_default_experiment(fmu_path):
    res = fmpy.simulate_fmu(fmu_path)  # DefaultExperiment: 0..1 s, step 0.005 s
    t = res["time"]
    assert t[0] == pytest.approx(0.0)
    assert t[-1] == pytest.approx(1.0, abs=1e-9)
    assert len(t) == 201
    assert np.allclose(np.diff(t), 0.005, rtol=0, atol=1e-9)
    for name in OUTPUTS:
        y = res[name]
        assert np.all(np.isfinite(y)), f"{name} has non-finite values"
    # a few physical sanity checks on the default operating point (100 rad/s, 0 N.m)
    ws = res["output_speed"]
    assert np.mean(ws) == pytest.approx(-250.0, rel=1e-2)
    # bearings carry the weight: journals sit below their centres under gravity for roller
    # bearings too (y negative on shaft 1's bearings)
    assert np.all(res["bearing_n3.y"] < 0) and np.all(res["bearing_n27.y"] < 0)
    # r_max bounds the instantaneous radius at the communication point
    for n in BEARING_NODES:
        r = np.hypot(res[f"bearing_n{n}.x"], res[f"bearing_n{n}.y"])
        assert np.all(res[f"bearing_n{n}.r_max"][1:] >= r[1:] * (1 - 1e-12))
    assert np.all(res["mesh.force_max"][1:] >= res["mesh.force"][1:] - 1e-9 * np.max(np.abs(res["mesh.force"])))
    assert np.all(res["mesh.stiffness"] > 0)
