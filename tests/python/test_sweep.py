"""Sweeps end to end: `capsimo sweep` (CSV, HDF5, JSON), resume after a
SIGKILL, a failing variant among good ones, and the same sweep on a real
Dask LocalCluster through `capsimo.sweep(..., executor=client)`."""

import concurrent.futures
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest

import capsimo

from conftest import ROOT, SHARED_CACHE, capsimo_bin

# Table 1's combined plant on JP 10-15 with a coarse DP grid; the sweep varies
# criterion weights only, so every variant shares the plant's cached maps.
STUDY = """
name = "sweep-test"
cycle = "jp_10_15"
baseline = "combined/cold"

[[plant]]
name = "combined"
file = "{plants}/compact-combined.toml"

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
{sweep}
"""

WEIGHTS = '"criterion.c3_engine_switch" = [0.0, 1.0, 3.0]\n"criterion.c4_gear_shift" = [0.0, 0.2]\n'


def write_study(folder: Path, sweep: str = WEIGHTS) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "sweep.toml"
    path.write_text(STUDY.format(plants=ROOT / "plants", sweep=sweep))
    return path


def cli(*args, check=True, cwd=None):
    out = subprocess.run([capsimo_bin(), *map(str, args)], capture_output=True, text=True, cwd=cwd)
    if check and out.returncode != 0:
        pytest.fail(f"capsimo {' '.join(map(str, args))} failed ({out.returncode}): {out.stderr.strip()}")
    return out


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The sweep run once by the CLI, 2 variants at a time."""
    folder = tmp_path_factory.mktemp("sweep")
    study = write_study(folder)
    out = folder / "out"
    res = cli("sweep", study, "-o", out, "--json", "--jobs", 2, "--quiet", "--cache-dir", SHARED_CACHE)
    return {"study": study, "out": out, "json": json.loads(res.stdout)}


def test_the_cli_writes_every_variant_to_csv_hdf5_and_json(local):
    j, out = local["json"], local["out"]
    assert j["skipped"] == 0 and j["failed"] == 0
    assert len(j["variants"]) == 6
    params = [v["parameters"] for v in j["variants"]]
    assert params[0] == {"criterion.c3_engine_switch": 0.0, "criterion.c4_gear_shift": 0.0}
    assert params[1] == {"criterion.c3_engine_switch": 0.0, "criterion.c4_gear_shift": 0.2}, "grid: last key fastest"
    for v in j["variants"]:
        assert [(c["plant"], c["case"]) for c in v["cases"]] == [("combined", "cold"), ("combined", "hot")]
        assert v["error"] is None
    table = pd.read_csv(out / "sweep.csv")
    assert len(table) == 12
    assert list(table.columns[:4]) == ["variant", "index", "criterion.c3_engine_switch", "criterion.c4_gear_shift"]
    # The CSV holds the JSON's numbers exactly.
    fuel = [c["fuel_g"] for v in j["variants"] for c in v["cases"]]
    assert table["fuel_g"].tolist() == fuel
    # Weighing starts more never gives more starts (same plant and cycle).
    cold = table[(table["case"] == "cold") & (table["criterion.c4_gear_shift"] == 0.0)]
    starts = cold.sort_values("criterion.c3_engine_switch")["engine_starts"].tolist()
    assert starts == sorted(starts, reverse=True) and starts[0] > starts[-1], starts
    with h5py.File(out / "sweep.h5", "r") as f:
        assert f["table/fuel_g"].attrs["units"] == "g"
        assert f["table/fuel_g"][:].tolist() == fuel
        assert [s.decode() if isinstance(s, bytes) else s for s in f["table/case"][:]][:2] == ["cold", "hot"]
        # Each variant's full results are linked in.
        vid = j["variants"][0]["id"]
        assert f[f"variants/{vid}/cases"] is not None
    assert (out / "plots" / "fuel_l_per_100km_vs_criterion-c3_engine_switch.png").is_file()
    assert not list(out.rglob(".*tmp*")), "no temporary files left"


def records_of(out: Path) -> dict:
    """Each variant's record file: {path: (mtime_ns, record)}."""
    return {p: (p.stat().st_mtime_ns, json.loads(p.read_text())) for p in sorted(out.glob("variants/*/result.json"))}


def outcomes(records) -> list:
    """What a variant's run found, per record in order: its error and each case's
    numbers (everything but the wall times, the DP's speed and where it ran)."""
    return [
        (r["id"], r["error"], [{k: v for k, v in c.items() if k not in TIMES} for c in r["cases"]]) for r in records
    ]


TIMES = {"dp_wall_s", "dp_evaluations_per_s"}


def test_a_rerun_skips_finished_variants(local):
    before = records_of(local["out"])
    res = cli("sweep", local["study"], "-o", local["out"], "--json", "--quiet", "--cache-dir", SHARED_CACHE)
    j = json.loads(res.stdout)
    assert j["skipped"] == 6
    assert [c["fuel_g"] for v in j["variants"] for c in v["cases"]] == [
        c["fuel_g"] for v in local["json"]["variants"] for c in v["cases"]
    ]
    # Not one record was written again.
    assert records_of(local["out"]) == before


def test_a_fresh_rerun_of_the_cli_redoes_every_variant_with_the_same_results(local):
    before = records_of(local["out"])
    assert len(before) == 6
    proc = subprocess.Popen(
        [capsimo_bin(), "sweep", local["study"], "-o", local["out"], "--fresh", "--json", "--jobs", "2", "--quiet",
         "--cache-dir", SHARED_CACHE],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    stdout, stderr = proc.communicate()
    assert proc.returncode == 0, stderr
    j = json.loads(stdout)
    assert j["skipped"] == 0 and j["failed"] == 0
    # Every record is new: written again, by this run's process.
    after = records_of(local["out"])
    assert after.keys() == before.keys()
    for p, (mtime, record) in after.items():
        assert mtime > before[p][0], f"{p} was not written again"
        assert record["ran_on"].rsplit(":", 1)[1] == str(proc.pid), (p, record["ran_on"])
    assert [v["ran_on"] for v in j["variants"]] == [r["ran_on"] for _, r in after.values()]
    # The same optima as the first run (a rerun is deterministic).
    assert outcomes(j["variants"]) == outcomes(local["json"]["variants"])


def test_fresh_in_python_redoes_every_variant_here_and_hands_every_one_to_an_executor(local):
    class Recorder:
        """An executor that records the variant folders handed to it and runs nothing."""

        def __init__(self):
            self.folders = []

        def submit(self, fn, folder, cache):
            self.folders.append(Path(folder))
            done = concurrent.futures.Future()
            done.set_result(None)
            return done

    study, out = local["study"], local["out"]
    folders = {p.parent for p in records_of(out)}
    assert len(folders) == 6
    recorder = Recorder()
    capsimo.sweep(study, out, executor=recorder, cache_dir=SHARED_CACHE)
    assert recorder.folders == [], "every variant is finished"
    capsimo.sweep(study, out, executor=recorder, fresh=True, cache_dir=SHARED_CACHE)
    assert set(recorder.folders) == folders and len(recorder.folders) == 6
    # Run here: every record written again, by this process.
    before = records_of(out)
    table = capsimo.sweep(study, out, jobs=2, fresh=True, cache_dir=SHARED_CACHE)
    after = records_of(out)
    assert after.keys() == before.keys()
    for p, (mtime, record) in after.items():
        assert mtime > before[p][0], f"{p} was not written again"
        assert record["ran_on"].rsplit(":", 1)[1] == str(os.getpid()), (p, record["ran_on"])
    assert outcomes([r for _, r in after.values()]) == outcomes([r for _, r in before.values()])
    assert table["fuel_g"].tolist() == [c["fuel_g"] for v in local["json"]["variants"] for c in v["cases"]]


def test_a_killed_sweep_resumes_without_recomputing_and_ends_equal(local, tmp_path):
    study = write_study(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [capsimo_bin(), "sweep", study, "-o", out, "--quiet", "--cache-dir", SHARED_CACHE],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.time() + 600
    done = []
    while time.time() < deadline and not done:
        done = list(out.glob("variants/*/result.json"))
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended before it was killed: {proc.stderr.read().decode()}")
        time.sleep(0.05)
    assert done, "no variant finished within 10 minutes"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / "sweep.csv").exists(), "the table is written only at the end"
    finished = {p: p.stat().st_mtime_ns for p in out.glob("variants/*/result.json")}
    assert 1 <= len(finished) < 6
    res = cli("sweep", study, "-o", out, "--json", "--quiet", "--cache-dir", SHARED_CACHE)
    j = json.loads(res.stdout)
    assert j["skipped"] == len(finished)
    for p, mtime in finished.items():
        assert p.stat().st_mtime_ns == mtime, f"{p} was recomputed"
    # The same table as the uninterrupted run (the same variants, the same optima).
    a, b = pd.read_csv(out / "sweep.csv"), pd.read_csv(local["out"] / "sweep.csv")
    for col in ("variant", "plant", "case", "fuel_g", "engine_starts", "gear_shifts", "replay_fuel_g"):
        assert a[col].tolist() == b[col].tolist(), col


def test_a_failing_variant_is_recorded_and_the_others_go_on(tmp_path):
    # A 5 t car on US06 (3.8 m/s^2, 129 km/h) with 144 kW: it cannot follow.
    sweep = 'mode = "zip"\n"combined.vehicle.mass_kg" = [1530.0, 5000.0]\ncycle = ["jp_10_15", "us06"]\n'
    study = write_study(tmp_path, sweep)
    res = cli("sweep", study, "-o", tmp_path / "out", "--json", "--quiet", "--cache-dir", SHARED_CACHE, check=False)
    assert res.returncode == 3, res.stderr
    j = json.loads(res.stdout)
    assert j["failed"] == 1
    good, bad = j["variants"]
    assert good["error"] is None and len(good["cases"]) == 2
    assert "cannot follow" in bad["error"] and bad["cases"] == []
    table = pd.read_csv(tmp_path / "out" / "sweep.csv")
    assert len(table) == 3
    assert table["error"].fillna("").str.contains("cannot follow").sum() == 1


def test_the_same_sweep_on_a_dask_cluster_gives_the_same_fuel_bit_for_bit(local, tmp_path):
    distributed = pytest.importorskip("distributed")
    study = write_study(tmp_path)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        table = capsimo.sweep(study, tmp_path / "out", executor=client, cache_dir=SHARED_CACHE)
        # The tasks ran in the worker processes, not here: every record
        # names the process that ran it (HOST:PID), a worker's.
        workers = client.run(os.getpid)
        assert len(workers) == 2 and os.getpid() not in workers.values()
        records = [
            json.loads(p.read_text()) for p in sorted((tmp_path / "out" / "variants").glob("*/result.json"))
        ]
        assert len(records) == len(set(table["variant"]))
        ran_on = {int(r["ran_on"].rsplit(":", 1)[1]) for r in records}
        assert ran_on <= set(workers.values()), (ran_on, workers)
    assert isinstance(table, pd.DataFrame)
    local_table = pd.read_csv(local["out"] / "sweep.csv")
    assert list(table.columns) == list(local_table.columns)
    assert table["variant"].tolist() == local_table["variant"].tolist()
    assert table["fuel_g"].tolist() == local_table["fuel_g"].tolist()
    assert table["engine_starts"].tolist() == local_table["engine_starts"].tolist()
    # Run here again, every variant is finished: the same table.
    again = capsimo.sweep(study, tmp_path / "out", cache_dir=SHARED_CACHE)
    assert np.array_equal(again["fuel_g"].to_numpy(), table["fuel_g"].to_numpy())


def test_bad_sweep_keys_raise_a_study_error_naming_the_key(tmp_path):
    study = write_study(tmp_path, '"combined.battery.capacity" = [5.0]\n')
    with pytest.raises(capsimo.StudyError, match=r'sweep\."combined\.battery\.capacity".*capacity_ah'):
        capsimo.sweep(study, tmp_path / "out")
    res = cli("sweep", study, "-o", tmp_path / "out", check=False)
    assert res.returncode == 1 and 'sweep."combined.battery.capacity"' in res.stderr


def test_emitted_variants_in_a_relative_folder_are_studies_of_their_own(tmp_path):
    study = write_study(tmp_path, '"combined.em2.power_scale" = [0.5, 1.5]\n')
    res = cli("sweep", study, "--emit", "emitted", cwd=tmp_path)
    folders = [Path(line.split("\t")[0]) for line in res.stdout.splitlines()]
    assert len(folders) == 2 and all(f.is_absolute() and f.is_dir() for f in folders), res.stdout
    for f in folders:
        # `capsimo check` validates the study and finds its plant file.
        cli("check", f / "study.toml", cwd="/")
        assert (f / "plants" / "combined.toml").is_file()
