#!/usr/bin/env python3
"""Reference timing of one backbone inference on onnxruntime (CPU), the counterpart of
`cotrate bench backbone`: same model file, same input size, same warm-up/runs protocol,
same JSON keys {"median_ms", "min_ms", "runs", "threads"} (plus "engine", "height", "width",
"model").

    python models/bench_onnxruntime.py --model vits16_224x224.onnx --height 224 --width 224 \
        --threads 2 --json ort_224.json

--compare-npy IN.npy OUT.npy additionally runs IN through onnxruntime and prints max abs and
relL2 against OUT (e.g. the output of `cotrate features --input-npy`).
"""

import argparse
import json
import time

import numpy as np
import onnxruntime as ort


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True)
    p.add_argument("--height", type=int, default=224)
    p.add_argument("--width", type=int, default=224)
    p.add_argument("--threads", type=int, default=1, help="intra-op threads")
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--json")
    p.add_argument("--compare-npy", nargs=2, metavar=("IN", "OUT"))
    args = p.parse_args()

    so = ort.SessionOptions()
    so.intra_op_num_threads = args.threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    sess = ort.InferenceSession(args.model, so, providers=["CPUExecutionProvider"])
    name = sess.get_inputs()[0].name

    if args.compare_npy:
        x = np.load(args.compare_npy[0])
        want = sess.run(None, {name: x})[0].astype(np.float64)
        got = np.load(args.compare_npy[1]).astype(np.float64)
        d = got - want
        print(f"compare {args.compare_npy[1]} vs onnxruntime: shape {got.shape} "
              f"max_abs {np.abs(d).max():.3e} relL2 {np.linalg.norm(d) / np.linalg.norm(want):.3e}")

    rng = np.random.default_rng(0)
    x = rng.uniform(-2, 2, (1, 3, args.height, args.width)).astype(np.float32)
    for _ in range(args.warmup):
        sess.run(None, {name: x})
    times = []
    for _ in range(args.runs):
        t = time.perf_counter()
        sess.run(None, {name: x})
        times.append((time.perf_counter() - t) * 1e3)
    times.sort()
    result = {
        "median_ms": float(np.median(times)),
        "min_ms": times[0],
        "runs": len(times),
        "threads": args.threads,
        "engine": f"onnxruntime {ort.__version__}",
        "height": args.height,
        "width": args.width,
        "model": args.model,
    }
    print(f"bench backbone onnxruntime {args.height}x{args.width} threads {args.threads}: "
          f"median {result['median_ms']:.2f} ms, min {result['min_ms']:.2f} ms over {len(times)} runs")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
            f.write("\n")


if __name__ == "__main__":
    main()
