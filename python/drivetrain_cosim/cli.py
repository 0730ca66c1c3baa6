"""``python -m drivetrain_cosim <subcommand>``; subcommand ``rosco``."""

from __future__ import annotations

import argparse
import json
import os
import sys

from .plants import FmuPlant, RigidPlant
from .plotting import plot_run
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
    r.add_argument("--progress", action="store_true", help="print progress during the run")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        wind = parse_wind(args.wind, args.t_end, args.dt)
        if args.fmu:
            main_bearings = [int(k) for k in args.main_bearings.split(",")] if args.main_bearings else None
            plant = FmuPlant(args.fmu, main_bearings=main_bearings)
        else:
            plant = RigidPlant()
        os.makedirs(args.out, exist_ok=True)
        ts, summary = run_closed_loop(plant, wind, t_end=args.t_end, dt=args.dt, workdir=args.out,
                                      settle_from=args.settle_from,
                                      initial_wind=args.init_wind, progress=args.progress)
    except (ValueError, RuntimeError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    csv_path = os.path.join(args.out, "rosco_closed_loop.csv")
    png_path = os.path.join(args.out, "rosco_closed_loop.png")
    json_path = os.path.join(args.out, "summary.json")
    write_csv(ts, csv_path)
    plot_run(ts, png_path, title=f"ROSCO NREL-5MW closed loop: {plant.describe()}\nwind: {wind.describe()}")
    with open(json_path, "w") as fh:
        json.dump(summary, fh, indent=2)
    print(f"plant: {plant.describe()}")
    print(f"wind: {wind.describe()}")
    print(format_summary(summary))
    print(f"wrote {csv_path}, {png_path}, {json_path}")
    return 0
