"""Registers the OmniClone tracking tasks with mjlab's task registry (loaded through the `mjlab.tasks` entry point).

  OmniClone-Tracking-G1-Teacher   PPO on the privileged teacher (runner: TeacherRunner)
  OmniClone-Tracking-G1-Student   DAgger distillation into the student (runner: StudentRunner)

mjlab's own launcher can train them too, e.g.
  train OmniClone-Tracking-G1-Teacher --env.commands.motion.motion-file recipes/tracker/omniclone.yaml
"""

from __future__ import annotations

from mjlab.tasks.registry import list_tasks, register_mjlab_task

from omniclone.train.env_cfg import tracker_env_cfg
from omniclone.train.rl_cfg import student_distillation_cfg, teacher_ppo_cfg
from omniclone.train.runner import StudentRunner, TeacherRunner

TEACHER_TASK = "OmniClone-Tracking-G1-Teacher"
STUDENT_TASK = "OmniClone-Tracking-G1-Student"
TASKS = {"teacher": TEACHER_TASK, "student": STUDENT_TASK}


def register() -> None:
    """Add both tasks to mjlab's registry (idempotent: a second import does nothing)."""
    if TEACHER_TASK in list_tasks():
        return
    register_mjlab_task(TEACHER_TASK, tracker_env_cfg(""), tracker_env_cfg("", play=True), teacher_ppo_cfg(), TeacherRunner)
    register_mjlab_task(STUDENT_TASK, tracker_env_cfg(""), tracker_env_cfg("", play=True), student_distillation_cfg(), StudentRunner)


register()
