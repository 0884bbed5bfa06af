#!/usr/bin/env python3
"""Self-supervised (label-free) pretraining of the tiny DINOv3 backbone on simulator camera frames.

Pipeline
  1. images: for every `--images-from ROBOT:SEED` (seed must be >= 5000) run
     `SIM sim --robot ROBOT --scenario continual --seed SEED --seconds N --out CACHE/sim_ROBOTSEED.mcap`
     (skipped when the MCAP exists), then read ONLY `/camera/image_raw` (rgb8) from it and cache
     the frames as uint8 `CACHE/frames_ROBOTSEED.npy` [N, H, W, 3]. `/gt/*` topics are never read.
     `--mcap PATH` adds an existing MCAP instead.
  2. model: the DINOv3 architecture of models/export_dinov3.py (`--config tiny`: hidden 64,
     2 layers, 2 heads, MLP 128, 4 registers, RoPE, LayerScale 0.1), random init with `--seed`.
  3. objective (no labels): DINO-style self-distillation with an EMA teacher, applied densely:
       * two random crops (mild scale jitter, hflip, mild colour jitter, light blur) of a frame;
       * the student sees view A with a random block of patch tokens masked (iBOT-style mask
         token), the teacher sees view B unmasked;
       * patch loss: for every student patch of view A, the teacher's patch-head distribution
         at the SAME image location in view B (known crop geometry, bilinear grid_sample on the
         teacher's patch grid) is the target; cross-entropy of softmax(student/0.1) against
         centred, sharpened softmax((teacher - c)/0.04); symmetric over the two views;
       * class-token DINO loss between the two views (same centring/sharpening), weight 0.5;
       * Koleo-free; collapse is prevented by centring + sharpening (standard DINO).
  4. export: the trained backbone (student or teacher, `--export teacher` default) goes through
     export_dinov3.export (dynamo, opset 18, static RoPE split, symbolic H, W), so the file obeys
     models/MODEL_CARD.md; onnxruntime is compared against PyTorch at 240x320 and 64x96.

Usage (from the repository root; the committed models/tiny_ssl.onnx came from this command,
829 steps in the 20 minutes on a loaded 2-core machine; with `--schedule time` the step count
depends on the machine, `--schedule steps --max-steps N` is bit-reproducible for a seed)
  cargo build --release -p cotrate
  python models/pretrain_backbone.py --sim target/release/cotrate \
      --images-from spot:5000,spot:5001,spot:5002,husky:5003,husky:5004 \
      --minutes 20 --seed 1 --out models/tiny_ssl.onnx
"""

import argparse
import math
import os
import random
import subprocess
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import export_dinov3 as ex  # noqa: E402  (model definition, static RoPE, ONNX export)
from transformers import DINOv3ViTConfig, DINOv3ViTModel  # noqa: E402

CAMERA_TOPIC = "/camera/image_raw"
MEAN = torch.tensor(ex.IMAGENET_MEAN).view(1, 3, 1, 1)
STD = torch.tensor(ex.IMAGENET_STD).view(1, 3, 1, 1)
P = ex.PATCH


# ---------------------------------------------------------------- images
def extract_frames(mcap_path, every):
    from mcap_ros2.reader import read_ros2_messages

    frames = []
    for i, m in enumerate(read_ros2_messages(mcap_path, topics=[CAMERA_TOPIC])):
        assert m.channel.topic == CAMERA_TOPIC
        if i % every:
            continue
        msg = m.ros_msg
        assert msg.encoding == "rgb8", msg.encoding
        a = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.step)
        frames.append(a[:, : msg.width * 3].reshape(msg.height, msg.width, 3).copy())
    return np.stack(frames)


def gather_images(args):
    os.makedirs(args.cache, exist_ok=True)
    sets = []
    for spec in [s for s in (args.images_from or "").split(",") if s]:
        robot, seed = spec.split(":")
        seed = int(seed)
        if seed < 5000:
            raise SystemExit(f"seed {seed}: pretraining images must come from seeds >= 5000")
        tag = f"{robot}{seed}-{args.sim_exposure}"
        npy = os.path.join(args.cache, f"frames_{tag}.npy")
        if not os.path.exists(npy):
            mcap = os.path.join(args.cache, f"sim_{tag}.mcap")
            if not os.path.exists(mcap):
                cmd = [args.sim, "sim", "--robot", robot, "--scenario", "continual", "--seed", str(seed),
                       "--seconds", str(args.sim_seconds), "--exposure", args.sim_exposure, "--out", mcap]
                print("+", " ".join(cmd), flush=True)
                subprocess.run(["nice", "-n", "5"] + cmd, check=True)
            fr = extract_frames(mcap, args.every)
            np.save(npy, fr)
            if not args.keep_mcap:
                os.remove(mcap)
        fr = np.load(npy)
        print(f"images {robot}:{seed}: {fr.shape}", flush=True)
        sets.append(fr)
    for path in args.mcap or []:
        fr = extract_frames(path, args.every)
        print(f"images {path}: {fr.shape}", flush=True)
        sets.append(fr)
    if not sets:
        raise SystemExit("no images: give --images-from or --mcap")
    # frames of different cameras may differ in size: resize all to the first one's size
    h, w = sets[0].shape[1:3]
    out = []
    for s in sets:
        t = torch.from_numpy(s).permute(0, 3, 1, 2)
        if t.shape[2:] != (h, w):
            t = F.interpolate(t.float(), size=(h, w), mode="bilinear", align_corners=False).round().clamp(0, 255).byte()
        out.append(t)
    return torch.cat(out)  # [N, 3, H, W] uint8


# ---------------------------------------------------------------- model
def build_backbone(seed):
    torch.manual_seed(seed)
    config = DINOv3ViTConfig(**ex.CONFIGS["tiny"])
    config._attn_implementation = "eager"
    return DINOv3ViTModel(config)


class Head(torch.nn.Module):
    """DINO projection head: MLP -> l2-normalised bottleneck -> weight-normalised prototypes."""

    def __init__(self, d, hidden=256, bottleneck=64, k=256):
        super().__init__()
        self.mlp = torch.nn.Sequential(torch.nn.Linear(d, hidden), torch.nn.GELU(),
                                       torch.nn.Linear(hidden, bottleneck))
        self.last = torch.nn.utils.parametrizations.weight_norm(torch.nn.Linear(bottleneck, k, bias=False))
        self.last.parametrizations.weight.original0.data.fill_(1.0)

    def forward(self, x):
        return self.last(F.normalize(self.mlp(x), dim=-1))


class Net(torch.nn.Module):
    def __init__(self, backbone, d, k_cls, k_patch):
        super().__init__()
        self.backbone = backbone
        self.cls_head = Head(d, k=k_cls)
        self.patch_head = Head(d, k=k_patch)

    def forward(self, x, mask=None):
        """x [B,3,H,W] normalised; mask [B, h*w] bool (True = patch replaced by the model's
        own mask token, DINOv3ViTEmbeddings' bool_masked_pos). Returns last_hidden_state."""
        return self.backbone(pixel_values=x, bool_masked_pos=mask).last_hidden_state


# ---------------------------------------------------------------- augmentation
def view_box(H, W, oh, ow, scale, rng):
    """A random crop (y0, x0, ch, cw) in source pixels, aspect of the output, and an h-flip."""
    s = rng.uniform(*scale)  # fraction of the source height
    ch = H * s
    cw = min(W, ch * ow / oh)
    y0 = rng.uniform(0, H - ch)
    x0 = rng.uniform(0, W - cw)
    return (y0, x0, ch, cw), rng.random() < 0.5


def sample_views(src, boxes, flips, oh, ow):
    """src [V,3,H,W] 0..1 -> the V crops resampled to [V,3,oh,ow] (bilinear)."""
    V, _, H, W = src.shape
    b = torch.tensor(boxes, dtype=torch.float32)  # [V,4]
    t = (torch.arange(oh, dtype=torch.float32) + 0.5) / oh
    u = (torch.arange(ow, dtype=torch.float32) + 0.5) / ow
    fl = torch.tensor(flips).view(V, 1)
    u = torch.where(fl, 1 - u.view(1, -1), u.view(1, -1))  # [V,ow]
    ys = b[:, 0:1] + t.view(1, -1) * b[:, 2:3]  # [V,oh]
    xs = b[:, 1:2] + u * b[:, 3:4]  # [V,ow]
    gy = (ys / H * 2 - 1).view(V, oh, 1).expand(V, oh, ow)
    gx = (xs / W * 2 - 1).view(V, 1, ow).expand(V, oh, ow)
    grid = torch.stack([gx, gy], dim=-1)
    return F.grid_sample(src, grid, mode="bilinear", align_corners=False, padding_mode="border")


def colour_aug_batch(v, rng, strength, p_blur=0.3):
    """Mild per-view brightness/contrast/saturation jitter (no hue shift) and light blur."""
    V = v.shape[0]
    if strength > 0:
        f = torch.tensor([[1 + rng.uniform(-strength, strength) for _ in range(3)] for _ in range(V)])
        v = v * f[:, 0].view(V, 1, 1, 1)
        m = v.mean(dim=(1, 2, 3), keepdim=True)
        v = (v - m) * f[:, 1].view(V, 1, 1, 1) + m
        g = v.mean(1, keepdim=True)
        v = (v - g) * f[:, 2].view(V, 1, 1, 1) + g
    blur = torch.tensor([rng.random() < p_blur for _ in range(V)]).view(V, 1, 1, 1)
    if bool(blur.any()):
        k = torch.tensor([1.0, 2.0, 1.0]) / 4
        k2 = (k[:, None] * k[None, :]).view(1, 1, 3, 3).repeat(3, 1, 1, 1)
        vb = F.conv2d(F.pad(v, (1, 1, 1, 1), mode="replicate"), k2, groups=3)
        v = torch.where(blur, vb, v)
    return v.clamp(0, 1)


def patch_centres(box, flip, gh, gw, H, W):
    """Source-image coordinates (normalised -1..1) of the patch centres of a view."""
    y0, x0, ch, cw = box
    ys = y0 + (torch.arange(gh) + 0.5) / gh * ch
    xs = x0 + (torch.arange(gw) + 0.5) / gw * cw
    if flip:
        xs = xs.flip(0)
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    return gy, gx


def correspond(box_a, flip_a, box_b, flip_b, gh, gw, H, W):
    """For each patch of view A, its location in view B's patch grid as grid_sample coords
    (-1..1, align_corners=False over B's grid) and whether it lies inside B."""
    gy, gx = patch_centres(box_a, flip_a, gh, gw, H, W)
    y0, x0, ch, cw = box_b
    u = (gx - x0) / cw  # 0..1 in B's crop
    v = (gy - y0) / ch
    if flip_b:
        u = 1 - u
    inside = (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    grid = torch.stack([u * 2 - 1, v * 2 - 1], dim=-1)
    return grid, inside


def block_mask(gh, gw, ratio, rng):
    m = torch.zeros(gh, gw, dtype=torch.bool)
    target = int(ratio * gh * gw)
    tries = 0
    while m.sum() < target and tries < 20:
        tries += 1
        area = rng.uniform(4, max(5, target - int(m.sum()) + 1))
        asp = math.exp(rng.uniform(math.log(0.3), math.log(3.3)))
        h = max(1, min(gh, int(round(math.sqrt(area * asp)))))
        w = max(1, min(gw, int(round(math.sqrt(area / asp)))))
        t = rng.randint(0, gh - h)
        l = rng.randint(0, gw - w)
        m[t:t + h, l:l + w] = True
    return m.flatten()


# ---------------------------------------------------------------- loss
def dino_ce(s_logits, t_logits, center, ts, tt):
    t = F.softmax((t_logits - center) / tt, dim=-1)
    return -(t * F.log_softmax(s_logits / ts, dim=-1)).sum(-1)


# ---------------------------------------------------------------- export
def export_onnx(backbone, out):
    backbone.eval()
    prefix = 1 + backbone.config.num_register_tokens
    ex.modeling_dinov3_vit.apply_rotary_pos_emb = ex.static_rope(prefix)
    ex.export(backbone, "dynamic", out)
    for (h, w) in [(240, 320), (64, 96)]:
        ex.compare_ort(backbone, out, h, w, 1)


# ---------------------------------------------------------------- main
def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--images-from", help="comma separated ROBOT:SEED (seeds >= 5000), e.g. spot:5000,husky:5003")
    p.add_argument("--mcap", action="append", help="an existing MCAP log to take camera frames from")
    p.add_argument("--sim", default="target/release/cotrate", help="cotrate sim binary")
    p.add_argument("--sim-seconds", type=int, default=300)
    p.add_argument("--sim-exposure", choices=["fixed", "metered"], default="fixed",
                   help="the simulated camera's exposure (the committed file's frames: fixed)")
    p.add_argument("--every", type=int, default=1, help="keep every N-th camera frame")
    p.add_argument("--cache", default=os.path.join(os.environ.get("TMPDIR", "/tmp"), "cotrate_pretrain_cache"))
    p.add_argument("--keep-mcap", action="store_true")
    p.add_argument("--extract-only", action="store_true")
    p.add_argument("--minutes", type=float, default=20.0, help="wall-clock cap of training")
    p.add_argument("--max-steps", type=int, default=100000, help="step cap (and schedule length with --schedule steps)")
    p.add_argument("--schedule", choices=["time", "steps"], default="time",
                   help="lr/EMA/temperature schedules over the wall-clock budget or over --max-steps")
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--view-size", type=int, nargs=2, default=[128, 160], metavar=("H", "W"))
    p.add_argument("--scale", type=float, nargs=2, default=[0.45, 0.8],
                   help="crop side fraction of the source (view pixels ~ source pixels at 0.5-0.67)")
    p.add_argument("--colour", type=float, default=0.15, help="brightness/contrast/saturation jitter")
    p.add_argument("--mask-ratio", type=float, nargs=2, default=[0.1, 0.5])
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--wd", type=float, default=0.04)
    p.add_argument("--ema", type=float, nargs=2, default=[0.99, 0.999])
    p.add_argument("--k-patch", type=int, default=256)
    p.add_argument("--k-cls", type=int, default=256)
    p.add_argument("--cls-weight", type=float, default=0.5)
    p.add_argument("--decorr-weight", type=float, default=0.0,
                   help="weight of the patch-feature decorrelation regulariser (0: off)")
    p.add_argument("--t-student", type=float, default=0.1)
    p.add_argument("--t-teacher", type=float, nargs=2, default=[0.04, 0.07])
    p.add_argument("--export", choices=["teacher", "student"], default="teacher")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", required=False)
    args = p.parse_args()

    torch.set_num_threads(args.threads)
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    rng = random.Random(args.seed)

    imgs = gather_images(args)
    print(f"training images: {tuple(imgs.shape)}", flush=True)
    if args.extract_only:
        return
    if not args.out:
        p.error("--out is required")
    N, _, H, W = imgs.shape

    d = ex.CONFIGS["tiny"]["hidden_size"]
    student = Net(build_backbone(args.seed), d, args.k_cls, args.k_patch)
    teacher = Net(build_backbone(args.seed), d, args.k_cls, args.k_patch)
    teacher.load_state_dict(student.state_dict())
    for q in teacher.parameters():
        q.requires_grad_(False)
    prefix = 1 + ex.REGISTER_TOKENS
    ex.modeling_dinov3_vit.apply_rotary_pos_emb = ex.static_rope(prefix)  # same maths as export

    params_wd = [q for n, q in student.named_parameters() if q.ndim >= 2 and "token" not in n]
    params_nowd = [q for n, q in student.named_parameters() if not (q.ndim >= 2 and "token" not in n)]
    opt = torch.optim.AdamW([{"params": params_wd, "weight_decay": args.wd},
                             {"params": params_nowd, "weight_decay": 0.0}], lr=args.lr)
    c_patch = torch.zeros(1, args.k_patch)
    c_cls = torch.zeros(1, args.k_cls)

    oh, ow = args.view_size
    gh, gw = oh // P, ow // P
    budget = args.minutes * 60
    t0 = time.time()
    # estimate total steps from the first 10 steps' speed for the schedules
    est_total = None
    step = 0
    hist = []
    student.train()
    teacher.train()
    while step < args.max_steps:
        el = time.time() - t0
        if el > budget:
            break
        if step == 10:
            est_total = int(budget / (el / 10))
            print(f"~{el / 10:.2f} s/step -> ~{est_total} steps in {args.minutes} min", flush=True)
        # schedules follow the wall-clock budget (the machine is shared: steps/s varies), or
        # --max-steps when that is the tighter limit
        # (--schedule steps: from the step count alone, reproducible run to run given the seed)
        prog = min(1.0, step / args.max_steps if args.schedule == "steps" else max(el / budget, step / args.max_steps))
        warm = 0.05
        lr = args.lr * (prog / warm if prog < warm else 0.5 * (1 + math.cos(math.pi * (prog - warm) / (1 - warm))))
        lr = max(lr, args.lr * 0.01) if step > 0 else args.lr * 0.01
        for g in opt.param_groups:
            g["lr"] = lr
        ema = args.ema[1] - (args.ema[1] - args.ema[0]) * 0.5 * (1 + math.cos(math.pi * prog))
        tt = args.t_teacher[0] + (args.t_teacher[1] - args.t_teacher[0]) * min(1.0, prog / 0.3)

        # ---- batch (vectorised: one grid_sample for all views)
        idx = [rng.randrange(N) for _ in range(args.batch)]
        src = imgs[idx].float().div_(255).repeat_interleave(2, dim=0)  # [2B,3,H,W], pairs (a,b)
        boxes, flips, grids, insides, masks = [], [], [], [], []
        for i in range(args.batch):
            pair = [view_box(H, W, oh, ow, args.scale, rng) for _ in range(2)]
            (ba, fa), (bb, fb) = pair
            ga, ia = correspond(ba, fa, bb, fb, gh, gw, H, W)  # A patches in B grid
            gb, ib = correspond(bb, fb, ba, fa, gh, gw, H, W)  # B patches in A grid
            r = rng.uniform(*args.mask_ratio)
            boxes += [ba, bb]
            flips += [fa, fb]
            grids += [ga, gb]
            insides += [ia, ib]
            masks += [block_mask(gh, gw, r, rng), block_mask(gh, gw, r, rng)]
        views = sample_views(src, boxes, flips, oh, ow)
        views = colour_aug_batch(views, rng, args.colour)
        x = (views - MEAN) / STD  # [2B,3,oh,ow]
        grid = torch.stack(grids)  # [2B, gh, gw, 2]
        inside = torch.stack(insides).flatten(1)  # [2B, gh*gw]
        mask = torch.stack(masks)  # [2B, gh*gw]
        # partner index: view 2i <-> 2i+1
        partner = torch.arange(2 * args.batch).view(-1, 2).flip(1).flatten()

        with torch.no_grad():
            th = teacher(x)
            t_cls = teacher.cls_head(th[:, 0])
            t_patch = teacher.patch_head(th[:, prefix:])  # [2B, hw, K]
            # teacher patch logits of the partner view resampled at this view's patch locations
            tp = t_patch[partner].transpose(1, 2).reshape(2 * args.batch, args.k_patch, gh, gw)
            tp = F.grid_sample(tp, grid, mode="bilinear", align_corners=False, padding_mode="border")
            tp = tp.flatten(2).transpose(1, 2)  # [2B, hw, K]
        sh = student(x, mask)
        s_cls = student.cls_head(sh[:, 0])
        s_patch = student.patch_head(sh[:, prefix:])

        lp = dino_ce(s_patch, tp, c_patch, args.t_student, tt)  # [2B, hw]
        w = inside.float()
        loss_patch = (lp * w).sum() / w.sum().clamp(min=1)
        loss_cls = dino_ce(s_cls, t_cls[partner], c_cls, args.t_student, tt).mean()
        loss = loss_patch + args.cls_weight * loss_cls
        loss_dec = torch.zeros(())
        if args.decorr_weight > 0:
            # spread regulariser on the backbone's own patch features (what COTRATE consumes):
            # squared off-diagonal correlations across the batch's patches, against the
            # dimensional collapse (few dominant directions) the distillation alone produces
            z = sh[:, prefix:].reshape(-1, sh.shape[-1])
            z = (z - z.mean(0)) / (z.std(0) + 1e-4)
            corr = (z.T @ z) / z.shape[0]
            off = corr - torch.diag(torch.diag(corr))
            loss_dec = off.pow(2).sum() / z.shape[1]
            loss = loss + args.decorr_weight * loss_dec

        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(student.parameters(), 3.0)
        opt.step()
        with torch.no_grad():
            for ps, pt in zip(student.parameters(), teacher.parameters()):
                pt.mul_(ema).add_(ps.detach(), alpha=1 - ema)
            c_patch.mul_(0.9).add_(t_patch.reshape(-1, args.k_patch).mean(0, keepdim=True), alpha=0.1)
            c_cls.mul_(0.9).add_(t_cls.mean(0, keepdim=True), alpha=0.1)
            # diagnostics: teacher patch-prototype usage entropy (collapse check)
            tprob = F.softmax((t_patch - c_patch) / tt, dim=-1).reshape(-1, args.k_patch).mean(0)
            usage = float(torch.exp(-(tprob * tprob.clamp_min(1e-12).log()).sum()))
        hist.append((step, loss_patch.item(), loss_cls.item(), loss_dec.item()))
        if step % 25 == 0:
            print(f"step {step:5d} t={time.time() - t0:6.0f}s lr={lr:.2e} ema={ema:.4f} tt={tt:.3f} "
                  f"patch={float(loss_patch):.4f} cls={float(loss_cls):.4f} decorr={float(loss_dec):.3f} "
                  f"proto_usage={usage:.1f}",
                  flush=True)
        step += 1

    print(f"trained {step} steps in {(time.time() - t0) / 60:.1f} min", flush=True)
    np.save(os.path.splitext(args.out)[0] + "_loss.npy", np.array(hist))
    net = teacher if args.export == "teacher" else student
    torch.save(net.backbone.state_dict(), os.path.splitext(args.out)[0] + ".pt")
    export_onnx(net.backbone, args.out)


if __name__ == "__main__":
    sys.exit(main())
