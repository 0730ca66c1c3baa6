"""200 load/simulate/unload cycles of the FMU's library in one process (issue 9): the
library is unmapped after every unload, no thread survives an instance, RSS stays flat
(medians over 30 cycles at the start and the end: single samples are noisy).

Run in a fresh interpreter, so that no other test's reference keeps the library loaded."""

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(r"""
    import re, sys, time
    import fmpy
    from fmpy.fmi2 import FMU2Slave
    fmu = sys.argv[1]
    md = fmpy.read_model_description(fmu)
    d = fmpy.extract(fmu)
    reals = [v.valueReference for v in md.modelVariables if v.type == "Real" and v.causality == "output"]
    so = f"{d}/binaries/linux64/{md.coSimulation.modelIdentifier}.so"
    def status():
        st = open("/proc/self/status").read()
        return int(re.search(r"Threads:\s+(\d+)", st).group(1)), int(re.search(r"VmRSS:\s+(\d+)", st).group(1)) / 1024
    threads0, _ = status()
    mapped, rss = [], []
    for i in range(200):
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"i{i}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([1], [100.0])
        s.exitInitializationMode()
        for k in range(2):
            s.doStep(k * 0.005, 0.005)
        s.getReal(reals)
        s.terminate()
        s.freeInstance()  # fmpy unloads the library here
        mapped.append(so in open("/proc/self/maps").read())
        t, r = status()
        # A joined thread can still be counted for a moment while the kernel
        # finishes its exit (the join wakes at the tid clear, before the
        # task leaves the group): a lasting thread stays, that one goes.
        for _ in range(200):
            if t == threads0:
                break
            time.sleep(0.01)
            t, r = status()
        assert t == threads0, f"cycle {i}: {t} threads 2 s after the unload, {threads0} before the first load"
        rss.append(r)
    # RSS of one moment moves by a few MB either way as the allocator
    # returns and takes pages (seen between cycles 20 and 200 of one library:
    # -3.9 to +5.7 MB, no trend across repeated runs); the medians of cycles 11-40 and
    # 171-200 are steadier (measured 0.3-2.2 MB apart), and a leak of 35 kB
    # per load still shows as 5.6 MB.
    a, b = sorted(rss[10:40])[15], sorted(rss[170:200])[15]
    print(f"still mapped after unload: {sum(mapped)} of 200; threads {threads0}; RSS median of cycles 11-40 {a:.1f} MB, "
          f"of 171-200 {b:.1f} MB (single samples {rss[19]:.1f} and {rss[-1]:.1f} MB)")
    assert not any(mapped), "the library stays mapped after dlclose"
    assert b - a < 5.0, f"RSS grew {b - a:.1f} MB (medians) over 160 cycles"
""")


def test_load_unload_200_cycles(fmu_path):
    r = subprocess.run([sys.executable, "-c", SCRIPT, fmu_path], capture_output=True, text=True, timeout=600)
    print(r.stdout)
    assert r.returncode == 0, r.stdout + r.stderr
