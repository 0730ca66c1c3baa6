#!/usr/bin/env python3
"""Time-step error of the paper case under each integrator (docs/time_step.md).

Runs `drivetrain simulate` on the paper's case (100 rad/s, 100 N.m, roller
bearings; 0.5 s recorded after 0.5 s) with Newmark and generalized-alpha at
several steps, and compares every output with a Newmark run at dt/8: the
fluctuating part (mean removed) low-passed at --split-hz (the mesh line at
795.8 Hz inside), as RMS of the difference over RMS of the reference, and the
part above the split the same way. Prints a table; the CPU time of each run
is its own `simulate` process time.

Usage: scripts/integrator_accuracy.py [--bin target/release/drivetrain] [--split-hz 1000]
"""

import argparse
import csv
import os
import resource
import subprocess
import sys
import tempfile

import numpy as np

OUTPUTS = ["node30_y_m", "node34_x_m", "mesh_force_n", "generator_shaft_torque_n_m"]


def run(binary, dt, integrator, out):
    args = [binary, "--torque", "100", "--bearings", "roller", "simulate", "--speed", "100", "--t-end", "1.0",
            "--keep-last", "0.5", "--dt", repr(dt), "--nodes", "30,34", "--dofs", "x,y", "--integrator", integrator,
            "--out", out]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    with open(out) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    return {h: data[:, i] for i, h in enumerate(head)}, after.ru_utime - before.ru_utime


def bands(t, x, t_ref, split_hz):
    """x on the common grid of 1e-5 s multiples in the window (every run
    samples them exactly), mean removed, split at split_hz."""
    grid = np.arange(np.ceil(t_ref[0] / 1e-5 - 1e-6), np.floor(t_ref[-1] / 1e-5 + 1e-6) + 1) * 1e-5
    idx = np.rint((grid - t[0]) / (t[1] - t[0])).astype(int)
    assert np.allclose(t[idx], grid, rtol=0, atol=1e-9), "the runs do not share the 1e-5 s grid"
    x = x[idx] - x[idx].mean()
    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(len(x), 1e-5)
    low, high = spec.copy(), spec.copy()
    low[f > split_hz] = 0
    high[f <= split_hz] = 0
    return np.fft.irfft(low, len(x)), np.fft.irfft(high, len(x))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(os.path.dirname(__file__), "..", "target", "release", "drivetrain"))
    ap.add_argument("--split-hz", type=float, default=1000.0)
    ap.add_argument("--dt", type=float, default=1e-5)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ref, ref_cpu = run(a.bin, a.dt / 8, "newmark", os.path.join(tmp, "ref.csv"))
        t_ref = ref["time_s"]
        ref_b = {o: bands(t_ref, ref[o], t_ref, a.split_hz) for o in OUTPUTS}
        cases = [(a.dt, "newmark"), (a.dt / 2, "newmark"), (a.dt / 4, "newmark")]
        cases += [(a.dt, f"generalized-alpha:{r}") for r in (0.9, 0.8, 0.6, 0.3)]
        cases += [(a.dt / 2, "generalized-alpha:0.8"), (a.dt / 4, "generalized-alpha:0.8")]
        print(f"reference: newmark at dt = {a.dt / 8:g} s ({ref_cpu:.1f} s CPU); split at {a.split_hz:g} Hz")
        print("| integrator | dt [s] | CPU [s] | " + " | ".join(f"{o} below / above [%]" for o in OUTPUTS) + " |")
        print("|---|---|---|" + "---|" * len(OUTPUTS))
        for dt, integ in cases:
            r, cpu = run(a.bin, dt, integ, os.path.join(tmp, "run.csv"))
            cells = []
            for o in OUTPUTS:
                lo, hi = bands(r["time_s"], r[o], t_ref, a.split_hz)
                rlo, rhi = ref_b[o]
                e_lo = 100 * np.sqrt(np.mean((lo - rlo) ** 2) / np.mean(rlo ** 2))
                e_hi = 100 * np.sqrt(np.mean((hi - rhi) ** 2) / np.mean(rhi ** 2))
                cells.append(f"{e_lo:.2f} / {e_hi:.0f}")
            print(f"| {integ} | {dt:g} | {cpu:.1f} | " + " | ".join(cells) + " |")
            sys.stdout.flush()
        # Each scheme against itself: the change of each band per halving of
        # dt (a converging band shrinks by 4 per halving).
        print("\nself-convergence: RMS change of each band between dt and dt/2, over the dt/2 run's RMS [%]")
        print("| integrator | dt [s] | " + " | ".join(f"{o} below / above [%]" for o in OUTPUTS) + " |")
        print("|---|---|" + "---|" * len(OUTPUTS))
        for integ in ("newmark", "generalized-alpha:0.8", "generalized-alpha:0.5"):
            runs = [run(a.bin, a.dt / 2 ** k, integ, os.path.join(tmp, f"s{k}.csv"))[0] for k in range(4)]
            for k in range(3):
                cells = []
                for o in OUTPUTS:
                    lo0, hi0 = bands(runs[k]["time_s"], runs[k][o], t_ref, a.split_hz)
                    lo1, hi1 = bands(runs[k + 1]["time_s"], runs[k + 1][o], t_ref, a.split_hz)
                    c_lo = 100 * np.sqrt(np.mean((lo0 - lo1) ** 2) / np.mean(lo1 ** 2))
                    c_hi = 100 * np.sqrt(np.mean((hi0 - hi1) ** 2) / np.mean(hi1 ** 2))
                    cells.append(f"{c_lo:.2f} / {c_hi:.1f}")
                print(f"| {integ} | {a.dt / 2 ** k:g} | " + " | ".join(cells) + " |")
                sys.stdout.flush()


if __name__ == "__main__":
    main()
