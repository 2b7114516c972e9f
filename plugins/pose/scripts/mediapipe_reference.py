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

Last, tuck's hand stage (src/blazepose/hands.rs) run by MediaPipe's own calculators, below the
presence gate (so a region without a clear hand still gives numbers to compare): for each hand of
the pose above whose wrist is visible, the first region (LandmarksToDetectionCalculator +
HandDetectionsFromPoseToRectsCalculator on the pose's wrist, pinky and index, as Holistic's
hand_landmarks_from_pose_to_recrop_roi, then RectTransformationCalculator enlarging it
POSE_ROI_SCALE times instead of Holistic's 2.7 for its re-crop model), then a graph of ImageToTensorCalculator, InferenceCalculator on
hand_landmark_full.tflite, TensorsToLandmarks/Floats and LandmarkProjectionCalculator with
hand_landmark_cpu's options, the second region from those landmarks by
hand_landmark_landmarks_to_roi's SplitNormalizedLandmarkList + HandLandmarksToRectCalculator +
RectTransformationCalculator, and the model again on it. Printed per pass: the region (centre x,
y and side in pixels, rotation in radians), the hand presence and the 21 points `[x, y]` in
pixels.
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
# hands.rs: POSE_ROI_SCALE, WRIST_VISIBILITY, and the pose's (wrist, pinky, index) per hand.
POSE_ROI_SCALE = 2.0
WRIST_VISIBILITY = 0.1
HAND_POSE_LANDMARKS = {"left": (15, 17, 19), "right": (16, 18, 20)}
HAND_MODEL = "mediapipe/modules/hand_landmark/hand_landmark_full.tflite"

# The first hand region from the pose's (wrist, pinky, index).
POSE_HAND_ROI_GRAPH = """
input_stream: "image"
input_stream: "hand_from_pose"
output_stream: "roi"
node {
  calculator: "ImagePropertiesCalculator"
  input_stream: "IMAGE:image"
  output_stream: "SIZE:image_size"
}
node {
  calculator: "LandmarksToDetectionCalculator"
  input_stream: "NORM_LANDMARKS:hand_from_pose"
  output_stream: "DETECTION:hand_detection"
}
node {
  calculator: "HandDetectionsFromPoseToRectsCalculator"
  input_stream: "DETECTION:hand_detection"
  input_stream: "IMAGE_SIZE:image_size"
  output_stream: "NORM_RECT:hand_rect"
}
node {
  calculator: "RectTransformationCalculator"
  input_stream: "NORM_RECT:hand_rect"
  input_stream: "IMAGE_SIZE:image_size"
  output_stream: "roi"
  options { [mediapipe.RectTransformationCalculatorOptions.ext] {
    scale_x: %r scale_y: %r square_long: true } }
}
""" % (POSE_ROI_SCALE, POSE_ROI_SCALE)

# One pass of the hand landmark model on a given region (hand_landmark_cpu's nodes and options
# without the presence gate), and the region its landmarks give (hand_landmark_landmarks_to_roi).
HAND_STAGE_GRAPH = """
input_stream: "image"
input_stream: "roi"
output_stream: "landmarks"
output_stream: "presence"
output_stream: "next_roi"
node {
  calculator: "ImageToTensorCalculator"
  input_stream: "IMAGE:image"
  input_stream: "NORM_RECT:roi"
  output_stream: "TENSORS:input_tensor"
  output_stream: "LETTERBOX_PADDING:letterbox_padding"
  options { [mediapipe.ImageToTensorCalculatorOptions.ext] {
    output_tensor_width: 224 output_tensor_height: 224 keep_aspect_ratio: true
    output_tensor_float_range { min: 0 max: 1 } } }
}
node {
  calculator: "InferenceCalculatorCpu"
  input_stream: "TENSORS:input_tensor"
  output_stream: "TENSORS:output_tensors"
  options { [mediapipe.InferenceCalculatorOptions.ext] {
    model_path: "%s" delegate { xnnpack {} } } }
}
node {
  calculator: "SplitTensorVectorCalculator"
  input_stream: "output_tensors"
  output_stream: "landmark_tensors"
  output_stream: "hand_flag_tensor"
  options { [mediapipe.SplitVectorCalculatorOptions.ext] {
    ranges { begin: 0 end: 1 } ranges { begin: 1 end: 2 } } }
}
node {
  calculator: "TensorsToFloatsCalculator"
  input_stream: "TENSORS:hand_flag_tensor"
  output_stream: "FLOAT:presence"
}
node {
  calculator: "TensorsToLandmarksCalculator"
  input_stream: "TENSORS:landmark_tensors"
  output_stream: "NORM_LANDMARKS:raw_landmarks"
  options { [mediapipe.TensorsToLandmarksCalculatorOptions.ext] {
    num_landmarks: 21 input_image_width: 224 input_image_height: 224 normalize_z: 0.4 } }
}
node {
  calculator: "LandmarkLetterboxRemovalCalculator"
  input_stream: "LANDMARKS:raw_landmarks"
  input_stream: "LETTERBOX_PADDING:letterbox_padding"
  output_stream: "LANDMARKS:scaled_landmarks"
}
node {
  calculator: "LandmarkProjectionCalculator"
  input_stream: "NORM_LANDMARKS:scaled_landmarks"
  input_stream: "NORM_RECT:roi"
  output_stream: "NORM_LANDMARKS:landmarks"
}
node {
  calculator: "ImagePropertiesCalculator"
  input_stream: "IMAGE:image"
  output_stream: "SIZE:image_size"
}
node {
  calculator: "SplitNormalizedLandmarkListCalculator"
  input_stream: "landmarks"
  output_stream: "partial_landmarks"
  options { [mediapipe.SplitVectorCalculatorOptions.ext] {
    ranges { begin: 0 end: 4 } ranges { begin: 5 end: 7 } ranges { begin: 9 end: 11 }
    ranges { begin: 13 end: 15 } ranges { begin: 17 end: 19 } combine_outputs: true } }
}
node {
  calculator: "HandLandmarksToRectCalculator"
  input_stream: "NORM_LANDMARKS:partial_landmarks"
  input_stream: "IMAGE_SIZE:image_size"
  output_stream: "NORM_RECT:hand_rect"
}
node {
  calculator: "RectTransformationCalculator"
  input_stream: "NORM_RECT:hand_rect"
  input_stream: "IMAGE_SIZE:image_size"
  output_stream: "next_roi"
  options { [mediapipe.RectTransformationCalculatorOptions.ext] {
    scale_x: 2.0 scale_y: 2.0 shift_y: -0.1 square_long: true } }
}
""" % HAND_MODEL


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

    from google.protobuf import text_format
    from mediapipe.framework import calculator_pb2
    from mediapipe.framework.formats import landmark_pb2
    from mediapipe.python.solution_base import SolutionBase

    def pose_hand_roi(rgb, pose, side):
        """The first region of `side`'s hand; None for a wrist visible at most WRIST_VISIBILITY
        (Holistic's hand_visibility_from_hand_landmarks_from_pose)."""
        points = [pose[k] for k in HAND_POSE_LANDMARKS[side]]
        if points[0].visibility <= WRIST_VISIBILITY:
            return None
        hand = landmark_pb2.NormalizedLandmarkList(landmark=points)
        config = text_format.Parse(POSE_HAND_ROI_GRAPH, calculator_pb2.CalculatorGraphConfig())
        with SolutionBase(graph_config=config, outputs=["roi"]) as graph:
            return graph.process({"image": rgb, "hand_from_pose": hand}).roi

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

    config = text_format.Parse(HAND_STAGE_GRAPH, calculator_pb2.CalculatorGraphConfig())
    for path in args.images:
        rgb = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        height, width = rgb.shape[:2]
        with mp_pose.Pose(static_image_mode=True, model_complexity=1,
                          enable_segmentation=False, smooth_landmarks=False) as pose:
            result = pose.process(rgb)
        if result.pose_landmarks is None:
            continue
        for side in ("left", "right"):
            roi = pose_hand_roi(rgb, result.pose_landmarks.landmark, side)
            print(f"{path.name} hand stage {side}:")
            if roi is None:
                print("    None")
                continue
            for n in (1, 2):
                # A fresh graph per pass: each is a still image, nothing carried over.
                with SolutionBase(graph_config=config,
                                  outputs=["landmarks", "presence", "next_roi"]) as stage:
                    out = stage.process({"image": rgb, "roi": roi})
                print(f"    pass {n} roi [{roi.x_center * width:.2f}, {roi.y_center * height:.2f}, "
                      f"{roi.width * width:.2f}, {roi.rotation:.4f}], presence {out.presence:.4f}:")
                print_points(out.landmarks, width, height, False)
                roi = out.next_roi


if __name__ == "__main__":
    main()
