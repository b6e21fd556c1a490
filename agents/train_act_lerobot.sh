#!/usr/bin/env bash
# The shipped ACT policy (agents/pretrained/act_pick_place): LeRobot's own trainer (lerobot-train)
# on the scripted expert's 200 pick-and-place episodes (rx150 collect --format lerobot, seeds
# 0-199), state-only (observation.state + observation.environment_state), CPU.
#
# Usage: bash agents/train_act_lerobot.sh DATASET_ROOT OUTPUT_DIR [STEPS] [INIT_CHECKPOINT] [LR]
#   The shipped run: stage 1 = this script with STEPS=500 (lr 1e-4, from scratch), stage 2 =
#   STEPS=N, INIT_CHECKPOINT=<stage 1>/checkpoints/000500/pretrained_model, LR=3e-4 (a fresh
#   optimiser on stage 1's weights); docs/lerobot.md gives N and the budget.
set -euo pipefail
DATA=${1:?dataset root, e.g. datasets/lerobot/rx150/pickplace-scripted}
OUT=${2:?output folder, e.g. runs/lerobot/act_pick_place}
STEPS=${3:-500}
INIT=${4:-}
LR=${5:-1e-4}
ARCH=(
  --policy.type=act
  --policy.dim_model=128 --policy.n_heads=4 --policy.dim_feedforward=512
  --policy.n_encoder_layers=2 --policy.n_decoder_layers=1 --policy.use_vae=false
  --policy.chunk_size=20 --policy.n_action_steps=10
)
if [ -n "$INIT" ]; then ARCH=(--policy.path="$INIT"); fi
HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 \
.venv-lerobot/bin/lerobot-train \
  --dataset.repo_id=rx150/pickplace-scripted --dataset.root="$DATA" \
  "${ARCH[@]}" --policy.device=cpu --policy.push_to_hub=false --policy.optimizer_lr="$LR" \
  --batch_size=64 --steps="$STEPS" --num_workers=1 --log_freq=50 --save_freq=250 \
  --output_dir="$OUT" --wandb.enable=false --seed=0
