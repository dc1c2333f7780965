"""Dask overhead of a sweep: N variants of identical cost run by the CLI
(`capsimo sweep --jobs 2`) and by `capsimo.sweep(..., executor=client)` on a
LocalCluster of 2 worker processes (1 thread each), alternately, each into a
fresh folder (nothing skipped), maps from one warmed cache. Prints both wall
times and their ratio.

    .venv/bin/python scripts/sweep_overhead.py [N] [ROUNDS]
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import capsimo
import distributed

ROOT = Path(__file__).resolve().parents[1]
N = int(sys.argv[1]) if len(sys.argv) > 1 else 6
ROUNDS = int(sys.argv[2]) if len(sys.argv) > 2 else 2
CACHE = ROOT / "target" / "tmp" / "map-cache"
BIN = ROOT / "target" / "release" / "capsimo"

def main() -> None:
    # Variants of identical cost: the gear-shift weight differs in its 12th digit
    # (a different id, the same work).
    weights = ", ".join(f"{0.2 + i * 1e-12!r}" for i in range(N))
    text = (ROOT / "studies" / "table1.toml").read_text()
    text = text.replace("../plants/", f"{ROOT / 'plants'}/").replace('cycle = "nedc"', 'cycle = "jp_10_15"')
    text = text.split("[[plant]]")[0] + '[[plant]]\nname = "combined"\nfile = "' + str(ROOT / "plants" / "compact-combined.toml") + '"\n'
    text += '\n[[case]]\nname = "cold"\nt0_c = 30.0\n\n[sweep]\n"criterion.c4_gear_shift" = [' + weights + "]\n"
    text = text.replace('baseline = "mild/cold"', 'baseline = "combined/cold"')

    with tempfile.TemporaryDirectory() as tmp:
        study = Path(tmp) / "overhead.toml"
        study.write_text(text)
        # Warm the maps (untimed).
        capsimo.run(study, cache_dir=CACHE)
        cli_s, dask_s = [], []
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                      dashboard_address=None) as cluster, distributed.Client(cluster) as client:
            for r in range(ROUNDS):
                out = Path(tmp) / f"cli-{r}"
                t = time.perf_counter()
                subprocess.run([BIN, "sweep", study, "-o", out, "--jobs", "2", "--quiet", "--cache-dir", CACHE], check=True)
                cli_s.append(time.perf_counter() - t)
                out = Path(tmp) / f"dask-{r}"
                t = time.perf_counter()
                capsimo.sweep(study, out, executor=client, cache_dir=CACHE)
                dask_s.append(time.perf_counter() - t)
                print(f"round {r + 1}: cli --jobs 2 {cli_s[-1]:.1f} s, dask 2 workers {dask_s[-1]:.1f} s", flush=True)
        cpu = next((l.split(":", 1)[1].strip() for l in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines() if l.startswith("Model name")), "?")
        print(f"CPU: {cpu}; {N} variants; cli {min(cli_s):.1f} s, dask {min(dask_s):.1f} s (best of {ROUNDS}); dask/cli = {min(dask_s) / min(cli_s):.3f}")


if __name__ == "__main__":  # the cluster's worker processes import this file
    main()
