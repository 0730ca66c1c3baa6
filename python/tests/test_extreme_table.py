"""The extreme-load table of `post` (issue 21) from a synthetic results
folder: minima, maxima and their times of every mesh (external and planet)
and bearing (incl. planet bearings) force, the contact counts where the
FMU reports contact states, and event cases kept out of the lifetime DELs."""

import json

import numpy as np
import pandas as pd
import pytest

from drivetrain_cosim.cli import main
from drivetrain_cosim.loadcase import LoadCase
from drivetrain_cosim.sweep import META_KEY, write_case

DT = 0.01
T = np.round(np.arange(0, 1001) * DT, 10)  # 0 .. 10 s


def _series(with_contact: bool, event_shift: float = 0.0) -> dict:
    n = len(T)
    cols = {"time_s": T, "wind_m_s": np.full(n, 12.0), "electrical_power_w": np.full(n, 5e6),
            "rotor_speed_rad_s": np.full(n, 1.2671), "pitch_deg": np.full(n, 2.0),
            # max 150 kN at t = 1 s (+4k), min 50 kN at t = 3 s: analytic
            "mesh_n17_n22_force_n": 1.0e5 + 5.0e4 * np.sin(2 * np.pi * T / 4.0) + event_shift,
            "main_bearing_n3_radial_n": 2.0e5 + 1.0e3 * T,  # min at the window start, max at the end
            "bearing_n9_radial_n": np.full(n, 7.0e4),
            "planet_n1_bearing_n": 1.5e6 - 1.0e5 * np.exp(-((T - 6.0) / 0.2) ** 2),  # min 1.4 MN at 6 s
            }
    sun = np.full(n, 8.0e5)
    sun[400] = -2.5e5  # one tensile sample at 4 s (a linear mesh pulling)
    sun[450] = 1.1e6
    cols["planet_n1_sun_mesh_force_n"] = sun
    cols["planet_n1_ring_mesh_force_n"] = np.full(n, 7.9e5)
    if with_contact:
        contact = np.ones(n)
        contact[100:105] = 0   # separated at 5 communication points: one episode
        contact[500:503] = -1  # on the back flank at 3 points: one episode
        sep = np.zeros(n)
        sep[100:106] = [0.2, 1, 1, 1, 1, 0.6]  # the separation ends inside step 105
        sep[300] = 0.3                         # a separation inside one step only: a second episode
        sep[499], sep[503] = 0.5, 0.5          # passing through separation to and from the back flank
        back = np.zeros(n)
        back[499:504] = [0.5, 1, 1, 1, 0.5]
        back[800] = 0.1                        # a back-flank touch inside one step: a second episode
        impacts = np.zeros(n)
        impacts[[105, 300, 499, 503, 800]] = 1
        cols["planet_n1_sun_mesh_contact"] = contact
        cols["planet_n1_sun_mesh_separated_fraction"] = sep
        cols["planet_n1_sun_mesh_back_flank_fraction"] = back
        cols["planet_n1_sun_mesh_impacts"] = impacts
        fmin = sun.copy()
        fmin[650] = -3.0e5  # inside step 650 only: the internal minimum
        cols["planet_n1_sun_mesh_force_min_n"] = fmin
        fmax = sun.copy()
        fmax[0] = 9e9  # row 0 has no step: must be ignored
        fmax[700] = 1.3e6
        cols["planet_n1_sun_mesh_force_max_n"] = fmax
    return cols


@pytest.fixture(scope="module")
def post(tmp_path_factory):
    out = tmp_path_factory.mktemp("synthetic")
    (out / "cases").mkdir()
    normal = LoadCase(12.0, 1, duration=10.0, transient=0.5, fmu="x.fmu")
    estop = LoadCase(12.0, 1, duration=10.0, transient=0.5, fmu="x.fmu", event="estop", event_time=5.0)
    grid = LoadCase(25.0, 2, duration=10.0, transient=0.5, fmu="x.fmu", event="grid_loss", event_time=5.0,
                    brake_delay=1.0)
    write_case(str(out / "cases" / f"{normal.case_id}.parquet"), normal, _series(False), {"wall_s": 1.0})
    write_case(str(out / "cases" / f"{estop.case_id}.parquet"), estop, _series(True, 1.0e4), {"wall_s": 1.0})
    write_case(str(out / "cases" / f"{grid.case_id}.parquet"), grid, _series(True), {"wall_s": 1.0})
    # a case file from before the event fields: no event keys in its metadata
    import pyarrow as pa
    import pyarrow.parquet as pq

    old = LoadCase(8.0, 3, duration=10.0, transient=0.5, fmu="x.fmu")
    meta = {"case": {k: v for k, v in old.as_dict().items() if k not in ("event", "event_time", "brake_delay")},
            "case_id": old.case_id, "summary": {"wall_s": 1.0}}
    table = pa.table({k: np.asarray(v, dtype=float) for k, v in _series(False).items()})
    pq.write_table(table.replace_schema_metadata({META_KEY: json.dumps(meta).encode()}),
                   str(out / "cases" / f"{old.case_id}.parquet"))
    assert main(["post", "--out", str(out)]) == 0
    return out, {"normal": normal, "estop": estop, "grid": grid, "old": old}


def test_extremes_and_their_times(post):
    out, cases = post
    ex = pd.read_csv(out / "extremes.csv")
    assert set(ex["case_id"]) == {c.case_id for c in cases.values()}
    for c in cases.values():
        rows = ex[ex["case_id"] == c.case_id].set_index("component")
        assert sorted(rows.index) == sorted(["mesh_n17_n22_force_n", "planet_n1_sun_mesh_force_n",
                                             "planet_n1_ring_mesh_force_n", "main_bearing_n3_radial_n",
                                             "bearing_n9_radial_n", "planet_n1_bearing_n"])
        shift = 1.0e4 if c is cases["estop"] else 0.0
        m = rows.loc["mesh_n17_n22_force_n"]
        assert (m["kind"], m["max_n"], m["t_max_s"]) == ("mesh", pytest.approx(1.5e5 + shift, rel=1e-12), pytest.approx(1.0))
        assert (m["min_n"], m["t_min_s"]) == (pytest.approx(0.5e5 + shift, rel=1e-12), pytest.approx(3.0))
        b = rows.loc["main_bearing_n3_radial_n"]
        assert (b["kind"], b["min_n"], b["t_min_s"], b["max_n"], b["t_max_s"]) == (
            "bearing", pytest.approx(2.005e5), pytest.approx(0.5), pytest.approx(2.1e5), pytest.approx(10.0))
        p = rows.loc["planet_n1_bearing_n"]
        assert (p["min_n"], p["t_min_s"]) == (pytest.approx(1.4e6, rel=1e-12), pytest.approx(6.0))
        s = rows.loc["planet_n1_sun_mesh_force_n"]
        assert (s["min_n"], s["t_min_s"], s["max_n"], s["t_max_s"], s["tension_samples"]) == (
            -2.5e5, pytest.approx(4.0), 1.1e6, pytest.approx(4.5), 1)
        assert rows.loc["mesh_n17_n22_force_n", "tension_samples"] == 0
        assert pd.isna(rows.loc["main_bearing_n3_radial_n", "tension_samples"])
    md = (out / "extremes.md").read_text()
    assert md.count("## ") == 1 + len(cases)
    assert "| planet_n1_sun_mesh_force_n | -250.0 |" in md


def test_contact_counts_where_the_fmu_reports_them(post):
    out, cases = post
    ex = pd.read_csv(out / "extremes.csv").set_index(["case_id", "component"])
    for name in ("estop", "grid"):
        r = ex.loc[(cases[name].case_id, "planet_n1_sun_mesh_force_n")]
        # separations: the run 100-105 (and 499 on the way to the back flank, 503 on the way back) + 300
        assert r["separations"] == 4
        assert r["back_flank_contacts"] == 2  # rows 499-503 and 800
        assert r["impacts"] == 5
        assert r["separated_s"] == pytest.approx((0.2 + 4 + 0.6 + 0.3 + 0.5 + 0.5) * DT, rel=1e-12)
        assert r["back_flank_s"] == pytest.approx((0.5 + 3 + 0.5 + 0.1) * DT, rel=1e-12)
        assert (r["internal_min_n"], r["t_internal_min_s"]) == (-3.0e5, pytest.approx(6.5))
        assert (r["internal_max_n"], r["t_internal_max_s"]) == (1.3e6, pytest.approx(7.0))  # row 0 left out
    r = ex.loc[(cases["normal"].case_id, "planet_n1_sun_mesh_force_n")]
    assert pd.isna(r["separations"]) and pd.isna(r["internal_min_n"])  # no contact outputs: skipped
    md = (out / "extremes.md").read_text()
    estop_section = md.split(f"## {cases['estop'].case_id}")[1].split("\n## ")[0]
    assert "estop at 5 s, brake delay none" in estop_section
    row = "| planet_n1_sun_mesh_force_n | -250.0 | 4.00 | 1100.0 | 4.50 | -300.0 | 1300.0 | 1 | 4 | 2 | 5 |"
    assert row in estop_section


def test_event_cases_stay_out_of_the_lifetime_dels(post):
    out, cases = post
    rows = pd.read_csv(out / "cases.csv")
    assert sorted(rows["event"]) == ["estop", "grid_loss", "none", "none"]
    assert "del_planet_n1_sun_mesh_force_n" in rows.columns and "del_planet_n1_bearing_n" in rows.columns
    life = pd.read_csv(out / "del_lifetime.csv")
    assert "planet_n1_sun_mesh_force_n" in set(life["component"]) and "planet_n1_bearing_n" in set(life["component"])
    md = (out / "del.md").read_text()
    # the bins of the normal-production cases only (8 and 12 m/s), not the grid loss's 25 m/s
    assert "| 8 m/s [kN] | 12 m/s [kN] |" in md and "25 m/s" not in md
    slopes = life.set_index("component")["slope_m"]
    assert slopes["planet_n1_sun_mesh_force_n"] == 8.7 and slopes["planet_n1_bearing_n"] == pytest.approx(10 / 3)
