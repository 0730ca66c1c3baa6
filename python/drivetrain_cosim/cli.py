"""``python -m drivetrain_cosim <subcommand>``: ``rosco`` (one closed loop), ``sweep``
(a load-case table on Dask), ``post`` (DELs, tables and figures of a sweep),
``rotor-table`` (the rotor FMU's table) and ``turbine`` (the turbine SSP of three
FMUs, run by the Python loop, ecos and an FMU container)."""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .events import parse_event
from .plants import FmuPlant, RigidPlant
from .plotting import plot_run, plot_transient
from .rosco_loop import format_summary, run_closed_loop, write_csv
from .wind import parse_wind


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m drivetrain_cosim")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("rosco", help="ROSCO closed loop with the NREL-5MW rotor on the FMU or a rigid drivetrain")
    plant = r.add_mutually_exclusive_group()
    plant.add_argument("--fmu", metavar="PATH", help="FMI 2.0 CS drivetrain FMU (torque-drive interface)")
    plant.add_argument("--rigid", action="store_true", help="rigid drivetrain, J = 43,702,538 kg m^2, ratio 97 (default)")
    r.add_argument("--wind", default="step:10:15:10",
                   help="step:V0:V1:T [m/s, m/s, s], kaimal:MEAN:SEED [m/s, int] or const:V [m/s] (default %(default)s)")
    r.add_argument("--t-end", type=float, default=60.0, help="simulated time [s] (default %(default)s)")
    r.add_argument("--dt", type=float, default=0.01, help="communication and ROSCO step [s] (default %(default)s)")
    r.add_argument("--out", default="rosco_out", help="output and ROSCO working folder (default %(default)s)")
    r.add_argument("--settle-from", type=float, default=None,
                   help="start of the window for the summary statistics [s] (default t_end/2)")
    r.add_argument("--init-wind", type=float, default=None, metavar="V",
                   help="start at the steady operating point of V [m/s] instead of that of the wind at t = 0")
    r.add_argument("--main-bearings", default=None, metavar="K,K",
                   help="FMU bearing node numbers to report as main bearings (default: those on the input shaft)")
    r.add_argument("--rotor-fmu", default=None, metavar="FMU",
                   help="the rotor FMU (NREL5MW_Rotor.fmu) as the loop's rotor, as the turbine SSP's masters use it "
                        "(default: the package's rotor model, the source of that FMU's table)")
    r.add_argument("--progress", action="store_true", help="print progress during the run")
    r.add_argument("--fmu-parameters", default="{}", metavar="JSON",
                   help='FMU parameters, e.g. \'{"reduced_modes": 40}\' for the reduced integrator (default none)')
    r.add_argument("--event", default=None, metavar="KIND@T",
                   help="transient event: estop@T (emergency stop) or grid_loss@T at T [s] (0 < T < t_end): "
                        "generator torque 0, pitch to 90 deg at 8 deg/s, HSS brake (default: none)")
    r.add_argument("--brake-delay", type=float, default=None, metavar="S",
                   help="HSS brake deployment S [s] after the event (default: estop at once, grid loss never)")

    sp = sub.add_parser("turbine", help="the NREL 5-MW turbine as three FMUs (rotor, drivetrain, ROSCO controller): "
                        "write its SSP and run it in the Python loop, ecos and an FMU container, compared")
    sp.add_argument("--drivetrain", required=True, metavar="FMU", help="torque-drive drivetrain FMU")
    sp.add_argument("--rotor", default="NREL5MW_Rotor.fmu", metavar="FMU", help="rotor FMU (default %(default)s)")
    sp.add_argument("--controller", default="ROSCO_Controller.fmu", metavar="FMU",
                    help="controller FMU (default %(default)s)")
    sp.add_argument("--wind", default="step:10:15:10", help="as for rosco (default %(default)s)")
    sp.add_argument("--t-end", type=float, default=60.0, help="simulated time [s] (default %(default)s)")
    sp.add_argument("--dt", type=float, default=0.01, help="communication step [s] (default %(default)s)")
    sp.add_argument("--settle-from", type=float, default=None, help="start of the settled window [s] (default t_end/2)")
    sp.add_argument("--ssp", default="turbine_nrel5mw.ssp", help="SSP to write (default %(default)s)")
    sp.add_argument("--ssp-only", action="store_true", help="write the SSP only")
    sp.add_argument("--masters", default="python,ecos,container", help="masters to run (default %(default)s)")
    sp.add_argument("--out", default="turbine_out", help="results folder: <master>.csv, summary.json, masters.png")

    rt = sub.add_parser("rotor-table", help="write the NREL-5MW rotor table the rotor FMU packages "
                        "(drivetrain fmu --rotor): ROSCO's Cq/Ct and their extension to feather on a dense grid")
    rt.add_argument("--out", default="rotor_table.json", help="JSON file to write (default %(default)s)")

    sw = sub.add_parser("sweep", help="run a load-case table (a CSV, IEC DLC 1.2, 2.3, 5.1) on Dask, then post-process it")
    sw.add_argument("--fmu", required=True, metavar="PATH", help="torque-drive FMU of every case")
    sw.add_argument("--cases", metavar="CSV", help="case table: a header of LoadCase fields "
                    "(wind_speed, seed; optional duration, i_ref, dt, transient, fmu_parameters as JSON, "
                    "event (none|grid_loss|estop), event_time, brake_delay)")
    sw.add_argument("--dlc12", action="store_true", help="IEC 61400-1 DLC 1.2 table (the default without --cases, "
                    "--dlc23, --dlc51)")
    sw.add_argument("--dlc23", action="store_true", help="IEC 61400-1 DLC 2.3 table: grid loss at --event-time at "
                    "--event-speeds, NTM turbulence (no gust model), no brake unless --brake-delay")
    sw.add_argument("--dlc51", action="store_true", help="IEC 61400-1 DLC 5.1 table: emergency stop at --event-time "
                    "at --event-speeds, NTM turbulence, brake at the event (+ --brake-delay)")
    sw.add_argument("--speeds", default="4:24:2", metavar="A:B:STEP", help="DLC 1.2 wind bins [m/s] (default %(default)s)")
    sw.add_argument("--event-speeds", default="9.4,13.4,25", metavar="V,V,...",
                    help="DLC 2.3 / 5.1 wind speeds [m/s] (default %(default)s: rated 11.4 -+ 2 and cut-out)")
    sw.add_argument("--event-time", type=float, default=30.0, help="DLC 2.3 / 5.1 event time [s] (default %(default)s)")
    sw.add_argument("--brake-delay", type=float, default=None, metavar="S",
                    help="DLC 2.3 / 5.1 brake deployment S [s] after the event (default: grid loss none, estop 0)")
    sw.add_argument("--seeds", default="1,2", help="turbulence seeds per wind speed (default %(default)s)")
    sw.add_argument("--duration", type=float, default=None, help="simulated time per case [s] (default 600, "
                    "DLC 2.3 / 5.1: 60)")
    sw.add_argument("--transient", type=float, default=None, help="start-up left out of the analysis [s] "
                    "(default 60, DLC 2.3 / 5.1: 10)")
    sw.add_argument("--i-ref", type=float, default=0.14, help="IEC reference turbulence intensity (default %(default)s: class B)")
    sw.add_argument("--dt", type=float, default=0.01, help="communication and ROSCO step [s] (default %(default)s)")
    sw.add_argument("--fmu-parameters", default="{}", metavar="JSON",
                    help='FMU parameters of every case, e.g. \'{"gravity": 0}\' (default none)')
    sw.add_argument("--out", default="sweep_out", help="results folder (resumes what is there; default %(default)s)")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786 "
                    "(--out must then be storage every worker sees); default: a LocalCluster")
    sw.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: one per core)")
    sw.add_argument("--no-post", action="store_true", help="only run the cases")
    _post_args(sw)

    po = sub.add_parser("post", help="DEL tables and figures of a sweep's results folder")
    po.add_argument("--out", default="sweep_out", help="results folder (default %(default)s)")
    _post_args(po)
    return p


def _post_args(p):
    p.add_argument("--m-gear", type=float, default=8.7, help="S-N slope for the gear meshes (default %(default)s: ISO 6336-3 tooth-root exponent)")
    p.add_argument("--m-bearing", type=float, default=10.0 / 3.0, help="S-N slope for the bearings (default 10/3)")
    p.add_argument("--iec-class", default="II", choices=["I", "II", "III"], help="wind class: Weibull mean 10, 8.5, 7.5 m/s "
                   "(default %(default)s)")
    p.add_argument("--case", default=None, metavar="CASE_ID", help="the case whose time series is drawn (default: the "
                   "one nearest rated wind, 12 m/s)")


def _range(spec: str):
    try:
        a, b, step = (float(x) for x in spec.split(":"))
    except ValueError:
        raise ValueError(f"--speeds {spec!r}: expected A:B:STEP [m/s]") from None
    if not (step > 0 and b >= a > 0):
        raise ValueError(f"--speeds {spec!r}: need 0 < A <= B and STEP > 0")
    return list(np.round(np.arange(a, b + 1e-9, step), 9))


def _floats(spec: str, what: str):
    try:
        out = [float(x) for x in spec.split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"{what} {spec!r}: expected numbers separated by commas") from None
    if not out:
        raise ValueError(f"{what} {spec!r}: no values")
    return out


def _post(args) -> int:
    from .postprocess import (case_rows, extreme_rows, lifetime_table, plot_case, plot_dels, plot_power_curve,
                              production_rows, write_extremes, write_tables)

    rows = case_rows(args.out, args.m_gear, args.m_bearing)
    production = production_rows(rows)
    # the lifetime DELs weigh normal production only; event cases are ultimate-load cases
    table, weights = (lifetime_table(production, args.iec_class, m_gear=args.m_gear, m_bearing=args.m_bearing)
                      if production else (None, None))
    paths = write_tables(rows, table, weights, args.out)
    paths += write_extremes(extreme_rows(args.out), args.out)
    if production:
        for name, fn in (("del_vs_wind.png", lambda p: plot_dels(production, table, p)),
                         ("power_curve.png", lambda p: plot_power_curve(production, p))):
            fn(os.path.join(args.out, name))
            paths.append(os.path.join(args.out, name))
    pool = production or rows
    case_id = args.case or min(pool, key=lambda r: (abs(r["wind_speed_m_s"] - 12.0), r["seed"]))["case_id"]
    p = os.path.join(args.out, f"case_{case_id}.png")
    plot_case(args.out, case_id, p)
    paths.append(p)
    if production:
        with open(os.path.join(args.out, "del.md")) as fh:
            print(fh.read())
    else:
        print(f"{len(rows)} event cases, no normal production: no lifetime DELs")
    with open(os.path.join(args.out, "extremes.md")) as fh:
        print(fh.read().split("\n## ")[1].split("\n", 1)[1].strip())  # the table over all cases
    print("wrote " + ", ".join(paths))
    return 0


def _fmu_parameters(text: str) -> dict:
    """The ``--fmu-parameters`` JSON object (name: value), refused by name when it is not one."""
    try:
        params = json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"--fmu-parameters {text!r}: not JSON ({err})") from None
    if not isinstance(params, dict):
        raise ValueError(f"--fmu-parameters {text!r}: expected a JSON object of name: value")
    return params


def _sweep(args) -> int:
    from .sweep import EVENT_DURATION_S, EVENT_TRANSIENT_S, dlc12_cases, event_cases, read_cases_csv, run_sweep

    if not os.path.isfile(args.fmu):
        raise FileNotFoundError(f"--fmu {args.fmu}: no such file (build it with scripts/build-fmu)")
    params = _fmu_parameters(args.fmu_parameters)
    fmu = os.path.abspath(args.fmu)
    if args.cases:
        if args.dlc12 or args.dlc23 or args.dlc51:
            raise ValueError("--cases: give a case table or DLC tables (--dlc12, --dlc23, --dlc51), not both")
        defaults = {"duration": 600.0 if args.duration is None else args.duration,
                    "transient": 60.0 if args.transient is None else args.transient,
                    "i_ref": args.i_ref, "dt": args.dt, "fmu": fmu}
        cases = read_cases_csv(args.cases, {**defaults, "fmu_parameters": json.dumps(params)})
    else:
        try:
            seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
        except ValueError:
            raise ValueError(f"--seeds {args.seeds!r}: expected integers separated by commas") from None
        cases = []
        if args.dlc12 or not (args.dlc23 or args.dlc51):
            cases += dlc12_cases(fmu, _range(args.speeds), seeds, 600.0 if args.duration is None else args.duration,
                                 60.0 if args.transient is None else args.transient, args.dt, args.i_ref, params)
        for flag, event in ((args.dlc23, "grid_loss"), (args.dlc51, "estop")):
            if flag:
                cases += event_cases(event, fmu, speeds=_floats(args.event_speeds, "--event-speeds"), seeds=seeds,
                                     duration=EVENT_DURATION_S if args.duration is None else args.duration,
                                     transient=EVENT_TRANSIENT_S if args.transient is None else args.transient,
                                     dt=args.dt, i_ref=args.i_ref, fmu_parameters=params,
                                     event_time=args.event_time, brake_delay=args.brake_delay)
    res = run_sweep(cases, args.out, scheduler=args.scheduler, n_workers=args.workers)
    minutes = res["wall_s"] / 60.0
    rate = len(res["ran"]) / minutes if res["ran"] and minutes > 0 else float("nan")
    peak = max((r["peak_rss_mb"] for r in res["ran"]), default=float("nan"))
    per_case = np.mean([r["wall_s"] for r in res["ran"]]) if res["ran"] else float("nan")
    print(f"{len(cases)} cases: {len(res['ran'])} run, {res['skipped']} already done; {res['workers']} workers, "
          f"{res['wall_s']:.1f} s wall, {rate:.2f} cases/min, {per_case:.1f} s per case on a worker, "
          f"peak memory per worker {peak:.0f} MB")
    with open(os.path.join(args.out, "sweep_log.json"), "a") as fh:
        fh.write(json.dumps({**res, "cases": len(cases)}) + "\n")
    return 0 if args.no_post else _post(args)


def _rotor_table(args) -> int:
    from .rotor import RotorModel, discon_perf_file, rosco_nrel5mw_dir
    table = RotorModel(discon_perf_file(os.path.join(rosco_nrel5mw_dir(), "DISCON.IN"))).table_dict()
    with open(args.out, "w") as fh:
        json.dump(table, fh)
    print(f"wrote {args.out}: {table['name']} rotor, {len(table['tsr'])} tip-speed ratios x "
          f"{len(table['pitch_rad'])} pitch angles")
    return 0


def _turbine(args) -> int:
    from .turbine import format_masters, run_masters, write_ssp
    wind = parse_wind(args.wind, args.t_end, args.dt)
    start = write_ssp(args.ssp, args.drivetrain, args.rotor, args.controller, wind, args.t_end, args.dt)
    print(f"wrote {args.ssp} (wind {wind.describe()}, start at {start.rotor_speed:.5f} rad/s, "
          f"pitch {np.rad2deg(start.pitch):.3f} deg)")
    if args.ssp_only:
        return 0
    summary = run_masters(args.ssp, args.t_end, args.dt, args.settle_from, args.out,
                          masters=[m.strip() for m in args.masters.split(",") if m.strip()])
    print(format_masters(summary))
    print(f"wrote {args.out}/summary.json, {args.out}/masters.png and one CSV per master")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "rotor-table":
        return _rotor_table(args)
    if args.command == "turbine":
        try:
            return _turbine(args)
        except (ValueError, FileNotFoundError) as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    if args.command in ("sweep", "post"):
        try:
            return _sweep(args) if args.command == "sweep" else _post(args)
        except (ValueError, FileNotFoundError) as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    try:
        wind = parse_wind(args.wind, args.t_end, args.dt)
        event = parse_event(args.event or "none", args.brake_delay)
        if event is not None and not event.time < args.t_end:
            raise ValueError(f"--event {args.event!r}: event time {event.time:g} s is outside the run "
                             f"(need 0 < T < --t-end {args.t_end:g} s)")
        if args.fmu:
            main_bearings = [int(k) for k in args.main_bearings.split(",")] if args.main_bearings else None
            plant = FmuPlant(args.fmu, main_bearings=main_bearings, parameters=_fmu_parameters(args.fmu_parameters))
        else:
            if args.fmu_parameters.strip() not in ("", "{}"):
                raise ValueError("--fmu-parameters: the rigid drivetrain has no FMU (give --fmu)")
            plant = RigidPlant()
        os.makedirs(args.out, exist_ok=True)
        rotor = None
        if args.rotor_fmu:
            from .turbine import FmuRotor
            rotor = FmuRotor(args.rotor_fmu)
        try:
            ts, summary = run_closed_loop(plant, wind, t_end=args.t_end, dt=args.dt, workdir=args.out,
                                          settle_from=args.settle_from, rotor=rotor,
                                          initial_wind=args.init_wind, progress=args.progress, event=event)
        finally:
            if rotor is not None:
                rotor.close()
    except (ValueError, RuntimeError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    csv_path = os.path.join(args.out, "rosco_closed_loop.csv")
    png_path = os.path.join(args.out, "rosco_closed_loop.png")
    json_path = os.path.join(args.out, "summary.json")
    write_csv(ts, csv_path)
    title = f"ROSCO NREL-5MW closed loop: {plant.describe()}\nwind: {wind.describe()}"
    if event is not None:
        plot_transient(ts, png_path, event, title=f"{title}; {event.describe()}")
    else:
        plot_run(ts, png_path, title=title)
    with open(json_path, "w") as fh:
        json.dump(summary, fh, indent=2)
    print(f"plant: {plant.describe()}")
    print(f"wind: {wind.describe()}")
    print(format_summary(summary))
    print(f"wrote {csv_path}, {png_path}, {json_path}")
    return 0
