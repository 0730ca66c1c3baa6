"""Many instances per process: interleaving, freeing one, and instantiate/free cycles."""

import gc

import numpy as np
import pytest

import re

from conftest import H, OUTPUTS, Logger, assert_close_columns

EXACT = 1e-12
A_SETUP = dict(params={}, inputs={"input_speed": 100.0, "input_torque": 0.0})
B_SETUP = dict(params={"bearing_model": 2, "mesh_stiffness_model": 2}, inputs={"input_speed": 80.0, "input_torque": 100.0})


CHANGE_AT = 10
B_CHANGE = {"input_torque": 50.0, "input_speed": 90.0}


def _solo(fmu, setup, n, change=None):
    with fmu.new(**setup) as inst:
        ys = []
        for k in range(n):
            inst.step(H)
            ys.append(inst.get(OUTPUTS))
            if change and k == CHANGE_AT:
                inst.set(change)
    return np.array(ys)


def test_interleaved_instances_equal_solo_runs(fmu):
    n = 20
    solo_a = _solo(fmu, A_SETUP, n)
    solo_b = _solo(fmu, B_SETUP, n, B_CHANGE)
    # the same setup twice plus a different one, all stepped in lock-step
    with fmu.new(**A_SETUP) as a1, fmu.new(**B_SETUP) as b, fmu.new(**A_SETUP) as a2:
        ya1, yb, ya2 = [], [], []
        for k in range(n):
            a1.step(H)
            b.step(H)
            ya1.append(a1.get(OUTPUTS))
            a2.step(H)
            yb.append(b.get(OUTPUTS))
            ya2.append(a2.get(OUTPUTS))
            if k == CHANGE_AT:  # input changes on one instance must not leak into the others
                b.set(B_CHANGE)
    assert_close_columns(np.array(ya1), solo_a, EXACT, "instance a1 vs solo")
    assert_close_columns(np.array(ya2), solo_a, EXACT, "instance a2 vs solo")
    assert_close_columns(np.array(yb), solo_b, EXACT, "instance b vs solo")
    assert not np.allclose(solo_a, solo_b), "the two setups must differ for this test to mean anything"


def test_second_instance_keeps_working_after_first_is_freed(fmu):
    n = 16
    solo = _solo(fmu, B_SETUP, n)
    first = fmu.new(**A_SETUP)
    second = fmu.new(**B_SETUP)
    _, y1 = second.run((n // 2, H))
    first.run((3, H))
    first.slave.terminate()
    first.free()
    _, y2 = second.run((n // 2, H))
    assert_close_columns(np.vstack([y1, y2]), solo, EXACT, "second instance across the first's free")
    # a third instance made after the free works as well
    with fmu.new(**A_SETUP) as third:
        third.run((2, H))
    second.slave.terminate()
    second.free()


def _rss_kb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def _live_instances(fmu):
    """Instances of the session's library copy still allocated, from the count
    fmi2Instantiate logs (this probe instance excluded)."""
    log = Logger()
    probe = fmu.new(initialize=False, logger=log, logging_on=True)
    probe.free()
    counts = [int(m.group(1)) for _, _, msg in log.messages
              if (m := re.match(r"fmi2Instantiate: (\d+) live instance\(s\) of this library", msg))]
    assert counts, log.messages
    return counts[-1] - 1


def test_1000_instantiate_free_cycles_without_memory_growth(fmu):
    """1000 fmi2Instantiate/fmi2FreeInstance cycles, and 100 full cycles (initialise, one
    step, terminate, free), on one loaded library. RSS is compared after a warm-up
    (allocator arenas and lazily initialised library state settle in the first cycles).
    RSS is allocator-noisy (a few MB) and an instance holds only hundreds of kB, so
    RSS alone cannot see one leaked instance; the library's own count of live
    instances (logged by fmi2Instantiate) must be back where it was. The 20 MB RSS
    bound catches what the count cannot: memory an instance leaves behind."""
    slave = fmu.slave("cycles")

    def bare():
        slave.instantiate()
        assert slave.component
        slave.fmi2FreeInstance(slave.component)

    def full():
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-4)
        slave.terminate()
        slave.fmi2FreeInstance(slave.component)

    # an instance that lives through all the cycles, stepped between them
    solo = _solo(fmu, A_SETUP, 22)
    alive = fmu.new(**A_SETUP)
    y_alive = []

    live0 = _live_instances(fmu)
    for _ in range(50):
        bare()
    for _ in range(10):
        full()
    gc.collect()
    rss0 = _rss_kb()
    for k in range(1000):
        bare()
        if k % 50 == 0:
            alive.step(H)
            y_alive.append(alive.get(OUTPUTS))
    gc.collect()
    rss1 = _rss_kb()
    for k in range(100):
        full()
        if k % 50 == 0:
            alive.step(H)
            y_alive.append(alive.get(OUTPUTS))
    gc.collect()
    rss2 = _rss_kb()
    # Exact, where RSS cannot be: one instance not freed in the 1160 cycles fails this.
    assert _live_instances(fmu) == live0, f"{_live_instances(fmu) - live0} instance(s) leaked by the cycles"
    alive.free()
    assert_close_columns(np.array(y_alive), solo, EXACT, "instance alive during the cycles")
    grow_bare = (rss1 - rss0) / 1024
    grow_full = (rss2 - rss1) / 1024
    print(f"RSS: {rss0} kB -> {rss1} kB after 1000 bare cycles -> {rss2} kB after 100 full cycles")
    assert grow_bare < 20, f"RSS grew by {grow_bare:.1f} MB over 1000 instantiate/free cycles"
    assert grow_full < 20, f"RSS grew by {grow_full:.1f} MB over 100 full cycles"
    # the library still serves a new instance
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
    slave.terminate()
    slave.freeInstance()
