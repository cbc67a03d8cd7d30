# SmolVLA fine-tuned from lerobot/smolvla_base. NEEDS HUB WEIGHTS: lerobot/smolvla_base and its
# VLM HuggingFaceTB/SmolVLM2-500M-Video-Instruct come from the Hugging Face Hub, which this machine
# cannot reach; `omniclone vla-train` says so and stops (--dry-run prints the command). Run it on a
# machine with Hub access and a GPU.
#
# Feature mapping: SmolVLA pads state and action to 32 dimensions and its pretrained projections
# are 32 wide, so it cannot take the 47-value layout. It sees and predicts the 31 upper-body
# values of meta/modality.json: waist (3 joints), left_arm (7), right_arm (7), left_hand (6),
# right_hand (6), head (2). vla-serve keeps the legs and the pelvis orientation on the plan in
# force (standing, held by the tracker). Camera: observation.images.head; language: the task.
name: smolvla
hub_weights: lerobot/smolvla_base
policy:
  path: lerobot/smolvla_base          # fine-tune the pretrained smolvla (lerobot-train --policy.path)
  chunk_size: 50
  n_action_steps: 50
train:
  steps: 20000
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
