"""The wheel a cluster installs: `maturin build --release` gives an abi3 wheel
that installs with pip into a fresh venv and runs a study there."""

import contextlib
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

from conftest import ROOT, SHARED_CACHE


@contextlib.contextmanager
def cargo_outputs_kept(folder: Path):
    """Puts cargo's builds of the extension module back as they were.

    maturin (1.16) stages cargo's lib_capsimo.so in target/maturin by a hard
    link and repairs the wheel's copy in place: cargo's own file then needs
    the wheel's renamed libhdf5, and the next `maturin develop`, with nothing
    to recompile, would install that into the venv. The copies kept here are
    written back as new files (breaking the link) with their old times, so
    that cargo still takes them for up to date."""
    folder.mkdir()
    release = ROOT / "target" / "release"
    kept = {}
    for path in (release / "deps" / "lib_capsimo.so", release / "lib_capsimo.so"):
        if path.is_file():
            kept[path] = folder / f"{len(kept)}.so"
            shutil.copy2(path, kept[path])
    try:
        yield
    finally:
        for path, copy in kept.items():
            if not path.is_file() or path.read_bytes() != copy.read_bytes():
                fresh = path.with_name(path.name + ".kept")
                shutil.copy2(copy, fresh)
                os.replace(fresh, path)


def test_the_abi3_wheel_installs_into_a_fresh_venv_and_runs_a_study(tmp_path):
    maturin = Path(sys.executable).with_name("maturin")
    if not maturin.exists():
        pytest.skip("maturin is not in this venv")
    wheels = tmp_path / "wheels"
    # The project's build cache; patchelf (for the wheel's bundled libraries) beside maturin.
    env = dict(os.environ, CARGO_TARGET_DIR=str(ROOT / "target"), PATH=f"{maturin.parent}:{os.environ['PATH']}")
    with cargo_outputs_kept(tmp_path / "kept"):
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
    # Table 1's combined plant, its cold case only, on JP 10-15 with a coarse DP grid.
    text = (ROOT / "studies" / "table1.toml").read_text()
    text = text.split('[[case]]\nname = "hot"\n')[0]
    for old, new in [
        ('baseline = "mild/cold"', 'baseline = "combined/cold"'),
        ('[[plant]]\nname = "mild"\nfile = "../plants/compact-mild.toml"\n', ""),
        ("../plants/", f"{ROOT / 'plants'}/"),
        ('cycle = "nedc"', 'cycle = "jp_10_15"'),
        ("soc_points = 121", "soc_points = 21"),
        ("coolant_points = 9", "coolant_points = 5"),
        ("ice_torque_points = 15", "ice_torque_points = 7"),
        ("em2_force_points = 15", "em2_force_points = 7"),
    ]:
        assert old in text, old
        text = text.replace(old, new)
    study = tmp_path / "study.toml"
    study.write_text(text)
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
