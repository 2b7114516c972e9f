#!/usr/bin/env python3
"""Rebuild plugins/pose/models/blazepose/*.onnx from MediaPipe's BlazePose and hand .tflite files.

One command, from anywhere:

    python3 plugins/pose/scripts/convert_blazepose.py            # rebuild, verify, write
    python3 plugins/pose/scripts/convert_blazepose.py --verify   # only compare the committed
                                                                 # .onnx files with the .tflite

What it does:

1. Makes (once) a virtual environment outside the repository, default
   /tmp/tuck-blazepose-venv, with the exact package versions in PINNED, and runs itself again
   inside it. Nothing is installed into the system Python.
2. `pip download`s the mediapipe 0.10.21 wheel (cp311 manylinux_2_28 x86_64; the .tflite files
   are the same in every platform's wheel, but only this one's hash is pinned), checks its
   SHA-256, and takes out
     mediapipe/modules/pose_detection/pose_detection.tflite      (the person detector)
     mediapipe/modules/pose_landmark/pose_landmark_full.tflite   (the 33-landmark model, "full")
     mediapipe/modules/hand_landmark/hand_landmark_full.tflite   (the 21-point hand model, "full")
     mediapipe/modules/palm_detection/palm_detection_full.tflite (the palm detector, "full")
   checking each file's SHA-256 too.
3. Densifies the pose detector (the other three have no sparse tensors): its convolution weights are stored sparse (fp16, CSR over the last
   axis) behind 38 DENSIFY ops, which tf2onnx cannot read. The dense values are taken from
   TFLite's own DENSIFY kernel (the interpreter, run once with every tensor preserved), written
   back as plain constant buffers, and the DENSIFY ops are removed; the fp16 DEQUANTIZE ops
   after them stay and tf2onnx folds them into f32 constants, as it does for the landmark model.
4. Converts all four with tf2onnx (opset 17) and renames the inputs and outputs after what they
   hold (the tflite names are `input_1`, `Identity`, `Identity_1`, ...):
     detector: image f32[1,224,224,3] (NHWC, [-1, 1])
               -> regressors f32[1,2254,12], classificators f32[1,2254,1]
     landmark: image f32[1,256,256,3] (NHWC, [0, 1])
               -> landmarks f32[1,195], pose_flag f32[1,1], segmentation f32[1,256,256,1],
                  heatmap f32[1,64,64,39], world_landmarks f32[1,117]
     hand:     image f32[1,224,224,3] (NHWC, [0, 1])
               -> landmarks f32[1,63], hand_flag f32[1,1], handedness f32[1,1],
                  world_landmarks f32[1,63]
     palm:     image f32[1,192,192,3] (NHWC, [0, 1])
               -> regressors f32[1,2016,18], classificators f32[1,2016,1]
5. Verifies each ONNX file under ONNX Runtime against the .tflite under the TFLite interpreter
   (reference kernels, no XNNPACK delegate) on a committed test photograph (astronaut.png for
   the pose models, camera.png, which shows two gloved hands, for the hand models; resized into the
   input square with tf.image.resize_with_pad: a real image, not the Rust pipeline's exact
   tensor) and on three seeded random inputs, prints the largest absolute difference per output,
   and fails where it exceeds TOLERANCE of that output's scale.
6. Writes the files to plugins/pose/models/blazepose/ and prints their SHA-256 (also recorded in
   that folder's LICENSE).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
CRATE = HERE.parent
MODELS = CRATE / "models" / "blazepose"
DATA = CRATE / "tests" / "data"

MEDIAPIPE_VERSION = "0.10.21"
WHEEL = f"mediapipe-{MEDIAPIPE_VERSION}-cp311-cp311-manylinux_2_28_x86_64.whl"
WHEEL_SHA256 = "05dc4a9e593655a79558d05d6227d31018c2537a4bd3362b51e230cf22aecfe3"
PIP_TARGET_ARGS = [
    "--platform", "manylinux_2_28_x86_64",
    "--python-version", "3.11",
    "--implementation", "cp",
    "--abi", "cp311",
]
DETECTOR_TFLITE = "mediapipe/modules/pose_detection/pose_detection.tflite"
LANDMARK_TFLITE = "mediapipe/modules/pose_landmark/pose_landmark_full.tflite"
HAND_TFLITE = "mediapipe/modules/hand_landmark/hand_landmark_full.tflite"
PALM_TFLITE = "mediapipe/modules/palm_detection/palm_detection_full.tflite"
TFLITE_SHA256 = {
    DETECTOR_TFLITE: "9ba9dd3d42efaaba86b4ff0122b06f29c4122e756b329d89dca1e297fd8f866c",
    LANDMARK_TFLITE: "e9a5c5cb17f736fafd4c2ec1da3b3d331d6edbe8a0d32395855aeb2cdfd64b9f",
    HAND_TFLITE: "11c272b891e1a99ab034208e23937a8008388cf11ed2a9d776ed3d01d0ba00e3",
    PALM_TFLITE: "1b14e9422c6ad006cde6581a46c8b90dd573c07ab7f3934b5589e7cea3f89a54",
}

# (tflite path, onnx file name, input name, output names in the tflite's output order, input
# range, test photo). The ranges are those of MediaPipe's ImageToTensorCalculator options in
# each model's graph (pose_detection_cpu, pose_landmark_by_roi_cpu, hand_landmark_cpu,
# palm_detection_cpu).
MODELS_TO_BUILD = [
    (
        DETECTOR_TFLITE,
        "pose_detection.onnx",
        "image",
        ["regressors", "classificators"],
        (-1.0, 1.0),
        "astronaut.png",
    ),
    (
        LANDMARK_TFLITE,
        "pose_landmark_full.onnx",
        "image",
        ["landmarks", "pose_flag", "segmentation", "heatmap", "world_landmarks"],
        (0.0, 1.0),
        "astronaut.png",
    ),
    (
        HAND_TFLITE,
        "hand_landmark_full.onnx",
        "image",
        ["landmarks", "hand_flag", "handedness", "world_landmarks"],
        (0.0, 1.0),
        "camera.png",
    ),
    (
        PALM_TFLITE,
        "palm_detection_full.onnx",
        "image",
        ["regressors", "classificators"],
        (0.0, 1.0),
        "camera.png",
    ),
]
OPSET = 17
# Largest accepted |onnx - tflite| per output, relative to the output's largest |value| (or 1 if
# smaller). Both run f32 with the same (f16-rounded) weights; what differs is summation order
# and the kernels' rounding. Relative because the outputs' scales differ by 10^4: box offsets
# are in 224-pixel units, segmentation logits reach -1650 (there f32 rounding alone accounts
# for differences near 1), the pose flag is a probability.
TOLERANCE = 1e-3

# The whole environment the conversion was run and checked with (`pip freeze`), so a rerun
# resolves nothing itself.
PINNED = """
absl-py==2.5.1 astunparse==1.6.3 certifi==2026.10.19.post1 charset-normalizer==3.5.3
flatbuffers==25.12.19 gast==0.7.0 google-pasta==0.2.0 grpcio==1.86.0 h5py==3.14.0 idna==3.22
keras==3.16.0 libclang==18.1.1 markdown-it-py==4.3.0 mdurl==0.1.2 ml_dtypes==0.7.0
namex==0.1.0 numpy==2.4.6 onnx==1.23.2 onnxruntime==1.31.1 opt_einsum==3.4.0 optree==0.20.0
packaging==26.4 protobuf==7.37.0 Pygments==2.21.0 requests==2.34.2 rich==15.0.0 six==1.17.0
tensorflow_cpu==2.22.0 termcolor==3.4.0 tf2onnx==1.17.0 typing_extensions==4.16.0
urllib3==2.8.0 wrapt==2.5.2
""".split()
IN_VENV_ENV = "TUCK_BLAZEPOSE_IN_VENV"


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def ensure_venv(venv: Path) -> None:
    """Re-runs this script inside `venv`, creating and filling it first if needed."""
    python = venv / "bin" / "python"
    stamp = venv / "tuck-pinned.txt"
    wanted = "\n".join(PINNED) + "\n"
    if not (python.exists() and stamp.exists() and stamp.read_text() == wanted):
        print(f"making the conversion environment in {venv}", flush=True)
        subprocess.run([sys.executable, "-m", "venv", "--clear", str(venv)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "-q", "--upgrade", "pip"], check=True)
        subprocess.run(
            [str(python), "-m", "pip", "install", "-q", "--no-deps", *PINNED], check=True
        )
        stamp.write_text(wanted)
    # tf2onnx names the tensors it makes from counters whose order follows set iteration, so a
    # fixed hash seed is what makes two runs write byte-identical files.
    env = dict(os.environ, **{IN_VENV_ENV: "1", "PYTHONHASHSEED": "0"})
    env.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    env.setdefault("TF_ENABLE_ONEDNN_OPTS", "0")
    os.execve(str(python), [str(python), __file__, *sys.argv[1:]], env)


def fetch_tflite(work: Path) -> dict[str, Path]:
    """The .tflite files from the pinned wheel, hash-checked, extracted under `work`."""
    wheel = work / WHEEL
    if not wheel.exists():
        subprocess.run(
            [sys.executable, "-m", "pip", "download", "-q", "--no-deps", "--only-binary=:all:",
             *PIP_TARGET_ARGS, f"mediapipe=={MEDIAPIPE_VERSION}", "-d", str(work)],
            check=True,
        )
    got = sha256_of(wheel)
    if got != WHEEL_SHA256:
        sys.exit(f"{wheel}: SHA-256 {got}, expected {WHEEL_SHA256}")
    out = {}
    with zipfile.ZipFile(wheel) as z:
        for member in TFLITE_SHA256:
            path = Path(z.extract(member, work / "wheel"))
            got = sha256_of(path)
            if got != TFLITE_SHA256[member]:
                sys.exit(f"{member}: SHA-256 {got}, expected {TFLITE_SHA256[member]}")
            out[member] = path
    return out


def reference_interpreter(model_path: Path, preserve: bool = False):
    import warnings

    import tensorflow as tf

    # tf.lite.Interpreter warns that it moves to ai-edge-litert; it is the pinned reference here.
    warnings.filterwarnings("ignore", message=r"(?s).*tf\.lite\.Interpreter is deprecated")
    # Reference kernels: XNNPACK would also be a valid reference, but the builtin kernels are
    # what every TFLite build shares, and DENSIFY's output must be readable (XNNPACK swallows it).
    return tf.lite.Interpreter(
        model_path=str(model_path),
        experimental_op_resolver_type=tf.lite.experimental.OpResolverType.BUILTIN_REF,
        experimental_preserve_all_tensors=preserve,
    )


def densify(src: Path, dst: Path) -> int:
    """Writes `src` with every DENSIFY op replaced by its dense constant output; returns how many."""
    import numpy as np
    from tensorflow.lite.tools import flatbuffer_utils as fu

    model = fu.read_model(str(src))
    names = {v: k for k, v in vars(fu.schema_fb.BuiltinOperator).items() if not k.startswith("_")}

    def op_name(op):
        code = model.operatorCodes[op.opcodeIndex]
        return names[max(code.builtinCode, code.deprecatedBuiltinCode)]

    graph = model.subgraphs[0]
    densify_ops = [op for op in graph.operators if op_name(op) == "DENSIFY"]
    if not densify_ops:
        fu.write_model(model, str(dst))
        return 0

    # TFLite's DENSIFY kernel computes its output once; run the model and read it back.
    interpreter = reference_interpreter(src, preserve=True)
    interpreter.allocate_tensors()
    detail = interpreter.get_input_details()[0]
    interpreter.set_tensor(detail["index"], np.zeros(detail["shape"], detail["dtype"]))
    interpreter.invoke()
    for op in densify_ops:
        sparse_index, dense_index = op.inputs[0], op.outputs[0]
        dense = np.ascontiguousarray(interpreter.get_tensor(dense_index))
        tensor = graph.tensors[dense_index]
        if list(dense.shape) != [int(d) for d in tensor.shape]:
            sys.exit(f"DENSIFY output {tensor.name}: shape {dense.shape} vs {list(tensor.shape)}")
        buffer = fu.schema_fb.BufferT()
        buffer.data = np.frombuffer(dense.tobytes(), dtype=np.uint8)
        model.buffers.append(buffer)
        tensor.buffer = len(model.buffers) - 1
        # The sparse source is now unused; make it an ordinary (empty) tensor so no reader
        # tries to interpret its sparsity metadata.
        source = graph.tensors[sparse_index]
        source.sparsity = None
        source.buffer = 0
        source.shape = np.array([0], dtype=np.int32)
    graph.operators = [op for op in graph.operators if op_name(op) != "DENSIFY"]
    fu.write_model(model, str(dst))
    return len(densify_ops)


def canonicalize(model):
    """Puts the nodes in a fixed topological order and names every inner tensor and node after
    its place in it. tf2onnx's output varies between runs in node order and in the counters of
    the names it makes up (its optimiser walks sets of objects), never in the computation; this
    makes two runs write byte-identical files."""
    import hashlib

    from onnx import numpy_helper

    graph = model.graph
    initializers = {i.name: i for i in graph.initializer}
    io_names = {v.name for v in list(graph.input) + list(graph.output)}
    names = {v.name: v.name for v in graph.input}
    content = {
        name: "w:" + hashlib.sha256(
            numpy_helper.to_array(init).tobytes() + repr((list(init.dims), init.data_type)).encode()
        ).hexdigest()
        for name, init in initializers.items()
    }

    def ready(node):
        return all(i == "" or i in names or i in initializers for i in node.input)

    def key(node):
        inputs = tuple(names.get(i) or content.get(i) or "" for i in node.input)
        attributes = tuple(a.SerializeToString() for a in node.attribute)
        return (node.op_type, node.domain, inputs, attributes)

    pending, ordered, kept_initializers, made = list(graph.node), [], [], 0
    while pending:
        candidates = sorted((n for n in pending if ready(n)), key=key)
        if not candidates:
            sys.exit("canonicalize: the graph has a cycle or an input nothing produces")
        node = candidates[0]
        pending.remove(node)
        for i in node.input:
            if i in initializers and i not in names:
                names[i] = f"w{len(kept_initializers)}"
                initializers[i].name = names[i]
                kept_initializers.append(initializers[i])
        for o in node.output:
            if o and o not in names:
                names[o] = o if o in io_names else f"t{made}"
                made += 1
        node.input[:] = [names[i] if i else i for i in node.input]
        node.output[:] = [names[o] if o else o for o in node.output]
        node.name = f"{node.op_type}_{len(ordered)}"
        ordered.append(node)
    del graph.node[:]
    graph.node.extend(ordered)
    del graph.initializer[:]
    graph.initializer.extend(kept_initializers)
    del graph.value_info[:]
    return model


def convert(tflite: Path, onnx_path: Path, input_name: str, output_names: list[str]) -> None:
    import onnx
    from tf2onnx import convert as t2o

    model_proto, _ = t2o.from_tflite(str(tflite), opset=OPSET)
    graph = model_proto.graph
    rename = {graph.input[0].name: input_name}
    if len(graph.output) != len(output_names):
        sys.exit(f"{tflite}: {len(graph.output)} outputs, expected {len(output_names)}")
    rename.update({o.name: n for o, n in zip(graph.output, output_names)})
    for value in list(graph.input) + list(graph.output):
        value.name = rename[value.name]
    for node in graph.node:
        node.input[:] = [rename.get(i, i) for i in node.input]
        node.output[:] = [rename.get(o, o) for o in node.output]
    model_proto.producer_name = "tuck convert_blazepose.py (tf2onnx)"
    model_proto.doc_string = (
        f"{tflite.name} from the mediapipe {MEDIAPIPE_VERSION} wheel, converted by tf2onnx; "
        "Apache-2.0, see LICENSE beside this file"
    )
    canonicalize(model_proto)
    onnx.checker.check_model(model_proto, full_check=True)
    onnx.save(model_proto, str(onnx_path))


def photo_input(photo: Path, size: int, lo: float, hi: float):
    """A test photograph letterboxed (centred, black border) into a `size` square, values
    scaled to [lo, hi], NHWC: like the Rust pipeline's detector input, resampled differently."""
    import numpy as np
    import tensorflow as tf

    rgb = tf.io.decode_png(photo.read_bytes(), channels=3)
    boxed = tf.image.resize_with_pad(tf.cast(rgb, tf.float32), size, size, antialias=False)
    return (boxed.numpy()[None] / 255.0 * (hi - lo) + lo).astype(np.float32)


def verify(
    tflite: Path,
    onnx_path: Path,
    output_names: list[str],
    value_range: tuple[float, float],
    photo: Path,
) -> dict[str, tuple[float, float]]:
    """Per output, over the photo and three random inputs: the largest |onnx - tflite| and the
    largest |tflite| value."""
    import numpy as np
    import onnxruntime as ort

    interpreter = reference_interpreter(tflite)
    interpreter.allocate_tensors()
    detail = interpreter.get_input_details()[0]
    outputs = interpreter.get_output_details()
    size = int(detail["shape"][1])
    lo, hi = value_range
    session = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(20250131)
    inputs = [photo_input(photo, size, lo, hi)] + [
        rng.uniform(lo, hi, size=detail["shape"]).astype(np.float32) for _ in range(3)
    ]
    worst = {name: (0.0, 0.0) for name in output_names}
    for x in inputs:
        interpreter.set_tensor(detail["index"], x)
        interpreter.invoke()
        got = session.run(output_names, {"image": x})
        for name, out, value in zip(output_names, outputs, got):
            want = interpreter.get_tensor(out["index"])
            diff, scale = worst[name]
            worst[name] = (
                max(diff, float(np.max(np.abs(want - value)))),
                max(scale, float(np.max(np.abs(want)))),
            )
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--venv", type=Path, default=Path("/tmp/tuck-blazepose-venv"))
    parser.add_argument("--work", type=Path, help="scratch folder (default: a temporary one)")
    parser.add_argument("--out", type=Path, default=MODELS)
    parser.add_argument("--verify", action="store_true",
                        help="only compare the .onnx files in --out with the .tflite files")
    args = parser.parse_args()
    if os.environ.get(IN_VENV_ENV) != "1":
        ensure_venv(args.venv.resolve())

    with tempfile.TemporaryDirectory(prefix="blazepose-") as tmp:
        work = (args.work or Path(tmp)).resolve()
        work.mkdir(parents=True, exist_ok=True)
        tflites = fetch_tflite(work)
        args.out.mkdir(parents=True, exist_ok=True)
        failed = False
        for member, onnx_name, input_name, output_names, value_range, photo in MODELS_TO_BUILD:
            onnx_path = args.out / onnx_name
            if not args.verify:
                dense = work / (Path(member).stem + "_dense.tflite")
                n = densify(tflites[member], dense)
                print(f"{Path(member).name}: densified {n} sparse tensors", flush=True)
                convert(dense, onnx_path, input_name, output_names)
            worst = verify(tflites[member], onnx_path, output_names, value_range, DATA / photo)
            for name, (diff, scale) in worst.items():
                relative = diff / max(scale, 1.0)
                ok = relative <= TOLERANCE
                failed |= not ok
                print(f"  {onnx_name} {name}: max |onnx - tflite| = {diff:.3g} "
                      f"(largest |tflite| {scale:.4g}, relative {relative:.2g})"
                      f"{'' if ok else f' > {TOLERANCE}: FAILED'}")
            print(f"  {onnx_name}: sha256 {sha256_of(onnx_path)}, {onnx_path.stat().st_size} bytes")
        if failed:
            sys.exit("verification failed")


if __name__ == "__main__":
    main()
