"""The tracking task on batched MuJoCo C: the CPU training back-end (`train-tracker --backend mujoco`).

B envs, each a `G1Sim` (MuJoCo C, mjlab's G1 body, the actuation model of the acting policy) with its
own randomised `MjModel`, stepped by a pool of threads (MuJoCo releases the GIL while it steps).
It runs the task of the mjlab back-end on the same definitions:
  - reference: a motion library (`train.command.load_library`), start frames by recipe weight and
    failure-adaptive bins (`train.sampling`), reset onto the reference frame with the reset
    perturbations of `train.env_cfg`;
  - observations: `controller.observations` (the same builders the runtime uses), from the
    states `G1Sim` would report (after-step kinematics and sensors);
  - domain randomisation: the paper's ranges and rules (`train.randomization_rules`) on per-env
    models: link masses and inertias, torso CoM, friction, PD gains, armature, action delay and
    noise, random joint torques; and velocity pushes of the pelvis;
  - terminations: BeyondMimic's anchor height error, and OmniBench's 0.5 m mean body error;
  - rewards (`rewards=True`, for PPO): the terms and weights of `train.env_cfg.REWARD_TERMS`, fed by
    `train.mujoco_rewards` from the arrays below (foot contacts and air times are kept per physics step).
"""

from __future__ import annotations

import copy
import math
import re
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from omniclone.bench.metrics import FALL_ANCHOR_HEIGHT_ERROR
from omniclone.controller.observations import DEFAULT_FUTURE_OFFSETS, RobotInputs, ReferenceWindow
from omniclone.embodiment.actuation import MJLAB_ACTUATION, ActuationModel
from omniclone.embodiment.bodies import ANCHOR_BODY, FEET, TRACKED_BODIES, TRACKED_BODY_INDICES
from omniclone.embodiment.g1 import EFFORT_LIMIT, NUM_JOINTS
from omniclone.embodiment.scene import IMU_GYRO_SENSOR, SceneOptions, build_g1_model
from omniclone.motion.clip import MotionClip
from omniclone.sim.g1sim import G1Sim, G1SimConfig, body_velocities
from omniclone.train import randomization_rules as dr
from omniclone.train import sampling

ANCHOR_TRACKED = TRACKED_BODIES.index(ANCHOR_BODY)
TRACKING_ERROR_M = 0.5  # OmniBench's failure: mean tracked-body position error


@dataclass
class MujocoEnvConfig:
    """The CPU back-end's knobs (the task itself is the shared definitions)."""

    num_envs: int = 128
    threads: int = 2
    future_offsets: tuple[int, ...] = DEFAULT_FUTURE_OFFSETS
    episode_length_s: float = 10.0
    randomize: bool = True
    push_interval_s: tuple[float, float] = (2.0, 6.0)  # time between pelvis velocity pushes (randomize only)
    push_speed: float = 0.5  # m/s, horizontal, random direction
    reset_velocity_scale: float = 0.2  # x mjlab's reset velocity ranges (train.env_cfg.RESET_VELOCITY_SCALE)
    reset_joint_noise: float = 0.05  # rad (train.env_cfg.RESET_JOINT_RANGE)
    bin_seconds: float = 1.0
    adaptive_share: float = 0.5
    failure_ema: float = 0.01
    terminate_on_tracking_error: bool = True
    rewards: bool = False  # compute the reward terms each step (PPO); DAgger needs none
    seed: int = 0


@dataclass
class StepResult:
    done: np.ndarray  # (B,) episode ended this step (the env was reset)
    fell: np.ndarray  # (B,) ended by the anchor-height termination
    failed: np.ndarray  # (B,) ended by a fall or the tracking-error rule
    mpjpe: np.ndarray  # (B,) mean tracked-body position error (m) before any reset
    time_out: np.ndarray | None = None  # (B,) ended by the clip's end or the episode length, not by a failure
    reward: np.ndarray | None = None  # (B,) weighted reward sum x policy dt (rewards=True)
    terms: dict[str, np.ndarray] | None = None  # (B,) each term's weighted contribution x dt (rewards=True)


class _Library:
    """All clips concatenated at the policy rate, with the per-frame arrays the task reads."""

    def __init__(self, clips: list[MotionClip], weights: np.ndarray, bin_frames: int) -> None:
        if not clips:
            raise ValueError("the motion library is empty")
        cat = lambda f: np.concatenate([f(c) for c in clips]).astype(np.float64)  # noqa: E731
        idx = TRACKED_BODY_INDICES
        self.joint_pos = cat(lambda c: c.joint_pos)
        self.joint_vel = cat(lambda c: c.joint_vel)
        self.root_pos = cat(lambda c: c.root_pos)
        self.root_quat = cat(lambda c: c.root_quat)
        self.root_lin_vel = cat(lambda c: c.root_lin_vel)
        self.root_ang_vel = cat(lambda c: c.root_ang_vel)
        self.body_pos = cat(lambda c: c.body_pos[:, idx])
        self.body_quat = cat(lambda c: c.body_quat[:, idx])
        self.body_lin_vel = cat(lambda c: c.body_lin_vel[:, idx])
        self.body_ang_vel = cat(lambda c: c.body_ang_vel[:, idx])
        self.length = np.array([c.num_frames for c in clips])
        self.start = np.concatenate([[0], np.cumsum(self.length)[:-1]])
        self.bins = sampling.make_bins(torch.tensor(self.length), torch.tensor(weights, dtype=torch.float32), bin_frames)
        self.first_bin = torch.tensor(np.concatenate([[0], np.cumsum(np.ceil(self.length / bin_frames).astype(int))[:-1]]))


class MujocoTrackingEnv:
    """B tracking envs on MuJoCo C. `step(actions)` takes raw actions of the acting policy's actuation model."""

    def __init__(self, clips: list[MotionClip], cfg: MujocoEnvConfig = MujocoEnvConfig(), actuation: ActuationModel = MJLAB_ACTUATION,
                 weights: np.ndarray | None = None) -> None:
        from omniclone.embodiment.timing import POLICY_HZ

        for c in clips:
            if abs(c.fps - POLICY_HZ) > 1e-6:
                raise ValueError(f"clip {c.name!r} is at {c.fps} fps; resample the library to {POLICY_HZ} Hz")
        self.cfg = cfg
        self.actuation = actuation
        self.num_envs = b = cfg.num_envs
        self.rng = np.random.default_rng(cfg.seed)
        self.torch_gen = torch.Generator().manual_seed(cfg.seed)
        w = np.ones(len(clips)) if weights is None else np.asarray(weights, dtype=np.float64)
        self.clips = clips
        self.bin_frames = max(1, int(round(cfg.bin_seconds * POLICY_HZ)))
        self.lib = _Library(clips, w, self.bin_frames)
        self.failure_ema = torch.zeros(self.lib.bins.clip.numel())
        self.offsets = np.asarray(cfg.future_offsets, dtype=np.int64)
        self.max_steps = int(round(cfg.episode_length_s * POLICY_HZ))

        base = build_g1_model(SceneOptions(with_head=False))
        self.sims = [G1Sim(G1SimConfig(with_head=False, actuation=actuation), model=copy.deepcopy(base) if i else base) for i in range(b)]
        self._nominal = copy.deepcopy(self.sims[0].model)
        names = [self._nominal.geom(g).name or "" for g in range(self._nominal.ngeom)]
        self._friction_geoms = [np.array([g for g, n in enumerate(names) if re.match(p, n)], dtype=np.int64) for p in dr.FRICTION_GEOMS.values()]
        s0 = self.sims[0]
        self._jq, self._jv, self._jc = s0._jq, s0._jv, s0._jc
        self._bodies = s0._body_ids[TRACKED_BODY_INDICES]  # model body ids of the tracked bodies
        self._root_body = s0._root_body
        g = s0.model.sensor(IMU_GYRO_SENSOR)
        self._gyro = slice(int(g.adr[0]), int(g.adr[0] + g.dim[0]))
        m = s0.model
        self.qpos = np.zeros((b, m.nq))
        self.qvel = np.zeros((b, m.nv))
        self.xpos = np.zeros((b, len(TRACKED_BODIES), 3))
        self.xquat = np.zeros((b, len(TRACKED_BODIES), 4))
        self.cvel = np.zeros((b, len(TRACKED_BODIES), 6))
        self.root_com = np.zeros((b, 3))
        self.gyro = np.zeros((b, 3))
        self.joint_acc = np.zeros((b, NUM_JOINTS))
        self.action = np.zeros((b, NUM_JOINTS))  # raw actions of this and the previous policy step (action_rate)
        self.previous_action = np.zeros((b, NUM_JOINTS))
        self.targets = np.tile(actuation.default_joint_pos, (b, 1))  # PD targets asked for (before noise)
        self.foot_contact = np.zeros((b, len(FEET)), dtype=bool)
        self.air_time = np.zeros((b, len(FEET)))  # s since the foot left the ground (0 in contact)
        self.last_air_time = np.zeros((b, len(FEET)))  # s of the flight that ended at the latest touch-down
        self.first_contact = np.zeros((b, len(FEET)), dtype=bool)  # touched down during this policy step
        self._foot_of_geom, self._floor_geom = self._contact_geoms(m)
        self.clip = np.zeros(b, dtype=np.int64)
        self.frame = np.zeros(b, dtype=np.int64)
        self.steps = np.zeros(b, dtype=np.int64)
        self.previous_targets = np.tile(actuation.default_joint_pos, (b, 1))
        self.delay = np.zeros(b, dtype=np.int64)
        self.noise_scale = np.zeros(b)
        self.next_push = np.zeros(b)
        self._pool = ThreadPoolExecutor(max(1, cfg.threads))
        self._chunks = [np.arange(i, b, max(1, cfg.threads)) for i in range(max(1, cfg.threads))]
        self.reset(np.arange(b))

    @staticmethod
    def _contact_geoms(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        """Per geom: which foot's subtree it belongs to (-1: none), and whether it is the world's (floor)."""
        foot = np.full(m.ngeom, -1, dtype=np.int64)
        roots = [m.body(name).id for name in FEET]
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            while b > 0:
                if b in roots:
                    foot[g] = roots.index(b)
                    break
                b = int(m.body_parentid[b])
        return foot, m.geom_bodyid == 0

    # -- randomisation -----------------------------------------------------------------------------

    def _randomize_model(self, i: int) -> None:
        """Re-draw env i's model fields from the nominal model (the paper's ranges)."""
        m, n, r = self.sims[i].model, self._nominal, self.rng
        m.body_mass[:] = n.body_mass
        m.body_inertia[:] = n.body_inertia
        m.body_ipos[:] = n.body_ipos
        m.geom_friction[:] = n.geom_friction
        m.dof_armature[:] = n.dof_armature
        jc = self._jc
        m.actuator_gainprm[jc, 0] = self.actuation.kp
        m.actuator_biasprm[jc, 1] = -self.actuation.kp
        m.actuator_biasprm[jc, 2] = -self.actuation.kd
        if not self.cfg.randomize:
            return
        for name in dr.MASS_BODIES:
            bid = m.body(name).id
            s = r.uniform(*dr.MASS_SCALE)
            m.body_mass[bid] *= s
            m.body_inertia[bid] *= s
        torso = m.body("torso_link").id
        for axis, (lo, hi) in dr.TORSO_COM_OFFSET_M.items():
            m.body_ipos[torso, axis] += r.uniform(lo, hi)
        for ids in self._friction_geoms:
            m.geom_friction[ids, 0] = r.uniform(*dr.FRICTION_RANGE)
        kp = self.actuation.kp * r.uniform(*dr.PD_GAIN_SCALE, NUM_JOINTS)
        kd = self.actuation.kd * r.uniform(*dr.PD_GAIN_SCALE, NUM_JOINTS)
        m.actuator_gainprm[jc, 0] = kp
        m.actuator_biasprm[jc, 1] = -kp
        m.actuator_biasprm[jc, 2] = -kd
        m.dof_armature[:] = n.dof_armature * r.uniform(*dr.ARMATURE_SCALE, m.nv)

    # -- reset ------------------------------------------------------------------------------------

    def reset(self, envs: np.ndarray) -> None:
        """Start new episodes in `envs`: sample (clip, frame), randomise, place the robot on the reference."""
        envs = np.asarray(envs, dtype=np.int64)
        if envs.size == 0:
            return
        p = sampling.sampling_probabilities(self.lib.bins.base, self.failure_ema, self.cfg.adaptive_share)
        clip, frame = sampling.sample_frames(self.lib.bins, p, int(envs.size), generator=self.torch_gen)
        clip, frame = clip.numpy(), frame.numpy()
        frame = np.minimum(frame, self.lib.length[clip] - 2)  # at least one step to track
        self.clip[envs], self.frame[envs], self.steps[envs] = clip, frame, 0
        c = self.cfg
        dt = self.actuation.physics_dt
        for k, i in enumerate(envs):
            self._randomize_model(int(i))
            sim = self.sims[i]
            sim.reset(self.clips[clip[k]].frame(int(frame[k]), with_bodies=False))
            if c.randomize:
                d = sim.data
                d.qpos[sim._jq] += self.rng.uniform(-c.reset_joint_noise, c.reset_joint_noise, NUM_JOINTS)
                d.qvel[0:6] += self.rng.uniform(-0.5, 0.5, 6) * c.reset_velocity_scale
                d.ctrl[sim._jc] = d.qpos[sim._jq]
                mujoco.mj_forward(sim.model, d)
            self._read(int(i))
        self.previous_targets[envs] = self.qpos[envs][:, self._jq]
        self.action[envs] = self.previous_action[envs] = 0.0
        self.air_time[envs] = self.last_air_time[envs] = 0.0
        self.first_contact[envs] = False
        if c.randomize:
            self.delay[envs] = dr.sample_delay_substeps(envs.size, dr.ACTION_DELAY_S, dt).numpy().clip(0, self.actuation.decimation - 1)
            self.noise_scale[envs] = dr.sample_noise_scale(envs.size, dr.ACTION_NOISE_RAD).numpy()
            self.next_push[envs] = self.rng.uniform(*c.push_interval_s, envs.size)
        self.reset_hook(envs)

    def reset_hook(self, envs: np.ndarray) -> None:
        """Called with the envs just reset (a trainer resets its policies' per-env memory here)."""

    # -- stepping ---------------------------------------------------------------------------------

    def _read(self, i: int) -> None:
        d = self.sims[i].data
        self.qpos[i] = d.qpos
        self.qvel[i] = d.qvel
        self.xpos[i] = d.xpos[self._bodies]
        self.xquat[i] = d.xquat[self._bodies]
        self.cvel[i] = d.cvel[self._bodies]
        self.root_com[i] = d.subtree_com[self._root_body]
        self.gyro[i] = d.sensordata[self._gyro]
        self.joint_acc[i] = d.qacc[self._jv]

    def _update_contacts(self, i: int, dt: float) -> None:
        """Foot-floor contact after one physics step; flight times at the physics rate (as mjlab's sensor keeps them)."""
        d = self.sims[i].data
        touching = np.zeros(len(FEET), dtype=bool)
        if d.ncon:
            g = d.contact.geom[: d.ncon]
            for a, b in ((0, 1), (1, 0)):
                foot = self._foot_of_geom[g[:, a]]
                hit = (foot >= 0) & self._floor_geom[g[:, b]]
                touching[foot[hit]] = True
        landed = touching & ~self.foot_contact[i]
        self.last_air_time[i] = np.where(landed, self.air_time[i], self.last_air_time[i])
        self.first_contact[i] |= landed
        self.air_time[i] = np.where(touching, 0.0, self.air_time[i] + dt)
        self.foot_contact[i] = touching

    def _physics(self, chunk: np.ndarray, targets: np.ndarray, torques: np.ndarray | None) -> None:
        dec, dt = self.actuation.decimation, self.actuation.physics_dt
        contacts = self.cfg.rewards
        for i in chunk:
            sim = self.sims[i]
            d = sim.data
            if torques is not None:
                d.qfrc_applied[sim._jv] = torques[i]
            delay = int(self.delay[i])
            self.first_contact[i] = False
            if contacts:
                for k in range(dec):
                    d.ctrl[sim._jc] = self.previous_targets[i] if k < delay else targets[i]
                    mujoco.mj_step(sim.model, d)
                    self._update_contacts(i, dt)
            else:
                if delay:
                    d.ctrl[sim._jc] = self.previous_targets[i]
                    mujoco.mj_step(sim.model, d, nstep=delay)
                d.ctrl[sim._jc] = targets[i]
                mujoco.mj_step(sim.model, d, nstep=dec - delay)
            sim._stale = True
            sim._refresh()
            self._read(i)

    def step(self, actions: np.ndarray) -> StepResult:
        """Apply raw actions (B, 29) for one policy step, advance the references, terminate and reset."""
        actions = np.asarray(actions, dtype=np.float64)
        self.previous_action, self.action = self.action, actions.copy()
        targets = self.actuation.targets(actions)
        self.targets = targets
        torques = None
        if self.cfg.randomize:
            targets = targets + dr.action_noise(torch.from_numpy(self.noise_scale), NUM_JOINTS).numpy()
            torques = dr.random_joint_torques(self.num_envs, torch.from_numpy(np.array(EFFORT_LIMIT)), dr.TORQUE_INJECTION_FRACTION).numpy()
        list(self._pool.map(lambda ch: self._physics(ch, targets, torques), self._chunks))
        self.previous_targets = targets
        self.frame += 1
        self.steps += 1
        if self.cfg.randomize:
            self._push()
        g = self.lib.start[self.clip] + self.frame
        err = np.linalg.norm(self.xpos - self.lib.body_pos[g], axis=-1)
        mpjpe = err.mean(-1)
        fell = np.abs(self.xpos[:, ANCHOR_TRACKED, 2] - self.lib.body_pos[g, ANCHOR_TRACKED, 2]) > FALL_ANCHOR_HEIGHT_ERROR  # BeyondMimic's anchor height termination, OmniBench's fall
        failed = fell | ((mpjpe > TRACKING_ERROR_M) if self.cfg.terminate_on_tracking_error else False)
        ended = (self.frame >= self.lib.length[self.clip] - 1) | (self.steps >= self.max_steps)
        done = failed | ended
        reward = terms = None
        if self.cfg.rewards:
            from omniclone.train.mujoco_rewards import reward_terms

            terms = reward_terms(self)
            reward = np.sum(list(terms.values()), axis=0)
        if failed.any():
            bins = sampling.bin_of(torch.from_numpy(self.frame[failed]), torch.from_numpy(self.clip[failed]), self.lib.first_bin, self.bin_frames)
            self.failure_ema = sampling.update_failure_ema(self.failure_ema, bins.clamp(max=self.failure_ema.numel() - 1), self.cfg.failure_ema)
        else:
            self.failure_ema = sampling.update_failure_ema(self.failure_ema, torch.zeros(0, dtype=torch.long), self.cfg.failure_ema)
        self.reset(np.flatnonzero(done))
        return StepResult(done=done, fell=fell, failed=failed, mpjpe=mpjpe, time_out=ended & ~failed, reward=reward, terms=terms)

    def _push(self) -> None:
        t = self.steps * self.actuation.physics_dt * self.actuation.decimation
        due = np.flatnonzero(t >= self.next_push)
        for i in due:
            angle = self.rng.uniform(0, 2 * math.pi)
            d = self.sims[i].data
            d.qvel[0] += self.cfg.push_speed * math.cos(angle)
            d.qvel[1] += self.cfg.push_speed * math.sin(angle)
            self.next_push[i] = t[i] + self.rng.uniform(*self.cfg.push_interval_s)

    # -- what the policies see -------------------------------------------------------------------

    def robot_inputs(self) -> RobotInputs:
        """The batch as `controller.observations` reads it (what G1Sim.state would report, tracked bodies)."""
        lin, ang = body_velocities(self.cvel, self.xpos, self.root_com)
        return RobotInputs(
            joint_pos=self.qpos[:, self._jq],
            joint_vel=self.qvel[:, self._jv],
            root_quat=self.qpos[:, 3:7],
            root_ang_vel_b=self.gyro,
            root_pos=self.qpos[:, 0:3],
            root_lin_vel=self.qvel[:, 0:3],
            body_pos=self.xpos,
            body_quat=self.xquat,
            body_lin_vel=lin,
            body_ang_vel=ang,
        )

    def root_ang_vel_body(self) -> np.ndarray:
        """(B, 3) pelvis angular velocity in the pelvis frame (the free joint's)."""
        return self.qvel[:, 3:6]

    def frame_indices(self, ahead: int = 0) -> np.ndarray:
        """Global library frame of each env's reference `ahead` steps from now (clamped to the clip)."""
        return self.lib.start[self.clip] + np.minimum(self.frame + ahead, self.lib.length[self.clip] - 1)

    def reference_window(self) -> ReferenceWindow:
        lib = self.lib
        g = lib.start[self.clip][:, None] + np.minimum(self.frame[:, None] + self.offsets[None], lib.length[self.clip][:, None] - 1)
        now = g[:, 0]
        return ReferenceWindow(
            joint_pos=lib.joint_pos[g], joint_vel=lib.joint_vel[g], root_pos=lib.root_pos[g], root_quat=lib.root_quat[g],
            root_lin_vel=lib.root_lin_vel[g], body_pos=lib.body_pos[g], body_quat=lib.body_quat[g],
            body_lin_vel=lib.body_lin_vel[now], body_ang_vel=lib.body_ang_vel[now],
        )

    def close(self) -> None:
        self._pool.shutdown(wait=True)
        for s in self.sims:
            s.close()
