#!/usr/bin/env python3
"""Prints what MediaPipe's own BlazePose and hand pipelines find in the test photographs, the
numbers `tests/blazepose.rs` and `tests/hands.rs` compare tuck's Rust pipeline with
(MEDIAPIPE_ASTRONAUT, MEDIAPIPE_CAMERA_* there).

    python3 plugins/pose/scripts/mediapipe_reference.py

Runs the legacy `mediapipe.solutions.pose.Pose` of the same wheel the models come from
(mediapipe 0.10.21) on still images: static_image_mode, model_complexity 1 (the "full"
landmark model), no smoothing, no segmentation. It makes (once) a virtual environment outside
the repository, default /tmp/tuck-mediapipe-venv, with the versions in PINNED.

Output: per image, `None` or the 33 landmarks as `[x, y, visibility]`, x and y in pixels.
(The legacy API leaves `presence` unset, so it is not printed.)

Then, per image, the hands of the legacy `mediapipe.solutions.holistic.Holistic` (static image,
model_complexity 1; its hand stage is the "full" hand landmark model on a region derived from
the pose's wrist, index and pinky landmarks, refined by MediaPipe's hand re-crop model): for the
person's left and right hand `None` or the 21 landmarks as `[x, y]` pixels, in MediaPipe's (and
COCO-WholeBody's) hand order: wrist; thumb CMC, MCP, IP, tip; index, middle, ring, pinky MCP,
PIP, DIP, tip. And those of `mediapipe.solutions.hands.Hands` (static image, model_complexity 1:
palm_detection_full + hand_landmark_full, up to two hands), with its handedness label (which
assumes a mirrored selfie image, so "Left" is the person's right in an unmirrored photo).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

CRATE = Path(__file__).resolve().parent.parent
IMAGES = [
    CRATE / "tests" / "data" / name for name in ("astronaut.png", "brick.png", "camera.png")
]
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
    from mediapipe.python.solutions import hands as mp_hands
    from mediapipe.python.solutions import holistic as mp_holistic
    from mediapipe.python.solutions import pose as mp_pose

    def print_points(landmarks, width, height, visibility):
        for lm in landmarks.landmark:
            tail = f", {lm.visibility:.3f}" if visibility else ""
            print(f"    [{lm.x * width:.1f}, {lm.y * height:.1f}{tail}],")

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
        print_points(result.pose_landmarks, width, height, True)

    for path in args.images:
        rgb = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        height, width = rgb.shape[:2]
        with mp_holistic.Holistic(static_image_mode=True, model_complexity=1,
                                  enable_segmentation=False, refine_face_landmarks=False) as h:
            result = h.process(rgb)
        for side in ("left", "right"):
            hand = getattr(result, f"{side}_hand_landmarks")
            print(f"{path.name} holistic {side} hand:")
            if hand is None:
                print("    None")
            else:
                print_points(hand, width, height, False)
        with mp_hands.Hands(static_image_mode=True, model_complexity=1, max_num_hands=2) as h:
            result = h.process(rgb)
        found = zip(result.multi_hand_landmarks or [], result.multi_handedness or [])
        if not result.multi_hand_landmarks:
            print(f"{path.name} hands: None")
        for hand, handedness in found:
            label = handedness.classification[0]
            print(f"{path.name} hands {label.label} (score {label.score:.3f}):")
            print_points(hand, width, height, False)


if __name__ == "__main__":
    main()
