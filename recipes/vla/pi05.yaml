# pi0.5 fine-tuned from lerobot/pi05_base. NEEDS HUB WEIGHTS: lerobot/pi05_base (PaliGemma 3B +
# action expert) and its tokenizer come from the Hugging Face Hub, which this machine cannot reach;
# `omniclone vla-train` says so and stops (--dry-run prints the command). Needs a GPU with >= 24 GB.
#
# Feature mapping: pi0.5 pads state and action to 32 dimensions (pretrained projections are 32
# wide), so it takes the 31 upper-body values of meta/modality.json: waist (3), left_arm (7),
# right_arm (7), left_hand (6), right_hand (6), head (2); legs and pelvis orientation stay with the
# tracker's standing reference. Normalisation: pi0.5 uses quantiles (q01/q99), which the dataset
# statistics already hold; the range floor widens near-constant dimensions.
name: pi05
hub_weights: lerobot/pi05_base
policy:
  path: lerobot/pi05_base          # fine-tune the pretrained pi05 (lerobot-train --policy.path)
  chunk_size: 50
  n_action_steps: 50
  dtype: bfloat16
train:
  steps: 30000
  batch_size: 32
  num_workers: 4
  save_freq: 5000
features:
  state: [waist, left_arm, right_arm, left_hand, right_hand, head]
  action: [waist, left_arm, right_arm, left_hand, right_hand, head]
normalization:
  std_floor: 0.01
  range_floor: 0.02
serve:
  chunk: 16
  exec: 8
