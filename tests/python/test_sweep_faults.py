"""A sweep on a real Dask LocalCluster survives a worker SIGKILLed while its
variant runs (issue 25 item 3), and a soak mixing fault-injecting plants with
healthy variants ends with exactly the healthy ones finished (item 5).

One sweep serves both: healthy variants (the combined car behind a
``kind = "faulty"`` plant with ``fault.kind = "none"``) and four faulty ones —
panic, NaN, never-settles and slow past the call timeout — on two worker
processes. When a worker
is seen executing the variant half-way through the sweep (healthy, with a
finer DP grid so that it runs for seconds), that worker process is
SIGKILLed. The same study run undisturbed, here in this
process, is the reference. ``CAPSIMO_SOAK_VARIANTS=40`` runs the full-size
soak (36 healthy + 4 faulty); the default is 10 (6 + 4, coarse grids).

The slow plant takes 0.5 s a call against the study's ``call_timeout_s =
0.2`` (a wall-time limit per plant call, checked when the call returns), so
it fails at its first call with the limit named.
"""

import concurrent.futures
import json
import os
import re
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import capsimo

from conftest import ROOT, SHARED_CACHE

distributed = pytest.importorskip("distributed")

VARIANTS = int(os.environ.get("CAPSIMO_SOAK_VARIANTS", "10"))

STUDY = """
name = "sweep-faults"
cycle = "jp_10_15"
baseline = "combined/cold"

[[plant]]
name = "combined"
file = "{plant}"
call_timeout_s = 0.2

[dp]
soc_points = 21
coolant_points = 5
ice_torque_points = 7
em2_force_points = 7

[[case]]
name = "cold"
t0_c = 30.0

[[case]]
name = "hot"
t0_c = 100.0

[sweep]
mode = "zip"
{sweep}
"""

FAULTY = """kind = "faulty"
wraps = "{wraps}"

[fault]
kind = "none"
after_s = 0.0
slow_s_per_call = 0.0
"""

# (fault kind, after_s, slow_s_per_call, what its error must say). "slow"
# takes 0.5 s a call against the study's call_timeout_s of 0.2 s: its first
# call fails it (a healthy call takes microseconds).
FAULTS = {
    "panic": (30.0, 0.0, "injected fault: panic"),
    "nan": (30.0, 0.0, "`fuel_flow` = NaN"),
    "never-settles": (0.0, 0.0, "did not settle"),
    "slow": (0.0, 0.5, "over its limit of 0.2 s per call"),
}

# The variant whose worker is killed, half-way through the sweep: healthy,
# with a DP grid fine enough (81 soc points, not 21) to run for some seconds.
KILLED_SOC_POINTS = 81


def plan(n: int) -> list:
    """The sweep's variants, in order: (fault kind, after_s, slow_s, c3 weight,
    DP soc points). Four faulty ones spread over the sweep, the rest healthy
    and distinct by their engine-switch weight; the one half-way has the fine
    DP grid."""
    order = ["panic", "nan", "slow", "never-settles"]
    spots = {round((k + 0.25) * n / len(order)): kind for k, kind in enumerate(order)}
    if len(spots) != len(order) or max(spots) >= n or n // 2 in spots:
        raise ValueError(f"{n} variants: too few for {len(order)} faulty ones apart")
    rows = []
    for i in range(n):
        kind = spots.get(i, "none")
        after, slow = FAULTS[kind][:2] if kind != "none" else (0.0, 0.0)
        c3 = round(0.1 * i, 6)
        rows.append((kind, after, slow, c3, KILLED_SOC_POINTS if i == n // 2 else 21))
    return rows


def write_study(folder: Path, rows: list) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    plant = folder / "faulty.toml"
    plant.write_text(FAULTY.format(wraps=ROOT / "plants" / "compact-combined.toml"))
    lists = [
        ('"combined.fault.kind"', [json.dumps(r[0]) for r in rows]),
        ('"combined.fault.after_s"', [repr(r[1]) for r in rows]),
        ('"combined.fault.slow_s_per_call"', [repr(r[2]) for r in rows]),
        ('"criterion.c3_engine_switch"', [repr(r[3]) for r in rows]),
        ('"dp.soc_points"', [str(r[4]) for r in rows]),
    ]
    sweep = "".join(f"{key} = [{', '.join(values)}]\n" for key, values in lists)
    path = folder / "sweep.toml"
    path.write_text(STUDY.format(plant=plant, sweep=sweep))
    return path


class Spy:
    """The real client, remembering which variant folder each task runs."""

    def __init__(self, client):
        self.client = client
        self.folder_of = {}

    def submit(self, fn, *args, **kwargs):
        future = self.client.submit(fn, *args, **kwargs)
        self.folder_of[future.key] = Path(args[0])
        return future


def executing(dask_worker) -> list:
    """The keys a worker is executing now (run on each worker by client.run)."""
    return [ts.key for ts in dask_worker.state.executing]


def record(folder: Path) -> dict | None:
    path = folder / "result.json"
    return json.loads(path.read_text()) if path.exists() else None


def kill_the_worker_running(client, spy, folder_wanted, sweep_thread, timeout_s=600.0) -> dict:
    """Polls the workers until one executes the variant in `folder_wanted`
    (no record yet), SIGKILLs that worker process; returns what was killed."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not sweep_thread.is_alive():
            pytest.fail("the sweep ended before the worker was killed")
        running = client.run(executing)
        for address, keys in running.items():
            for key in keys:
                if spy.folder_of.get(key) == folder_wanted:
                    pid = client.run(os.getpid, workers=[address])[address]
                    assert record(folder_wanted) is None, "the variant finished before the kill"
                    os.kill(pid, signal.SIGKILL)
                    return {"pid": pid, "address": address, "folder": folder_wanted}
        time.sleep(0.05)
    pytest.fail(f"no worker ran {folder_wanted} within {timeout_s} s")


@pytest.fixture(scope="module")
def soak(tmp_path_factory):
    rows = plan(VARIANTS)
    folder = tmp_path_factory.mktemp("soak")
    study = write_study(folder, rows)
    killed_index = len(rows) // 2
    # Undisturbed: the same study, run here.
    t = time.monotonic()
    reference = capsimo.sweep(study, folder / "reference", jobs=2, cache_dir=SHARED_CACHE)
    reference_wall_s = time.monotonic() - t
    out = folder / "out"
    plan_rows = capsimo._capsimo.sweep_plan(study, os.fspath(out), fresh=False)
    killed_folder = Path(plan_rows[killed_index]["folder"])
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        spy = Spy(client)
        result = {}

        def run():
            try:
                result["table"] = capsimo.sweep(study, out, executor=spy, cache_dir=SHARED_CACHE)
            except BaseException as e:  # handed to the test below
                result["error"] = e

        t = time.monotonic()
        thread = threading.Thread(target=run)
        thread.start()
        killed = kill_the_worker_running(client, spy, killed_folder, thread)
        thread.join(timeout=1800)
        wall_s = time.monotonic() - t
        assert not thread.is_alive(), "the sweep did not end within 30 minutes of the kill"
        if "error" in result:
            raise result["error"]
        workers_after = client.run(os.getpid)
    print(
        f"\nsoak: {VARIANTS} variants ({sum(r[0] == 'none' for r in rows)} healthy), "
        f"Dask with one worker killed {wall_s:.1f} s, undisturbed here {reference_wall_s:.1f} s"
    )
    return {
        "rows": rows,
        "out": out,
        "table": result["table"],
        "reference": reference,
        "killed": killed,
        "workers_after": workers_after,
    }


TIMES = {"dp_wall_s", "dp_evaluations_per_s"}


def test_a_killed_worker_s_variant_is_rerun_and_the_table_equals_an_undisturbed_run(soak):
    table, reference, killed = soak["table"], soak["reference"], soak["killed"]
    # The killed process is gone, a new one took its place (the nanny's).
    with pytest.raises(ProcessLookupError):
        os.kill(killed["pid"], 0)
    assert len(soak["workers_after"]) == 2 and killed["pid"] not in soak["workers_after"].values()
    # The killed variant ran again elsewhere, to the end.
    r = record(killed["folder"])
    assert r is not None and r["error"] is None, r
    assert int(r["ran_on"].rsplit(":", 1)[1]) != killed["pid"], r["ran_on"]
    # The table equals the undisturbed run's, bit for bit (but the DP's times).
    assert list(table.columns) == list(reference.columns)
    healthy = sum(FAULTS.get(r[0], (0, 0, None))[2] is None for r in soak["rows"])
    assert len(table) == 2 * healthy + (VARIANTS - healthy), "two cases per finished variant, one row per failed"
    for col in table.columns:
        if col in TIMES:
            continue
        a, b = table[col].to_numpy(), reference[col].to_numpy()
        if a.dtype.kind == "f":
            assert a.tobytes() == b.tobytes(), col
        else:
            # A call-timeout error says how long the call took (wall time).
            def untimed(x):
                return re.sub(r"took \d+\.\d+ s", "took … s", str(x))

            assert [untimed(x) for x in a] == [untimed(x) for x in b], col
    # No variant folder half-written: no temporary file anywhere, every
    # record complete (both cases, or an error and none), healthy variants
    # with their results file.
    assert not [p for p in soak["out"].rglob("*") if ".tmp" in p.name], "temporary files left"
    folders = sorted((soak["out"] / "variants").iterdir())
    assert len(folders) == VARIANTS
    for f in folders:
        r = record(f)
        assert r is not None and r["version"] == 1, f
        if r["error"] is None:
            assert [(c["plant"], c["case"]) for c in r["cases"]] == [("combined", "cold"), ("combined", "hot")], f
            assert (f / "results.h5").is_file(), f
        else:
            assert r["cases"] == [], f


def test_the_soak_ends_with_exactly_the_healthy_variants_finished_and_each_fault_named(soak):
    rows, out = soak["rows"], soak["out"]
    by_index = {}
    for f in (out / "variants").iterdir():
        r = record(f)
        by_index[r["index"]] = r
    assert sorted(by_index) == list(range(len(rows)))
    for i, (kind, *_rest) in enumerate(rows):
        r = by_index[i]
        assert r["parameters"]["combined.fault.kind"] == kind
        says = FAULTS[kind][2] if kind != "none" else None
        if says is None:
            assert r["error"] is None, (i, kind, r["error"])
            assert len(r["cases"]) == 2
        else:
            assert r["error"] is not None and says in r["error"], (i, kind, r["error"])
    finished = {i for i, r in by_index.items() if r["error"] is None}
    healthy = {i for i, row in enumerate(rows) if FAULTS.get(row[0], (0, 0, None))[2] is None}
    assert finished == healthy
    # The table: a failed variant is one row naming its error, a finished
    # one a row per case without one.
    table = soak["table"]
    errors = table["error"].fillna("")
    assert (errors != "").sum() == len(rows) - len(healthy), table[["variant", "error"]]
    assert np.isfinite(table.loc[errors == "", "fuel_g"].to_numpy()).all()


def test_a_lost_task_is_raised_only_after_every_other_task_ended(tmp_path):
    class Lost(concurrent.futures.Future):
        """A task whose result is waited for, or not."""

        awaited = []

        def result(self, timeout=None):
            Lost.awaited.append(self)
            return super().result(timeout)

    class Executor:
        def __init__(self):
            self.futures = []

        def submit(self, fn, folder, cache):
            f = Lost()
            if not self.futures:
                f.set_exception(RuntimeError("Attempted to run task on 4 different workers (KilledWorker)"))
            else:
                f.set_result(None)
            self.futures.append(f)
            return f

    executor = Executor()
    study = write_study(tmp_path, plan(10))
    with pytest.raises(RuntimeError, match="KilledWorker") as raised:
        capsimo.sweep(study, tmp_path / "out", executor=executor, cache_dir=SHARED_CACHE)
    assert len(executor.futures) == 10
    assert Lost.awaited == executor.futures, "every task is waited for before the first failure is raised"
    assert "1 of 10 variant tasks failed" in "".join(raised.value.__notes__)
