#!/usr/bin/env python3
"""Prints what MediaPipe's own BlazePose pipeline finds in the test photographs, the numbers
`tests/blazepose.rs` compares tuck's Rust pipeline with (MEDIAPIPE_ASTRONAUT there).

    python3 plugins/pose/scripts/mediapipe_reference.py

Runs the legacy `mediapipe.solutions.pose.Pose` of the same wheel the models come from
(mediapipe 0.10.21) on still images: static_image_mode, model_complexity 1 (the "full"
landmark model), no smoothing, no segmentation. It makes (once) a virtual environment outside
the repository, default /tmp/tuck-mediapipe-venv, with the versions in PINNED.

Output: per image, `None` or the 33 landmarks as `[x, y, visibility]`, x and y in pixels.
(The legacy API leaves `presence` unset, so it is not printed.)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

CRATE = Path(__file__).resolve().parent.parent
IMAGES = [CRATE / "tests" / "data" / name for name in ("astronaut.png", "brick.png")]
PINNED = """
mediapipe==0.10.21 absl-py==2.5.1 attrs==26.1.0 cffi==2.1.1 contourpy==1.3.3 cycler==0.12.1
flatbuffers==25.12.19 fonttools==4.69.1 jax==0.7.1 jaxlib==0.7.1 kiwisolver==1.5.1
matplotlib==3.11.2 ml_dtypes==0.5.4 numpy==1.26.4 opencv-contrib-python==4.11.0.86
opt_einsum==3.4.0 packaging==26.4 pillow==13.0.0 protobuf==4.25.9 pycparser==3.12
pyparsing==3.3.3 python-dateutil==4.0.0 scipy==1.17.1 sentencepiece==0.2.3 sounddevice==0.5.6
tzdata==2026.6
""".split()
IN_VENV_ENV = "TUCK_MEDIAPIPE_IN_VENV"


def ensure_venv(venv: Path) -> None:
    python = venv / "bin" / "python"
    stamp = venv / "tuck-pinned.txt"
    wanted = "\n".join(PINNED) + "\n"
    if not (python.exists() and stamp.exists() and stamp.read_text() == wanted):
        subprocess.run([sys.executable, "-m", "venv", "--clear", str(venv)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", *PINNED], check=True)
        stamp.write_text(wanted)
    env = dict(os.environ, **{IN_VENV_ENV: "1"})
    os.execve(str(python), [str(python), __file__, *sys.argv[1:]], env)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--venv", type=Path, default=Path("/tmp/tuck-mediapipe-venv"))
    parser.add_argument("images", nargs="*", type=Path, default=IMAGES)
    args = parser.parse_args()
    if os.environ.get(IN_VENV_ENV) != "1":
        ensure_venv(args.venv.resolve())

    import cv2
    from mediapipe.python.solutions import pose as mp_pose

    for path in args.images:
        rgb = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        height, width = rgb.shape[:2]
        with mp_pose.Pose(static_image_mode=True, model_complexity=1,
                          enable_segmentation=False, smooth_landmarks=False) as pose:
            result = pose.process(rgb)
        print(f"{path.name}:")
        if result.pose_landmarks is None:
            print("    None")
            continue
        for lm in result.pose_landmarks.landmark:
            print(f"    [{lm.x * width:.1f}, {lm.y * height:.1f}, {lm.visibility:.3f}],")


if __name__ == "__main__":
    main()
