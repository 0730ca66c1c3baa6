"""FmuPlant wiring against a stand-in for the torque-drive FMU.

The real FMU is not built here, so the test writes a modelDescription.xml
with the torque-drive interface (plus resources/model.json) into an
"extracted FMU" folder and injects a fake FMU2Slave that integrates the
rigid NREL-5MW drivetrain.  That checks name discovery, main-bearing
selection, the FMI call sequence, the sign handling and the closed loop
through the FmuPlant path, without the FMU binary.
"""

import json

import numpy as np
import pytest

from drivetrain_cosim import ConstantWind, FmuPlant, run_closed_loop

J, RATIO = 43_702_538.0, 97.0
MESHES = [(5, 14), (16, 19), (21, 25)]  # one per stage, rotor side first
BEARINGS = [2, 10, 13, 20, 27]  # 2 and 10 sit on the input shaft (nodes 1..11)


def _write_fake_fmu(folder):
    inputs = [("rotor_torque", "N.m"), ("generator_torque", "N.m")]
    outputs = [("rotor_speed", "rad/s"), ("generator_speed", "rad/s"), ("rotor_azimuth", "rad"),
               ("input_shaft_torque", "N.m"), ("generator_shaft_torque", "N.m")]
    outputs += [(f"mesh_n{i}_n{j}.force_rms", "N") for i, j in MESHES]
    outputs += [(f"bearing_n{k}.{c}", "N") for k in BEARINGS for c in ("fx", "fy")]
    vars_xml, out_idx = [], []
    vr = 0
    for name, unit in inputs:
        vars_xml.append(f'<ScalarVariable name="{name}" valueReference="{vr}" causality="input" '
                        f'variability="continuous"><Real unit="{unit}" start="0"/></ScalarVariable>')
        vr += 1
    vars_xml.append(f'<ScalarVariable name="initial_rotor_speed" valueReference="{vr}" causality="parameter" '
                    f'variability="fixed" initial="exact"><Real unit="rad/s" start="0"/></ScalarVariable>')
    vr += 1
    for name, unit in outputs:
        vars_xml.append(f'<ScalarVariable name="{name}" valueReference="{vr}" causality="output" '
                        f'variability="continuous"><Real unit="{unit}"/></ScalarVariable>')
        vr += 1
        out_idx.append(vr)  # 1-based index into ModelVariables
    units = "".join(f'<Unit name="{u}"/>' for u in ("N", "N.m", "rad", "rad/s"))
    xml = (f'<?xml version="1.0" encoding="UTF-8"?>\n'
           f'<fmiModelDescription fmiVersion="2.0" modelName="FakeDrivetrain" guid="{{fake-guid}}" '
           f'variableNamingConvention="structured">'
           f'<CoSimulation modelIdentifier="FakeDrivetrain"/>'
           f'<UnitDefinitions>{units}</UnitDefinitions>'
           f'<ModelVariables>{"".join(vars_xml)}</ModelVariables>'
           f'<ModelStructure><Outputs>{"".join(f"<Unknown index={chr(34)}{i}{chr(34)}/>" for i in out_idx)}'
           f'</Outputs><InitialUnknowns>{"".join(f"<Unknown index={chr(34)}{i}{chr(34)}/>" for i in out_idx)}'
           f'</InitialUnknowns></ModelStructure></fmiModelDescription>')
    (folder / "modelDescription.xml").write_text(xml)
    (folder / "resources").mkdir()
    elem = lambda n: [{"count": n, "length_m": 0.1, "outer_diameter_m": 0.2, "inner_diameter_m": 0.0}]  # noqa: E731
    model = {"input_node": 1, "shafts": [{"name": s, "elements": elem(n)} for s, n in
                                         (("input", 10), ("stage1", 5), ("stage2", 5), ("output", 5))]}
    (folder / "resources" / "model.json").write_text(json.dumps(model))


class FakeSlave:
    """FMU2Slave stand-in: rigid drivetrain behind value references."""

    def __init__(self, md, instance_name, gen_sign):
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.name = {v: k for k, v in self.vr.items()}
        self.gen_sign = gen_sign
        self.calls = []
        self.u = {"rotor_torque": 0.0, "generator_torque": 0.0, "initial_rotor_speed": 0.0}
        self.omega = self.theta = self.t = 0.0

    def __getattr__(self, fn):  # record the life-cycle calls
        if fn in ("instantiate", "setupExperiment", "enterInitializationMode", "terminate", "freeInstance"):
            return lambda *a, **k: self.calls.append(fn)
        raise AttributeError(fn)

    def exitInitializationMode(self):
        self.calls.append("exitInitializationMode")
        self.omega = self.u["initial_rotor_speed"]

    def setReal(self, vrs, values):
        self.calls.append("setReal")
        for v, x in zip(vrs, values):
            self.u[self.name[v]] = x

    def doStep(self, currentCommunicationPoint, communicationStepSize):
        assert currentCommunicationPoint == pytest.approx(self.t)
        h = communicationStepSize
        acc = (self.u["rotor_torque"] - RATIO * self.u["generator_torque"]) / J
        self.theta += self.omega * h + 0.5 * acc * h * h
        self.omega += acc * h
        self.t += h
        self.calls.append("doStep")

    def getReal(self, vrs):
        tq = self.u["rotor_torque"]
        val = {"rotor_speed": self.omega, "generator_speed": self.gen_sign * RATIO * self.omega,
               "rotor_azimuth": self.theta, "input_shaft_torque": tq,
               "generator_shaft_torque": self.u["generator_torque"]}
        for s, (i, j) in enumerate(MESHES):
            val[f"mesh_n{i}_n{j}.force_rms"] = tq / (0.5 * 3.0 ** s)  # falls stage by stage
        for k in BEARINGS:
            val[f"bearing_n{k}.fx"], val[f"bearing_n{k}.fy"] = 3.0e5 + k, -4.0e5
        return [val[self.name[v]] for v in vrs]


@pytest.fixture
def fake_fmu(tmp_path):
    folder = tmp_path / "fake_fmu"
    folder.mkdir()
    _write_fake_fmu(folder)
    return folder


def test_discovery(fake_fmu):
    plant = FmuPlant(str(fake_fmu))
    assert [c for c, _ in plant.mesh_outputs] == [f"mesh_n{i}_n{j}_force_rms_n" for i, j in MESHES]
    assert plant.main_bearings == [2, 10]
    assert FmuPlant(str(fake_fmu), main_bearings=[13]).main_bearings == [13]
    with pytest.raises(ValueError):
        FmuPlant(str(fake_fmu), main_bearings=[99])


@pytest.mark.parametrize("gen_sign", [1.0, -1.0])
def test_closed_loop_through_fmu_plant(fake_fmu, tmp_path, gen_sign):
    slaves = []

    def factory(md, name):
        slaves.append(FakeSlave(md, name, gen_sign))
        return slaves[-1]

    plant = FmuPlant(str(fake_fmu), slave_factory=factory)
    ts, s = run_closed_loop(plant, ConstantWind(16.0), t_end=10.0, dt=0.01, workdir=str(tmp_path / "run"),
                            settle_from=5.0)
    calls = slaves[0].calls
    assert calls[:3] == ["instantiate", "setupExperiment", "enterInitializationMode"]
    assert calls.index("exitInitializationMode") < calls.index("doStep")
    assert calls.count("doStep") == 1000 and calls[-2:] == ["terminate", "freeInstance"]
    assert slaves[0].u["initial_rotor_speed"] == pytest.approx(122.90967 / RATIO, rel=1e-6)  # rated rotor speed
    assert s["gearbox_ratio"] == pytest.approx(RATIO)  # sign normalised for ROSCO
    assert plant.signed_ratio == pytest.approx(gen_sign * RATIO)
    # starts at the 16 m/s steady point and stays there, as the rigid plant does
    assert s["max_abs_speed_error_rad_s"] < 0.01 and s["mean_power_w"] == pytest.approx(5e6, rel=1e-3)
    for i, j in MESHES:
        assert np.all(np.isfinite(ts[f"mesh_n{i}_n{j}_force_rms_n"]))
    for k in (2, 10):
        assert ts[f"main_bearing_n{k}_radial_n"][0] == pytest.approx(np.hypot(3.0e5 + k, 4.0e5))
    assert "main_bearing_n13_radial_n" not in ts
    assert ts["input_shaft_torque_n_m"][1] == pytest.approx(ts["aero_torque_n_m"][0])  # held over step 0
