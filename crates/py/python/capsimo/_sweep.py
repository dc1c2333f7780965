"""Design-space sweeps from Python, locally or on any executor (a Dask cluster).

``capsimo.sweep(study, out, executor=None)`` runs every variant of the study's
``[sweep]`` (the same variants, files and resume rule as ``capsimo sweep
STUDY -o OUT``): with no executor here (``jobs`` at a time), with a
``dask.distributed.Client`` or any ``concurrent.futures.Executor`` one task
per unfinished variant. The workers need capsimo installed and ``out`` (a
shared folder), the study's plant files and the map cache reachable at the
same paths. Each task writes its variant's ``result.json``; a variant that
fails records its error and the others go on.

A worker that dies (SIGKILL, out of memory, a lost machine) is Dask's to
handle: the scheduler gives its unfinished tasks to another worker, up to
``distributed.scheduler.allowed-failures`` (default 3) deaths per task, after
which that task's future raises ``KilledWorker``. A killed variant leaves no
record (records are written atomically at its end), so the re-run starts it
afresh. ``sweep`` waits for every task before it raises the first task's
exception, so that the other variants still finish and keep their records.
"""

from __future__ import annotations

import os
from typing import Any

from capsimo import _capsimo


def run_variant(folder: str, cache_dir: str | None = None) -> dict[str, Any]:
    """One variant's task: runs the variant folder ``folder`` (from the plan)."""
    return _capsimo.sweep_variant(folder, cache_dir=cache_dir)


def sweep(
    study: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    executor: Any = None,
    jobs: int = 1,
    fresh: bool = False,
    cache_dir: str | os.PathLike[str] | None = None,
) -> Any:
    """Runs the sweep of ``study`` into ``out``; returns its table.

    The table has the columns of ``out/sweep.csv`` (one row per variant x
    plant x case): a pandas ``DataFrame`` when pandas is installed, else a
    dict of numpy arrays. Finished variants (a previous run's) are skipped
    unless ``fresh``. ``executor``: ``None`` (run here, ``jobs`` variants at
    a time), or an object with ``submit(fn, *args)`` returning futures with
    ``result()`` (``dask.distributed.Client``, ``concurrent.futures``
    executors). Raises ``StudyError`` for a bad ``[sweep]`` (naming the key),
    and a task's own exception (Dask's ``KilledWorker``: its workers died
    more often than ``allowed-failures``) once every other task has ended.
    """
    out = os.fspath(out)
    cache = None if cache_dir is None else os.fspath(cache_dir)
    if executor is None:
        _capsimo.sweep_run(study, out, jobs=jobs, fresh=fresh, cache_dir=cache)
    else:
        plan = _capsimo.sweep_plan(study, out, fresh=fresh)
        futures = [
            executor.submit(run_variant, os.fspath(v["folder"]), cache)
            for v in plan
            if not v["done"]
        ]
        # Every task to its end before raising: a future dropped here would
        # cancel its task (Dask forgets tasks nobody holds).
        failures = []
        for f in futures:
            try:
                f.result()
            except Exception as e:  # noqa: BLE001 (raised below, after the others)
                failures.append(e)
        if failures:
            first = failures[0]
            first.add_note(f"capsimo.sweep: {len(failures)} of {len(futures)} variant tasks failed; the others finished")
            raise first
    columns = _capsimo.sweep_table(study, out)
    try:
        import pandas  # type: ignore[import-untyped]  # (no pandas-stubs in the venv)
    except ImportError:
        import numpy

        return {name: numpy.asarray(values) for name, values in columns.items()}
    return pandas.DataFrame(columns)
