#!/usr/bin/env bash
# Rebuilds the committed EM*D models from scratch: data from the simulator, then both trainings, seeded.
#
#   plugins/emd/training/rebuild.sh [DATA_DIR]      # default DATA_DIR: /tmp/emd-data
#
# Needs a venv with training/requirements.txt (VENV, default /tmp/emd-venv) and a release build of tuck.
# Datasets stay in DATA_DIR (never in git). Datagen keeps finished shards, so a rerun resumes.
# Environment: WORKERS (datagen threads, default 2), THREADS (torch threads per training, default 1),
# DEPTH_EPOCHS / VOXEL_EPOCHS (defaults: what the committed models used; see MODEL_CARD.md).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../../.." && pwd)"
data="${1:-/tmp/emd-data}"
venv="${VENV:-/tmp/emd-venv}"
workers="${WORKERS:-2}"
threads="${THREADS:-1}"
py="$venv/bin/python"
[ -x "$py" ] || { echo "no venv at $venv: python3 -m venv $venv && $venv/bin/pip install -r $here/requirements.txt" >&2; exit 1; }

cd "$repo"
cargo build --release --bin tuck
# Training set (seed 1) and held-out test set (seed 2): episode seeds of the two never coincide.
target/release/tuck sim datagen --out "$data/train" --random 51200 --final 2048 --seed 1 --workers "$workers"
target/release/tuck sim datagen --out "$data/test" --random 4096 --final 512 --seed 2 --workers "$workers"

# The two trainings run side by side, one thread each.
"$py" "$here/train.py" --kind depth --data "$data/train" --test "$data/test" \
    --out plugins/emd/models/depth --epochs "${DEPTH_EPOCHS:-6}" --threads "$threads" --seed 0 \
    > "$data/train_depth.log" 2>&1 &
depth=$!
"$py" "$here/train.py" --kind voxel --data "$data/train" --test "$data/test" \
    --out plugins/emd/models/voxel --epochs "${VOXEL_EPOCHS:-3}" --threads "$threads" --seed 0 \
    > "$data/train_voxel.log" 2>&1 &
voxel=$!
echo "training (logs: $data/train_depth.log, $data/train_voxel.log)"
status=0
wait "$depth" || status=1
wait "$voxel" || status=1
tail -n 1 "$data/train_depth.log" "$data/train_voxel.log"
exit "$status"
