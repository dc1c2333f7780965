"""Shared fixtures: the CLI binary, the example plant module, the shared map
cache, the one Table 1 run of the suite and a small study through CLI and Python."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "crates" / "py" / "examples"
if str(EXAMPLES) not in sys.path:
    sys.path.insert(0, str(EXAMPLES))


def capsimo_bin() -> str:
    return os.environ.get("CAPSIMO_BIN", str(ROOT / "target" / "release" / "capsimo"))


# One map cache for the whole suite (and the Rust tests'), keyed like the real
# one: every study of the reference plants on the default map grids generates
# its maps once per machine, not once per test.
SHARED_CACHE = Path(os.environ.get("CAPSIMO_TEST_CACHE", ROOT / "target" / "tmp" / "map-cache"))


@pytest.fixture(scope="session")
def table1(tmp_path_factory):
    """The paper's Table 1 study, run once for the whole suite through Python
    (`capsimo.run(..., output=h5)`); `h5` is its results file."""
    import capsimo

    if os.environ.get("CAPSIMO_SKIP_TABLE1"):
        pytest.skip("CAPSIMO_SKIP_TABLE1 is set (the full Table 1 study)")
    h5 = tmp_path_factory.mktemp("table1") / "table1.h5"
    result = capsimo.run(ROOT / "studies" / "table1.toml", output=h5, cache_dir=SHARED_CACHE)
    return {"py": result, "h5": h5}


@pytest.fixture(scope="session")
def small_cli(tmp_path_factory):
    """Table 1's study on JP 10-15 with a coarse DP grid, through the CLI
    (`capsimo run --json -o`) and through Python: `cli` (the JSON), `cli_h5`,
    `py` (the StudyResult)."""
    import capsimo

    folder = tmp_path_factory.mktemp("small")
    text = (ROOT / "studies" / "table1.toml").read_text()
    text = text.replace('cycle = "nedc"', 'cycle = "jp_10_15"').replace("../plants/", f"{ROOT / 'plants'}/")
    for key, coarse in [("soc_points = 121", 21), ("coolant_points = 9", 5), ("ice_torque_points = 15", 7),
                        ("em2_force_points = 15", 7)]:
        assert key in text, key
        text = text.replace(key, f"{key.split(' = ')[0]} = {coarse}")
    assert 'cycle = "jp_10_15"' in text
    study = folder / "small.toml"
    study.write_text(text)
    h5 = folder / "cli.h5"
    out = subprocess.run(
        [capsimo_bin(), "run", str(study), "--json", "--quiet", "-o", str(h5), "--cache-dir", str(SHARED_CACHE)],
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        pytest.fail(f"capsimo run failed: {out.stderr.strip()}")
    return {"cli": json.loads(out.stdout), "cli_h5": h5, "py": capsimo.run(study, cache_dir=SHARED_CACHE)}
