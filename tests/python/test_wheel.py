"""The wheel a cluster installs: `maturin build --release` gives an abi3 wheel
that installs with pip into a fresh venv and runs a study there."""

import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

from conftest import ROOT, SHARED_CACHE


def test_the_abi3_wheel_installs_into_a_fresh_venv_and_runs_a_study(tmp_path):
    maturin = Path(sys.executable).with_name("maturin")
    if not maturin.exists():
        pytest.skip("maturin is not in this venv")
    wheels = tmp_path / "wheels"
    # The project's build cache; patchelf (for the wheel's bundled libraries) beside maturin.
    env = dict(os.environ, CARGO_TARGET_DIR=str(ROOT / "target"), PATH=f"{maturin.parent}:{os.environ['PATH']}")
    subprocess.run(
        [str(maturin), "build", "--release", "-q", "-o", str(wheels)],
        cwd=ROOT / "crates" / "py",
        env=env,
        check=True,
        capture_output=True,
    )
    (wheel,) = wheels.glob("capsimo-*.whl")
    assert "-abi3-" in wheel.name, wheel.name
    fresh = tmp_path / "venv"
    venv.create(fresh, with_pip=True)
    python = fresh / "bin" / "python"
    # numpy from the running venv's pip cache or index; nothing of the project's venv.
    subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)], check=True, capture_output=True)
    study = tmp_path / "study.toml"
    study.write_text(
        (ROOT / "studies" / "table1.toml").read_text()
        .replace("../plants/", f"{ROOT / 'plants'}/")
        .replace('cycle = "nedc"', 'cycle = "jp_10_15"')
        .replace("soc_points = 121", "soc_points = 21")
        .replace("coolant_points = 9", "coolant_points = 5")
    )
    script = (
        "import capsimo, sys; "
        f"r = capsimo.run({str(study)!r}, cache_dir={str(SHARED_CACHE)!r}); "
        "print(capsimo.__file__); print(r.case('combined', 'cold').fuel_g)"
    )
    out = subprocess.run([str(python), "-c", script], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    where, fuel = out.stdout.split()
    assert where.startswith(str(fresh)), f"capsimo came from {where}, not the fresh venv"
    assert 50.0 < float(fuel) < 300.0, fuel
    shutil.rmtree(fresh)
