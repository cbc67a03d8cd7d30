# ACT trained from scratch on scripted pick_place demonstrations (`omniclone task record pick_place`), on a CPU.
#   omniclone task record pick_place --episodes 50 --root outputs/tasks/pick_place_50
#   omniclone vla-train --recipe recipes/vla/pick_place_act.yaml --dataset outputs/tasks/pick_place_50 --output outputs/tasks/act
#   omniclone task eval pick_place --policy outputs/tasks/act/train/checkpoints/last/pretrained_model --trials 20 --chunk 16 --exec 8
# The budget below is what this machine (2 CPU cores) affords in a session; docs/tasks.md gives its measured cost and SR.
name: pick_place_act
description: >
  Head camera (downscaled to 96x128) + the 47-value observation.state -> chunks of 16 whole-body
  commands (29 joints, 12 hand closures, waist quaternion, 2 head joints) for the pick_place task.
policy:
  type: act
  chunk_size: 16
  n_action_steps: 8
  pretrained_backbone_weights: null   # no ImageNet download here (see act.yaml)
  dim_model: 256                      # half ACT's default width: a CPU trains it ~3x faster
  dim_feedforward: 1024
images:
  size: [96, 128]          # the view's videos, area-averaged; vla-serve resizes the live camera the same way
train:
  steps: 1000
  batch_size: 8
  num_workers: 0
  save_freq: 1000
  log_freq: 50
features:
  state: all
  action: all
normalization:
  std_floor: 0.01
  range_floor: 0.02
serve:
  chunk: 16
  exec: 8
