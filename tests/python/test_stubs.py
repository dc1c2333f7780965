"""The type stub of the native module (`crates/py/python/capsimo/_capsimo.pyi`)
agrees with the built module: mypy's stubtest compares every name, signature,
default and property of the package `capsimo` (the stub, and the plain Python
modules that are their own stubs) with what `import capsimo` has at runtime.
A stub kept by hand that drifts from the pyo3 signatures fails here, with
stubtest's report."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import capsimo

from conftest import ROOT

PACKAGE = ROOT / "crates" / "py" / "python"
ALLOWLIST = ROOT / "crates" / "py" / "stubtest-allowlist.txt"


def stubtest(package: Path, work: Path) -> subprocess.CompletedProcess:
    """`python -m mypy.stubtest capsimo` with the stubs of `package` (a folder
    holding `capsimo/`) against the installed module, mypy's cache in `work`."""
    # MYPYPATH comes before site-packages: the stub of `package` is the one
    # checked, the runtime is the module `import capsimo` finds.
    env = dict(os.environ, MYPYPATH=str(package), MYPY_CACHE_DIR=str(work / "mypy-cache"))
    return subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "capsimo", "--allowlist", str(ALLOWLIST)],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_stubtest_finds_no_disagreement_between_the_stub_and_the_module(tmp_path):
    done = stubtest(PACKAGE, tmp_path)
    assert done.returncode == 0, f"stubtest failed:\n{done.stdout}{done.stderr}"
    assert "Success" in done.stdout, done.stdout + done.stderr


def test_stubtest_fails_on_a_renamed_parameter_and_a_dropped_property(tmp_path):
    """The check can fail: a copy of the stub with `simulate(substep_s=...)`
    renamed and `CaseResult.metrics` dropped is reported, both."""
    package = tmp_path / "python"
    shutil.copytree(PACKAGE / "capsimo", package / "capsimo", ignore=shutil.ignore_patterns("*.so", "__pycache__"))
    stub = package / "capsimo" / "_capsimo.pyi"
    text = stub.read_text()
    renamed = text.replace("substep_s: float = 0.05", "substep: float = 0.05")
    metrics = "    @property\n    def metrics(self) -> dict[str, float]:"
    assert renamed != text and metrics in renamed
    stub.write_text(renamed.replace(metrics, "    def _metrics_dropped(self) -> dict[str, float]:"))
    done = stubtest(package, tmp_path)
    out = done.stdout + done.stderr
    assert done.returncode != 0, out
    assert "capsimo._capsimo.simulate" in out and "substep" in out, out
    assert "capsimo._capsimo.CaseResult.metrics" in out, out


def test_the_observation_type_has_exactly_the_keys_a_python_plant_is_asked_for():
    protocol = capsimo.PROTOCOL
    keys = protocol["observation_keys"] + protocol["engine_out_keys"] + protocol["battery_power_keys"]
    assert list(capsimo.Observation.__annotations__) == keys
