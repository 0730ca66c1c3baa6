"""A sweep's results -> DEL tables, the extreme-load table and figures.

Per case, over its analysed window (t >= the case's ``transient``): the DEL
amplitude (:mod:`.fatigue`) of every mesh force at the gear-contact slope
and of every bearing's radial force at the rolling-bearing slope, N_ref =
1 Hz x window; mean power, rotor speed and pitch. Then per component the
lifetime DEL, Weibull-weighted (IEC class mean wind speed). Mesh forces are
the FMU's force at each communication point (100 Hz with dt = 0.01 s): the
rainflow count sees the load history the controller and wind make, not the
tooth-pass vibration inside a step, which is aliased, not resolved.

Cases with a transient event (grid loss, emergency stop) are ultimate-load
cases: they get their per-case DELs in cases.csv but stay out of the
Weibull-weighted lifetime DELs (which are for normal production only), and
every case gets its extremes (:func:`extreme_rows`).
"""

from __future__ import annotations

import glob
import os

import numpy as np

from . import fatigue
from .loadcase import bearing_columns, is_mesh_force_column, mesh_columns
from .sweep import read_case

#: Reference cycles per second of window for the DELs.
F_REF_HZ = 1.0


def case_rows(out_dir: str, m_gear: float = fatigue.M_GEAR_CONTACT, m_bearing: float = fatigue.M_ROLLER_BEARING):
    """One dict per case file: its fields, mean power / speeds / pitch and
    a ``del_<column>`` per mesh and bearing [N]."""
    rows = []
    for path in sorted(glob.glob(os.path.join(out_dir, "cases", "*.parquet"))):
        df, meta = read_case(path)
        case = meta["case"]
        w = df["time_s"].to_numpy() >= case["transient"] - 1e-9
        window = float(df["time_s"].to_numpy()[w][-1] - df["time_s"].to_numpy()[w][0])
        n_ref = F_REF_HZ * window
        row = {"case_id": meta["case_id"], "wind_speed_m_s": case["wind_speed"], "seed": case["seed"],
               **_event_fields(case),
               "duration_s": case["duration"], "window_s": window, "i_ref": case["i_ref"],
               "mean_wind_m_s": float(df["wind_m_s"][w].mean()),
               "mean_power_w": float(df["electrical_power_w"][w].mean()),
               "mean_rotor_speed_rad_s": float(df["rotor_speed_rad_s"][w].mean()),
               "mean_pitch_deg": float(df["pitch_deg"][w].mean()),
               "wall_s": meta["summary"].get("wall_s", float("nan"))}
        for col in mesh_columns(df.columns):
            row[f"del_{col}"] = fatigue.damage_equivalent_load(df[col][w].to_numpy(), m_gear, n_ref)
        for col in bearing_columns(df.columns):
            row[f"del_{col}"] = fatigue.damage_equivalent_load(df[col][w].to_numpy(), m_bearing, n_ref)
        rows.append(row)
    if not rows:
        raise ValueError(f"{out_dir}: no case files in {os.path.join(out_dir, 'cases')}")
    # A folder reused with other options holds two cases of one (bin, seed,
    # event): counting both would weigh that seed twice.
    seen = {}
    for r in rows:
        key = (r["wind_speed_m_s"], r["seed"], r["event"], r["event_time_s"], r["brake_delay_s"])
        if key in seen:
            what = f"wind {key[0]} m/s, seed {key[1]}" + ("" if key[2] == "none" else f", {key[2]} at {key[3]} s")
            raise ValueError(f"{out_dir}: cases {seen[key]} and {r['case_id']} are both {what}; "
                             f"post-process one sweep per folder")
        seen[key] = r["case_id"]
    return rows


def _event_fields(case: dict) -> dict:
    # case files written before the event fields existed have none
    return {"event": case.get("event", "none"), "event_time_s": case.get("event_time"),
            "brake_delay_s": case.get("brake_delay")}


def production_rows(rows) -> list:
    """The normal-production cases (no event): the lifetime DELs' cases."""
    return [r for r in rows if r["event"] == "none"]


def lifetime_table(rows, iec_class: str = "II", k: float = 2.0, m_gear: float = fatigue.M_GEAR_CONTACT,
                   m_bearing: float = fatigue.M_ROLLER_BEARING):
    """Per component: slope, lifetime-weighted DEL [N], and the DEL of each
    wind bin (seed-averaged in damage); the Weibull probabilities."""
    v_ave = fatigue.IEC_V_AVE[iec_class]
    speeds = np.array([r["wind_speed_m_s"] for r in rows])
    bins = np.unique(speeds)
    p = fatigue.weibull_bin_probabilities(bins, v_ave, k)
    out = []
    for key in [c for c in rows[0] if c.startswith("del_")]:
        m = m_gear if is_mesh_force_column(key[4:]) else m_bearing
        dels = np.array([r[key] for r in rows])
        life, covered = fatigue.lifetime_del(speeds, dels, m, v_ave, k)
        per_bin = {float(b): float(np.mean(dels[speeds == b] ** m) ** (1.0 / m)) for b in bins}
        out.append({"component": key[4:], "slope_m": m, "lifetime_del_n": life, "per_bin_del_n": per_bin})
    return out, {"iec_class": iec_class, "v_ave_m_s": v_ave, "weibull_k": k,
                 "bins_m_s": [float(b) for b in bins], "probability": [float(x) for x in p],
                 "covered": float(np.sum(p))}


def write_tables(rows, table, weights, out_dir: str) -> list[str]:
    """cases.csv (one row per case), and with normal-production cases
    (``table`` not None) del_lifetime.csv and del.md."""
    import pandas as pd

    paths = []
    p = os.path.join(out_dir, "cases.csv")
    pd.DataFrame(rows).sort_values(["event", "wind_speed_m_s", "seed"]).to_csv(p, index=False)
    paths.append(p)
    if table is None:
        return paths
    p = os.path.join(out_dir, "del_lifetime.csv")
    pd.DataFrame([{k: v for k, v in t.items() if k != "per_bin_del_n"} for t in table]).to_csv(p, index=False)
    paths.append(p)
    bins = weights["bins_m_s"]
    lines = [f"# Damage-equivalent loads (amplitudes, N_ref = {F_REF_HZ:g} Hz x window)", "",
             f"Weibull k = {weights['weibull_k']:g}, mean {weights['v_ave_m_s']:g} m/s (IEC class "
             f"{weights['iec_class']}); the simulated bins cover {100 * weights['covered']:.1f} % of the time, "
             f"the rest does no damage (the lifetime DEL is referenced to 1 Hz over the whole time).", "",
             "| component | m | lifetime DEL [kN] | " + " | ".join(f"{b:g} m/s [kN]" for b in bins) + " |",
             "|---|---|---|" + "---|" * len(bins)]
    for t in table:
        lines.append(f"| {t['component']} | {t['slope_m']:.3g} | {t['lifetime_del_n'] / 1e3:.3f} | "
                     + " | ".join(f"{t['per_bin_del_n'][b] / 1e3:.3f}" for b in bins) + " |")
    lines += ["", "| wind bin [m/s] | " + " | ".join(f"{b:g}" for b in bins) + " |",
              "|---|" + "---|" * len(bins),
              "| Weibull probability | " + " | ".join(f"{x:.4f}" for x in weights["probability"]) + " |"]
    p = os.path.join(out_dir, "del.md")
    with open(p, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    paths.append(p)
    return paths


def component_label(col: str) -> str:
    """"mesh_n11_n15_force_n" -> "mesh n11-n15"; "main_bearing_n3_radial_n" -> "main bearing n3";
    "planet_n1_sun_mesh_force_n" -> "planet sun mesh n1"; "planet_n2_bearing_n" -> "planet bearing n2"."""
    stem = col
    for suffix in ("_force_n", "_radial_n", "_n"):
        if stem.endswith(suffix):
            stem = stem.removesuffix(suffix)
            break
    parts = stem.split("_")
    nodes = [p for p in parts if p.startswith("n") and p[1:].isdigit()]
    words = [p for p in parts if p not in nodes]
    return " ".join(words) + " " + "-".join(nodes)


def plot_dels(rows, table, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    meshes = [t for t in table if is_mesh_force_column(t["component"])]
    bearings = [t for t in table if not is_mesh_force_column(t["component"])]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
    speeds = np.array([r["wind_speed_m_s"] for r in rows])
    slope = lambda g: f"{g[0]['slope_m']:.3g}" if g else "-"  # noqa: E731
    for ax, group, title in ((axes[0], meshes, f"Gear meshes (m = {slope(meshes)})"),
                             (axes[1], bearings, f"Bearings, radial (m = {slope(bearings)})")):
        for i, t in enumerate(group):
            col = plt.get_cmap("tab20").colors[i % 20]
            key = "del_" + t["component"]
            ax.plot(speeds, [r[key] / 1e3 for r in rows], "o", color=col, alpha=0.45, ms=4)
            b = sorted(t["per_bin_del_n"])
            ax.plot(b, [t["per_bin_del_n"][x] / 1e3 for x in b], "-", color=col,
                    label=f"{component_label(t['component'])} (lifetime {t['lifetime_del_n'] / 1e3:.2f} kN)")
        ax.set_xlabel("Mean wind speed at hub [m/s]")
        ax.set_ylabel("DEL amplitude, 1 Hz equivalent [kN]")
        ax.set_title(title + ": points per seed, lines per bin")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_power_curve(rows, path: str) -> None:
    """The sweep's mean power and rotor speed per case against ROSCO's
    steady-state operating points of the NREL-5MW tuning."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # Each case at its analysed window's mean wind: a short record's mean is
    # not its bin's (it is the start of a 10-minute realisation).
    v = np.array([r["mean_wind_m_s"] for r in rows])
    grid, steady, eff = steady_curve(np.linspace(3.0, 25.0, 89))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    a1.plot(grid, [eff * op.generator_torque_n_m * op.generator_speed_rad_s / 1e6 for op in steady], "k-",
            label="ROSCO steady state")
    a1.plot(v, [r["mean_power_w"] / 1e6 for r in rows], "o", label="sweep, per case (window mean wind)")
    a1.set_xlabel("Mean wind speed at hub [m/s]")
    a1.set_ylabel("Electrical power [MW]")
    a2.plot(grid, [op.rotor_speed_rad_s * 30 / np.pi for op in steady], "k-", label="ROSCO steady state")
    a2.plot(v, [r["mean_rotor_speed_rad_s"] * 30 / np.pi for r in rows], "o", label="sweep, per case (window mean wind)")
    a2.set_xlabel("Mean wind speed at hub [m/s]")
    a2.set_ylabel("Rotor speed [rpm]")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
        a.legend()
    fig.suptitle("Power and rotor speed the sweep traces out, against ROSCO's steady operating points")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def steady_curve(speeds):
    """(speeds, OperatingPoint per speed, generator efficiency) of ROSCO's
    NREL-5MW tuning (DISCON.IN)."""
    from .rotor import RotorModel, discon_perf_file, load_discon, rosco_nrel5mw_dir, steady_operating_point

    discon_path = os.path.join(rosco_nrel5mw_dir(), "DISCON.IN")
    discon = load_discon(discon_path)
    rotor = RotorModel(discon_perf_file(discon_path), radius=discon["WE_BladeRadius"], rho=discon["WE_RhoAir"])
    return speeds, [steady_operating_point(rotor, discon, float(x)) for x in speeds], discon["VS_GenEff"] / 100.0


def steady_power_w(speed: float) -> float:
    """Electrical power of ROSCO's steady operating point at ``speed`` [m/s]."""
    _, (op,), eff = steady_curve([speed])
    return eff * op.generator_torque_n_m * op.generator_speed_rad_s


def plot_case(out_dir: str, case_id: str, path: str) -> None:
    """Time series of one case: wind, rotor speed, pitch, power, mesh forces, bearing forces."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    df, meta = read_case(os.path.join(out_dir, "cases", f"{case_id}.parquet"))
    t = df["time_s"]
    panels = [("wind_m_s", "Wind [m/s]", 1.0), ("rotor_speed_rad_s", "Rotor speed [rpm]", 30 / np.pi),
              ("pitch_deg", "Pitch [deg]", 1.0), ("electrical_power_w", "Power [MW]", 1e-6)]
    fig, axes = plt.subplots(6, 1, figsize=(11, 13), sharex=True, constrained_layout=True)
    # More curves than tab10 has colours on the bearing panel.
    for ax in axes:
        ax.set_prop_cycle(color=plt.get_cmap("tab20").colors)
    for ax, (col, label, f) in zip(axes, panels):
        ax.plot(t, df[col] * f, lw=0.8)
        ax.set_ylabel(label)
    for col in mesh_columns(df.columns):
        axes[4].plot(t, df[col] / 1e3, lw=0.6, label=col)
    axes[4].set_ylabel("Mesh force [kN]")
    axes[4].legend(fontsize=7, ncol=3)
    for col in bearing_columns(df.columns):
        axes[5].plot(t, df[col] / 1e3, lw=0.6, label=col)
    axes[5].set_ylabel("Bearing radial force [kN]")
    axes[5].legend(fontsize=7, ncol=4)
    axes[-1].set_xlabel("Time [s]")
    tr = meta["case"]["transient"]
    c = meta["case"]
    event = c.get("event", "none")
    for ax in axes:
        ax.axvspan(0, tr, color="0.9", zorder=-1)
        if event != "none":
            ax.axvline(c["event_time"], color="tab:red", ls="--", lw=0.8)
        ax.grid(True, alpha=0.3)
    what = "" if event == "none" else f", {event} at {c['event_time']:g} s (red)"
    fig.suptitle(f"Case {case_id}: {c['wind_speed']:g} m/s, I_ref {c['i_ref']:g}, seed {c['seed']}{what} "
                 f"(grey: start-up, not analysed)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _runs(flag: np.ndarray) -> int:
    """Number of runs of consecutive True values."""
    f = np.asarray(flag, dtype=bool)
    return int(np.count_nonzero(f[1:] & ~f[:-1]) + (1 if len(f) and f[0] else 0))


def case_extremes(df, meta) -> list[dict]:
    """The extreme-load rows of one case (see :func:`extreme_rows`)."""
    case = meta["case"]
    t_all = df["time_s"].to_numpy()
    w = t_all >= case["transient"] - 1e-9
    t = t_all[w]
    # rows k >= 1 carry statistics of the step (t_{k-1}, t_k]; row 0 has none
    stepped = w & (np.arange(len(t_all)) >= 1)
    dt_step = np.diff(t_all, prepend=np.nan)[stepped]
    base = {"case_id": meta["case_id"], "wind_speed_m_s": case["wind_speed"], "seed": case["seed"],
            **_event_fields(case)}
    out = []
    for kind, cols in (("mesh", mesh_columns(df.columns)), ("bearing", bearing_columns(df.columns))):
        for col in cols:
            x = df[col].to_numpy()[w]
            i, j = int(np.nanargmin(x)), int(np.nanargmax(x))
            row = {**base, "component": col, "kind": kind, "min_n": float(x[i]), "t_min_s": float(t[i]),
                   "max_n": float(x[j]), "t_max_s": float(t[j])}
            if kind == "mesh":
                m = col.removesuffix("_force_n")
                # a linear mesh pulling: a tensile force no tooth pair carries
                row["tension_samples"] = int(np.count_nonzero(x < 0.0))
                ts = t_all[stepped]
                for stat, fn, suffix in (("internal_min", np.nanargmin, "_force_min_n"),
                                         ("internal_max", np.nanargmax, "_force_max_n")):
                    if m + suffix in df.columns and stepped.any():
                        y = df[m + suffix].to_numpy()[stepped]
                        k = int(fn(y))
                        row[f"{stat}_n"], row[f"t_{stat}_s"] = float(y[k]), float(ts[k])
                have = {q: m + q in df.columns for q in ("_contact", "_separated_fraction", "_back_flank_fraction",
                                                         "_impacts")}
                if any(have.values()) and stepped.any():
                    contact = df[m + "_contact"].to_numpy()[stepped] if have["_contact"] else None
                    sep = df[m + "_separated_fraction"].to_numpy()[stepped] if have["_separated_fraction"] else None
                    back = df[m + "_back_flank_fraction"].to_numpy()[stepped] if have["_back_flank_fraction"] else None
                    zeros = np.zeros(int(stepped.sum()), dtype=bool)
                    sep_flag = (contact == 0 if contact is not None else zeros) | (sep > 0 if sep is not None else zeros)
                    back_flag = (contact == -1 if contact is not None else zeros) | (back > 0 if back is not None else zeros)
                    row["separations"] = _runs(sep_flag)
                    row["back_flank_contacts"] = _runs(back_flag)
                    if have["_impacts"]:
                        row["impacts"] = int(np.nansum(df[m + "_impacts"].to_numpy()[stepped]))
                    if sep is not None:
                        row["separated_s"] = float(np.nansum(sep * dt_step))
                    if back is not None:
                        row["back_flank_s"] = float(np.nansum(back * dt_step))
            out.append(row)
    return out


def extreme_rows(out_dir: str) -> list[dict]:
    """Per case and per mesh-force and bearing-force column, over the
    analysed window (t >= the case's ``transient``): the minimum and maximum
    at the communication points and the time of each [N, s]. Per mesh also
    ``tension_samples`` (communication points with a tensile force: a
    linear mesh pulling) and, where the FMU gives them (SPEC §13.3), the
    extremes over the internal steps (``internal_min_n``/``internal_max_n``
    from ``<m>.force_min``/``force_max``, timed at the end of their
    communication step) and the contact counts: ``separations`` and
    ``back_flank_contacts``, the episodes (runs of consecutive communication
    steps) with the mesh separated, or on the back flank, at the
    communication point or during any internal step; ``impacts``, the
    FMU's re-contacts (a flank reached from separation or from the other
    flank) summed over the steps; and the
    times separated and on the back flank, ``separated_s``/``back_flank_s``
    (fractions times step lengths). Bearings: every bearing's radial force
    and every planet bearing's force magnitude."""
    rows = []
    for path in sorted(glob.glob(os.path.join(out_dir, "cases", "*.parquet"))):
        df, meta = read_case(path)
        rows += case_extremes(df, meta)
    if not rows:
        raise ValueError(f"{out_dir}: no case files in {os.path.join(out_dir, 'cases')}")
    return rows


def write_extremes(rows, out_dir: str) -> list[str]:
    """extremes.csv (every row of :func:`extreme_rows`) and extremes.md:
    per component the extremes over all cases, then one table per case."""
    import pandas as pd

    df = pd.DataFrame(rows)
    p_csv = os.path.join(out_dir, "extremes.csv")
    df.to_csv(p_csv, index=False)
    has = lambda c: c in df.columns and df[c].notna().any()  # noqa: E731
    lines = ["# Extreme loads", "",
             "Minimum and maximum of each mesh force and bearing force over each case's analysed window "
             "(t >= transient), at the communication points, with the time of each; forces in kN.",
             "Contact counts (where the FMU reports contact states): separations and back-flank contacts are "
             "episodes of consecutive communication steps in that state (at the communication point or in any "
             "internal step); impacts are the FMU's re-contacts (a flank reached from separation or from the other "
             "flank) summed over the steps; tensile samples are communication points with a negative mesh force.",
             "",
             "## Over all cases", "",
             "| component | min [kN] | case | t [s] | max [kN] | case | t [s] |", "|---|---|---|---|---|---|---|"]
    for comp, g in df.groupby("component", sort=False):
        lo, hi = g.loc[g["min_n"].idxmin()], g.loc[g["max_n"].idxmax()]
        lines.append(f"| {comp} | {lo['min_n'] / 1e3:.1f} | {lo['case_id']} | {lo['t_min_s']:.2f} | "
                     f"{hi['max_n'] / 1e3:.1f} | {hi['case_id']} | {hi['t_max_s']:.2f} |")
    extra = [(c, h, f) for c, h, f in (("internal_min_n", "internal min [kN]", "{:.1f}"),
                                       ("internal_max_n", "internal max [kN]", "{:.1f}"),
                                       ("tension_samples", "tensile samples", "{:.0f}"),
                                       ("separations", "separations", "{:.0f}"),
                                       ("back_flank_contacts", "back-flank contacts", "{:.0f}"),
                                       ("impacts", "impacts", "{:.0f}"),
                                       ("separated_s", "separated [s]", "{:.3f}"),
                                       ("back_flank_s", "back flank [s]", "{:.3f}")) if has(c)]
    for case_id, g in df.groupby("case_id", sort=True):
        r0 = g.iloc[0]
        what = "normal production" if r0["event"] == "none" else (
            f"{r0['event']} at {r0['event_time_s']:g} s, brake delay "
            + ("none" if pd.isna(r0["brake_delay_s"]) else f"{r0['brake_delay_s']:g} s"))
        lines += ["", f"## {case_id}: {r0['wind_speed_m_s']:g} m/s, seed {r0['seed']}, {what}", "",
                  "| component | min [kN] | t min [s] | max [kN] | t max [s] | " + " | ".join(h for _, h, _ in extra) + " |",
                  "|---|---|---|---|---|" + "---|" * len(extra)]
        for _, r in g.iterrows():
            cells = []
            for c, _, f in extra:
                v = r.get(c)
                cells.append("" if v is None or pd.isna(v) else f.format(v / 1e3 if c.endswith("_n") else v))
            lines.append(f"| {r['component']} | {r['min_n'] / 1e3:.1f} | {r['t_min_s']:.2f} | {r['max_n'] / 1e3:.1f} | "
                         f"{r['t_max_s']:.2f} | " + " | ".join(cells) + " |")
    p_md = os.path.join(out_dir, "extremes.md")
    with open(p_md, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return [p_csv, p_md]
