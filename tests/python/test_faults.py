"""Faults inside a plant and Ctrl-C, through Python: the fault-injecting
plant (``kind = "faulty"``) gives a ``capsimo.PlantError`` naming the call
and the time while the interpreter lives on, and a ``KeyboardInterrupt``
reaches the caller of a long run within about a second."""

import json
import threading
import time
from pathlib import Path

import pytest

import capsimo
from conftest import ROOT, SHARED_CACHE, assert_same_simulation


def faulty(tmp_path, kind, after_s, slow_s=0.02):
    path = tmp_path / f"{kind}.toml"
    path.write_text(
        f'kind = "faulty"\nwraps = "{ROOT / "plants" / "compact-combined.toml"}"\n\n'
        f'[fault]\nkind = "{kind}"\nafter_s = {after_s}\nslow_s_per_call = {slow_s}\n'
    )
    return path


@pytest.mark.parametrize(
    "kind, says",
    [("panic", "panicked in `advance` at t = "), ("nan", "`fuel_flow` = NaN at t = ")],
)
def test_a_faulty_plant_is_a_python_exception_and_the_interpreter_lives_on(tmp_path, kind, says):
    healthy = ROOT / "plants" / "compact-combined.toml"
    before = capsimo.simulate(healthy, "nedc")
    plant = faulty(tmp_path, kind, 30.0)
    with pytest.raises(capsimo.PlantError, match="t = ") as err:
        capsimo.simulate(plant, "nedc")
    assert says in str(err.value)
    # Still alive: the healthy plant runs the whole cycle (1180 s) as it did
    # before the fault, bit for bit.
    after = capsimo.simulate(healthy, "nedc")
    assert len(after.trajectory["t"]) == 1181 and after.trajectory["t"][-1] > 1179.99
    assert_same_simulation(after, before)


def test_keyboard_interrupt_reaches_the_caller_of_a_long_map_generation(tmp_path, ctrl_c):
    plant = faulty(tmp_path, "slow", 0.0)
    out = tmp_path / "maps.h5"
    ctrl_c.after(1.0)
    with pytest.raises(KeyboardInterrupt):
        capsimo.generate_maps(plant, output=out)
    assert ctrl_c.since() < 3.0, f"stopped only {ctrl_c.since():.1f} s after Ctrl-C"
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]


def combined_study(dp_grid: str, sweep: str = "") -> str:
    """The combined reference plant on JP 10-15 from 30 degC, DP grid `dp_grid`
    (lines of [dp]), then `sweep`."""
    return (
        f'name = "ctrl-c"\ncycle = "jp_10_15"\n\n[[plant]]\nname = "combined"\n'
        f'file = "{ROOT / "plants" / "compact-combined.toml"}"\n\n[[case]]\nname = "cold"\nt0_c = 30.0\n\n'
        f"[dp]\n{dp_grid}\n{sweep}"
    )


# A DP of about a minute on this plant and cycle (401 soc x 9 coolant
# states, 15 x 15 controls; the suite's sweeps use 21 x 5, 7 x 7): it is
# still running when Ctrl-C comes.
LONG_DP = "soc_points = 401\ncoolant_points = 9\nice_torque_points = 15\nem2_force_points = 15"


def left_behind(folder):
    """Temporary files anywhere below `folder`."""
    return [p for p in folder.rglob("*") if ".tmp" in p.name]


@pytest.mark.parametrize("stage", ["maps", "dp"])
def test_keyboard_interrupt_stops_a_run_in_its_maps_or_its_dp_and_writes_nothing(tmp_path, ctrl_c, stage):
    # "maps": an empty map cache, Ctrl-C as the maps are generated; "dp":
    # the suite's cached maps, Ctrl-C as the DP starts.
    cache = tmp_path / "cache" if stage == "maps" else SHARED_CACHE
    study = tmp_path / "study.toml"
    study.write_text(combined_study(LONG_DP))
    out = tmp_path / "results.h5"
    stages = []

    def progress(s, what):
        stages.append(s)
        if s == stage and ctrl_c.sent is None:
            ctrl_c.press()

    with pytest.raises(KeyboardInterrupt):
        capsimo.run(study, output=out, cache_dir=cache, progress=progress)
    # The call returns once the run has stopped: nothing goes on behind it.
    assert ctrl_c.since() < 3.0, f"stopped only {ctrl_c.since():.1f} s after Ctrl-C"
    assert stage in stages and stages[-1] == ("map" if stage == "maps" else stage), stages
    assert not out.exists(), "no results file"
    assert not left_behind(tmp_path), left_behind(tmp_path)
    if stage == "maps":
        assert not cache.exists() or list(cache.iterdir()) == [], "no map cache entry, whole or partial"


def test_keyboard_interrupt_stops_a_sweep_and_keeps_its_finished_variants(tmp_path, ctrl_c):
    # Two variants: a coarse DP of about a second, then LONG_DP. Ctrl-C once
    # the first has its record, as the second runs.
    coarse = "soc_points = 21\ncoolant_points = 5\nice_torque_points = 7\nem2_force_points = 7"
    sweep = (
        '[sweep]\nmode = "zip"\n"dp.soc_points" = [21, 401]\n"dp.coolant_points" = [5, 9]\n'
        '"dp.ice_torque_points" = [7, 15]\n"dp.em2_force_points" = [7, 15]\n'
    )
    study = tmp_path / "sweep.toml"
    study.write_text(combined_study(coarse, sweep))
    out = tmp_path / "out"
    first = {}
    stop_watching = threading.Event()

    def watch():
        # The first variant's record, as soon as it is there (within 10 min).
        deadline = time.monotonic() + 600
        while not stop_watching.is_set() and time.monotonic() < deadline:
            done = list(out.glob("variants/*/result.json"))
            if done:
                first.update(path=done[0], mtime=done[0].stat().st_mtime_ns)
                ctrl_c.press()
                return
            stop_watching.wait(0.02)

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            capsimo.sweep(study, out, cache_dir=SHARED_CACHE)
    finally:
        stop_watching.set()
        watcher.join()
    assert ctrl_c.since() < 3.0, f"stopped only {ctrl_c.since():.1f} s after Ctrl-C"
    # The finished variant is kept as it was; the stopped one left no record
    # (a re-run redoes it) and no results; the sweep wrote no table.
    plan = capsimo._capsimo.sweep_plan(study, out)
    assert [v["parameters"]["dp.soc_points"] for v in plan] == [21, 401]
    assert [v["done"] for v in plan] == [True, False]
    assert first["path"].parent == Path(plan[0]["folder"])
    assert first["path"].stat().st_mtime_ns == first["mtime"]
    record = json.loads(first["path"].read_text())
    assert record["error"] is None and len(record["cases"]) == 1
    stopped = Path(plan[1]["folder"])
    assert not (stopped / "result.json").exists() and not (stopped / "results.h5").exists()
    assert not (out / "sweep.csv").exists() and not (out / "sweep.h5").exists()
    assert not left_behind(out), left_behind(out)
