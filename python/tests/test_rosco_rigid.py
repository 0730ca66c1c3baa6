"""ROSCO on the rigid NREL-5MW drivetrain, and the wind generator."""

import numpy as np
import pytest
from scipy.integrate import quad

from drivetrain_cosim import ConstantWind, RigidPlant, StepWind, run_closed_loop, write_csv
from drivetrain_cosim.rotor import RotorModel, discon_perf_file, load_discon, prepare_rosco_workdir, \
    steady_operating_point
from drivetrain_cosim.wind import (iec_length_scale, iec_sigma1, kaimal_cdf, kaimal_psd, kaimal_series,
                                   parse_wind)

RATED_GEN_SPEED = 122.90967  # rad/s, DISCON.IN PC_RefSpd
RATED_POWER = 5.0e6  # W


@pytest.fixture(scope="module")
def const16(tmp_path_factory):
    """16 m/s constant wind, started from the 10 m/s operating point so that
    ROSCO really has to settle (rotor 13 % slow, pitch 0, region-2 torque)."""
    wd = tmp_path_factory.mktemp("const16")
    return run_closed_loop(RigidPlant(), ConstantWind(16.0), t_end=40.0, dt=0.01, workdir=str(wd),
                           settle_from=25.0, initial_wind=10.0), wd


@pytest.fixture(scope="module")
def step10to15(tmp_path_factory):
    wd = tmp_path_factory.mktemp("step")
    return run_closed_loop(RigidPlant(), StepWind(10.0, 15.0, 10.0), t_end=60.0, dt=0.01, workdir=str(wd),
                           settle_from=40.0), wd


def test_16_m_s_settles_at_rated(const16):
    (ts, s), wd = const16
    assert ts["generator_speed_rad_s"][0] == pytest.approx(7.5 * 10.0 / 63.0 * 97.0)  # started at 10 m/s TSR_opt
    assert s["max_abs_speed_error_rad_s"] < 0.01  # float32 avrSWAP resolves ~1e-5 rad/s
    assert s["mean_power_w"] == pytest.approx(RATED_POWER, abs=5e3)  # "5.000 MW"
    assert s["max_abs_power_error_pct"] < 0.1
    assert s["mean_pitch_deg"] == pytest.approx(12.0, abs=0.3)
    assert s["max_pitch_deg"] - s["min_pitch_deg"] < 0.05
    # ROSCO's settled pitch is the pitch that balances rated torque in the Cq table
    discon = load_discon(str(wd / "DISCON.IN"))
    op = steady_operating_point(RotorModel(discon_perf_file(str(wd / "DISCON.IN"))), discon, 16.0)
    assert op.region == "3"
    assert s["mean_pitch_deg"] == pytest.approx(np.rad2deg(op.pitch_rad), abs=0.05)
    # loose bound for busy machines; measured ~300x on an idle core
    assert s["speedup"] > 20
    assert (wd / "rosco.RO.dbg").stat().st_size > 0  # ROSCO wrote its debug file into the workdir


def test_step_10_to_15_m_s(step10to15, tmp_path):
    (ts, s), wd = step10to15
    t, g = ts["time_s"], ts["generator_speed_rad_s"]
    # region 2 before the step: the bumpless start keeps the 10 m/s operating point
    assert np.all(np.abs(g[t < 10.0] / (7.5 * 10.0 / 63.0 * 97.0) - 1.0) < 0.005)
    assert np.all(ts["pitch_deg"][t < 10.0] < 0.5)
    # region 3 after settling
    assert s["max_abs_speed_error_pct"] < 3.0
    assert s["max_abs_power_error_pct"] < 5.0
    assert s["min_pitch_deg"] > 0.0
    p = ts["electrical_power_w"]
    assert np.allclose(p, 0.944 * ts["generator_torque_n_m"] * g)  # VS_GenEff = 94.4 %
    write_csv(ts, str(tmp_path / "run.csv"))
    header = (tmp_path / "run.csv").read_text().splitlines()[0].split(",")
    assert header[:9] == ["time_s", "wind_m_s", "rotor_speed_rad_s", "generator_speed_rad_s",
                          "generator_torque_n_m", "pitch_deg", "aero_torque_n_m", "electrical_power_w",
                          "rotor_azimuth_rad"]


def test_rigid_plant_exact_step():
    p = RigidPlant(inertia=2.0, gearbox_ratio=10.0)
    p.initialize(rotor_speed=1.0, rotor_torque=0.0, generator_torque=0.0)
    p.set_torques(30.0, 1.0)  # net 20 N.m on J = 2 kg m^2: 10 rad/s^2
    p.step(0.5)
    assert p.rotor_speed() == pytest.approx(6.0)
    assert p.generator_speed() == pytest.approx(60.0)
    assert p.azimuth() == pytest.approx(1.0 * 0.5 + 0.5 * 10.0 * 0.25)


def test_operating_point_10_m_s(tmp_path):
    path = prepare_rosco_workdir(str(tmp_path))
    op = steady_operating_point(RotorModel(discon_perf_file(path)), load_discon(path), 10.0)
    assert op.region == "2"
    assert op.rotor_speed_rad_s == pytest.approx(7.5 * 10.0 / 63.0)
    assert op.generator_torque_n_m == pytest.approx(op.aero_torque_n_m / 97.0)


# -- wind -----------------------------------------------------------------------

def test_kaimal_reproducible_bit_for_bit():
    t1, u1 = kaimal_series(12.0, seed=7, duration=600.0, dt=0.01)
    t2, u2 = kaimal_series(12.0, seed=7, duration=600.0, dt=0.01)
    assert u1.tobytes() == u2.tobytes() and t1.tobytes() == t2.tobytes()
    _, u3 = kaimal_series(12.0, seed=8, duration=600.0, dt=0.01)
    assert not np.array_equal(u1, u3)
    # the CLI spec builds the same record
    w = parse_wind("kaimal:12:7", t_end=60.0, dt=0.01)
    assert np.array_equal(w.u, u1)


@pytest.mark.parametrize("mean,seed", [(8.0, 1), (15.0, 2), (22.0, 3)])
def test_kaimal_mean_and_std(mean, seed):
    """Amplitudes are deterministic (exact cell integrals of the Kaimal PSD,
    first cell from 0 Hz, last to infinity) and only the phases are random,
    so by Parseval the whole record's mean and variance equal the targets
    for every seed: the only tolerance needed is floating-point rounding of
    the FFT, ~1e-13 relative for 60 000 samples; 1e-9 leaves a wide margin."""
    t, u = kaimal_series(mean, seed, duration=600.0, dt=0.01)
    sigma = iec_sigma1(mean, 0.14)
    assert sigma == pytest.approx(0.14 * (0.75 * mean + 5.6))  # IEC NTM, class B
    assert u.size == 60000 and t[1] - t[0] == pytest.approx(0.01)
    assert np.mean(u) == pytest.approx(mean, rel=1e-9)
    assert np.std(u) == pytest.approx(sigma, rel=1e-9)
    # not a degenerate record: turbulence spread over many frequencies
    assert np.max(u) - np.min(u) > 4.0 * sigma


def test_kaimal_spectrum_normalisation_and_shape():
    mean, sigma, length = 11.4, 2.0, iec_length_scale(90.0)
    assert length == pytest.approx(8.1 * 42.0)  # Lambda_1 = 42 m above 60 m hub height
    total, _ = quad(kaimal_psd, 0.0, np.inf, args=(mean, sigma, length), limit=200)
    assert total == pytest.approx(sigma**2, rel=1e-6)  # PSD integrates to sigma^2
    # the record's periodogram carries the Kaimal band energies
    t, u = kaimal_series(mean, 3, duration=600.0, dt=0.01, sigma=sigma)
    spec = np.fft.rfft(u - mean)
    f = np.fft.rfftfreq(u.size, 0.01)
    energy = 2.0 * np.abs(spec) ** 2 / u.size**2
    for lo, hi in [(0.05, 0.1), (0.1, 1.0), (1.0, 10.0)]:
        band = (f >= lo - 1e-12) & (f < hi - 1e-12)
        edges = np.array([lo, hi]) - 0.5 / 600.0  # cells are centred on the bins
        expected = np.diff(kaimal_cdf(edges, mean, sigma, length))[0]
        assert energy[band].sum() == pytest.approx(expected, rel=1e-9)


def test_step_wind():
    w = StepWind(10.0, 15.0, 10.0)
    assert w(9.99) == 10.0 and w(1000 * 0.01) == 15.0 and w(30.0) == 15.0
