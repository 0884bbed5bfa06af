#!/usr/bin/env python3
"""Export a DINOv3 ViT backbone to ONNX under the COTRATE backbone contract (MODEL_CARD.md).

Two sources of weights:

  * official weights from a local Hugging Face-format checkpoint directory
    (config.json + model.safetensors, e.g. facebook/dinov3-vits16-pretrain-lvd1689m
    downloaded by the user elsewhere):
        python models/export_dinov3.py --checkpoint DIR --size 224 224 --out vits16.onnx
  * random initialisation of a known config, for tests and benchmarks:
        python models/export_dinov3.py --random-init --config vits16 --size 224 224 --out vits16_224.onnx
        python models/export_dinov3.py --random-init --config tiny --size dynamic --out models/tiny_dinov3.onnx

The exporter is torch.onnx's dynamo exporter, opset 18, with eager attention: the legacy
TorchScript exporter is numerically off for DINOv3 (relL2 ~3e-3 against PyTorch), the dynamo
one matches to ~1e-6. Before export the RoPE prefix/patch split is rewritten as static slicing
on the known prefix count (1 class + R register tokens), which is numerically identical and lets
tract type one plan with symbolic H and W; the RoPE cos/sin tables are expanded to the full
[B, heads, P, head_dim] so tract multiplies same-shape tensors (its fast path).

Extra outputs:
  --reference-prefix P --reference-size H W  writes P_input.npy (a seeded NCHW input) and
      P_output.npy (onnxruntime's output on the exported file) and checks onnxruntime
      against PyTorch;
  --bad-models DIR  writes the small contract-breaking models the Rust tests load.

Every run prints the onnxruntime-vs-PyTorch max abs and relL2 difference of the export.
"""

import argparse
import math
import os
import sys

import numpy as np
import onnx
import torch
from onnx import TensorProto, helper
from transformers import DINOv3ViTConfig, DINOv3ViTModel
from transformers.models.dinov3_vit import modeling_dinov3_vit

PATCH = 16
REGISTER_TOKENS = 4
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)

CONFIGS = {
    # ViT-S/16 as the official DINOv3 small model: 384 wide, 12 layers, 6 heads, 4 registers.
    "vits16": dict(
        hidden_size=384,
        intermediate_size=1536,
        num_hidden_layers=12,
        num_attention_heads=6,
        num_register_tokens=REGISTER_TOKENS,
        layerscale_value=1.0e-5,
    ),
    # Same architecture, shrunk so the committed file stays a few hundred KB.
    "tiny": dict(
        hidden_size=64,
        intermediate_size=128,
        num_hidden_layers=2,
        num_attention_heads=2,
        num_register_tokens=REGISTER_TOKENS,
        layerscale_value=0.1,
    ),
}


class TokensOnly(torch.nn.Module):
    """Returns `last_hidden_state` [1, 1+R+(H/16)(W/16), D] only (after the final norm)."""

    def __init__(self, model: DINOv3ViTModel):
        super().__init__()
        self.model = model

    def forward(self, pixel_values: torch.Tensor) -> torch.Tensor:
        return self.model(pixel_values=pixel_values).last_hidden_state


def static_rope(num_prefix: int):
    """`apply_rotary_pos_emb` with the prefix/patch split on a constant prefix count."""

    def apply_rotary_pos_emb(q, k, cos, sin, **kwargs):
        q_prefix, q_patches = q[..., :num_prefix, :], q[..., num_prefix:, :]
        k_prefix, k_patches = k[..., :num_prefix, :], k[..., num_prefix:, :]
        # cos/sin are [P, head_dim]; expanded to the full [B, heads, P, head_dim] the
        # multiplications are same-shape. Broadcast over the heads axis, tract moves that
        # axis to the middle and falls back to its generic (slow) broadcasting Mul.
        cos = cos.expand(q_patches.shape)
        sin = sin.expand(q_patches.shape)
        rot = modeling_dinov3_vit.rotate_half
        q_patches = (q_patches * cos) + (rot(q_patches) * sin)
        k_patches = (k_patches * cos) + (rot(k_patches) * sin)
        return torch.cat((q_prefix, q_patches), dim=-2), torch.cat((k_prefix, k_patches), dim=-2)

    return apply_rotary_pos_emb


def build_model(args) -> DINOv3ViTModel:
    if args.checkpoint:
        model = DINOv3ViTModel.from_pretrained(args.checkpoint, attn_implementation="eager")
    else:
        torch.manual_seed(args.seed)
        config = DINOv3ViTConfig(**CONFIGS[args.config])
        config._attn_implementation = "eager"
        model = DINOv3ViTModel(config)
    model.eval()
    prefix = 1 + model.config.num_register_tokens
    modeling_dinov3_vit.apply_rotary_pos_emb = static_rope(prefix)
    return model


def export(model: DINOv3ViTModel, size, out: str):
    wrapper = TokensOnly(model).eval()
    if size == "dynamic":
        example = torch.randn(1, 3, 64, 96)
        ph = torch.export.Dim("ph", min=1, max=128)
        pw = torch.export.Dim("pw", min=1, max=128)
        dynamic_shapes = {"pixel_values": {2: PATCH * ph, 3: PATCH * pw}}
    else:
        example = torch.randn(1, 3, size[0], size[1])
        dynamic_shapes = None
    with torch.no_grad():
        program = torch.onnx.export(
            wrapper,
            (example,),
            dynamo=True,
            opset_version=18,
            input_names=["pixel_values"],
            output_names=["last_hidden_state"],
            dynamic_shapes=dynamic_shapes,
            external_data=False,
            optimize=True,
        )
    program.save(out, external_data=False)
    # One self-contained file: fold any external data back in and check the graph.
    proto = onnx.load(out, load_external_data=True)
    proto.producer_name = "cotrate export_dinov3.py"
    strip_metadata(proto)
    onnx.checker.check_model(proto)
    onnx.save(proto, out, save_as_external_data=False)
    print(f"wrote {out} ({os.path.getsize(out) / 1e6:.2f} MB)")


def strip_metadata(proto):
    """Drops the exporter's per-node provenance (stack traces, FX names): a third of a tiny
    file, and nothing a runtime reads."""
    graph = proto.graph
    for coll in (graph.node, graph.input, graph.output, graph.value_info, graph.initializer):
        for item in coll:
            del item.metadata_props[:]
            if hasattr(item, "doc_string"):
                item.doc_string = ""
    del proto.metadata_props[:]
    proto.metadata_props.add(key="cotrate.contract", value="pixel_values NCHW f32 ImageNet-normalised"
                             f" -> tokens [1, 1+R+(H/16)(W/16), D]; patch {PATCH}")


def compare_ort(model: DINOv3ViTModel, path: str, height: int, width: int, seed: int):
    """Runs the export on onnxruntime and PyTorch; returns (input, ort output)."""
    import onnxruntime as ort

    rng = np.random.default_rng(seed)
    x = rng.standard_normal((1, 3, height, width), dtype=np.float32)
    sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    y_ort = sess.run(None, {sess.get_inputs()[0].name: x})[0]
    with torch.no_grad():
        y_pt = TokensOnly(model)(torch.from_numpy(x)).numpy()
    diff = y_ort.astype(np.float64) - y_pt.astype(np.float64)
    rel = np.linalg.norm(diff) / np.linalg.norm(y_pt.astype(np.float64))
    tokens = 1 + model.config.num_register_tokens + (height // PATCH) * (width // PATCH)
    assert y_ort.shape == (1, tokens, model.config.hidden_size), y_ort.shape
    print(
        f"onnxruntime vs PyTorch at {height}x{width}: shape {y_ort.shape} "
        f"max_abs {np.abs(diff).max():.3e} relL2 {rel:.3e}"
    )
    return x, y_ort


def write_bad_models(out_dir: str):
    """Small ONNX files that break the contract in one way each."""
    os.makedirs(out_dir, exist_ok=True)

    # Input rank 3 ([1, 3, L]) instead of NCHW.
    x = helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, [1, 3, 256])
    y = helper.make_tensor_value_info("tokens", TensorProto.FLOAT, [1, 256, 3])
    node = helper.make_node("Transpose", ["pixel_values"], ["tokens"], perm=[0, 2, 1])
    g = helper.make_graph([node], "wrong_input_rank", [x], [y])
    save_small(helper.make_model(g, opset_imports=[helper.make_opsetid("", 18)]),
               os.path.join(out_dir, "wrong_input_rank.onnx"))

    # NCHW input but the output is [1, (H/16)(W/16), D]: patch tokens only, no class or
    # register tokens (a plain patch embedding), so the token count is wrong.
    d = 8
    rng = np.random.default_rng(0)
    w = helper.make_tensor("w", TensorProto.FLOAT, [d, 3, PATCH, PATCH],
                           rng.standard_normal(d * 3 * PATCH * PATCH).astype(np.float32).tolist())
    shape = helper.make_tensor("shape", TensorProto.INT64, [3], [1, d, -1])
    x = helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, [1, 3, "h", "w"])
    y = helper.make_tensor_value_info("tokens", TensorProto.FLOAT, [1, None, d])
    nodes = [
        helper.make_node("Conv", ["pixel_values", "w"], ["p"], kernel_shape=[PATCH, PATCH],
                         strides=[PATCH, PATCH]),
        helper.make_node("Reshape", ["p", "shape"], ["flat"]),
        helper.make_node("Transpose", ["flat"], ["tokens"], perm=[0, 2, 1]),
    ]
    g = helper.make_graph(nodes, "no_prefix_tokens", [x], [y], initializer=[w, shape])
    save_small(helper.make_model(g, opset_imports=[helper.make_opsetid("", 18)]),
               os.path.join(out_dir, "no_prefix_tokens.onnx"))

    # NCHW input but a rank-2 output (a pooled [1, 3] vector).
    x = helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, [1, 3, "h", "w"])
    y = helper.make_tensor_value_info("pooled", TensorProto.FLOAT, [1, 3])
    axes = helper.make_tensor("axes", TensorProto.INT64, [2], [2, 3])
    node = helper.make_node("ReduceMean", ["pixel_values", "axes"], ["pooled"], keepdims=0)
    g = helper.make_graph([node], "pooled_output", [x], [y], initializer=[axes])
    save_small(helper.make_model(g, opset_imports=[helper.make_opsetid("", 18)]),
               os.path.join(out_dir, "pooled_output.onnx"))


def save_small(model, path):
    onnx.checker.check_model(model)
    onnx.save(model, path)
    print(f"wrote {path} ({os.path.getsize(path)} bytes)")


def parse_size(values):
    if values == ["dynamic"]:
        return "dynamic"
    if len(values) != 2:
        raise SystemExit("--size takes H W or 'dynamic'")
    h, w = int(values[0]), int(values[1])
    if h <= 0 or w <= 0 or h % PATCH or w % PATCH:
        raise SystemExit(f"--size {h} {w}: both must be positive multiples of {PATCH}")
    return (h, w)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--checkpoint", help="local HF-format DINOv3 checkpoint directory")
    src.add_argument("--random-init", action="store_true", help="random weights of --config")
    p.add_argument("--config", choices=sorted(CONFIGS), default="vits16")
    p.add_argument("--size", nargs="+", default=["224", "224"], help="H W, or 'dynamic'")
    p.add_argument("--out", help="output .onnx file")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--reference-prefix", help="write PREFIX_input.npy and PREFIX_output.npy")
    p.add_argument("--reference-size", nargs=2, type=int, default=None, metavar=("H", "W"))
    p.add_argument("--bad-models", metavar="DIR", help="also write contract-breaking test models")
    p.add_argument("--check-size", nargs=2, type=int, action="append", metavar=("H", "W"),
                   help="extra sizes to compare onnxruntime against PyTorch at (dynamic exports)")
    args = p.parse_args()

    if args.bad_models:
        write_bad_models(args.bad_models)
    if not (args.checkpoint or args.random_init):
        if args.bad_models:
            return
        p.error("give --checkpoint DIR or --random-init")
    if not args.out:
        p.error("--out is required")

    size = parse_size(args.size)
    model = build_model(args)
    export(model, size, args.out)

    sizes = []
    if size != "dynamic":
        sizes.append(size)
    if args.reference_size:
        sizes.append(tuple(args.reference_size))
    for s in args.check_size or []:
        sizes.append(tuple(s))
    if not sizes:
        sizes.append((64, 96))
    for (h, w) in dict.fromkeys(sizes):
        x, y = compare_ort(model, args.out, h, w, args.seed + 1)
        if args.reference_prefix and args.reference_size and (h, w) == tuple(args.reference_size):
            np.save(f"{args.reference_prefix}_input.npy", x)
            np.save(f"{args.reference_prefix}_output.npy", y)
            print(f"wrote {args.reference_prefix}_input.npy {x.shape} and _output.npy {y.shape}")


if __name__ == "__main__":
    sys.exit(main())
