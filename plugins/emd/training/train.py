#!/usr/bin/env python3
"""Train one EM*D forward model on `tuck sim datagen` shards and export it as ONNX for tuck-emd.

    python3 plugins/emd/training/train.py --kind depth --data DATA/train --test DATA/test \
        --out plugins/emd/models/depth

Reads every random_*.npz / final_*.npz in --data (before u8 [N,64,64], action f32 [N,4] in grid cells,
after u8 [N,64,64], kind u8), trains E, M and D jointly on Ŝ_{k+1} = D(M(E(S_k), o_k)), reports held-out
errors on --test (a dataset made from another seed), and writes into --out:

    encoder.onnx      grid [B,64,64] (levels 0..31)            -> latent [B,1024]
    manipulate.onnx   latent [B,1024], action [B,4] (cells)     -> next_latent [B,1024]
    decoder.onnx      latent [B,1024]                           -> levels [B,64,64]
    decoder_logp.onnx (voxel only) latent [B,1024]              -> logp [B,32,64,64], per-cell log-probabilities
    metrics.json      data sizes, training time, held-out errors

Deterministic for a seed on one thread (torch.use_deterministic_algorithms); progress goes to stdout.
"""

import argparse
import glob
import json
import math
import os
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from model import GRID, LATENT, LEVELS, Emd, levels_from_logits  # noqa: E402

OPSET = 17


def load(folder: str):
    """All shards of a datagen folder, in name order."""
    files = sorted(glob.glob(os.path.join(folder, "random_*.npz"))) + sorted(
        glob.glob(os.path.join(folder, "final_*.npz"))
    )
    if not files:
        sys.exit(f"no random_*.npz / final_*.npz shards in {folder}")
    parts = {k: [] for k in ("before", "action", "after", "kind")}
    for f in files:
        with np.load(f) as z:
            for k in parts:
                parts[k].append(z[k])
    data = {k: np.concatenate(v) for k, v in parts.items()}
    assert data["before"].shape[1:] == (GRID, GRID), data["before"].shape
    assert data["action"].shape[1:] == (4,)
    assert data["before"].max() < LEVELS and data["after"].max() < LEVELS
    return data, len(files)


def loss_fn(kind, out, after):
    if kind == "depth":
        # Eq. 4 on levels scaled to 0..1 (the same minimiser as on raw levels, better-conditioned steps).
        return F.mse_loss(out / (LEVELS - 1), after / (LEVELS - 1))
    return F.cross_entropy(out, after.long())


def predicted_levels(kind, out):
    return out if kind == "depth" else levels_from_logits(out)


@torch.no_grad()
def evaluate(model, data, batch=256):
    """Held-out errors in level units: mse, no-change mse, ratio, mean |err| cm, occupancy IoU, loss."""
    model.eval()
    n = len(data["before"])
    se = se0 = ae = loss = 0.0
    inter = union = 0
    for s in range(0, n, batch):
        b = torch.from_numpy(data["before"][s : s + batch]).float()
        a = torch.from_numpy(data["action"][s : s + batch])
        t = torch.from_numpy(data["after"][s : s + batch]).float()
        out = model(b, a)
        p = predicted_levels(model.kind, out)
        loss += loss_fn(model.kind, out, t).item() * len(b)
        se += ((p - t) ** 2).sum().item()
        se0 += ((b - t) ** 2).sum().item()
        ae += (p - t).abs().sum().item()
        po, to = p >= 0.5, t >= 0.5
        inter += (po & to).sum().item()
        union += (po | to).sum().item()
    cells = n * GRID * GRID
    model.train()
    mse, mse0 = se / cells, se0 / cells
    return {
        "transitions": n,
        "loss": loss / n,
        "mse": mse,
        "mse_no_change": mse0,
        "ratio": mse / mse0,
        "mean_abs_cm": ae / cells * 0.5,
        "iou": inter / max(union, 1),
    }


class Head(torch.nn.Module):
    """Exports the decoder with levels (depth: regressed; voxel: expected level under the softmax)."""

    def __init__(self, decoder, kind, logp=False):
        super().__init__()
        self.decoder, self.kind, self.logp = decoder, kind, logp

    def forward(self, latent):
        if self.logp:
            return torch.log_softmax(self.decoder(latent), dim=1)
        if self.kind == "voxel":
            return self.decoder.expected_levels(latent)
        return self.decoder(latent)


def export(model, out_dir):
    model.eval()
    b = 3
    grid = torch.randint(0, 8, (b, GRID, GRID)).float()
    act = torch.rand(b, 4) * (GRID - 1)
    lat = model.encoder(grid)
    batch = {0: "B"}
    jobs = [
        ("encoder.onnx", model.encoder, (grid,), ["grid"], ["latent"]),
        ("manipulate.onnx", model.manipulate, (lat, act), ["latent", "action"], ["next_latent"]),
        ("decoder.onnx", Head(model.decoder, model.kind), (lat,), ["latent"], ["levels"]),
    ]
    if model.kind == "voxel":
        jobs.append(("decoder_logp.onnx", Head(model.decoder, model.kind, True), (lat,), ["latent"], ["logp"]))
    for name, module, args, ins, outs in jobs:
        path = os.path.join(out_dir, name)
        torch.onnx.export(
            module,
            args,
            path,
            input_names=ins,
            output_names=outs,
            dynamic_axes={n: batch for n in ins + outs},
            opset_version=OPSET,
            dynamo=False,
        )
        print(f"wrote {path} ({os.path.getsize(path) / 1e6:.2f} MB)", flush=True)
    check_onnx(model, out_dir, grid, act)


def check_onnx(model, out_dir, grid, act):
    """The exported chain must give what torch gives."""
    try:
        import onnxruntime as ort
    except ImportError:
        print("onnxruntime not installed: exported graphs not cross-checked", flush=True)
        return
    run = lambda f, feed: ort.InferenceSession(os.path.join(out_dir, f)).run(None, feed)[0]  # noqa: E731
    z = run("encoder.onnx", {"grid": grid.numpy()})
    z2 = run("manipulate.onnx", {"latent": z, "action": act.numpy()})
    lv = run("decoder.onnx", {"latent": z2})
    with torch.no_grad():
        want = predicted_levels(model.kind, model(grid, act)).numpy()
    err = float(np.abs(lv - want).max())
    print(f"onnxruntime vs torch: max |levels diff| = {err:.2e}", flush=True)
    if err > 1e-3:
        sys.exit("exported ONNX disagrees with torch")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kind", choices=["depth", "voxel"], required=True)
    ap.add_argument("--data", required=True, help="training datagen folder")
    ap.add_argument("--test", required=True, help="held-out datagen folder (another seed)")
    ap.add_argument("--out", required=True, help="model folder to write")
    ap.add_argument("--epochs", type=int, default=6)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--weight-decay", type=float, default=1e-4)
    ap.add_argument("--final-weight", type=int, default=4, help="final-covering samples drawn this many times per epoch")
    ap.add_argument("--latent-weight", type=float, default=0.1, help="weight of |M(E(S_k),o) - E(S_k+1)|^2 (keeps chains in the encoder's space)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--max-minutes", type=float, default=0, help="safety net: stop after this long (0: never); recorded in metrics.json")
    ap.add_argument("--checkpoint", default=None, help="where to save the torch weights (default: not saved)")
    args = ap.parse_args()

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    torch.use_deterministic_algorithms(True)
    rng = np.random.default_rng(args.seed)

    t0 = time.time()
    train, train_shards = load(args.data)
    test, test_shards = load(args.test)
    n = len(train["before"])
    finals = np.flatnonzero(train["kind"] == 1)
    print(
        f"train: {n} transitions ({n - len(finals)} random, {len(finals)} final) from {train_shards} shards; "
        f"test: {len(test['before'])} ({int((test['kind'] == 1).sum())} final); loaded in {time.time() - t0:.0f} s",
        flush=True,
    )

    model = Emd(args.kind)
    params = sum(p.numel() for p in model.parameters())
    print(f"model {args.kind}: {params} parameters", flush=True)
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    pool = np.concatenate([np.arange(n)] + [finals] * (args.final_weight - 1))
    steps_per_epoch = len(pool) // args.batch
    total = steps_per_epoch * args.epochs
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=args.lr, total_steps=total, pct_start=0.05)

    start = time.time()
    step = 0
    history = []
    stopped_at = None
    for epoch in range(args.epochs):
        if stopped_at is not None:
            break
        order = rng.permutation(pool)
        running, counted = 0.0, 0
        for k in range(steps_per_epoch):
            idx = np.sort(order[k * args.batch : (k + 1) * args.batch])
            b = torch.from_numpy(train["before"][idx]).float()
            a = torch.from_numpy(train["action"][idx])
            t = torch.from_numpy(train["after"][idx]).float()
            z = model.manipulate(model.encoder(b), a)
            if args.kind == "voxel":
                # The same cross-entropy as loss_fn, on the decoder's output before the sub-pixel shuffle
                # (and the target unshuffled to match): no 32 x 64 x 64 shuffle per sample.
                y = model.decoder.raw(z)
                target = F.pixel_unshuffle(t.unsqueeze(1), 2).long()
                loss = F.cross_entropy(y.view(len(y), LEVELS, 4, *y.shape[2:]), target)
            else:
                loss = loss_fn(args.kind, model.decoder(z), t)
            if args.latent_weight > 0:
                with torch.no_grad():
                    target = model.encoder(t)
                loss = loss + args.latent_weight * F.mse_loss(z, target)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            step += 1
            running += loss.item()
            counted += 1
            if args.max_minutes > 0 and time.time() - start > 60 * args.max_minutes:
                stopped_at = step
                print(f"stopping at step {step} of {total}: --max-minutes {args.max_minutes} reached", flush=True)
                break
            if step % 100 == 0 or step == total:
                el = time.time() - start
                rate = step * args.batch / el
                eta = (total - step) * el / step
                print(
                    f"epoch {epoch + 1}/{args.epochs} step {step}/{total} loss {running / counted:.5f} "
                    f"lr {sched.get_last_lr()[0]:.2e} {rate:.0f} samples/s eta {eta / 60:.1f} min",
                    flush=True,
                )
                running, counted = 0.0, 0
        m = evaluate(model, test)
        m["epoch"] = epoch + 1
        history.append(m)
        print(f"held-out after epoch {epoch + 1}: " + json.dumps({k: round(v, 5) for k, v in m.items()}), flush=True)
    train_s = time.time() - start

    os.makedirs(args.out, exist_ok=True)
    if args.checkpoint:
        torch.save(model.state_dict(), args.checkpoint)
    export(model, args.out)
    test_final = {k: v[test["kind"] == 1] for k, v in test.items()}
    def data_seed(folder):
        try:
            with open(os.path.join(folder, "dataset.json")) as f:
                return json.load(f).get("seed")
        except (OSError, ValueError):
            return None

    metrics = {
        "kind": args.kind,
        "train_data": os.path.abspath(args.data),
        "train_data_seed": data_seed(args.data),
        "test_data_seed": data_seed(args.test),
        "latent": LATENT,
        "parameters": params,
        "train_transitions": int(n),
        "train_final": int(len(finals)),
        "train_shards": train_shards,
        "test_transitions": int(len(test["before"])),
        "test_final": int(len(test_final["before"])),
        "epochs": args.epochs,
        "batch": args.batch,
        "lr": args.lr,
        "seed": args.seed,
        "threads": args.threads,
        "train_seconds": round(train_s, 1),
        "steps": step,
        "stopped_early_at_step": stopped_at,
        "torch": torch.__version__,
        "test": evaluate(model, test),
        "test_final_only": evaluate(model, test_final),
        "history": history,
    }
    with open(os.path.join(args.out, "metrics.json"), "w") as f:
        json.dump(metrics, f, indent=2)
        f.write("\n")
    print(json.dumps(metrics["test"]), flush=True)


if __name__ == "__main__":
    main()
