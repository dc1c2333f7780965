"""Cases on several cycles through Python: each case's cycle on the
CaseResult, every cycle of the study, a plant's demand per cycle, and the
results file's layout (read by h5py) and its round trip."""

import h5py
import numpy as np

import capsimo
from conftest import COARSE, ROOT, SHARED_CACHE


def test_cases_on_two_cycles_in_python_and_the_results_file(tmp_path):
    jp = (ROOT / "cycles" / "jp_10_15.csv").read_text().splitlines()
    (tmp_path / "short.csv").write_text("\n".join(jp[:122]) + "\n")
    study = tmp_path / "study.toml"
    study.write_text(
        'name = "two"\ncycle = "short.csv"\n'
        f'[[plant]]\nname = "mild"\nfile = "{ROOT / "plants" / "compact-mild.toml"}"\n'
        '[[case]]\nname = "jp"\nt0_c = 30.0\n'
        '[[case]]\nname = "highway"\nt0_c = 30.0\ncycle = "hwfet"\n' + COARSE
    )
    out = tmp_path / "results.h5"
    r = capsimo.run(study, output=out, cache_dir=SHARED_CACHE)
    assert [(c.case, c.cycle) for c in r.cases] == [("jp", "short"), ("highway", "hwfet")]
    assert [k["name"] for k in r.cycles] == ["short", "hwfet"] and r.cycle["name"] == "short"
    assert len(r.demand("mild", "hwfet")["v_veh"]) == len(r.cycles[1]["t"]) == 766
    assert len(r.demand("mild")["v_veh"]) == 121
    # Each case normalised on its own cycle: both are the baseline plant's first there.
    assert [c.normalized for c in r.cases] == [1.0, 1.0]
    assert [c["cycle"] for c in r.summary["cases"]] == ["short", "hwfet"]
    assert r.summary["cycles"] == ["short", "hwfet"]
    with h5py.File(out, "r") as f:
        assert f.attrs["format_version"] == 2
        assert sorted(f["cycles"]) == ["hwfet", "short"]
        assert f["cycles/hwfet"].attrs["cases"] == "highway" and f["cycles/hwfet"].attrs["order"] == 1
        assert f["cases/mild/highway"].attrs["cycle"] == "hwfet"
        assert f["cases/mild/jp"].attrs["cycle"] == "short"
        np.testing.assert_array_equal(f["plants/mild/demand/hwfet/f_veh"][()], r.demand("mild", "hwfet")["f_veh"])
        assert len(f["plants/mild/demand/short/t"]) == 121
    back = capsimo.load_results(out)
    assert [(c.case, c.cycle) for c in back.cases] == [("jp", "short"), ("highway", "hwfet")]
    np.testing.assert_array_equal(back.cycles[1]["v_dem"], r.cycles[1]["v_dem"])
