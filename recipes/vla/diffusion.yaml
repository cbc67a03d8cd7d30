# Diffusion Policy trained from scratch on an omniclone_g1 dataset. Runs here (CPU) and anywhere
# LeRobot runs; no pretrained weights are needed.
#   omniclone vla-train --recipe recipes/vla/diffusion.yaml --dataset DIR
#   omniclone vla-serve --policy OUT/train/checkpoints/last/pretrained_model --chunk 16 --exec 8
name: diffusion
description: >
  Two observation steps (20 ms apart) of the head camera, resized to 120x160, and the 47-value
  state -> 16 whole-body commands from the current step, denoised in 10 DDIM steps.
policy:
  type: diffusion
  n_obs_steps: 2
  horizon: 24             # a multiple of 8 (three U-Net downsamplings)
  n_action_steps: 16      # predict_action_chunk returns these: the chunk vla-serve executes
  drop_n_last_frames: 7   # horizon - n_action_steps - n_obs_steps + 1
  resize_shape: [120, 160]
  crop_ratio: 0.95
  pretrained_backbone_weights: null   # no ImageNet download here; GroupNorm instead of frozen BatchNorm
  use_group_norm: true
  # LeRobot's default U-Net (512, 1024, 2048) has 265M parameters: a 3 GB checkpoint with its optimizer
  # state and slow on a CPU. Half the widths: about a quarter of the parameters.
  down_dims: [256, 512, 1024]
  noise_scheduler_type: DDIM
  num_inference_steps: 10
train:
  steps: 100000
  batch_size: 8
  num_workers: 2
  save_freq: 10000
  log_freq: 200
features:
  state: all
  action: all
normalization:          # LeRobot's MIN_MAX for state and action, with these floors
  std_floor: 0.01
  range_floor: 0.02
serve:
  chunk: 16
  exec: 8
