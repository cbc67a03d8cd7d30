"""The OmniClone tracking task's env config: mjlab's G1 flat tracking task with a motion library, the paper's rewards and DR.

Built on `unitree_g1_flat_tracking_env_cfg` (robot, actuators, terrain, solver, terminations,
reset perturbations); replaced: the motion command (multi-clip library), the observations
(teacher and student token groups), the action term (with delay and noise), the rewards and
the events (the paper's domain randomisation).

Exp-kernel widths (std) are ours: those of BeyondMimic/mjlab for the whole-body terms
(0.3 m, 0.4 rad, 1.0 m/s, 3.14 rad/s) and a tighter 0.2 m for end-effector positions, whose
errors matter most for manipulation.
"""

from __future__ import annotations

from mjlab.asset_zoo.robots import G1_ACTION_SCALE
from mjlab.envs import ManagerBasedRlEnvCfg
from mjlab.managers.observation_manager import ObservationGroupCfg, ObservationTermCfg
from mjlab.managers.reward_manager import RewardTermCfg
from mjlab.sensor import ContactMatch, ContactSensorCfg
from mjlab.tasks.tracking.config.g1.env_cfgs import unitree_g1_flat_tracking_env_cfg

from omniclone.controller.observations import DEFAULT_FUTURE_OFFSETS
from omniclone.embodiment.bodies import END_EFFECTORS, FEET, TRACKED_BODIES
from omniclone.train import mdp
from omniclone.train.command import MotionLibraryCommandCfg
from omniclone.train.randomization import RandomizedJointPositionActionCfg, domain_randomization_events

FEET_SENSOR = "feet_ground_contact"
# Reset perturbations (BeyondMimic's pose noise; root velocity and joint noise scaled down from mjlab's
# +-0.5 m/s, +-0.52 rad/s and +-0.1 rad, which knock a young policy over within half a second).
RESET_VELOCITY_SCALE = 0.2
RESET_JOINT_RANGE = (-0.05, 0.05)
MIN_AIR_TIME_S = 0.05

# name: (function, weight, params) - the paper's weights.
REWARD_TERMS: dict[str, tuple] = {
    "torso_position": (mdp.torso_position, 0.5, {"std": 0.3}),
    "torso_orientation": (mdp.torso_orientation, 0.5, {"std": 0.4}),
    "body_linear_velocity": (mdp.body_global_linear_velocity, 1.0, {"std": 1.0}),
    "body_angular_velocity": (mdp.body_global_angular_velocity, 1.0, {"std": 3.14}),
    "body_position": (mdp.body_relative_position, 1.0, {"std": 0.3}),
    "body_orientation": (mdp.body_relative_orientation, 1.0, {"std": 0.4}),
    "ee_position": (mdp.body_relative_position, 0.5, {"std": 0.2, "body_names": END_EFFECTORS}),
    "ee_orientation": (mdp.body_relative_orientation, 0.5, {"std": 0.4, "body_names": END_EFFECTORS}),
    "ee_linear_velocity": (mdp.body_relative_linear_velocity, 0.5, {"std": 1.0, "body_names": END_EFFECTORS}),
    "ee_angular_velocity": (mdp.body_relative_angular_velocity, 0.5, {"std": 3.14, "body_names": END_EFFECTORS}),
    "action_rate": (mdp.action_rate, -8.0, {}),
    "contact_air_time": (mdp.contact_air_time, -100.0, {"sensor_name": FEET_SENSOR, "min_air_time": MIN_AIR_TIME_S}),
    "joint_acceleration": (mdp.joint_acceleration, -1e-7, {}),
    "joint_position_limits": (mdp.joint_position_limits, -10.0, {}),
    "joint_velocity_limits": (mdp.joint_velocity_limits, -1.0, {}),
    "action_limits": (mdp.action_limits, -1.0, {}),
}


def observation_groups() -> dict[str, ObservationGroupCfg]:
    """Two groups, each term one token: `teacher` (4 tokens, privileged) and `student` (2 tokens)."""
    term = lambda f: ObservationTermCfg(func=f)  # noqa: E731
    teacher = {"proprio": term(mdp.obs_proprio), "privileged": term(mdp.obs_privileged), "ref_joints": term(mdp.obs_ref_joints), "ref_bodies": term(mdp.obs_ref_bodies)}
    student = {"proprio": term(mdp.obs_proprio), "reference": term(mdp.obs_student_reference)}
    return {
        "teacher": ObservationGroupCfg(terms=teacher, concatenate_terms=True, enable_corruption=False),
        "student": ObservationGroupCfg(terms=student, concatenate_terms=True, enable_corruption=False),
    }


def tracker_env_cfg(
    motion_file: str,
    num_envs: int = 64,
    future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS,
    randomize: bool = True,
    play: bool = False,
    episode_length_s: float = 10.0,
) -> ManagerBasedRlEnvCfg:
    """The env config; `motion_file` is a recipe YAML or a single motion file. `play` evaluates: no DR, start at frame 0."""
    cfg = unitree_g1_flat_tracking_env_cfg(play=play)
    cfg.scene.num_envs = num_envs
    cfg.episode_length_s = episode_length_s if not play else cfg.episode_length_s
    base = cfg.commands["motion"]
    cfg.commands = {
        "motion": MotionLibraryCommandCfg(
            motion_file=str(motion_file),
            resampling_time_range=base.resampling_time_range,
            debug_vis=base.debug_vis,
            pose_range=dict(base.pose_range),
            velocity_range={k: (RESET_VELOCITY_SCALE * lo, RESET_VELOCITY_SCALE * hi) for k, (lo, hi) in base.velocity_range.items()},
            joint_position_range=RESET_JOINT_RANGE if not play else base.joint_position_range,
            sampling_mode="start" if play else "adaptive",
            body_names=TRACKED_BODIES,
            future_offsets=tuple(future_offsets),
        )
    }
    cfg.observations = observation_groups()
    cfg.actions = {
        "joint_pos": RandomizedJointPositionActionCfg(
            entity_name="robot",
            actuator_names=(".*",),
            scale=G1_ACTION_SCALE,
            use_default_offset=True,
            delay_range_s=(0.0, 0.02) if randomize else (0.0, 0.0),
            noise_range=(0.0, 0.02) if randomize else (0.0, 0.0),
        )
    }
    cfg.scene.sensors = (
        ContactSensorCfg(
            name=FEET_SENSOR,
            primary=ContactMatch(mode="subtree", pattern="^(" + "|".join(FEET) + ")$", entity="robot"),
            secondary=ContactMatch(mode="body", pattern="terrain"),
            fields=("found", "force"),
            reduce="netforce",
            num_slots=1,
            track_air_time=True,
        ),
    )
    cfg.rewards = {name: RewardTermCfg(func=f, weight=w, params=dict(p)) for name, (f, w, p) in REWARD_TERMS.items()}
    cfg.events = domain_randomization_events() if randomize else {}
    return cfg
