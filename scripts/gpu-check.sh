#!/usr/bin/env bash
# The prepared check for a machine with a GPU (issue 13): builds, runs the GPU parity tests,
# measures throughput at batches 64 to 65536, runs one nominal rear at population 256 on the GPU
# backend and one robust rear, prints one summary and writes it as JSON. Meant to finish in under
# 8 minutes on a data-centre GPU once built; each step has its own time limit (a cap on a stuck
# step, not an estimate), and a step that fails or runs out of time is reported, not fatal.
#
#   scripts/gpu-check.sh [OUT_DIR]        # default: target/gpu-check
#   GPU_CHECK_QUICK=1 scripts/gpu-check.sh  # a few-minute rehearsal on a software adapter
#
# Every figure it writes names the adapter it ran on (`hyq-gpu info`, the bench's device column).
set -u
out="${1:-target/gpu-check}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
cd "$(dirname "$0")/.."
bin=target/release/hyq-gpu
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

if [ "${GPU_CHECK_QUICK:-0}" = 1 ]; then
    batches=64,256
    bench_steps=20
    rear_evals=1024
    robust_evals=2000
    seeds=1-2
    seeds_evals=256
    tests=(gpu::stages_on_the_gpu_equal_the_cpu_f32_stages gpu::assembled_wgsl_validates)
else
    batches=64,256,1024,4096,16384,65536
    bench_steps=100
    rear_evals=60000
    robust_evals=210000
    seeds=1-8
    seeds_evals=2048
    tests=(gpu:: gpu_spatial::)
fi

steps=()
# step NAME LIMIT_S COMMAND...: runs it with its output in $out/NAME.log; records rc and seconds.
step() {
    local name="$1" limit="$2"
    shift 2
    local start=$SECONDS
    echo "== $name (at most ${limit} s): $*"
    timeout "$limit" "$@" >"$out/$name.log" 2>&1
    local rc=$?
    local took=$((SECONDS - start))
    echo "   rc $rc after ${took} s (log: $out/$name.log)"
    tail -n 4 "$out/$name.log" | sed 's/^/   | /'
    steps+=("{\"step\": \"$name\", \"rc\": $rc, \"seconds\": $took}")
    return $rc
}

# The test binary and, with it, the binary (the tests run it): one build, the same one the parity
# step then runs without compiling.
step build 600 cargo test --release --locked --test tests --no-run ||
    { echo "the build failed: nothing else runs"; exit 1; }
step adapters 60 "$bin" info
HYQ_GPU_REQUIRE_ADAPTER=1 step parity 240 cargo test --release --locked --test tests -- "${tests[@]}"
step bench 180 "$bin" bench --backends cpu,gpu --lanes 0 --batches "$batches" --steps "$bench_steps" \
    --json "$out/bench.json"
step rear-pop256 120 "$bin" optimize --task rear --worlds 1 --pop 256 --backend gpu --seed 1 \
    --max-evals "$rear_evals" --no-progress-bar --force --out "$out/rear-pop256"
# Eight seeds of the same rear (two in the rehearsal), their generations in the same dispatches.
step seeds 150 "$bin" optimize --task rear --worlds 1 --pop 256 --backend gpu --seeds "$seeds" \
    --max-evals "$seeds_evals" --no-progress-bar --force --out "$out/seeds"
step robust-rear 240 "$bin" optimize --task rear --backend gpu --seed 1 \
    --max-evals "$robust_evals" --no-progress-bar --force --out "$out/robust-rear"

# The adapter: `info`'s first adapter, "[0] NAME", and its backend line.
adapter="$(grep -m1 -A1 '^\[0\]' "$out/adapters.log" | tr -s ' \n\t' ' ' | tr -d '"\\' | sed 's/^ *//; s/ *$//')"
# A file's JSON if it parses (a step killed mid-write leaves none), else null.
json_of() {
    if [ -s "$1" ] && { ! command -v python3 >/dev/null || python3 -m json.tool "$1" >/dev/null 2>&1; }; then
        cat "$1"
    else
        echo null
    fi
}
quick=false
[ "${GPU_CHECK_QUICK:-0}" = 1 ] && quick=true
{
    echo "{"
    echo "  \"adapter\": \"$adapter\","
    echo "  \"quick\": $quick,"
    echo "  \"steps\": [$(IFS=,; echo "${steps[*]}")],"
    echo "  \"bench\": $(json_of "$out/bench.json"),"
    echo "  \"rear_pop256_best\": $(json_of "$out/rear-pop256/best.json"),"
    echo "  \"robust_rear_robustness\": $(json_of "$out/robust-rear/robustness.json")"
    echo "}"
} >"$out/summary.json"

echo
echo "== summary (adapter: $adapter)"
for s in "${steps[@]}"; do echo "   $s"; done
grep -E "^(backend|cpu|gpu)" "$out/bench.log" 2>/dev/null | sed 's/^/   /'
grep -hE "^(run |seed [0-9]|[0-9]+ runs together)" "$out/seeds.log" 2>/dev/null | sed 's/^/   seeds: /'
for run in rear-pop256 robust-rear; do
    grep -hE "^(stopped|goal|kept candidate|[0-9]+ rollouts, )" "$out/$run.log" 2>/dev/null |
        sed "s/^/   $run: /"
    grep -hE "held-out|success rate" "$out/$run.log" 2>/dev/null | tail -n 2 | sed "s/^/   $run: /"
done
echo "   written: $out/summary.json"
