#!/usr/bin/env bash
# The paper's full Table I on one CUDA GPU: eight models (and three beyond the paper), 500 epochs.
#
#   tools/table1-gpu.sh [OUT_DIR]          (default: $OUT or ./table1-gpu)
#
# Needs: a CUDA build of torch and gripsense installed (pip install -e .); PYTHON picks the
# interpreter (default .venv/bin/python, else python3). Expected wall time on one H100: about
# 5-10 minutes (eleven runs share the GPU as parallel processes; 60 synthetic captures, 720 train
# and 180 test samples after the paper's ±35° augmentation). Writes table1.txt, table1.json,
# loss_curves.png (Fig. 7/8), one checkpoint per run, and default/model.pt (see below).
# Knobs (environment): JOBS, EPOCHS, CAPTURES, DEFAULT_MODEL=0 to skip the default checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT_DIR="${1:-${OUT:-table1-gpu}}"
PY="${PYTHON:-}"
if [[ -z "$PY" ]]; then
  if [[ -x .venv/bin/python ]]; then PY=.venv/bin/python; else PY=python3; fi
fi
JOBS="${JOBS:-11}"
EPOCHS="${EPOCHS:-500}"
CAPTURES="${CAPTURES:-60}"
DEVICE="${DEVICE:-cuda}"      # DEVICE=cpu WIDTH=0.0625 POINTS=64 EPOCHS=1 ... : a smoke test of this script
WIDTH="${WIDTH:-1.0}"
POINTS="${POINTS:-1024}"
mkdir -p "$OUT_DIR"
gripsense() { "$PY" -c 'import sys; from gripsense.cli import main; sys.exit(main(sys.argv[1:]))' "$@"; }
DEVICE="$DEVICE" "$PY" - <<'PY'
import os, sys, torch
if os.environ["DEVICE"] == "cpu":
    print(f"torch {torch.__version__}, CPU smoke test", flush=True)
elif not torch.cuda.is_available():
    sys.exit("table1-gpu: no CUDA device visible to torch; run it on a GPU machine (or use `gripsense grasp table1 --device cpu` with a reduced setting)")
else:
    print(f"torch {torch.__version__}, {torch.cuda.get_device_name(0)}", flush=True)
PY
start=$(date +%s)
gripsense dataset synth-grasp --out "$OUT_DIR/synth${CAPTURES}.npz" --captures "$CAPTURES" --seed 1 --points "$POINTS"
# Beside the table, a full-size default checkpoint (PointNet++ SSG, 1024 points) on a larger,
# separately seeded data set: copy $OUT_DIR/default/model.pt to
# host/gripsense/data/grasp/pointnet2_default.pt to ship it.
if [[ "${DEFAULT_MODEL:-1}" == 1 ]]; then
  gripsense dataset synth-grasp --out "$OUT_DIR/default-data.npz" --captures "${DEFAULT_CAPTURES:-200}" --seed 11 --points "$POINTS"
  gripsense grasp train --dataset "$OUT_DIR/default-data.npz" --out "$OUT_DIR/default" --arch pointnet2 \
      --loss geodesic --variant B --symmetric --input-frame footprint --epochs "${DEFAULT_EPOCHS:-200}" --device "$DEVICE" --width "$WIDTH" --eval-every 25 \
      > "$OUT_DIR/default.log" 2>&1 &
  default_pid=$!
fi
gripsense grasp table1 --dataset "$OUT_DIR/synth${CAPTURES}.npz" --out "$OUT_DIR" \
    --epochs "$EPOCHS" --jobs "$JOBS" --extras --device "$DEVICE" --width "$WIDTH" --eval-every 25 2>&1 | tee "$OUT_DIR/table1.log"
if [[ -n "${default_pid:-}" ]]; then
  wait "$default_pid" && tail -n 1 "$OUT_DIR/default.log" || echo "table1-gpu: default model training failed, see $OUT_DIR/default.log"
fi
echo "table1-gpu: $(( $(date +%s) - start )) s in all; results in $OUT_DIR/table1.txt"
