#!/usr/bin/env python3
"""Draws held-out predictions of the committed models side by side, for the model card.

    python3 plugins/emd/training/preview.py --test DATA/test --out plugins/emd/preview.png

Each row: S_k, the simulator's S_{k+1}, the depth model's prediction, the voxel model's (expected level);
levels × 8 as grey, the grasp cell red, the release cell green. Rows 1–3 are random transitions, 4–5
final-covering ones (the first shards' samples 0, 8, 40 and 0, 16). Needs numpy and onnxruntime only.
"""

import argparse
import glob
import os
import struct
import zlib

import numpy as np
import onnxruntime as ort

MODELS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "models")


def predict(kind, before, action):
    d = os.path.join(MODELS, kind)
    s = lambda f: ort.InferenceSession(os.path.join(d, f))  # noqa: E731
    z = s("encoder.onnx").run(None, {"grid": before})[0]
    z = s("manipulate.onnx").run(None, {"latent": z, "action": action})[0]
    return s("decoder.onnx").run(None, {"latent": z})[0]


def png(path, img):
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--test", required=True, help="held-out datagen folder")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    rnd = np.load(sorted(glob.glob(os.path.join(args.test, "random_*.npz")))[0])
    fin = np.load(sorted(glob.glob(os.path.join(args.test, "final_*.npz")))[0])
    rows = []
    for src, i in [(rnd, 0), (rnd, 8), (rnd, 40), (fin, 0), (fin, 16)]:
        b = src["before"][i : i + 1].astype(np.float32)
        a = src["action"][i : i + 1]
        t = src["after"][i : i + 1].astype(np.float32)
        tiles = [b[0], t[0], predict("depth", b, a)[0], predict("voxel", b, a)[0]]
        grey = np.concatenate([np.pad(np.clip(x * 8, 0, 255), 2, constant_values=255) for x in tiles], axis=1)
        rgb = np.stack([grey] * 3, -1).astype(np.uint8)
        gx, gy, rx, ry = [int(round(float(v))) for v in a[0]]
        for x, y, colour in [(gx, gy, (255, 0, 0)), (rx, ry, (0, 200, 0))]:
            for k in range(4):
                rgb[max(0, y + 1) : y + 4, k * 68 + 2 + max(0, x - 1) : k * 68 + 2 + x + 2] = colour
        rows.append(rgb)
    img = np.concatenate(rows, axis=0).repeat(3, 0).repeat(3, 1)
    png(args.out, img)
    print(f"wrote {args.out} {img.shape[1]}x{img.shape[0]}")


if __name__ == "__main__":
    main()
