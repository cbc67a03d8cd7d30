# The recipe of OmniClone's shipped default tracker, trained on 2 CPU cores (see docs/tracker.md):
#   omniclone train-tracker --recipe recipes/tracker/cpu.yaml            (add --resume to continue)
# DAgger distillation on the MuJoCo C back-end from TWIST2 (MIT) with OmniClone's drift correction;
# the student inherits TWIST2's actuation model and sees where the reference is relative to itself.
# Data: OmniBench's procedural generator with seed 1 (the evaluation suite is seed 0, so no
# evaluation clip is ever trained on; generated on first use into outputs/train_suites/) and,
# where ../shared/data is present, LAFAN1-G1 subjects 1 and 2 (subject 3 is held out for evaluation).
name: cpu
sources:
  - {kind: directory, path: ../../outputs/train_suites/seed1/clips/manipulation, pattern: "*.npz", category: standing}
  - {kind: directory, path: ../../outputs/train_suites/seed1/clips/squat, pattern: "*.npz", category: standing}
  - {kind: directory, path: ../../outputs/train_suites/seed1/clips/loco_manipulation, pattern: "*.npz", category: stable}
  - {kind: directory, path: ../../outputs/train_suites/seed1/clips/walk, pattern: "*.npz", category: stable}
  - {kind: directory, path: ../../outputs/train_suites/seed1/clips/run, pattern: "*.npz", category: dynamic}
  - {kind: directory, path: ../../outputs/train_suites/seed1/clips/jump, pattern: "*.npz", category: dynamic}
  - {kind: directory, path: ../../../shared/data/lafan1_g1, pattern: "*_subject[12].csv", optional: true}
segment_seconds: 10
min_segment_seconds: 2
filters:
  root_height: [0.25, 1.3]
  root_speed_max: 4.5
  joint_energy_max: 400
mix:
  standing: 0.4
  stable: 0.3
  dynamic: 0.3
training:
  backend: mujoco
  stage: student
  teacher: twist2:../../../shared/data/baselines/twist2_1017_20k.onnx?drift=3   # relative to this file
  generate_suites: [1]           # OmniBench generator seeds to build into suite_root before training
  suite_root: ../../outputs/train_suites
  num_envs: 128
  iterations: 100000             # the wall-time budget below ends the run
  max_minutes: 75
  steps_per_env: 16
  updates_per_iteration: 3
  batch_size: 2048
  buffer_samples: 250000
  beta_iterations: 80
  save_interval: 20
  # PPO fine-tuning of the distilled student with the task's rewards (train.mujoco_rewards):
  #   omniclone train-tracker --recipe recipes/tracker/cpu.yaml --stage finetune --init outputs/tracker/cpu/<run>
  finetune:
    num_envs: 128
    iterations: 100000           # the wall-time budget below ends the run (the shipped file is the DAgger student: docs/tracker.md)
    max_minutes: 75
    steps_per_env: 24
    critic_warmup: 15
    init_std: 0.15
    actor_lr: 1.0e-6
    save_interval: 10
