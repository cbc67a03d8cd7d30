"""rsl_rl configurations of the tracker: PPO for the privileged teacher, DAgger distillation for the student.

Written in mjlab's config style (dataclasses turned into rsl_rl's dict by `asdict`). The models
are `omniclone.controller.models.TransformerModel` (or rsl_rl's `MLPModel` for the ablation),
sized by `TEACHER_SPEC` / `STUDENT_SPEC`, with token sizes from the observation layouts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from mjlab.rl import RslRlBaseRunnerCfg, RslRlModelCfg, RslRlOnPolicyRunnerCfg, RslRlPpoAlgorithmCfg

from omniclone.controller.models import STUDENT_SPEC, TEACHER_SPEC, TransformerSpec
from omniclone.controller.observations import DEFAULT_FUTURE_OFFSETS, layout_for

TRANSFORMER_CLASS = "omniclone.controller.models:TransformerModel"
# What both runners share: rollout length, checkpoint interval, tensorboard logging, no uploads.
RUNNER_DEFAULTS = dict(num_steps_per_env=24, save_interval=100, logger="tensorboard", upload_model=False)
ARCHITECTURES = ("transformer", "mlp")
MLP_HIDDEN_DIMS = (512, 256, 128)


@dataclass
class TransformerModelCfg(RslRlModelCfg):
    """An rsl_rl model config with the token transformer's sizes."""

    class_name: str = TRANSFORMER_CLASS
    token_sizes: tuple[int, ...] = ()
    d_model: int = 256
    ffn_dim: int = 512
    num_heads: int = 4
    num_layers: int = 1
    hidden_dims: tuple[int, ...] = (256, 128)


def model_cfg(kind: str, architecture: str, future_offsets: tuple[int, ...], stochastic: bool, init_std: float = 0.3) -> RslRlModelCfg:
    """The config of one network reading the `kind` observation group (teacher or student)."""
    if architecture not in ARCHITECTURES:
        raise ValueError(f"architecture must be one of {ARCHITECTURES}, got {architecture!r}")
    dist = {"class_name": "GaussianDistribution", "init_std": init_std, "std_type": "scalar"} if stochastic else None
    if architecture == "mlp":
        return RslRlModelCfg(hidden_dims=MLP_HIDDEN_DIMS, activation="elu", obs_normalization=True, distribution_cfg=dist)
    spec: TransformerSpec = TEACHER_SPEC if kind == "teacher" else STUDENT_SPEC
    return TransformerModelCfg(
        token_sizes=layout_for(kind, future_offsets).token_sizes,
        d_model=spec.d_model,
        ffn_dim=spec.ffn_dim,
        num_heads=spec.num_heads,
        num_layers=spec.num_layers,
        hidden_dims=spec.head_dims,
        activation="elu",
        obs_normalization=True,
        distribution_cfg=dist,
    )


@dataclass
class TeacherPpoRunnerCfg(RslRlOnPolicyRunnerCfg):
    max_wall_minutes: float = 0.0  # stop (with a checkpoint) after this much wall time; 0 = no limit


def teacher_ppo_cfg(architecture: str = "transformer", future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS, max_iterations: int = 1000) -> TeacherPpoRunnerCfg:
    """PPO with the privileged teacher as actor and critic (both read the `teacher` group)."""
    return TeacherPpoRunnerCfg(
        actor=model_cfg("teacher", architecture, future_offsets, stochastic=True),
        critic=model_cfg("teacher", architecture, future_offsets, stochastic=False),
        algorithm=RslRlPpoAlgorithmCfg(
            value_loss_coef=1.0,
            use_clipped_value_loss=True,
            clip_param=0.2,
            entropy_coef=0.005,
            num_learning_epochs=5,
            num_mini_batches=4,
            learning_rate=1.0e-3,
            schedule="adaptive",
            gamma=0.99,
            lam=0.95,
            desired_kl=0.01,
            max_grad_norm=1.0,
        ),
        obs_groups={"actor": ("teacher",), "critic": ("teacher",)},
        max_iterations=max_iterations,
        experiment_name="omniclone_teacher",
        **RUNNER_DEFAULTS,
    )


@dataclass
class DistillationAlgorithmCfg:
    """rsl_rl's `Distillation` (DAgger: the student acts, the teacher labels every visited state)."""

    class_name: str = "Distillation"
    num_learning_epochs: int = 2
    gradient_length: int = 1
    learning_rate: float = 5.0e-4
    max_grad_norm: float | None = 1.0
    loss_type: str = "mse"
    optimizer: str = "adam"


@dataclass
class DistillationRunnerCfg(RslRlBaseRunnerCfg):
    class_name: str = "DistillationRunner"
    student: RslRlModelCfg = field(default_factory=RslRlModelCfg)
    teacher: RslRlModelCfg = field(default_factory=RslRlModelCfg)
    algorithm: DistillationAlgorithmCfg = field(default_factory=DistillationAlgorithmCfg)
    teacher_checkpoint: str = ""  # PPO checkpoint (model_*.pt) of the teacher to distil
    max_wall_minutes: float = 0.0  # stop (with a checkpoint) after this much wall time; 0 = no limit


def student_distillation_cfg(
    architecture: str = "transformer",
    teacher_architecture: str = "transformer",
    future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS,
    teacher_checkpoint: str = "",
    max_iterations: int = 500,
) -> DistillationRunnerCfg:
    return DistillationRunnerCfg(
        student=model_cfg("student", architecture, future_offsets, stochastic=True, init_std=0.05),
        teacher=model_cfg("teacher", teacher_architecture, future_offsets, stochastic=True),
        obs_groups={"student": ("student",), "teacher": ("teacher",)},
        max_iterations=max_iterations,
        experiment_name="omniclone_student",
        teacher_checkpoint=teacher_checkpoint,
        **RUNNER_DEFAULTS,
    )


def as_rsl_rl_dict(cfg: Any) -> dict:
    """The runner dict rsl_rl takes: `asdict`, with tuples as lists and unset optional model keys dropped."""
    from dataclasses import asdict

    d = asdict(cfg)
    for key in ("actor", "critic", "student", "teacher"):
        if key in d:
            strip_unset_model_options(d[key])
    return d


def strip_unset_model_options(model: dict) -> None:
    """rsl_rl's MLPModel takes no cnn/rnn keyword arguments: drop those left at None (as mjlab's runner does)."""
    for opt in ("cnn_cfg", "distribution_cfg"):
        if model.get(opt) is None:
            model.pop(opt, None)
    if model.get("rnn_type") is None:
        for opt in ("rnn_type", "rnn_hidden_dim", "rnn_num_layers"):
            model.pop(opt, None)
