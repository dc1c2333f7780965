#!/usr/bin/env bash
# capsimo's one-command set-up for a fresh Debian/Ubuntu machine.
#
#   bash scripts/dev.sh run     # the main job (builds what is needed first)
#   bash scripts/dev.sh test    # the house rules (cargo fmt --check, clippy -D warnings),
#                               # then every test: Rust (cargo test) and Python (pytest)
#   bash scripts/dev.sh setup   # only install what is missing
#   bash scripts/dev.sh fuzz [SECONDS [TARGET...]]  # each fuzz target in turn, SECONDS each (600)
#
# `fuzz` needs cargo-fuzz and a nightly toolchain (cargo +nightly fuzz); it
# seeds fuzz/corpus/<target> from the repo's files and fuzz/seeds, runs one
# target at a time on one core under `nice -n 10`, and prints per target the
# execs/s, total execs and the crashes / hangs / out-of-memory inputs found
# (saved in fuzz/artifacts/<target>/). CAPSIMO_FUZZ_PREBUILT=1 fuzzes the
# binaries already in fuzz/target as they are (no rebuild);
# CAPSIMO_FUZZ_NO_HDF5_SEEDS=1 skips writing the HDF5 seeds (a cargo test).
#
# Installs what is missing by itself: Debian packages (libhdf5-dev, pkg-config,
# python3-venv) with apt-get (as root, or through sudo), and a project-local
# Python venv in .venv with maturin, numpy, h5py, pytest and mypy (stubtest). Needs a Rust
# toolchain (cargo >= 1.85, e.g. from rustup) on PATH.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$PWD
VENV=$ROOT/.venv
PY_PACKAGES=(maturin==1.* patchelf numpy h5py pytest mypy fmpy pythonfmu "dask[distributed]" pandas)
# Builds use the project's own target/ (ignore a caller's CARGO_TARGET_DIR so
# the binaries are where the tests look for them).
export CARGO_TARGET_DIR=$ROOT/target
export PYO3_PYTHON=$VENV/bin/python

say() { printf '\033[1m[capsimo] %s\033[0m\n' "$*" >&2; }

install_system_packages() {
    local missing=()
    for pkg in libhdf5-dev pkg-config; do
        dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
    done
    if ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
        missing+=(python3-venv)
    fi
    command -v python3 >/dev/null 2>&1 || missing+=(python3 python3-venv)
    if ((${#missing[@]})); then
        say "installing Debian packages: ${missing[*]}"
        local sudo=""
        [ "$(id -u)" -eq 0 ] || sudo=sudo
        $sudo apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
    fi
    if ! command -v cargo >/dev/null 2>&1; then
        say "error: cargo not found. Install a Rust toolchain (>= 1.85, e.g. with rustup) and re-run."
        exit 1
    fi
}

install_venv() {
    if [ ! -x "$VENV/bin/python" ]; then
        say "creating the Python venv in .venv"
        python3 -m venv "$VENV"
    fi
    if ! "$VENV/bin/python" -c 'import numpy, h5py, pytest, mypy.stubtest, fmpy, pythonfmu, distributed, pandas' >/dev/null 2>&1 || [ ! -x "$VENV/bin/maturin" ] || [ ! -x "$VENV/bin/patchelf" ]; then
        say "installing ${PY_PACKAGES[*]} into .venv"
        "$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
        "$VENV/bin/python" -m pip install -q "${PY_PACKAGES[@]}"
    fi
}

setup() {
    install_system_packages
    install_venv
}

build_cli() {
    say "building the capsimo CLI and its FMU slave library (release)"
    # --workspace, as in run_tests' `cargo test --workspace`: cargo resolves
    # features over the packages a command names, so `-p capsimo-cli` would
    # build most crates a second time with other features. --bins builds
    # capsimo, capsimo-fmu-host and what they link, among it the slave library
    # that goes into exported FMUs (target/release/deps/libcapsimo_fmu_slave.so,
    # where capsimo looks first). After run_tests' cargo test it is all built.
    cargo build --release -q --workspace --bins
}

build_python() {
    say "building the Python package into .venv (maturin develop --release)"
    local log
    log=$(mktemp)
    if ! (cd crates/py && VIRTUAL_ENV=$VENV PATH="$VENV/bin:$PATH" "$VENV/bin/maturin" develop --release > "$log" 2>&1); then
        grep -vE '^ +(Compiling|Fresh|Downloaded|Downloading) ' "$log" | tail -n 40 >&2
        rm -f "$log"
        return 1
    fi
    # maturin builds capsimo-py alone; the crates below it must be those the
    # workspace build made (same features, profile and target dir), else they
    # are all compiled again (see the comments in crates/py/Cargo.toml).
    local again
    again=$(sed -nE 's/^ +Compiling (capsimo[a-z-]*) .*/\1/p' "$log" | grep -vx capsimo-py | tr '\n' ' ' || true)
    [ -z "$again" ] || say "warning: maturin compiled again: ${again}(its feature set differs from cargo build --workspace's)"
    rm -f "$log"
}

main_job() {
    # The paper's Table 1 study: combined vs mild HEV on NEDC, cold / hot /
    # cold without switching penalties. Results, plots and the table.
    local capsimo=$ROOT/target/release/capsimo
    mkdir -p out
    "$capsimo" run studies/table1.toml -o out/table1.h5 --plots out/plots
}

# check_rules: the house rules (formatting, and clippy with warnings as
# errors, Cargo.toml's [workspace.lints]); prints what fails and returns 1,
# but leaves the tests to run. Clippy checks the release profile, so that it
# shares build scripts and proc macros with `cargo test --release`.
check_rules() {
    local log ok=0
    log=$(mktemp)
    say "cargo fmt --all --check"
    if ! cargo fmt --all --check >"$log" 2>&1; then
        head -n 60 "$log"
        say "FAILED: formatting (cargo fmt --all --check); run \`cargo fmt --all\` to fix"
        ok=1
    fi
    say "cargo clippy --release --workspace --all-targets -- -D warnings"
    if ! cargo clippy --release --workspace --all-targets -q --message-format=short -- -D warnings >"$log" 2>&1; then
        grep -E '^[^ ]+:[0-9]+:[0-9]+: (warning|error)|^error' "$log" | head -n 60 || true
        say "FAILED: clippy -D warnings (the lints are in Cargo.toml's [workspace.lints])"
        ok=1
    fi
    rm -f "$log"
    return $ok
}

run_tests() {
    local cargo_log py_log status=0 rules=0
    check_rules || rules=1
    cargo_log=$(mktemp)
    py_log=$(mktemp)
    say "cargo test --release --workspace"
    set +e
    # The release profile and the whole workspace, so that the tests, the CLI
    # (build_cli: nothing left to compile) and the Python module (maturin:
    # only capsimo-py and pyo3) share one build of every crate.
    cargo test --release --workspace --no-fail-fast 2>&1 | tee "$cargo_log" | grep --line-buffered -E '^(test result|     Running|error|failures:|---- |thread .* panicked)'
    [ "${PIPESTATUS[0]}" -eq 0 ] || status=1
    set -e
    build_cli
    build_python
    say "pytest tests/python"
    set +e
    CAPSIMO_BIN=$ROOT/target/release/capsimo "$VENV/bin/python" -m pytest tests/python -q 2>&1 | tee "$py_log"
    [ "${PIPESTATUS[0]}" -eq 0 ] || status=1
    set -e
    # One closing line over both runners.
    awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } }
         END { print p + 0, f + 0 }' "$cargo_log" > "$cargo_log.sum"
    awk '/[0-9]+ (passed|failed)/ && !/^test result/ { p = 0; f = 0; for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p = $i; if ($(i+1) ~ /^failed/) f = $i } }
         END { print p + 0, f + 0 }' "$py_log" > "$py_log.sum"
    read -r cargo_passed cargo_failed < "$cargo_log.sum"
    read -r py_passed py_failed < "$py_log.sum"
    rm -f "$cargo_log" "$py_log" "$cargo_log.sum" "$py_log.sum"
    echo "cargo test: $cargo_passed passed, $cargo_failed failed; pytest: $py_passed passed, $py_failed failed"
    echo "capsimo: $((cargo_passed + py_passed)) passed, $((cargo_failed + py_failed)) failed"
    if ((rules)); then
        echo "capsimo: the house rules FAILED (cargo fmt --check or clippy -D warnings, above)"
        status=1
    fi
    return $status
}

FUZZ_TARGETS=(study_file plant_file cycle_csv map_file results_file model_description fmu_zip)
# -s none: no sanitizer (the parsers are safe Rust; libhdf5 is not instrumented
# anyway); -a: debug assertions (integer overflow is a finding).
FUZZ_FLAGS=(-s none -O -a)

seed_corpus() {
    local c=fuzz/corpus
    mkdir -p "${FUZZ_TARGETS[@]/#/$c/}"
    cp studies/*.toml "$c/study_file/"
    cp plants/*.toml "$c/plant_file/"
    cp cycles/*.csv "$c/cycle_csv/"
    local t
    for t in "${FUZZ_TARGETS[@]}"; do
        [ -d "fuzz/seeds/$t" ] && cp -r "fuzz/seeds/$t/." "$c/$t/"
    done
    if [ -z "${CAPSIMO_FUZZ_NO_HDF5_SEEDS:-}" ] && { [ ! -e "$c/map_file/maps.h5" ] || [ ! -e "$c/results_file/results.h5" ]; }; then
        say "writing the HDF5 seeds (a small map file, a one-case results file)"
        CAPSIMO_FUZZ_SEEDS=$ROOT/$c PYO3_PYTHON=python3 \
            cargo test -q --test fuzz_regressions hdf5_seed_files_load >/dev/null
    fi
}

# fuzz_watchdog PID LIMIT_S: kills the fuzzer's workers that sleep for 60 s
# (a deadlocked crash handler), and the fuzzer's process group after LIMIT_S.
fuzz_watchdog() {
    local pid=$1 limit=$2 start=$SECONDS w ticks
    declare -A idle last
    while kill -0 "$pid" 2>/dev/null; do
        sleep 10
        if ((SECONDS - start > limit)); then
            kill -TERM -- "-$pid" 2>/dev/null; sleep 5; kill -KILL -- "-$pid" 2>/dev/null
            return
        fi
        for w in $(pgrep -g "$pid" -x "$(basename "$(readlink "/proc/$pid/exe")")" | grep -vx "$pid"); do
            ticks=$(awk '{print $14 + $15}' "/proc/$w/stat" 2>/dev/null) || continue
            if [ "${last[$w]:-}" = "$ticks" ]; then idle[$w]=$(( ${idle[$w]:-0} + 10 )); else idle[$w]=0; fi
            last[$w]=$ticks
            ((${idle[$w]} < 60)) || kill -KILL "$w" 2>/dev/null
        done
    done
}

fuzz_all() {
    local seconds=${1:-600}
    shift || true
    local targets=("$@")
    ((${#targets[@]})) || targets=("${FUZZ_TARGETS[@]}")
    if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
        say "error: cargo-fuzz on a nightly toolchain is needed (rustup toolchain install nightly; cargo install cargo-fuzz)"
        exit 1
    fi
    seed_corpus
    [ -n "${CAPSIMO_FUZZ_PREBUILT:-}" ] || say "building the fuzz targets (fuzz/target, nightly)"
    [ -n "${CAPSIMO_FUZZ_PREBUILT:-}" ] || (cd fuzz && unset CARGO_TARGET_DIR && nice -n 10 cargo +nightly fuzz build "${FUZZ_FLAGS[@]}" 2>&1 | grep -E '^(error|warning: unused)' ; exit "${PIPESTATUS[0]}")
    local t log found bin max_len
    bin=fuzz/target/$(rustc +nightly -vV | sed -n 's/^host: //p')/release
    for t in "${targets[@]}"; do
        say "fuzzing $t for ${seconds}s"
        log=fuzz/artifacts/$t.log
        mkdir -p "fuzz/artifacts/$t"
        found=$(find "fuzz/artifacts/$t" -type f | wc -l)
        # -fork=1: one worker process that is restarted after a crash, so one
        # run collects every crash, hang (-timeout=10 s) and out-of-memory input
        # (-rss_limit_mb / -malloc_limit_mb) instead of stopping at the first.
        # The binary built above is run directly, so that editing the sources
        # meanwhile does not rebuild (or change) what is being fuzzed.
        # In its own process group, with a watchdog: without a sanitizer,
        # libFuzzer's crash handler can deadlock in malloc after libhdf5
        # corrupted the heap, and the fork-mode parent then waits for ever.
        # A worker stuck for 60 s without using CPU is killed (the parent goes
        # on), and the whole group at SECONDS + 300.
        # libFuzzer caps inputs at 1 MiB unless told: allow the largest seed
        # (a results file is about 1.3 MB).
        max_len=$(find "fuzz/corpus/$t" -type f -printf '%s\n' | sort -n | tail -n 1)
        max_len=$(( ${max_len:-0} > 4096 ? max_len : 4096 ))
        setsid nice -n 10 "$bin/$t" "fuzz/corpus/$t" -artifact_prefix="fuzz/artifacts/$t/" \
            -max_len="$max_len" -max_total_time="$seconds" -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
            -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 > "$log" 2>&1 &
        local pid=$! dog
        fuzz_watchdog "$pid" "$((seconds + 300))" &
        dog=$!
        wait "$pid" || true
        kill "$dog" 2>/dev/null || true
        # The last status line of fork mode: "#N: cov: … exec/s: E oom/timeout/crash: O/T/C time: Ss …".
        awk -v t="$t" -v before="$found" '
            /^#[0-9]+: cov:/ { line = $0 }
            END {
                n = line; sub(/^#/, "", n); sub(/:.*/, "", n)
                e = line; sub(/.*exec\/s: /, "", e); sub(/ .*/, "", e)
                o = line; sub(/.*oom\/timeout\/crash: /, "", o); sub(/ .*/, "", o)
                s = line; sub(/.* time: /, "", s); sub(/ .*/, "", s); sub(/s$/, "", s)
                split(o, c, "/")
                # execs/s over the whole run (fork mode prints the rate of its last job).
                printf "%-18s %8d execs/s %12s execs in %ss  crashes %s, hangs %s, out-of-memory %s\n", t, (s + 0 > 0 ? n / s : e), n, s, c[3] + 0, c[2] + 0, c[1] + 0
            }' "$log"
        echo "    artifacts: $(( $(find "fuzz/artifacts/$t" -type f | wc -l) - found )) new in fuzz/artifacts/$t/ (log: $log)"
    done
}

case "${1:-}" in
    setup) setup ;;
    run) setup; build_cli; main_job ;;
    test) setup; run_tests ;;
    fuzz) shift; fuzz_all "$@" ;;
    *)
        echo "usage: bash scripts/dev.sh run|test|setup|fuzz [SECONDS [TARGET...]]" >&2
        exit 2
        ;;
esac
