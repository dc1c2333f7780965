"""Shared fixtures: the CLI binary, the example plant module, the Table 1 run."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "crates" / "py" / "examples"
if str(EXAMPLES) not in sys.path:
    sys.path.insert(0, str(EXAMPLES))


def capsimo_bin() -> str:
    return os.environ.get("CAPSIMO_BIN", str(ROOT / "target" / "release" / "capsimo"))


@pytest.fixture(scope="session")
def table1(tmp_path_factory):
    """`capsimo run studies/table1.toml --json -o <tmp>/cli.h5` (CLI first: it
    fills the map cache), then the same study from Python; both timed (the
    CLI's time includes writing its results file)."""
    import capsimo

    if os.environ.get("CAPSIMO_SKIP_TABLE1"):
        pytest.skip("CAPSIMO_SKIP_TABLE1 is set (the full Table 1 study runs twice: CLI and Python)")
    study = ROOT / "studies" / "table1.toml"
    h5 = tmp_path_factory.mktemp("table1-cli") / "cli.h5"
    start = time.perf_counter()
    out = subprocess.run(
        [capsimo_bin(), "run", str(study), "--json", "--quiet", "-o", str(h5)], capture_output=True, text=True
    )
    cli_wall = time.perf_counter() - start
    if out.returncode != 0:
        pytest.fail(f"capsimo run failed: {out.stderr.strip()}")
    start = time.perf_counter()
    result = capsimo.run(study)
    py_wall = time.perf_counter() - start
    return {"cli": json.loads(out.stdout), "cli_wall": cli_wall, "cli_h5": h5, "py": result, "py_wall": py_wall}
