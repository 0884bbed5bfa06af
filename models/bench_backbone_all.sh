#!/usr/bin/env bash
# Runs every backbone variant of BENCHMARKS.md ("Visual backbone") in one session,
# interleaved round by round so machine load hits all variants alike, and prints the table.
#
#   bash models/bench_backbone_all.sh DIR ROUNDS
#
# DIR holds vits16_224x224.onnx and vits16_448x448.onnx (models/MODEL_CARD.md says how to
# make them) and two release builds of `cotrate` (`bench backbone` is the same code):
#   cotrate_backbone_st  cargo build --release -p cotrate --no-default-features
#                        (single-threaded, rayon-free backbone)
#   cotrate_backbone_mt  cargo build --release -p cotrate (default: `multithread` on)
# PYTHON (default python3) must have onnxruntime (models/requirements.txt).
set -euo pipefail
dir=${1:?model dir}
rounds=${2:-3}
py=${PYTHON:-python3}
here=$(cd "$(dirname "$0")" && pwd)
out=$dir/results
mkdir -p "$out"
runs=10

run() { # name size cmd...
  local name=$1 size=$2; shift 2
  local json=$out/${name}_${size}_r${round}.json
  "$@" --json "$json" | tail -1
}

for round in $(seq 1 "$rounds"); do
  for s in 224 448; do
    m=$dir/vits16_${s}x${s}.onnx
    r=$runs; [ "$s" = 448 ] && r=5
    common=(--model "$m" --height "$s" --width "$s" --runs "$r" --warmup 2)
    run ort_t1 $s "$py" "$here/bench_onnxruntime.py" "${common[@]}" --threads 1
    run ort_t2 $s "$py" "$here/bench_onnxruntime.py" "${common[@]}" --threads 2
    run tract_t1 $s "$dir/cotrate_backbone_st" bench backbone "${common[@]}"
    run tract_t1_transformers $s "$dir/cotrate_backbone_st" bench backbone "${common[@]}" --transformers
    run tract_t1_noavx512 $s env TRACT_CPU_ISA=-avx512f "$dir/cotrate_backbone_st" bench backbone "${common[@]}"
    run tract_t2 $s "$dir/cotrate_backbone_mt" bench backbone "${common[@]}" --threads 2
    run tract_t2_transformers $s "$dir/cotrate_backbone_mt" bench backbone "${common[@]}" --threads 2 --transformers
    run tract_t2_noavx512 $s env TRACT_CPU_ISA=-avx512f "$dir/cotrate_backbone_mt" bench backbone "${common[@]}" --threads 2
    if [ "$s" = 224 ]; then
      run tract_t1_f16 $s "$dir/cotrate_backbone_st" bench backbone "${common[@]}" --f16
    fi
  done
done

"$py" - "$out" <<'EOF'
import glob, json, os, re, statistics, sys
rows = {}
for f in sorted(glob.glob(os.path.join(sys.argv[1], "*.json"))):
    name, size = re.match(r"(.*)_(\d+)_r\d+\.json", os.path.basename(f)).groups()
    j = json.load(open(f))
    rows.setdefault((int(size), name), []).append(j)
print("| size | variant | threads | median of medians ms | best min ms | rounds |")
print("|---|---|---|---|---|---|")
for (size, name), js in sorted(rows.items()):
    med = statistics.median(j["median_ms"] for j in js)
    mn = min(j["min_ms"] for j in js)
    print(f"| {size} | {name} | {js[0]['threads']} | {med:.1f} | {mn:.1f} | {len(js)} |")
EOF
