# ACT (Action Chunking with Transformers) trained from scratch on an omniclone_g1 dataset.
# Runs on this machine (CPU) and anywhere LeRobot runs; no pretrained weights are needed.
#   omniclone vla-train --recipe recipes/vla/act.yaml --dataset DIR
#   omniclone vla-serve --policy OUT/train/checkpoints/last/pretrained_model --chunk 16 --exec 8 --task "..."
name: act
description: >
  Head camera (480x640) + the 47-value observation.state -> chunks of 16 whole-body commands
  (the 47-value action: 29 joints, 12 Inspire hand joints, waist quaternion, 2 head joints).
policy:
  type: act
  chunk_size: 16          # the chunk vla-serve executes with --chunk 16
  n_action_steps: 8       # LeRobot's own select_action loop; vla-serve uses predict_action_chunk and --exec
  # torchvision's ImageNet ResNet-18 must be downloaded; this machine cannot. Where it can, set
  # ResNet18_Weights.IMAGENET1K_V1: ACT converges much faster from it.
  pretrained_backbone_weights: null
  # Inference cost on a 2-core CPU at 480x640 is ~0.6 s, longer than a 16-step chunk lasts (0.32 s):
  # serve from a GPU, or train a longer chunk (--set policy.chunk_size=50) and serve it with --chunk 50.
train:
  steps: 50000
  batch_size: 8
  num_workers: 2
  save_freq: 10000
  log_freq: 200
features:               # groups of meta/modality.json the policy sees and predicts
  state: all
  action: all
normalization:          # LeRobot's MEAN_STD for state and action, with these floors (see omniclone/vla/train.py)
  std_floor: 0.01
  range_floor: 0.02
serve:
  chunk: 16
  exec: 8
