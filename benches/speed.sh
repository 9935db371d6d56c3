#!/usr/bin/env bash
# Issue 28's speed figures, each beside its goal and beside the commit before the work
# (`BASE`, default 087d0fa), run alternately in this one script: `make bench-speed`.
#
# - Experiment 1, detected features, `--save`, the whole process pinned to core 0;
# - the same run watched live by a real receiver (`rerun --serve-grpc`, pinned to core 1, a
#   fresh one each round that has been shown one untimed run) against the same run file-only
#   just before it, as the ratio of the medians and as the median of each round's ratio (the
#   host's speed drifts between rounds), and the `.rrd` each saves;
# - projected features, no sink: the loop's own figure (`wall time`, printed by the run);
# - the free-flying camera, projected, no sink, in control steps per second (the loop's own
#   figure), with the theory tap and without (`--theory off`, which BASE does not have),
#   against ViSP's own 4-point IBVS on its simulated camera (`VISP_BIN`, `make bench-visp`);
# - the sweep of Experiment 1's starts (`sweeps/exp1_starts.toml`: detected features, every
#   controller) on both cores, `SWEEP_RUNS` runs (default 16) timed as a whole process and
#   scaled to the issue's 1000 runs.
#
# The baseline binary is built once from a worktree of BASE into the shared target folder
# ($CARGO_TARGET_DIR, default target/) and kept as baseline/dmp-ibvs-BASE.
set -euo pipefail
cd "$(dirname "$0")/.."
BASE=${BASE:-087d0fa}
ROUNDS=${ROUNDS:-3}
SWEEP_RUNS=${SWEEP_RUNS:-16}
TARGET=${CARGO_TARGET_DIR:-$PWD/target}
NEW=$TARGET/release/dmp-ibvs
OLD=$TARGET/baseline/dmp-ibvs-$BASE
PORT=${PORT:-9977}
VISP_BIN=${VISP_BIN:-$TARGET/visp/ibvs_4pts}
[ -x "$VISP_BIN" ] || { echo "no $VISP_BIN: run make bench-visp" >&2; exit 1; }

if [ ! -x "$OLD" ]; then
  tree=$(mktemp -d)
  git worktree add --detach "$tree" "$BASE" >/dev/null
  (cd "$tree" && CARGO_TARGET_DIR=$TARGET cargo build --release --locked --bin dmp-ibvs)
  mkdir -p "$(dirname "$OLD")"
  cp "$TARGET/release/dmp-ibvs" "$OLD"
  git worktree remove --force "$tree"
  # The baseline's path crates were built into the same units as this checkout's, newer than
  # its sources: without this, cargo would take them as fresh and link the baseline's.
  touch src/lib.rs crates/*/src/lib.rs
fi
cargo build --release --locked --bin dmp-ibvs
scratch=$(mktemp -d)
trap '[ -n "${receiver:-}" ] && kill -- "-$receiver" 2>/dev/null || true; rm -rf "$scratch" scenes/.bench_projected.toml scenes/.bench_free.toml' EXIT

# Whole-process seconds of `$@`, pinned to core 0.
seconds() {
  /usr/bin/time -f %e -o "$scratch/t" taskset -c 0 "$@" >"$scratch/out" 2>&1 || true
  cat "$scratch/t"
}
# The loop's own seconds, as the run prints them.
loop_seconds() {
  taskset -c 0 "$@" 2>&1 | sed -n 's/^wall time \([0-9.]*\) s.*/\1/p'
}
median() { sort -g | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}'; }
# Experiment 1's 4800 control steps per second of the loop.
steps_per_s() { loop_seconds "$@" | awk '{printf "%.0f\n", 4800 / $1}'; }

# A fresh receiver on core 1 for each live run, up once its port answers: one kept for every
# round would hold all their data and answer the later rounds more slowly. `rerun` is pip's
# wrapper around the viewer binary, so the receiver runs in a session of its own, and its whole
# process group is stopped, and the port seen free, before the next one starts.
listening() { (exec 3<>"/dev/tcp/127.0.0.1/$PORT") 2>/dev/null; }
receiver_up() {
  if listening; then
    echo "port $PORT is taken before the receiver starts" >&2
    exit 1
  fi
  setsid taskset -c 1 rerun --serve-grpc --port "$PORT" --server-memory-limit 2GiB \
    >>"$scratch/receiver.log" 2>&1 &
  receiver=$!
  for _ in $(seq 100); do
    listening && return
    sleep 0.1
  done
  echo "the receiver did not listen on port $PORT" >&2
  exit 1
}
receiver_down() {
  kill -- "-$receiver" 2>/dev/null || true
  wait "$receiver" 2>/dev/null || true
  for _ in $(seq 100); do
    listening || return 0
    sleep 0.1
  done
  echo "the receiver on port $PORT did not stop" >&2
  exit 1
}
for bin in OLD NEW; do
  : >"$scratch/$bin.save"; : >"$scratch/$bin.live"; : >"$scratch/$bin.ratio"
  : >"$scratch/$bin.loop"; : >"$scratch/$bin.free"; : >"$scratch/$bin.sweep"
done
: >"$scratch/NEW.free_off"; : >"$scratch/visp"
# A copy of scene $1 with projected features, beside it as $2 (its relative paths hold).
projected() { sed 's/^features = .*//; s/^\[robot\]/features = "projected"\n\n[robot]/' "$1" >"$2"; }
projected scenes/exp1_free_camera.toml scenes/.bench_free.toml
projected scenes/exp1.toml scenes/.bench_projected.toml
for round in $(seq "$ROUNDS"); do
  taskset -c 0 "$VISP_BIN" 4800 120 | awk '{print $7}' >>"$scratch/visp"
  steps_per_s "$OLD" run scenes/.bench_free.toml >>"$scratch/OLD.free"
  steps_per_s "$NEW" run scenes/.bench_free.toml >>"$scratch/NEW.free"
  steps_per_s "$NEW" run scenes/.bench_free.toml --theory off >>"$scratch/NEW.free_off"
  for bin in OLD NEW; do
    exe=${!bin}
    file_only=$(seconds "$exe" run scenes/exp1.toml --save "$scratch/$bin-file.rrd")
    # The viewer a person watches with is open already and has shown a run: one untimed run
    # first (a receiver's first recording at times costs the sender far more: 1.48x file-only
    # in one bench of session 18).
    receiver_up
    seconds "$exe" run scenes/exp1.toml --connect "rerun+http://127.0.0.1:$PORT/proxy" >/dev/null
    live=$(seconds "$exe" run scenes/exp1.toml --save "$scratch/$bin-live.rrd" \
      --connect "rerun+http://127.0.0.1:$PORT/proxy")
    receiver_down
    echo "$file_only" >>"$scratch/$bin.save"
    echo "$live" >>"$scratch/$bin.live"
    awk -v l="$live" -v f="$file_only" 'BEGIN {print l / f}' >>"$scratch/$bin.ratio"
    loop_seconds "$exe" run scenes/.bench_projected.toml >>"$scratch/$bin.loop"
    /usr/bin/time -f %e -o "$scratch/t" "$exe" sweep sweeps/exp1_starts.toml \
      --runs "$SWEEP_RUNS" --jobs 2 -o "$scratch/$bin-sweep" >/dev/null 2>&1
    cat "$scratch/t" >>"$scratch/$bin.sweep"
  done
done

simulated=40
report() {
  local bin=$1 label=$2
  local save live ratio loop sweep
  save=$(median <"$scratch/$bin.save")
  live=$(median <"$scratch/$bin.live")
  ratio=$(median <"$scratch/$bin.ratio")
  loop=$(median <"$scratch/$bin.loop")
  sweep=$(median <"$scratch/$bin.sweep")
  awk -v l="$label" -v s="$save" -v v="$live" -v r="$ratio" -v p="$loop" -v d=$simulated \
    -v w="$sweep" -v n="$SWEEP_RUNS" \
    -v fs="$(stat -c %s "$scratch/$bin-file.rrd")" -v ls="$(stat -c %s "$scratch/$bin-live.rrd")" \
    'BEGIN {
      printf "%-8s detected --save: %5.2f s, %5.1fx real time (goal >= 100x)\n", l, s, d / s
      printf "%-8s watched live:    %5.2f s, %4.2fx file-only (goal <= 1.10x; median of per-round ratios %4.2fx); .rrd %.1f MB live, %.1f MB file-only (goal <= 1.10x)\n", l, v, v / s, r, ls / 1e6, fs / 1e6
      printf "%-8s projected loop:  %5.3f s, %5.0fx real time (goal >= 1000x)\n", l, p, d / p
      printf "%-8s sweep, 2 cores:  %5.1f s for %d runs, %4.1f min for 1000 (goal < 5 min)\n", l, w, n, w * 1000 / n / 60
    }'
}
free() {
  local label=$1 file=$2
  awk -v l="$label" -v f="$(median <"$file")" -v v="$(median <"$scratch/visp")" 'BEGIN {
    printf "%-8s free camera:      %7.0f steps/s, %5.2fx ViSP (goal >= 10x)\n", l, f, f / v }'
}
echo "median of $ROUNDS rounds, alternately, on $(nproc) cores of $(uname -n), $(date -u +%F)"
report OLD "$BASE"
head=$(git rev-parse --short HEAD)$(git diff --quiet || echo +)
report NEW "$head"
echo "ViSP 3.5 4-point IBVS on vpSimulatorCamera: $(median <"$scratch/visp") steps/s"
free "$BASE" "$scratch/OLD.free"
free "$head" "$scratch/NEW.free"
free "$head --theory off" "$scratch/NEW.free_off"
