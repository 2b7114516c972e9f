#!/usr/bin/env python3
"""Fetch the ONNX Runtime shared library used by the `tuck-onnx` crate.

The crate loads ONNX Runtime at run time (ort's `load-dynamic`), so nothing is
downloaded during `cargo build`. This script puts the exact library the crate
was tested against at:

    <repo>/.cache/onnxruntime/libonnxruntime.so.1.31.1

It takes the library out of the official `onnxruntime==1.31.1` PyPI wheel
(downloaded with pip, so proxies and mirrors configured for pip just work) and
checks it against a pinned SHA-256. Running it again is a no-op.

Usage:
    python3 scripts/fetch_onnxruntime.py               # fetch if needed
    python3 scripts/fetch_onnxruntime.py --print-path  # print target path only
"""

from __future__ import annotations

import argparse
import hashlib
import os
import platform
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ORT_VERSION = "1.31.1"
LIB_NAME = f"libonnxruntime.so.{ORT_VERSION}"
WHEEL_MEMBER = f"onnxruntime/capi/{LIB_NAME}"
# SHA-256 of WHEEL_MEMBER in onnxruntime-1.31.1-cp311-cp311-manylinux_2_28_x86_64.whl
# (matches the wheel's own RECORD entry).
EXPECTED_SHA256 = "fc44112fbe06d7d689c57e11d3862031f64711007e4ee020f8eed5185fd2c1d3"

# Pin the exact wheel rather than "whatever fits this interpreter": other
# cp3xx wheels are separate builds and their library need not hash the same.
# The native library does not link against Python, so any python3 can use it.
PIP_TARGET_ARGS = [
    "--platform", "manylinux_2_28_x86_64",
    "--python-version", "3.11",
    "--implementation", "cp",
    "--abi", "cp311",
]

REPO = Path(__file__).resolve().parent.parent
TARGET = REPO / ".cache" / "onnxruntime" / LIB_NAME


class FetchError(Exception):
    pass


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def download_wheel(dest: Path) -> Path:
    cmd = [
        sys.executable, "-m", "pip", "download",
        "--no-deps", "--only-binary=:all:", "--disable-pip-version-check",
        *PIP_TARGET_ARGS,
        f"onnxruntime=={ORT_VERSION}",
        "-d", str(dest),
    ]
    print(f"downloading onnxruntime=={ORT_VERSION} wheel with pip ...", flush=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
        raise FetchError(
            f"pip download failed (exit {proc.returncode}): {' '.join(cmd)}\n{tail}"
        )
    wheels = sorted(dest.glob(f"onnxruntime-{ORT_VERSION}-*.whl"))
    if not wheels:
        raise FetchError(f"pip reported success but no onnxruntime wheel is in {dest}")
    return wheels[0]


def extract_member(wheel: Path, out: Path) -> None:
    try:
        with zipfile.ZipFile(wheel) as zf:
            try:
                info = zf.getinfo(WHEEL_MEMBER)
            except KeyError:
                raise FetchError(f"{wheel.name} has no member {WHEEL_MEMBER}") from None
            with zf.open(info) as src, out.open("wb") as dst:
                while chunk := src.read(1 << 20):
                    dst.write(chunk)
    except zipfile.BadZipFile as e:
        raise FetchError(f"{wheel} is not a valid wheel (zip): {e}") from None


def fetch() -> None:
    if TARGET.is_file():
        if sha256_of(TARGET) == EXPECTED_SHA256:
            print(f"ONNX Runtime {ORT_VERSION} already present (hash ok): {TARGET}")
            return
        print(f"{TARGET} exists but its SHA-256 is wrong; fetching it again")

    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FetchError(
            f"only linux x86_64 is supported (this is {sys.platform}/{platform.machine()}); "
            "get libonnxruntime for your platform yourself and set ORT_DYLIB_PATH"
        )

    start = time.monotonic()
    TARGET.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fetch-ort-") as tmp:
        wheel = download_wheel(Path(tmp))
        # Extract next to the target so the final rename stays on one filesystem
        # and is atomic: readers never see a half-written library.
        fd, partial_name = tempfile.mkstemp(prefix=f".{LIB_NAME}.", dir=TARGET.parent)
        os.close(fd)
        partial = Path(partial_name)
        try:
            extract_member(wheel, partial)
            got = sha256_of(partial)
            if got != EXPECTED_SHA256:
                raise FetchError(
                    f"SHA-256 mismatch for {WHEEL_MEMBER} from {wheel.name}:\n"
                    f"  expected {EXPECTED_SHA256}\n  got      {got}"
                )
            partial.chmod(0o644)
            os.replace(partial, TARGET)
        finally:
            partial.unlink(missing_ok=True)
    print(f"ONNX Runtime {ORT_VERSION} installed at {TARGET} ({time.monotonic() - start:.1f}s)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--print-path", action="store_true",
        help="print where the library goes (fetching nothing) and exit",
    )
    args = parser.parse_args()
    if args.print_path:
        print(TARGET)
        return 0
    try:
        fetch()
    except FetchError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
