"""`capsimo maps` writes a file h5py reads with the documented layout."""

import json
import os
import subprocess
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def capsimo_bin() -> str:
    return os.environ.get("CAPSIMO_BIN", str(ROOT / "target" / "release" / "capsimo"))


def test_map_file_layout_read_by_h5py(tmp_path):
    out = tmp_path / "mild.h5"
    run = subprocess.run(
        [capsimo_bin(), "maps", str(ROOT / "plants" / "compact-mild.toml"), "-o", str(out), "--json", "--quiet"],
        check=True, capture_output=True, text=True,
    )
    summary = json.loads(run.stdout)
    assert "em2" not in summary["maps"], "the mild plant has no EM2"
    for name in ("ice", "em1", "trn"):
        s = summary["maps"][name]
        assert s["points"] == s["settled"] + s["infeasible"] + s["unsettled"] + s["edge_probes"]
        # Points beyond a line's edge do not settle by design; inside the
        # operating region every point of the reference plant settles.
        assert s["unsettled"] == 0, (name, s, summary["unsettled"])
    assert summary["maps"]["ice"]["edge_probes"] > 0, "the ICE map probes beyond the drag torque"
    with h5py.File(out, "r") as f:
        assert f.attrs["format"] == "capsimo-maps"
        assert int(f.attrs["has_em2"]) == 0
        assert "em2" not in f
        ice = f["ice"]
        assert ice["omega_s"].attrs["units"] == "rad/s"
        assert ice["temp"].attrs["units"] == "degC"
        assert ice["tau_s"].attrs["units"] == "N*m"
        shape = (len(ice["omega_s"]), len(ice["temp"]), len(ice["tau_s"]))
        assert ice["fuel_flow"].shape == shape and ice["fuel_flow"].attrs["units"] == "kg/s"
        feasible = ice["feasible"][()].astype(bool)
        fuel = ice["fuel_flow"][()]
        assert feasible.any() and np.all(np.isfinite(fuel[feasible]))
        # Fuel rises with torque along every feasible line above zero torque (a real engine).
        tau = ice["tau_s"][()]
        for i in range(shape[0]):
            for j in range(shape[1]):
                line = fuel[i, j][feasible[i, j] & (tau > 0)]
                assert np.all(np.diff(line) > 0), (i, j)
        assert ice["tau_s_max"].shape == shape[:2]
        assert f["trn"]["f_trn"].attrs["units"] == "N"
        assert f["engine_off"]["dtemp_dt"].attrs["units"] == "K/s"
