"""One PNG of a closed-loop run (no pyplot: safe without a display)."""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

RATED_GENERATOR_SPEED_RAD_S = 122.90967  # NREL-5MW, DISCON.IN PC_RefSpd
RATED_POWER_W = 5.0e6  # NREL-5MW, DISCON.IN VS_RtPwr


def _missing(ax, what):
    ax.text(0.5, 0.5, f"{what}: not provided by this plant", transform=ax.transAxes,
            ha="center", va="center", color="0.4")
    ax.set_yticks([])


def plot_run(ts: dict, path: str, title: str = "", rated_speed: float = RATED_GENERATOR_SPEED_RAD_S,
             rated_power: float = RATED_POWER_W) -> None:
    """Panels: wind; rotor and generator speed; generator torque; pitch;
    electrical power; mesh force RMS per stage; main-bearing radial forces;
    with a planetary stage, each planet's bearing (pin) force and sun-mesh force."""
    t = ts["time_s"]
    fig = Figure(figsize=(11, 16), layout="constrained")
    FigureCanvasAgg(fig)
    planets = [k for k in ts if k.startswith(("planet_n", "stage")) and k.endswith("_bearing_n")]
    fig.set_size_inches(11, 18 if planets else 16)
    axes = fig.subplots(8 if planets else 7, 1, sharex=True)
    if title:
        fig.suptitle(title, fontsize=11)

    ax = axes[0]
    ax.plot(t, ts["wind_m_s"], color="tab:blue", lw=1)
    ax.set_ylabel("wind [m/s]")

    ax = axes[1]
    ax.plot(t, ts["generator_speed_rad_s"], color="tab:red", lw=1, label="generator")
    ax.axhline(rated_speed, color="k", ls="--", lw=0.8, label=f"rated {rated_speed:.2f} rad/s")
    ax.set_ylabel("generator speed\n[rad/s]")
    ax2 = ax.twinx()
    # rotor speed as a wide pale band behind the generator speed: visible where they overlay
    ax2.plot(t, ts["rotor_speed_rad_s"], color="tab:green", lw=4, alpha=0.35, label="rotor (right axis)")
    ax.set_zorder(ax2.get_zorder() + 1)
    ax.patch.set_visible(False)
    ax2.set_ylabel("rotor speed [rad/s]", color="tab:green")
    ax2.tick_params(axis="y", colors="tab:green")
    # same relative scale on both axes when the ratio is constant, so the curves overlay
    lo, hi = ax.get_ylim()
    ratio = np.median(ts["generator_speed_rad_s"] / np.where(ts["rotor_speed_rad_s"] != 0,
                                                               ts["rotor_speed_rad_s"], np.nan))
    if np.isfinite(ratio) and ratio > 0:
        ax2.set_ylim(lo / ratio, hi / ratio)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="best", fontsize=8, framealpha=0.9)

    ax = axes[2]
    ax.plot(t, ts["generator_torque_n_m"] / 1e3, color="tab:purple", lw=1)
    ax.set_ylabel("generator torque\n[kN m]")

    ax = axes[3]
    ax.plot(t, ts["pitch_deg"], color="tab:orange", lw=1)
    ax.set_ylabel("pitch [deg]")

    ax = axes[4]
    ax.plot(t, ts["electrical_power_w"] / 1e6, color="tab:brown", lw=1, label="electrical")
    ax.axhline(rated_power / 1e6, color="k", ls="--", lw=0.8, label=f"rated {rated_power / 1e6:g} MW")
    ax.set_ylabel("power [MW]")
    ax.legend(loc="best", fontsize=8, framealpha=0.9)

    ax = axes[5]
    mesh = [k for k in ts if k.startswith("mesh_") and k.endswith("_force_rms_n")]
    if mesh:
        first = 2 if planets else 1  # a planetary stage is stage 1
        for i, key in enumerate(mesh, first):
            ax.plot(t, ts[key] / 1e3, lw=1, label=f"stage {i}: {key[:-len('_force_rms_n')]}")
        ax.legend(loc="best", fontsize=8, framealpha=0.9)
    else:
        _missing(ax, "mesh force RMS")
    ax.set_ylabel("mesh force RMS\n[kN]")

    ax = axes[6]
    bearings = [k for k in ts if k.startswith("main_bearing_") and k.endswith("_radial_n")]
    if bearings:
        for key in bearings:
            ax.plot(t, ts[key] / 1e3, lw=1, label=key[:-len("_radial_n")].replace("_", " "))
        ax.legend(loc="best", fontsize=8, framealpha=0.9)
    else:
        _missing(ax, "main-bearing forces")
    ax.set_ylabel("main-bearing radial\nforce [kN]")
    if planets:
        ax = axes[7]
        for key in planets:
            name = key[:-len("_bearing_n")]
            line, = ax.plot(t, ts[key] / 1e3, lw=1, label=f"{name.replace('_', ' ')} bearing")
            sun = f"{name}_sun_mesh_force_n"
            if sun in ts:
                ax.plot(t, ts[sun] / 1e3, lw=0.8, ls=":", color=line.get_color(), label=f"{name.replace('_', ' ')} sun mesh")
        ax.legend(loc="best", fontsize=8, framealpha=0.9, ncol=2)
        ax.set_ylabel("stage 1 planets:\npin force, sun mesh [kN]")
    axes[-1].set_xlabel("time [s]")
    ax.set_xlim(t[0], t[-1])

    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", useOffset=False)  # absolute values, no "+5e2" offsets
    fig.savefig(path, dpi=110)


def plot_transient(ts: dict, path: str, event, title: str = "") -> None:
    """Panels of a shutdown (:mod:`.events`): speeds; pitch (applied and
    ROSCO's overridden command); low-speed-shaft torques (rotor aerodynamic,
    input shaft); high-speed-shaft torques (generator input = electrical +
    brake, brake capacity, generator shaft); each planet's sun-mesh force
    and, where the FMU reports it, its contact state; the parallel stages'
    mesh forces; the main-bearing radial forces. Red dashed: the event;
    black dotted: the brake's deployment."""
    t = ts["time_s"]
    planets = sorted({k[: -len("_sun_mesh_force_n")] for k in ts if k.endswith("_sun_mesh_force_n")},
                     key=lambda n: (len(n), n))
    contact = [p for p in planets if f"{p}_sun_mesh_contact" in ts]
    meshes = [k for k in ts if k.startswith("mesh") and k.endswith("_force_n") and not k.endswith(("_rms_n",
              "_min_n", "_max_n"))]
    bearings = [k for k in ts if k.startswith("main_bearing_") and k.endswith("_radial_n")]
    panels = ["speed", "pitch", "lss", "hss"] + (["sun"] if planets else []) + (["contact"] if planets else []) \
        + (["mesh"] if meshes else []) + (["bearing"] if bearings else [])
    # a contact panel without contact states only carries a note: keep it low
    heights = [0.35 if p == "contact" and not contact else 1.0 for p in panels]
    fig = Figure(figsize=(11, 2.3 * sum(heights) + 1.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = dict(zip(panels, fig.subplots(len(panels), 1, sharex=True, gridspec_kw={"height_ratios": heights})))
    if title:
        fig.suptitle(title, fontsize=10)
    legend = dict(loc="upper right", fontsize=8, framealpha=0.9)

    ax = axes["speed"]
    ax.plot(t, ts["generator_speed_rad_s"], color="tab:red", lw=1.2, label="generator (HSS)")
    ax.set_ylabel("generator speed\n[rad/s]")
    ax2 = ax.twinx()
    ax2.plot(t, ts["rotor_speed_rad_s"] * 30.0 / np.pi, color="tab:green", lw=1.0, ls="--", label="rotor (right axis)")
    ax2.set_ylabel("rotor speed [rpm]", color="tab:green")
    ax2.tick_params(axis="y", colors="tab:green")
    ratio = ts["generator_speed_rad_s"][0] / ts["rotor_speed_rad_s"][0] if ts["rotor_speed_rad_s"][0] else 0.0
    if ratio > 0:  # same relative scale: the two curves overlay while the train is stiff
        lo, hi = ax.get_ylim()
        ax2.set_ylim(lo / ratio * 30.0 / np.pi, hi / ratio * 30.0 / np.pi)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, **legend)

    ax = axes["pitch"]
    ax.plot(t, ts["pitch_deg"], color="tab:orange", lw=1.2, label="applied")
    if "rosco_pitch_deg" in ts:
        ax.plot(t, ts["rosco_pitch_deg"], color="0.4", lw=0.8, ls=":", label="ROSCO's command (overridden after the event)")
    ax.set_ylabel("pitch [deg]")
    ax.legend(**legend)

    ax = axes["lss"]
    ax.plot(t, ts["aero_torque_n_m"] / 1e6, color="tab:blue", lw=1.0, label="rotor aerodynamic torque")
    if "input_shaft_torque_n_m" in ts:
        ax.plot(t, ts["input_shaft_torque_n_m"] / 1e6, color="tab:cyan", lw=0.8, label="input (main) shaft torque")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_ylabel("LSS torque\n[MN m]")
    ax.legend(**legend)

    ax = axes["hss"]
    # the shaft torque first and pale: it rings, and would hide the input
    if "generator_shaft_torque_n_m" in ts:
        ax.plot(t, ts["generator_shaft_torque_n_m"] / 1e3, color="tab:pink", lw=0.6, alpha=0.7,
                label="generator shaft torque")
    ax.plot(t, ts["generator_torque_n_m"] / 1e3, color="tab:purple", lw=1.4, label="generator input (electrical + brake)")
    if "brake_capacity_n_m" in ts:
        ax.plot(t, ts["brake_capacity_n_m"] / 1e3, color="k", lw=0.8, ls="--", label="brake capacity T_b(t)")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_ylabel("HSS torque\n[kN m]")
    ax.legend(**legend)

    if planets:
        ax = axes["sun"]
        for p in planets:
            ax.plot(t, ts[f"{p}_sun_mesh_force_n"] / 1e3, lw=0.9, label=f"{p.replace('_', ' ')} sun mesh")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel("sun-mesh force\n[kN]")
        ax.legend(ncol=3, **legend)
        ax = axes["contact"]
        if contact:
            for i, p in enumerate(contact):
                ax.step(t, ts[f"{p}_sun_mesh_contact"] + 0.08 * (i - 1), where="post", lw=1.0,
                        label=f"{p.replace('_', ' ')} (offset {0.08 * (i - 1):+.2f})")
            ax.set_yticks([-1, 0, 1], ["back flank", "separated", "drive flank"])
            ax.set_ylim(-1.4, 1.4)
            ax.legend(ncol=3, **legend)
        else:
            ax.text(0.5, 0.5, "sun-mesh contact state: not reported by this FMU (linear meshes, no backlash)",
                    transform=ax.transAxes, ha="center", va="center", color="0.3")
            ax.set_yticks([])
        ax.set_ylabel("sun-mesh\ncontact")
    if meshes:
        ax = axes["mesh"]
        for k in meshes:
            ax.plot(t, ts[k] / 1e3, lw=0.8, label=k[: -len("_force_n")].replace("_", " "))
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel("parallel-stage\nmesh force [kN]")
        ax.legend(**legend)
    if bearings:
        ax = axes["bearing"]
        for k in bearings:
            ax.plot(t, ts[k] / 1e3, lw=0.8, label=k[: -len("_radial_n")].replace("_", " "))
        ax.set_ylabel("main-bearing radial\nforce [kN]")
        ax.legend(**legend)

    for ax in axes.values():
        ax.axvline(event.time, color="tab:red", ls="--", lw=0.8)
        if event.brake_start is not None:
            ax.axvline(event.brake_start, color="k", ls=":", lw=0.9)
        ax.grid(True, alpha=0.3)
    last = axes[panels[-1]]
    last.set_xlabel("time [s]")
    last.set_xlim(t[0], t[-1])
    fig.savefig(path, dpi=110)
