"""Closed loop: wind -> NREL-5MW rotor -> drivetrain plant -> ROSCO -> torque and pitch.

Per communication step [t_k, t_k + dt] (explicit coupling, everything held
over the step):

1. v_k = wind(t_k); T_aero,k = rotor torque at the plant's rotor speed at
   t_k and the pitch in force beta_k;
2. plant.set_torques(T_aero,k, T_gen,k); plant.step(dt);
3. ROSCO is called at t_{k+1} with the new generator and rotor speeds,
   v(t_{k+1}), and the generator torque and pitch that were applied
   (T_gen,k, beta_k); its generator torque and pitch commands are applied
   directly over the next step (no actuator model -- rosco.toolbox.sim.Sim
   does the same; ROSCO's own rate limits still act inside the controller).

ROSCO call sequence (iStatus): 0 once in ControllerInterface's constructor
(at t = 0, with the initial operating point, see :class:`_Discon`), 1 at
t = dt .. t_end - dt, and -1 at t_end (ROSCO then closes its .dbg file and
computes nothing; its returned commands are the previous ones).

A transient event (:mod:`.events`: grid loss or emergency stop) overrides
ROSCO from the first communication point t_k >= t_e: electrical torque 0,
the shutdown pitch law, and the HSS brake's friction torque through the
plant's generator-torque input. ROSCO keeps being called with the measured
speeds, the pitch in force and the electrical torque (0: the brake is no
converter measurement); its commands are recorded (``rosco_*`` columns) but
not applied.
"""

from __future__ import annotations

import os
import time
import warnings

import numpy as np

import rosco
from rosco.toolbox.control_interface import ControllerInterface

from .events import FrictionBrake, ShutdownSettings, TransientEvent, brake_capacity, check_event, shutdown_pitch_deg
from .rotor import RotorModel, discon_perf_file, load_discon, prepare_rosco_workdir, steady_operating_point

#: avrSWAP length handed to ROSCO.  The NREL-5MW DISCON.IN sets Ext_Interface = 1,
#: with which ROSCO reads avrSWAP(1001:1018) (platform motion) on every call;
#: ControllerInterface's default of 500 entries would make that an out-of-bounds
#: read.  3000 covers the extended interface (cable control 2601+, StC 2801+).
AVR_SIZE = 3000

# Python (0-based) avrSWAP indices, as in rosco.toolbox.control_interface
_AVR_MEAS_PWR, _AVR_GEN_SPEED, _AVR_ROT_SPEED, _AVR_GEN_TQ, _AVR_WIND = 14, 19, 20, 22, 26


class _Discon(ControllerInterface):
    """rosco's ControllerInterface with a bumpless first call.

    ControllerInterface makes ROSCO's iStatus = 0 call inside its
    constructor with hard-coded measurements (generator and rotor speed
    1 rad/s, torque 0, wind 10 m/s).  ROSCO initialises its filters, the
    wind-speed estimator and the torque PI from that call, so those values
    would start a large transient.  This subclass writes the actual initial
    measurements into avrSWAP just before that one call.
    """

    def __init__(self, lib_name, param_filename, initial_avr: dict, **kwargs):
        self._initial_avr = dict(initial_avr)
        super().__init__(lib_name, param_filename=param_filename, **kwargs)

    def call_discon(self):
        if self._initial_avr:
            for index, value in self._initial_avr.items():
                self.avrSWAP[index] = value
            self._initial_avr = {}
        super().call_discon()


def _message(ci) -> str:
    return ci.avcMSG.value.decode(errors="replace").strip()


def run_closed_loop(plant, wind, t_end: float = 60.0, dt: float = 0.01, workdir: str = "rosco_run",
                    settle_from: float | None = None, discon_src: str | None = None,
                    rotor: RotorModel | None = None, lib_path: str | None = None,
                    initial_wind: float | None = None, progress: bool = False,
                    event: TransientEvent | None = None, shutdown: ShutdownSettings | None = None):
    """Run ROSCO in closed loop with ``plant`` under ``wind`` (callable v(t) [m/s]).

    ``workdir`` receives the copied DISCON.IN and rotor table and ROSCO's
    ``rosco.RO.dbg``.  The plant starts at the steady operating point
    (:func:`steady_operating_point`) of ``initial_wind`` [m/s], default
    wind(0); the generator torque is then set to balance the rotor torque at
    the plant's actual initial speed and gearbox ratio.  ``settle_from`` [s] starts the
    window for the speed-error statistics (default t_end / 2).

    Returns ``(ts, summary)``: ``ts`` maps CSV column names (units in the
    name) to arrays of length N + 1 at t_k = k dt; row k holds the state at
    t_k and the inputs held over [t_k, t_k+1) (the last row repeats the last
    commands).  ``summary`` is a dict of scalars (see :func:`summarize`).

    ``event`` (:class:`~drivetrain_cosim.events.TransientEvent`, at 0 <
    t_e < t_end) shuts the turbine down as the module docs say, with the
    numbers of ``shutdown`` (default: the NREL 5-MW's). Its runs add the
    columns ``electrical_torque_n_m`` (the generator's, 0 after the event),
    ``brake_capacity_n_m``, ``brake_torque_n_m`` (``generator_torque_n_m`` =
    electrical + brake, the plant's input), ``brake_stick`` (1 while the
    brake holds), ``rosco_generator_torque_n_m`` and ``rosco_pitch_deg``
    (ROSCO's commands, overridden after the event), and the summary the
    entries of :func:`event_summary`.
    """
    n_steps = int(round(t_end / dt))
    if n_steps < 1 or abs(n_steps * dt - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError(f"t_end = {t_end} s must be a positive multiple of dt = {dt} s")
    settle_from = 0.5 * t_end if settle_from is None else float(settle_from)
    shutdown = shutdown or ShutdownSettings()
    if event is not None:
        check_event(event.kind, event.time, event.brake_delay, duration=t_end)
    brake = FrictionBrake(shutdown)

    discon_path = prepare_rosco_workdir(workdir, discon_src)
    discon = load_discon(discon_path)
    rotor = rotor or RotorModel(discon_perf_file(discon_path),
                                radius=discon["WE_BladeRadius"], rho=discon["WE_RhoAir"])
    gen_eff = discon["VS_GenEff"] / 100.0  # VS_GenEff [%]: mechanical -> electrical
    nominal_ratio = float(discon["WE_GearboxRatio"])

    # initial operating point: plant first, then the torque scaled to the plant's own ratio
    v0 = float(wind(0.0))
    v_init = v0 if initial_wind is None else float(initial_wind)
    op = steady_operating_point(rotor, discon, v_init)
    plant.initialize(op.rotor_speed_rad_s, op.aero_torque_n_m, op.generator_torque_n_m, 0.0)
    try:
        omega, omega_g = plant.rotor_speed(), plant.generator_speed()
        ratio = omega_g / omega if omega > 0.0 else nominal_ratio
        if not ratio > 0.0:
            raise RuntimeError(f"plant starts at rotor speed {omega:g} rad/s and generator speed "
                               f"{omega_g:g} rad/s: no positive gearbox ratio for ROSCO")
        if abs(ratio / nominal_ratio - 1.0) > 0.01:
            warnings.warn(f"plant gearbox ratio {ratio:.4g} differs from DISCON.IN WE_GearboxRatio "
                          f"{nominal_ratio:g}; ROSCO still regulates the generator speed to "
                          f"{discon['PC_RefSpd']:g} rad/s")
        pitch = op.pitch_rad
        # balance the rotor torque of the initial operating point: zero initial acceleration
        gen_torque = rotor.torque(omega, pitch, v_init) / ratio

        ci = _Discon(lib_path or rosco.discon_lib_path, param_filename=discon_path, DT=dt,
                     pitch=np.rad2deg(pitch), sim_name=os.path.join(os.path.abspath(workdir), "rosco"),
                     avr_size=AVR_SIZE,
                     initial_avr={_AVR_GEN_SPEED: omega_g, _AVR_ROT_SPEED: omega, _AVR_GEN_TQ: gen_torque,
                                  _AVR_WIND: v0, _AVR_MEAS_PWR: gen_eff * gen_torque * omega_g})
    except BaseException:
        plant.close()
        raise
    # ControllerInterface swallows ROSCO's init error (ValueError); check it here
    if ci.aviFAIL.value < 0:
        msg = _message(ci)
        ci.kill_discon()
        plant.close()
        raise RuntimeError(f"ROSCO initialisation failed: {msg}")

    n = n_steps + 1
    t = np.arange(n) * dt
    names = ["wind_m_s", "rotor_speed_rad_s", "generator_speed_rad_s", "generator_torque_n_m", "pitch_deg",
             "aero_torque_n_m", "electrical_power_w", "rotor_azimuth_rad"]
    if event is not None:
        names += ["electrical_torque_n_m", "brake_capacity_n_m", "brake_torque_n_m", "brake_stick",
                  "rosco_generator_torque_n_m", "rosco_pitch_deg"]
    cols = {k: np.empty(n) for k in names}
    extra = {}
    state = {"iStatus": 1, "t": 0.0, "dt": dt, "bld_pitch": pitch, "gen_torque": gen_torque,
             "gen_speed": omega_g, "gen_eff": gen_eff, "rot_speed": omega, "ws": v0,
             "Y_MeasErr": 0.0, "Yaw_fromNorth": 0.0}
    # ROSCO's latest commands; what is applied may differ after an event
    cmd_torque, cmd_pitch = gen_torque, pitch
    pitch_at_event_deg = None
    brake_start = event.brake_start if event is not None else None
    report_every = max(1, n_steps // 20)
    wall0 = time.perf_counter()
    try:
        for k in range(n):
            v = float(wind(t[k]))
            shut = event is not None and t[k] >= event.time - 1e-9 * max(1.0, event.time)
            if shut:
                if pitch_at_event_deg is None:
                    pitch_at_event_deg = float(np.rad2deg(pitch))  # the pitch in force at t_e
                pitch = float(np.deg2rad(shutdown_pitch_deg(t[k], event.time, pitch_at_event_deg, shutdown)))
                elec_torque = 0.0
            else:
                pitch, elec_torque = cmd_pitch, cmd_torque
            t_aero = rotor.torque(omega, pitch, v)
            brake_torque, stick = 0.0, False
            if event is not None:
                capacity = brake_capacity(t[k], brake_start, shutdown)
                if capacity > 0.0:
                    brake_torque, stick = brake.torque(capacity, omega_g, plant.generator_drive_torque(t_aero),
                                                       plant.generator_inertia(), dt)
                cols["electrical_torque_n_m"][k] = elec_torque
                cols["brake_capacity_n_m"][k] = capacity
                cols["brake_torque_n_m"][k] = brake_torque
                cols["brake_stick"][k] = float(stick)
                cols["rosco_generator_torque_n_m"][k] = cmd_torque
                cols["rosco_pitch_deg"][k] = np.rad2deg(cmd_pitch)
            gen_torque = elec_torque + brake_torque
            cols["wind_m_s"][k] = v
            cols["rotor_speed_rad_s"][k] = omega
            cols["generator_speed_rad_s"][k] = omega_g
            cols["generator_torque_n_m"][k] = gen_torque
            cols["pitch_deg"][k] = np.rad2deg(pitch)
            cols["aero_torque_n_m"][k] = t_aero
            cols["electrical_power_w"][k] = gen_eff * elec_torque * omega_g
            cols["rotor_azimuth_rad"][k] = plant.azimuth()
            for key, value in plant.extra_outputs().items():
                extra.setdefault(key, np.full(n, np.nan))[k] = value
            if k == n_steps:
                break
            plant.set_torques(t_aero, gen_torque)
            plant.step(dt)
            omega, omega_g = plant.rotor_speed(), plant.generator_speed()
            state["iStatus"] = 1 if k + 1 < n_steps else -1
            state["t"] = t[k + 1]
            state["bld_pitch"] = pitch
            state["gen_torque"] = elec_torque
            state["gen_speed"] = omega_g
            state["rot_speed"] = omega
            state["ws"] = float(wind(t[k + 1]))
            tq, pc, _ = ci.call_controller(state)
            if ci.aviFAIL.value < 0:
                raise RuntimeError(f"ROSCO failed at t = {t[k + 1]:g} s: {_message(ci)}")
            if state["iStatus"] == 1:  # the -1 call computes nothing; keep the held commands
                cmd_torque, cmd_pitch = float(tq), float(pc)
            if progress and (k + 1) % report_every == 0:
                print(f"  t = {t[k + 1]:7.2f} s  gen speed {omega_g:7.3f} rad/s  "
                      f"pitch {np.rad2deg(pitch):6.2f} deg", flush=True)
    finally:
        wall = time.perf_counter() - wall0
        ci.kill_discon()
        plant.close()

    ts = {"time_s": t, **cols, **extra}
    summary = summarize(ts, discon, settle_from, wall, t_end)
    if event is not None:
        summary.update(event_summary(ts, event, shutdown))
    summary["gearbox_ratio"] = ratio
    summary["initial_region"] = op.region
    summary["initial_rotor_speed_rad_s"] = float(cols["rotor_speed_rad_s"][0])
    summary["initial_generator_torque_n_m"] = float(cols["generator_torque_n_m"][0])
    summary["initial_pitch_deg"] = float(cols["pitch_deg"][0])
    return ts, summary


def summarize(ts: dict, discon: dict, settle_from: float, wall_s: float, t_end: float) -> dict:
    """Scalars over the settled window t >= settle_from [s]: generator-speed
    error against DISCON.IN PC_RefSpd (122.91 rad/s for the NREL-5MW), power,
    pitch, and wall time against simulated time."""
    rated = float(discon["PC_RefSpd"])
    rated_power = float(discon["VS_RtPwr"])
    w = ts["time_s"] >= settle_from - 1e-9
    if not np.any(w):
        raise ValueError(f"settle_from = {settle_from} s leaves no samples (t_end = {t_end} s)")
    err = ts["generator_speed_rad_s"][w] - rated
    power = ts["electrical_power_w"][w]
    pitch = ts["pitch_deg"][w]
    return {
        "settle_from_s": float(settle_from),
        "rated_generator_speed_rad_s": rated,
        "mean_speed_error_rad_s": float(np.mean(err)),
        "max_abs_speed_error_rad_s": float(np.max(np.abs(err))),
        "mean_speed_error_pct": float(100.0 * np.mean(err) / rated),
        "max_abs_speed_error_pct": float(100.0 * np.max(np.abs(err)) / rated),
        "mean_generator_speed_rad_s": float(np.mean(ts["generator_speed_rad_s"][w])),
        "mean_power_w": float(np.mean(power)),
        "min_power_w": float(np.min(power)),
        "max_power_w": float(np.max(power)),
        "max_abs_power_error_pct": float(100.0 * np.max(np.abs(power - rated_power)) / rated_power),
        "mean_pitch_deg": float(np.mean(pitch)),
        "min_pitch_deg": float(np.min(pitch)),
        "max_pitch_deg": float(np.max(pitch)),
        "simulated_s": float(t_end),
        "wall_s": float(wall_s),
        "speedup": float(t_end / wall_s) if wall_s > 0 else float("inf"),
    }


def event_summary(ts: dict, event: TransientEvent, shutdown: ShutdownSettings) -> dict:
    """Scalars of a shutdown: the pitch at the event, the largest pitch rate
    and when feather is reached; the peak generator speed after the event
    (the overspeed) and its time; when the brake first holds (the train
    stopped) and the lowest generator speed after it; the extremes of the
    shaft torques after the event (a negative one is a torque reversal)."""
    t = ts["time_s"]
    after = t >= event.time - 1e-9 * max(1.0, event.time)
    k0 = int(np.argmax(after))
    pitch = ts["pitch_deg"]
    rate = np.diff(pitch[k0:]) / np.diff(t[k0:]) if after.sum() > 1 else np.zeros(0)
    feathered = after & (pitch >= shutdown.feather_pitch_deg - 1e-9)
    g = ts["generator_speed_rad_s"]
    stuck = after & (ts["brake_stick"] > 0.5)
    k_peak = k0 + int(np.argmax(g[after]))
    out = {
        "event": event.kind,
        "event_time_s": float(event.time),
        "brake_start_s": None if event.brake_start is None else float(event.brake_start),
        "pitch_at_event_deg": float(pitch[k0]),
        "max_pitch_rate_deg_s": float(np.max(rate)) if len(rate) else float("nan"),
        "feather_time_s": float(t[np.argmax(feathered)]) if feathered.any() else None,
        "peak_generator_speed_rad_s": float(g[k_peak]),
        "peak_generator_speed_time_s": float(t[k_peak]),
        "brake_hold_time_s": float(t[np.argmax(stuck)]) if stuck.any() else None,
        "min_generator_speed_after_event_rad_s": float(np.min(g[after])),
        "final_generator_speed_rad_s": float(g[-1]),
        "final_rotor_speed_rad_s": float(ts["rotor_speed_rad_s"][-1]),
        "min_aero_torque_n_m": float(np.min(ts["aero_torque_n_m"][after])),
    }
    for col in ("input_shaft_torque_n_m", "generator_shaft_torque_n_m"):
        if col in ts:
            x = ts[col][after]
            out[f"min_{col}"] = float(np.min(x))
            out[f"max_{col}"] = float(np.max(x))
    return out


def format_summary(summary: dict) -> str:
    s = summary
    if "event" in s:
        fmt = lambda x, f="{:.2f}": "never" if x is None else f.format(x)  # noqa: E731
        lines = [
            f"event: {s['event']} at {s['event_time_s']:g} s, brake from {fmt(s['brake_start_s'], '{:g} s')}",
            f"  pitch {s['pitch_at_event_deg']:.2f} deg at the event, max rate {s['max_pitch_rate_deg_s']:.3f} deg/s, "
            f"feathered at {fmt(s['feather_time_s'], '{:.2f} s')}",
            f"  generator speed: peak {s['peak_generator_speed_rad_s']:.3f} rad/s at "
            f"{s['peak_generator_speed_time_s']:.2f} s, min after the event "
            f"{s['min_generator_speed_after_event_rad_s']:+.2e} rad/s, final {s['final_generator_speed_rad_s']:+.3e} "
            f"rad/s; brake holds from {fmt(s['brake_hold_time_s'], '{:.2f} s')}",
            f"  min aerodynamic torque {s['min_aero_torque_n_m'] / 1e6:.3f} MN m",
        ]
        for col, unit, f in (("input_shaft_torque_n_m", "MN m", 1e-6), ("generator_shaft_torque_n_m", "kN m", 1e-3)):
            if f"min_{col}" in s:
                lines.append(f"  {col[:-4].replace('_', ' ')} after the event: min {s['min_' + col] * f:.3f} {unit}, "
                             f"max {s['max_' + col] * f:.3f} {unit}")
        lines.append(f"  wall {s['wall_s']:.3f} s for {s['simulated_s']:g} s simulated: "
                     f"{s['speedup']:.1f}x faster than real time")
        return "\n".join(lines)
    return "\n".join([
        f"settled window t >= {s['settle_from_s']:g} s (rated generator speed {s['rated_generator_speed_rad_s']:.5f} rad/s)",
        f"  generator speed error: mean {s['mean_speed_error_rad_s']:+.4f} rad/s ({s['mean_speed_error_pct']:+.3f} %), "
        f"max |err| {s['max_abs_speed_error_rad_s']:.4f} rad/s ({s['max_abs_speed_error_pct']:.3f} %)",
        f"  electrical power: mean {s['mean_power_w'] / 1e6:.4f} MW, min {s['min_power_w'] / 1e6:.4f} MW, "
        f"max {s['max_power_w'] / 1e6:.4f} MW (max |dev| from rated {s['max_abs_power_error_pct']:.2f} %)",
        f"  pitch: mean {s['mean_pitch_deg']:.3f} deg, min {s['min_pitch_deg']:.3f} deg, max {s['max_pitch_deg']:.3f} deg",
        f"  gearbox ratio seen by ROSCO: {s['gearbox_ratio']:.6g} (generator/rotor speed at t = 0)",
        f"  wall {s['wall_s']:.3f} s for {s['simulated_s']:g} s simulated: {s['speedup']:.0f}x faster than real time",
    ])


def write_csv(ts: dict, path: str) -> None:
    """CSV with the column names of ``ts`` (SI units in the names) as header."""
    names = list(ts)
    data = np.column_stack([ts[k] for k in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")
