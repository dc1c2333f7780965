#!/usr/bin/env bash
# Same-run benchmark: revision REV against the working tree, on this machine,
# in this session (absolute times differ ~3x between machines of one kind;
# only ratios measured side by side mean anything).
#
#   bash scripts/bench.sh [REV] [STUDY]
#
#   REV    a git revision (default HEAD~1, the previous main)
#   STUDY  a study file (default studies/table1.toml)
#
# Builds REV's `capsimo` in a git worktree under target/bench/, builds the
# working tree's, then runs `capsimo run STUDY --json` with REV and with the
# working tree alternately (BENCH_RUNS times each, default 2, at least 2).
# Both read one map cache (target/bench/map-cache), warmed by one untimed run
# of each first, so the times are those of an engineer's loop with the maps
# cached. REV runs the working tree's study file copied into REV's tree, so
# that its plant files are REV's own. Prints per case the DP wall (s) of each run, the study
# wall (s) and the peak RSS (MB) of each run, their ratios (REV / working
# tree; > 1 means the working tree is faster), and whether every case's fuel
# (within 0.05 %), engine starts and gear shifts agree.
#
# Environment: BENCH_RUNS (runs per revision), BENCH_KEEP=1 keeps the JSON
# outputs in target/bench/out.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$PWD
REV=${1:-HEAD~1}
STUDY=${2:-studies/table1.toml}
RUNS=${BENCH_RUNS:-2}
((RUNS >= 2)) || { echo "bench: BENCH_RUNS must be at least 2, got $RUNS" >&2; exit 2; }
[ -f "$STUDY" ] || { echo "bench: no study file $STUDY" >&2; exit 2; }
STUDY=$(realpath "$STUDY")
BENCH=$ROOT/target/bench
SHA=$(git rev-parse --verify "$REV^{commit}") || { echo "bench: unknown revision $REV" >&2; exit 2; }
SHORT=${SHA:0:9}
TREE=$BENCH/rev-$SHORT
OUT=$BENCH/out
CACHE=$BENCH/map-cache
mkdir -p "$BENCH" "$OUT" "$CACHE"
export PYO3_PYTHON=${PYO3_PYTHON:-python3}

say() { printf '\033[1m[bench] %s\033[0m\n' "$*" >&2; }

if [ ! -d "$TREE" ]; then
    say "worktree of $REV ($SHORT) in $TREE"
    git worktree add --detach "$TREE" "$SHA" >/dev/null
fi
say "building $SHORT (release)"
(cd "$TREE" && CARGO_TARGET_DIR=$TREE/target cargo build --release -q -p capsimo-cli)
say "building the working tree (release)"
# The selection of dev.sh's build_cli (and so its features): the suite's build is reused.
CARGO_TARGET_DIR=$ROOT/target cargo build --release -q --workspace --bins
BASE_BIN=$TREE/target/release/capsimo
WORK_BIN=$ROOT/target/release/capsimo

# REV runs the working tree's study file, copied into REV's tree so that its
# relative paths (plant files) resolve to REV's own files, which REV can read
# (a plant file may have gained keys since).
BASE_STUDY=$TREE/studies/bench-$(basename "$STUDY")
mkdir -p "$TREE/studies"
cp "$STUDY" "$BASE_STUDY"

# One timed run: JSON to $OUT/<label>-<i>.json, "peak_kb wall_s" to .time.
run_once() {
    local bin=$1 study=$2 out=$3
    /usr/bin/time -f '%M %e' -o "$out.time" \
        "$bin" run "$study" --json --quiet --cache-dir "$CACHE" >"$out.json"
}

say "warming the map caches of both (untimed)"
"$BASE_BIN" run "$BASE_STUDY" --json --quiet --cache-dir "$CACHE" >/dev/null
"$WORK_BIN" run "$STUDY" --json --quiet --cache-dir "$CACHE" >/dev/null
lscpu | sed -n 's/^Model name: *//p' | sed 's/^/[bench] CPU: /' >&2
say "cpus: $(nproc); study: $STUDY"
for i in $(seq 1 "$RUNS"); do
    say "run $i/$RUNS: $SHORT"
    run_once "$BASE_BIN" "$BASE_STUDY" "$OUT/base-$i"
    say "run $i/$RUNS: working tree"
    run_once "$WORK_BIN" "$STUDY" "$OUT/work-$i"
done

python3 - "$OUT" "$RUNS" "$SHORT" <<'PY'
import json, sys
out, runs, short = sys.argv[1], int(sys.argv[2]), sys.argv[3]

def load(label):
    rows = []
    for i in range(1, runs + 1):
        with open(f"{out}/{label}-{i}.json") as f:
            study = json.load(f)
        with open(f"{out}/{label}-{i}.time") as f:
            peak_kb, wall = f.read().split()[-2:]
        rows.append((study, float(peak_kb) / 1024.0, float(wall)))
    return rows

base, work = load("base"), load("work")
key = lambda c: (c["plant"], c["case"])
cases = [key(c) for c in base[0][0]["cases"]]
def by_case(study):
    return {key(c): c for c in study["cases"]}
fmt = lambda xs: " ".join(f"{x:7.2f}" for x in xs)
mean = lambda xs: sum(xs) / len(xs)

print(f"per-case DP wall, s ({short} runs | working-tree runs | ratio of means)")
agree = True
for k in cases:
    b = [by_case(s)[k]["dp_wall_s"] for s, _, _ in base]
    w = [by_case(s)[k]["dp_wall_s"] if k in by_case(s) else float("nan") for s, _, _ in work]
    print(f"  {k[0] + '/' + k[1]:<20} {fmt(b)} | {fmt(w)} | {mean(b) / mean(w):5.2f}x")
print("study wall, s (process, /usr/bin/time)")
bw, ww = [r[2] for r in base], [r[2] for r in work]
print(f"  {short:<20} {fmt(bw)}\n  {'working tree':<20} {fmt(ww)}\n  ratio {mean(bw) / mean(ww):.2f}x")
print("peak RSS, MB")
br, wr = [r[1] for r in base], [r[1] for r in work]
print(f"  {short:<20} {fmt(br)}\n  {'working tree':<20} {fmt(wr)}\n  ratio {max(br) / max(wr):.2f}x (of the maxima)")
print("answers (fuel g, starts, shifts): first run of each")
b0, w0 = by_case(base[0][0]), by_case(work[0][0])
for k in cases:
    cb, cw = b0[k], w0.get(k)
    if cw is None:
        print(f"  {k[0] + '/' + k[1]:<20} MISSING in the working tree")
        agree = False
        continue
    rel = (cw["fuel_g"] - cb["fuel_g"]) / cb["fuel_g"] * 100.0
    same = abs(rel) <= 0.05 and cb["engine_starts"] == cw["engine_starts"] and cb["gear_shifts"] == cw["gear_shifts"]
    agree &= same
    print(f"  {k[0] + '/' + k[1]:<20} {cb['fuel_g']:9.3f} -> {cw['fuel_g']:9.3f} ({rel:+.4f} %)"
          f"  starts {cb['engine_starts']} -> {cw['engine_starts']}"
          f"  shifts {cb['gear_shifts']} -> {cw['gear_shifts']}  {'agree' if same else 'DIFFER'}")
print("every case agrees" if agree else "SOME CASES DIFFER")
PY
[ "${BENCH_KEEP:-0}" = 1 ] || rm -f "$OUT"/base-*.json "$OUT"/work-*.json "$OUT"/*.time
