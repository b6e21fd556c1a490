#!/usr/bin/env bash
# The shipped ACT policy (agents/pretrained/act_pick_place): LeRobot's own trainer (lerobot-train)
# on the scripted expert's 200 pick-and-place episodes, state-only, CPU.
#
# The dataset is recorded with the "plan" environment state (rx150 collect --format lerobot
# --env-state plan, seeds 0-199): besides the cube's pose and the target, the episode time and
# the joint-space grasp and hold goals (arm.grasp.nominal_plan_joints). ACT then learns when to
# move between those goals, the approach and carry paths, the gravity offsets and the gripper,
# rather than the arm's inverse kinematics from 200 examples (docs/lerobot.md has both runs).
#
# Usage: bash agents/train_act_lerobot.sh DATASET_ROOT OUTPUT_DIR [STEPS] [LR] [INIT_CHECKPOINT]
#   e.g. DATASET_ROOT=datasets/lerobot/rx150/pickplace-scripted, STEPS=8000, LR=3e-4
#   (AdamW, 200 warm-up steps, cosine annealing to 0 over the run). INIT_CHECKPOINT: start
#   from a trained policy's weights (its pretrained_model folder) with a fresh optimiser;
#   docs/lerobot.md gives the stages of the shipped policy.
set -euo pipefail
DATA=${1:?dataset root, e.g. datasets/lerobot/rx150/pickplace-scripted}
OUT=${2:?output folder, e.g. runs/lerobot/act_pick_place}
STEPS=${3:-8000}
LR=${4:-3e-4}
INIT=${5:-}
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
  "${ARCH[@]}" \
  --policy.device=cpu --policy.push_to_hub=false \
  --use_policy_training_preset=false \
  --optimizer.type=adamw --optimizer.lr="$LR" --optimizer.weight_decay=1e-4 \
  --optimizer.grad_clip_norm=10 \
  --scheduler.type=cosine_annealing_with_warmup --scheduler.num_warmup_steps=200 \
  --batch_size=64 --steps="$STEPS" --num_workers=1 --log_freq=100 --save_freq=2000 \
  --output_dir="$OUT" --wandb.enable=false --seed=0
