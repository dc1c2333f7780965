"""Damaged HDF5 files are refused by their checksum before libhdf5 opens
them, and map values are checked on load (the second line of defence for
files read unchecked). Independent checks: hashlib recomputes the checksum
capsimo stamps, h5py edits the files."""

import hashlib
import random
import shutil

import h5py
import numpy as np
import pytest

import capsimo
from conftest import ROOT, SHARED_CACHE

USER_BLOCK = 512
CRASHES = ROOT / "fuzz" / "known-crashes" / "libhdf5"


def stored_checksum(path):
    head = path.read_bytes()[:USER_BLOCK]
    assert head.startswith(b"capsimo-sha256 "), head[:40]
    return head[len(b"capsimo-sha256 "):len(b"capsimo-sha256 ") + 64].decode()


def random_middle(path, n=4096, seed=7):
    """Overwrites n bytes in the middle of path with random bytes (a bad sector)."""
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid:mid + n] = random.Random(seed).randbytes(n)
    path.write_bytes(bytes(data))


def test_results_files_carry_the_sha256_of_their_bytes_after_the_user_block(table1):
    path = table1["h5"]
    assert stored_checksum(path) == hashlib.sha256(path.read_bytes()[USER_BLOCK:]).hexdigest()
    with h5py.File(path, "r") as f:  # h5py reads it as any HDF5 file
        assert f.userblock_size == USER_BLOCK and f.attrs["format"] == "capsimo-results"


def test_a_damaged_results_file_is_a_named_error_and_verify_false_opens_an_edited_one(table1, tmp_path):
    damaged = tmp_path / "damaged.h5"
    shutil.copyfile(table1["h5"], damaged)
    random_middle(damaged)
    with pytest.raises(capsimo.OutputError) as e:
        capsimo.load_results(damaged)
    message = str(e.value)
    assert "damaged.h5" in message and "damaged or was changed after capsimo wrote it" in message
    assert stored_checksum(damaged) in message and "verify=False" in message
    cut = tmp_path / "cut.h5"
    cut.write_bytes(table1["h5"].read_bytes()[:100_000])
    with pytest.raises(capsimo.OutputError, match="damaged or was changed"):
        capsimo.load_results(cut)


@pytest.mark.parametrize("crash", sorted(p for p in CRASHES.rglob("*") if p.is_file()), ids=lambda p: p.name)
def test_inputs_that_crash_libhdf5_are_refused_unopened(crash, tmp_path):
    # Each of these crashes, hangs or exhausts libhdf5 1.10 when opened; the
    # checksum check never lets libhdf5 see them.
    copy = tmp_path / "results.h5"
    shutil.copyfile(crash, copy)
    with pytest.raises(capsimo.OutputError, match="carries no capsimo checksum"):
        capsimo.load_results(copy)
    with pytest.raises(capsimo.MapError, match="carries no capsimo checksum"):
        capsimo.load_maps(copy)


def test_known_crash_inputs_are_there():
    assert len([p for p in CRASHES.rglob("*") if p.is_file()]) >= 3


def a_map_file(table1, tmp_path):
    cached = sorted(SHARED_CACHE.glob("compact-combined-*.h5"))
    assert cached, "the Table 1 run caches its maps"
    path = tmp_path / "maps.h5"
    shutil.copyfile(cached[0], path)
    return path


def test_a_map_value_edited_to_nan_or_a_negative_flow_is_refused_even_unchecked(table1, tmp_path):
    path = a_map_file(table1, tmp_path)
    capsimo.load_maps(path)  # intact
    with h5py.File(path, "r+") as f:
        feasible = np.argwhere(f["ice/feasible"][()] != 0)[5]
        node = tuple(int(i) for i in feasible)
        co = f["ice/co_flow"][()]
        co[node] = -1.0e-3
        f["ice/co_flow"][...] = co
    with pytest.raises(capsimo.MapError, match="damaged or was changed"):
        capsimo.load_maps(path)
    with pytest.raises(capsimo.MapError) as e:
        capsimo.load_maps(path, verify=False)
    message = str(e.value)
    assert f"ice/co_flow at feasible node [{node[0]}, {node[1]}, {node[2]}]" in message, message
    assert "-1e-3 kg/s" in message and "expected a mass flow in 0..=10 kg/s" in message, message
    with h5py.File(path, "r+") as f:
        co[node] = 0.0
        f["ice/co_flow"][...] = co
        fuel = f["ice/fuel_flow"][()]
        fuel[node] = np.nan
        f["ice/fuel_flow"][...] = fuel
    with pytest.raises(capsimo.MapError, match=r"ice/fuel_flow at feasible node .* is NaN kg/s"):
        capsimo.load_maps(path, verify=False)


def test_an_infeasible_node_may_hold_nan(table1, tmp_path):
    # The transmission map leaves nodes outside the operating region NaN:
    # that is not damage.
    path = a_map_file(table1, tmp_path)
    with h5py.File(path, "r") as f:
        trn_feasible = f["trn/feasible"][()] != 0
        assert np.isnan(f["trn/omega_s"][()][~trn_feasible]).any()
    capsimo.load_maps(path)
