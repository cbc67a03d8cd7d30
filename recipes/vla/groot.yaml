# GR00T post-training, two ways (docs/vla.md walks through both):
#
# 1. Isaac-GR00T itself (the paper's model, GR00T N1.6): `omniclone vla-train --recipe recipes/vla/groot.yaml
#    --dataset DIR --trainer isaac-gr00t --isaac-gr00t-dir ISAAC_GR00T_CLONE` exports the recording with
#    `omniclone dataset export --format groot` (Isaac-GR00T's LeRobot v2.1 layout, meta/modality.json and
#    stats, and omniclone_g1_config.py for --modality-config-path: video ego_view, the nine state/action
#    groups, serve.chunk-step action chunks, annotation.human.task_description) into OUT/dataset and runs
#    gr00t/experiment/launch_finetune.py with the isaac_gr00t options below (keys as its --kebab-case
#    options; true/false as --flag/--no-flag). Needs a GPU machine with a clone of Isaac-GR00T and its
#    environment; --dry-run exports and prints the command. Serve a checkpoint with Isaac-GR00T's
#    gr00t/eval/run_gr00t_server.py and `omniclone vla-serve --policy zmq://GPU_HOST:5555`.
#
# 2. LeRobot's `groot` policy (GR00T N1.7, base nvidia/GR00T-N1.7-3B) through lerobot-train (the default
#    --trainer lerobot). NEEDS HUB WEIGHTS: the 3B base model comes from the Hugging Face Hub, which this
#    machine cannot reach; `omniclone vla-train` says so and stops (--dry-run prints the command). Needs a GPU.
#    GR00T takes up to 132 state/action dimensions, so the whole 47-value layout goes in (embodiment tag
#    new_embodiment); GR00T normalises inside its own processor (the floors here only shape the view's statistics).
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
isaac_gr00t:
  base_model_path: nvidia/GR00T-N1.6-3B
  embodiment_tag: NEW_EMBODIMENT
  num_gpus: 1
  max_steps: 20000
  global_batch_size: 32
  save_steps: 5000
  save_total_limit: 4
  dataloader_num_workers: 4
  tune_llm: false
  tune_visual: false
  tune_projector: true
  tune_diffusion_model: true
features:
  state: all
  action: all
normalization:
  std_floor: 0.01
  range_floor: 0.02
serve:
  chunk: 16
  exec: 8
