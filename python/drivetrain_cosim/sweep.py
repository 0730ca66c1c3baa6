"""Load-case sweeps on Dask: every case of a table run once, written at once.

Results layout (``out/``)::

    cases/<case_id>.parquet   one file per finished case: its time series,
                              the case's fields and summary in the schema
                              metadata (key ``drivetrain_case``)

A case file appears atomically (written under a temporary name in the same
folder, then ``os.replace``), so a file that exists is complete. A sweep
therefore resumes by skipping the cases whose file exists; a case a lost
worker was running is recomputed by Dask on another worker (the scheduler
retries it) and, whichever run finishes, lands in the same one file:
nothing is lost and nothing is counted twice. On a real cluster, point
``--scheduler`` at its scheduler (``tcp://host:8786``) and ``--out`` at
storage every worker mounts (NFS, a parallel file system).
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

from .loadcase import LoadCase, run_case, tmp_path_next_to

#: Parquet schema-metadata key holding the case and its summary (JSON).
META_KEY = b"drivetrain_case"


def case_path(out_dir: str, case: LoadCase) -> str:
    return os.path.join(out_dir, "cases", f"{case.case_id}.parquet")


def write_case(path: str, case: LoadCase, columns: dict, summary: dict) -> None:
    """The case's time series as Parquet, its fields and summary in the
    schema metadata; atomic (see the module docs)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({k: np.asarray(v, dtype=float) for k, v in columns.items()})
    meta = {"case": case.as_dict(), "case_id": case.case_id, "summary": summary}
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, default=float).encode()})
    tmp = tmp_path_next_to(path)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def read_case(path: str):
    """(columns as a pandas DataFrame, metadata dict) of a case file."""
    import pyarrow.parquet as pq

    t = pq.read_table(path)
    meta = json.loads(t.schema.metadata[META_KEY])
    return t.to_pandas(), meta


def read_meta(path: str) -> dict:
    import pyarrow.parquet as pq

    return json.loads(pq.read_schema(path).metadata[META_KEY])


def run_and_write(case_fields: dict, out_dir: str) -> dict:
    """The task a worker runs: one case, written to its file. Returns the
    case id, wall time, the worker's process id and its peak resident
    memory so far [MB] (for the records and the scale figures)."""
    import resource

    case = LoadCase.from_dict(case_fields)
    path = case_path(out_dir, case)
    t0 = time.perf_counter()
    columns, summary = run_case(case)
    write_case(path, case, columns, summary)
    # ru_maxrss is in KiB on Linux.
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"case_id": case.case_id, "wall_s": time.perf_counter() - t0, "pid": os.getpid(), "peak_rss_mb": peak_mb}


def pending(cases, out_dir: str) -> list:
    """The cases without a result file (a resumed sweep runs only these)."""
    return [c for c in cases if not os.path.exists(case_path(out_dir, c))]


def run_sweep(cases, out_dir: str, scheduler: str | None = None, n_workers: int | None = None,
              progress: bool = True, client=None) -> dict:
    """Runs every case of ``cases`` that has no result in ``out_dir`` on
    Dask: the cluster at ``scheduler``, else a new ``LocalCluster`` of
    ``n_workers`` single-threaded worker processes (default: one per core).
    Returns {"ran": [...], "skipped": n, "wall_s": s, "workers": n}."""
    from distributed import Client, LocalCluster, as_completed

    ids = [c.case_id for c in cases]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"the case table repeats case(s) {dup}")
    os.makedirs(os.path.join(out_dir, "cases"), exist_ok=True)
    todo = pending(cases, out_dir)
    skipped = len(cases) - len(todo)
    own_cluster = None
    if client is None:
        if scheduler:
            client = Client(scheduler)
        else:
            n = n_workers or os.cpu_count() or 1
            own_cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(own_cluster)
    own_client = own_cluster is not None or scheduler is not None
    t0 = time.perf_counter()
    ran = []
    try:
        workers = len(client.scheduler_info()["workers"])
        # pure=False: a resubmitted case (after a lost worker) is run again,
        # not served from a cache; the file write makes that idempotent.
        futures = [client.submit(run_and_write, c.as_dict(), os.path.abspath(out_dir), pure=False,
                                 key=f"case-{c.case_id}") for c in todo]
        bar = None
        if progress and futures:
            from tqdm import tqdm

            bar = tqdm(total=len(futures), unit="case", desc=f"sweep ({workers} workers)")
        for fut in as_completed(futures):
            ran.append(fut.result())
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
    finally:
        if own_client:
            client.close()
        if own_cluster is not None:
            own_cluster.close()
    return {"ran": ran, "skipped": skipped, "wall_s": time.perf_counter() - t0, "workers": workers}


def dlc12_cases(fmu: str, speeds=None, seeds=(1, 2), duration: float = 600.0, transient: float = 60.0,
                dt: float = 0.01, i_ref: float = 0.14, fmu_parameters: dict | None = None) -> list:
    """IEC 61400-1 DLC 1.2 (power production, normal turbulence): every
    wind bin from cut-in (3 m/s) to cut-out (25 m/s), 2 m/s apart by
    default, ``seeds`` each; ``transient`` seconds of start-up left out of
    the analysis (the file keeps them)."""
    speeds = list(range(4, 25, 2)) if speeds is None else list(speeds)
    params = tuple(sorted((fmu_parameters or {}).items()))
    return [LoadCase(float(v), int(s), duration=duration, i_ref=i_ref, dt=dt, transient=transient, fmu=fmu,
                     fmu_parameters=params) for v in speeds for s in seeds]


#: NREL 5-MW rated and cut-out wind speeds [m/s] (Jonkman et al. 2009, Table 1-1).
RATED_WIND_M_S, CUT_OUT_WIND_M_S = 11.4, 25.0
#: IEC 61400-1 DLC 2.3 and 5.1 wind speeds: V_r - 2, V_r + 2 and V_out [m/s].
EVENT_WIND_SPEEDS_M_S = (RATED_WIND_M_S - 2.0, RATED_WIND_M_S + 2.0, CUT_OUT_WIND_M_S)
#: Defaults of the event tables: 60 s per case, the first 10 s left out of
#: the analysis (the start from the steady operating point settles under
#: turbulence), the event at 30 s, leaving 30 s for the stop.
EVENT_DURATION_S, EVENT_TRANSIENT_S, EVENT_TIME_S = 60.0, 10.0, 30.0


def event_cases(event: str, fmu: str, speeds=EVENT_WIND_SPEEDS_M_S, seeds=(1, 2),
                duration: float = EVENT_DURATION_S, transient: float = EVENT_TRANSIENT_S, dt: float = 0.01,
                i_ref: float = 0.14, fmu_parameters: dict | None = None, event_time: float = EVENT_TIME_S,
                brake_delay: float | None = None) -> list:
    """A transient table: ``event`` ('grid_loss', IEC 61400-1 DLC 2.3, or
    'estop', DLC 5.1) at ``event_time`` in normal turbulence at every wind
    speed of ``speeds`` (default V_r +- 2 m/s and V_out) and seed. IEC asks
    for an extreme operating gust in DLC 2.3; this package has no gust
    model, so both tables use the normal turbulence model (NTM), which is
    DLC 5.1's wind. ``brake_delay`` None: the grid loss stops by pitch
    alone, the emergency stop brakes at the event."""
    params = tuple(sorted((fmu_parameters or {}).items()))
    return [LoadCase(float(v), int(s), duration=duration, i_ref=i_ref, dt=dt, transient=transient, fmu=fmu,
                     fmu_parameters=params, event=event, event_time=event_time, brake_delay=brake_delay)
            for v in speeds for s in seeds]


def dlc23_cases(fmu: str, **kw) -> list:
    """IEC 61400-1 DLC 2.3 (power production with loss of the electrical
    network): :func:`event_cases` with a grid loss."""
    return event_cases("grid_loss", fmu, **kw)


def dlc51_cases(fmu: str, **kw) -> list:
    """IEC 61400-1 DLC 5.1 (emergency shutdown): :func:`event_cases` with
    an emergency stop."""
    return event_cases("estop", fmu, **kw)


def read_cases_csv(path: str, defaults: dict | None = None) -> list:
    """Cases from a CSV with a header naming :class:`LoadCase` fields
    (``wind_speed`` and ``seed`` at least; ``fmu_parameters`` as JSON;
    optional ``event``, ``event_time``, ``brake_delay``); missing fields
    and empty cells from ``defaults``."""
    import csv

    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"{path}: no cases")
    cases = []
    for i, row in enumerate(rows, start=2):
        d = dict(defaults or {})
        d.update({k.strip(): v.strip() for k, v in row.items() if k and v is not None and v.strip() != ""})
        try:
            cases.append(LoadCase.from_dict(d))
        except (ValueError, TypeError) as err:
            raise ValueError(f"{path}:{i}: {err}") from None
    return cases
