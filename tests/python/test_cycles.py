"""The Python package's view of the shipped cycles matches the CLI's."""

import json
import os
import subprocess
from pathlib import Path

import pytest

import capsimo

ROOT = Path(__file__).resolve().parents[2]


def capsimo_bin() -> str:
    return os.environ.get("CAPSIMO_BIN", str(ROOT / "target" / "release" / "capsimo"))


def test_cycles_match_the_cli():
    from_python = capsimo.cycles()
    out = subprocess.run([capsimo_bin(), "cycles", "--json"], check=True, capture_output=True, text=True)
    from_cli = json.loads(out.stdout)
    assert [c["name"] for c in from_python] == [c["name"] for c in from_cli]
    for p, c in zip(from_python, from_cli):
        for key in ("samples", "duration_s", "distance_km", "max_speed_kmh"):
            assert p[key] == c[key], (p["name"], key)


def test_nedc_statistics():
    nedc = next(c for c in capsimo.cycles() if c["name"] == "nedc")
    assert nedc["duration_s"] == 1180.0
    assert abs(nedc["distance_km"] - 11.0) <= 0.05
    assert nedc["max_speed_kmh"] == pytest.approx(120.0)


def test_load_and_resample():
    t, v, g = capsimo.load_cycle("nedc", h=0.5)
    assert len(t) == len(v) == len(g) == 2361
    assert t[1] == 0.5


def test_bad_cycle_file_raises_cycle_error(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,speed\n0,0\n1,-2\n")
    with pytest.raises(capsimo.CycleError, match=r"bad.csv:3: speed -2 m/s is negative"):
        capsimo.load_cycle(str(bad))
    with pytest.raises(capsimo.CapsimoError, match="unknown cycle"):
        capsimo.load_cycle("no-such-cycle")
