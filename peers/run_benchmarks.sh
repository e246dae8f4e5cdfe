#!/usr/bin/env bash
# Runs the Rust and Python sides of the benchmark on the same data and writes
# BENCHMARKS.md and docs/figures/scaling.svg. Not part of CI (about 5 minutes
# on 2 cores).
#
#   bash peers/run_benchmarks.sh
#
# Environment:
#   PEERS_PYTHON=/path/to/python  use an existing interpreter with the pinned
#                                 peers instead of creating peers/.venv
#   BENCH_SEED=1                  collection and split seed
#   BENCH_ROUNDS=4                rounds of both sides, alternating (each time
#                                 reported is the lower of the rounds' medians)
#   BENCH_QUICK=1                 few repeats and small scaling sizes (checks the
#                                 plumbing in about a minute; numbers not for committing)
#   BENCH_KEEP_OPENBLAS_ENV=1     leave OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE set for
#                                 the Python side (by default they are unset there:
#                                 they slow a current numpy)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
start_s=$(date +%s)
seed="${BENCH_SEED:-1}"
work="$root/target/bench-run"
mkdir -p "$work" docs/figures

if [ -n "${PEERS_PYTHON:-}" ]; then
  py="$PEERS_PYTHON"
else
  bash peers/setup_venv.sh
  py="$root/peers/.venv/bin/python"
fi

if [ -n "${BENCH_QUICK:-}" ]; then
  rust_args=(--repeats 3 --em-repeats 1 --accuracy-seeds 1 --query-passes 5)
  py_args=(--repeats 3 --em-repeats 1 --gmr-repeats 1 --accuracy-seeds 1 --gmr-accuracy-seeds 1 --sweep-repeats 1 --calls 200)
  scaling_args=(--sizes 1000,3000,10000 --repeats 1 --query-passes 3)
  out_md="$work/BENCHMARKS.quick.md"
  svg="$work/scaling.quick.svg"
else
  rust_args=()
  py_args=()
  scaling_args=()
  out_md="$root/BENCHMARKS.md"
  svg="$root/docs/figures/scaling.svg"
fi

echo "== build (release)"
cargo build --release --quiet --bin tendon-ik --example peer_bench --example scaling
bin="$(cargo metadata --format-version 1 --no-deps | "$py" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/release"

echo "== collect (seed $seed) and split"
"$bin/tendon-ik" collect --out "$work/data.csv" --seed "$seed"
"$bin/examples/peer_bench" split --data "$work/data.csv" --train "$work/train.csv" \
  --test "$work/test.csv" --test-rows 2000 --seed "$seed"

rounds="${BENCH_ROUNDS:-4}"
coretype="${OPENBLAS_CORETYPE:-}"
l2size="${OPENBLAS_L2_SIZE:-}"
if [ -n "${BENCH_KEEP_OPENBLAS_ENV:-}" ]; then
  unset_openblas=false
  py_env=(env)
else
  unset_openblas=true
  py_env=(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE)
fi
rust_json=()
rust_single_json=()
peers_json=()
load_rust=()
load_python=()
for round in $(seq 1 "$rounds"); do
  echo "== Rust side (round $round of $rounds)"
  load_rust+=("$(cut -d' ' -f1-3 /proc/loadavg)")
  "$bin/examples/peer_bench" run --train "$work/train.csv" --test "$work/test.csv" \
    --out "$work/rust.$round.json" "${rust_args[@]}"
  rust_json+=("$work/rust.$round.json")

  echo "== Rust side on one thread (round $round of $rounds)"
  RAYON_NUM_THREADS=1 "$bin/examples/peer_bench" run --train "$work/train.csv" --test "$work/test.csv" \
    --out "$work/rust1.$round.json" "${rust_args[@]}"
  rust_single_json+=("$work/rust1.$round.json")

  echo "== Python side (round $round of $rounds)"
  load_python+=("$(cut -d' ' -f1-3 /proc/loadavg)")
  "${py_env[@]}" "$py" peers/bench.py --train "$work/train.csv" --test "$work/test.csv" \
    --out "$work/peers.$round.json" "${py_args[@]}"
  peers_json+=("$work/peers.$round.json")
done

echo "== scaling study"
"$bin/examples/scaling" --out "$work/scaling.json" --svg "$svg" --seed "$seed" "${scaling_args[@]}"

join() { local IFS="|"; echo "$*"; }
"$py" - "$work/run.json" "$(join "${load_rust[@]}")" "$(join "${load_python[@]}")" <<EOF
import json, sys, datetime
json.dump({
    "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    "seed": $seed,
    "wall_s": $(( $(date +%s) - start_s )),
    "load_rust": sys.argv[2].split("|"),
    "load_python": sys.argv[3].split("|"),
    "openblas_coretype": "$coretype",
    "openblas_l2_size": "$l2size",
    "openblas_unset": $( $unset_openblas && echo True || echo False ),
}, open(sys.argv[1], "w"))
EOF
"$py" peers/compose_benchmarks.py --rust "${rust_json[@]}" --peers "${peers_json[@]}" \
  --rust-single "${rust_single_json[@]}" \
  --scaling "$work/scaling.json" --run-info "$work/run.json" --out "$out_md"
echo "== wrote $out_md and $svg"
