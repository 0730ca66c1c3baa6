"""The Windows DLL in every FMU (issue 23), run under Wine.

scripts/build-fmu cross-builds binaries/win64/<modelIdentifier>.dll from
Debian packages and records the outcome in target/win64-status; these tests
run when it says "built" and are skipped with its reason otherwise.
tests/windows/harness.c is compiled twice, with gcc (dlopen of the Linux
library) and with mingw-w64 (LoadLibraryW of the DLL), and both run the same
calls on the same FMU extracted into a folder whose name has spaces and
non-ASCII characters: every output of every step as a hex float, a state
saved, serialized, restored and repeated bit for bit, an illegal call
sequence, a NaN input and a corrupt state refused with the instance still
stepping, and the library unloaded (gone from the process) and loaded again.

The two platforms' outputs are not bit-identical: they differ from the first
step by up to a few 1e-9 of each output's largest magnitude. That is the size
of the Linux library's own response to a one-ulp change of the first input
(measured beside it in the same test), i.e. rounding, consistent with the two
C runtimes' math libraries (glibc, msvcrt) differing in the last bit of exp,
sin and cos; it is not traced further. The test bounds the platform
difference by 10 times that response."""

import os
import shutil
import subprocess
import urllib.parse
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from conftest import REPO
from test_binary import FMI2_FUNCTIONS, MAX_SIZE

STATUS = REPO / "target" / "win64-status"
HARNESS = REPO / "tests" / "windows" / "harness.c"
SHIM = REPO / "tests" / "windows" / "bcryptprimitives_shim.c"
# What a DLL built for Windows 10 may import: the system's own libraries.
SYSTEM_DLLS = {"kernel32.dll", "ntdll.dll", "userenv.dll", "ws2_32.dll", "msvcrt.dll", "bcryptprimitives.dll",
               "advapi32.dll", "api-ms-win-core-synch-l1-2-0.dll"}
FMUS = {
    "speed": ("DRIVETRAIN_FMU", "GearedDrivetrain.fmu", {"input_speed": 100.0, "input_torque": 100.0}),
    "planetary torque": ("DRIVETRAIN_PLANETARY_TORQUE_FMU", "NREL5MW_planetary_Torque.fmu",
                         {"rotor_torque": 4.18e6, "generator_torque": 4.18e6 / 97.0, "initial_rotor_speed": 1.2671}),
    # The rotor is another slave of the same DLL.
    "rotor": ("DRIVETRAIN_ROTOR_FMU", "NREL5MW_Rotor.fmu", {"wind_speed": 11.4, "rotor_speed": 1.2671, "blade_pitch": 0.02}),
}


def _status():
    return STATUS.read_text().strip() if STATUS.is_file() else "not built: scripts/build-fmu has not run"


pytestmark = pytest.mark.skipif(_status() != "built", reason=f"win64 DLL {_status()}")


def fmu_path(key):
    env, name, _ = FMUS[key]
    return Path(os.environ.get(env, REPO / name))


@pytest.fixture(scope="module")
def harnesses(tmp_path_factory):
    d = tmp_path_factory.mktemp("harness")
    for tool in ("gcc", "x86_64-w64-mingw32-gcc", "wine"):
        assert shutil.which(tool), f"{tool} not found (scripts/test installs it)"
    subprocess.run(["gcc", "-O2", "-Wall", "-Werror", "-o", d / "harness", HARNESS, "-ldl", "-lm"], check=True)
    subprocess.run(["x86_64-w64-mingw32-gcc", "-O2", "-Wall", "-Werror", "-o", d / "harness.exe", HARNESS, "-lshell32"],
                   check=True)
    # Test-only stand-in for Windows 10's ProcessPrng, which Wine 8 lacks.
    subprocess.run(["x86_64-w64-mingw32-gcc", "-O2", "-shared", "-o", d / "bcryptprimitives.dll", SHIM, "-ladvapi32"],
                   check=True)
    return d


@pytest.fixture(scope="module")
def wine_env(tmp_path_factory):
    # A prefix of the project's own (created on the first run, a few seconds);
    # no .NET or HTML engine is asked for.
    prefix = REPO / "target" / "wineprefix"
    return dict(os.environ, WINEDEBUG="-all", WINEPREFIX=str(prefix), WINEDLLOVERRIDES="bcryptprimitives=n,b;mscoree=;mshtml=")


def extract(fmu, tmp_path):
    # Spaces and non-ASCII characters in the resources path, on both platforms.
    d = tmp_path / "FMU folder é €"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
    return d


def harness_args(md, d, windows, inputs, nudge=False):
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    vr = {v.name: v.valueReference for v in md.modelVariables}
    mid = md.coSimulation.modelIdentifier
    res = str(d / "resources")
    if windows:
        lib = "Z:" + str(d / "binaries" / "win64" / f"{mid}.dll").replace("/", "\\")
        uri = "file:///Z:" + urllib.parse.quote(res)
    else:
        lib = str(d / "binaries" / "linux64" / f"{mid}.so")
        uri = "file://" + urllib.parse.quote(res)
    pairs = []
    for k, (name, value) in enumerate(inputs.items()):
        if nudge and k == 0:
            value = float(np.nextafter(value, 2 * value))
        pairs.append(f"{vr[name]}={value!r}")
    return [lib, uri, md.guid, "20", "0.01", ",".join(map(str, outs))] + pairs


def parse(stdout):
    return np.array([[float.fromhex(x) for x in line.split()[2:]] for line in stdout.splitlines() if line.startswith("step ")])


def test_every_fmu_has_both_platforms():
    for env, name in [("DRIVETRAIN_FMU", "GearedDrivetrain.fmu"), ("DRIVETRAIN_TORQUE_FMU", "GearedDrivetrainTorque.fmu"),
                      ("DRIVETRAIN_NREL5MW_TORQUE_FMU", "NREL5MW_parallel_Torque.fmu"),
                      ("DRIVETRAIN_PLANETARY_FMU", "NREL5MW_planetary.fmu"),
                      ("DRIVETRAIN_PLANETARY_TORQUE_FMU", "NREL5MW_planetary_Torque.fmu"),
                      ("DRIVETRAIN_ROTOR_FMU", "NREL5MW_Rotor.fmu")]:
        path = Path(os.environ.get(env, REPO / name))
        mid = read_model_description(str(path)).coSimulation.modelIdentifier
        names = zipfile.ZipFile(path).namelist()
        assert f"binaries/linux64/{mid}.so" in names and f"binaries/win64/{mid}.dll" in names, (path, names)


def test_the_dll_exports_the_fmi_functions_and_imports_only_system_dlls(tmp_path):
    d = extract(fmu_path("speed"), tmp_path)
    dll = d / "binaries" / "win64" / "GearedDrivetrain.dll"
    dump = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", dll], capture_output=True, text=True, check=True).stdout
    imports = {line.split("DLL Name:")[1].strip().lower() for line in dump.splitlines() if "DLL Name:" in line}
    assert imports and imports <= SYSTEM_DLLS, imports - SYSTEM_DLLS
    # The export table: exactly the 34 FMI 2.0 functions, nothing of Rust's.
    table = dump.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0]
    exports = {line.split("]", 1)[1].strip() for line in table.strip().splitlines()}
    assert exports == FMI2_FUNCTIONS, exports ^ FMI2_FUNCTIONS
    assert dll.stat().st_size < MAX_SIZE, dll.stat().st_size


@pytest.mark.parametrize("key", sorted(FMUS))
def test_the_windows_dll_under_wine_runs_as_the_linux_library(key, harnesses, wine_env, tmp_path):
    fmu = fmu_path(key)
    md = read_model_description(str(fmu))
    d = extract(fmu, tmp_path)
    inputs = FMUS[key][2]
    lin = subprocess.run([harnesses / "harness"] + harness_args(md, d, False, inputs), capture_output=True, text=True)
    assert lin.returncode == 0, lin.stdout[-2000:] + lin.stderr[-2000:]
    win = subprocess.run(["wine", harnesses / "harness.exe"] + harness_args(md, d, True, inputs), capture_output=True,
                         text=True, errors="replace", env=wine_env, timeout=600)
    assert win.returncode == 0, win.stdout[-2000:] + win.stderr[-2000:]
    for out in (lin.stdout, win.stdout):
        for line in ("restore ok", "doStep before init: 3", "NaN input: 3", "corrupt state: 3", "still steps", "unload ok"):
            assert line in out, (line, out[-1500:])
    a, b = parse(lin.stdout), parse(win.stdout)
    assert a.shape == b.shape and a.shape[0] == 20 and np.all(np.isfinite(b))
    # The Linux library's own response to one ulp of the first input.
    nudged = subprocess.run([harnesses / "harness"] + harness_args(md, d, False, inputs, nudge=True), capture_output=True,
                            text=True, check=True)
    c = parse(nudged.stdout)
    scale = np.abs(a).max(axis=0)
    scale[scale == 0] = 1.0
    platform = float((np.abs(b - a) / scale).max())
    ulp = float((np.abs(c - a) / scale).max())
    identical = np.array_equal(a, b)
    print(f"{key}: Windows (Wine) vs Linux: {'bit-identical' if identical else f'{platform:.2e}'} of each output's "
          f"largest magnitude; the Linux library's response to one ulp of {next(iter(inputs))}: {ulp:.2e}")
    assert identical or platform <= 10 * ulp, (platform, ulp)
