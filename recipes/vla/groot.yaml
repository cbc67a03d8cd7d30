# GR00T fine-tuned through LeRobot's `groot` policy (GR00T N1.7, base nvidia/GR00T-N1.7-3B).
# NEEDS HUB WEIGHTS: the 3B base model comes from the Hugging Face Hub, which this machine cannot
# reach; `omniclone vla-train` says so and stops (--dry-run prints the command). Needs a GPU.
#
# Feature mapping: GR00T takes up to 132 state/action dimensions, so the whole 47-value layout goes
# in (embodiment tag new_embodiment); GR00T normalises inside its own processor (the floors here
# only shape the view's statistics). The paper's model, GR00T N1.6 trained with Isaac-GR00T itself,
# reads the same dataset through meta/modality.json (video ego_view, the nine state/action groups,
# annotation.human.task_description) — see docs/vla.md — and is served to the robot with
# `omniclone vla-serve --policy zmq://GPU_HOST:5555`.
name: groot
hub_weights: nvidia/GR00T-N1.7-3B
policy:
  type: groot
  base_model_path: nvidia/GR00T-N1.7-3B
  embodiment_tag: new_embodiment
  chunk_size: 16
  n_action_steps: 16
  tune_diffusion_model: true
  tune_projector: true
train:
  steps: 20000
  batch_size: 32
  num_workers: 4
  save_freq: 5000
features:
  state: all
  action: all
normalization:
  std_floor: 0.01
  range_floor: 0.02
serve:
  chunk: 16
  exec: 8
