"""Jumps: stand, crouch, push off, a ballistic flight to a given pelvis apex (legs tucking), land, recover.

The pelvis is a free projectile between take-off and touch-down (z'' = -g, constant horizontal
velocity, constant turn rate), so the apex fixes the take-off speed and the flight time. The feet
stay planted until take-off and land on prints displaced by the jump's distance and turn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omniclone import rotations as rot
from omniclone.bench.motiongen.curves import Profile, min_jerk
from omniclone.bench.motiongen.gait import GRAVITY
from omniclone.bench.motiongen.stance import planted_feet
from omniclone.bench.motiongen.targets import MotionTargets, heading_quat
from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, JOINT_INDEX


@dataclass(frozen=True)
class JumpParams:
    apex: float  # highest pelvis height (m): the stratum's statistic
    stand_height: float = 0.74
    crouch_height: float = 0.56  # pelvis at the bottom of the counter-movement
    takeoff_height: float = 0.77  # pelvis when the feet leave the floor (legs nearly straight)
    touchdown_height: float = 0.70  # pelvis when the feet touch down again (knees bent to absorb)
    landing_height: float = 0.55  # pelvis at the bottom of the landing
    distance: float = 0.0  # m travelled forward in the air
    turn: float = 0.0  # rad turned in the air
    width: float = 0.24
    lead_in: float = 0.3  # s standing
    crouch_time: float = 0.4
    absorb_factor: float = 3.5  # landing descent time = factor x depth / impact speed
    push_factor: float = 3.0  # push-off time = factor x travel / take-off speed
    recover_time: float = 0.6
    tuck: float = 0.25  # m the feet draw up towards the pelvis at the apex
    arm_back: float = 0.9  # rad the arms swing back in the crouch
    arm_up: float = 1.6  # rad forward-up in the flight
    torso_pitch: float = 0.3  # rad forward lean in the crouches
    yaw: float = 0.0


def _turned(centre_land: np.ndarray, prints_takeoff: np.ndarray, centre_takeoff: np.ndarray, turn: float) -> np.ndarray:
    """Take-off prints carried to the landing: offsets from the pelvis rotated by the turn."""
    c, s = np.cos(turn), np.sin(turn)
    rel = prints_takeoff - centre_takeoff
    return centre_land + rel @ np.array([[c, s], [-s, c]])


def jump_takeoff_speed(p: JumpParams) -> float:
    return float(np.sqrt(2.0 * GRAVITY * max(p.apex - p.takeoff_height, 0.01)))


def jump_targets(p: JumpParams, duration: float, fps: float, name: str = "") -> MotionTargets:
    T = int(round(duration * fps)) + 1
    t = np.arange(T) / fps
    v_to = jump_takeoff_speed(p)
    drop = p.takeoff_height - p.touchdown_height
    flight = (v_to + np.sqrt(v_to**2 + 2.0 * GRAVITY * drop)) / GRAVITY
    v_td = np.sqrt(v_to**2 + 2.0 * GRAVITY * drop)  # impact speed
    push = p.push_factor * (p.takeoff_height - p.crouch_height) / v_to
    absorb = p.absorb_factor * (p.touchdown_height - p.landing_height) / v_td
    z = Profile(0.0, p.stand_height).hold(p.lead_in).to(p.crouch_height, p.crouch_time).to(p.takeoff_height, push, v_to)
    t_takeoff = z.t
    z.ballistic(flight, -GRAVITY)
    t_land = z.t
    z.to(p.landing_height, absorb).to(p.stand_height, p.recover_time).hold(max(duration - z.t + 0.1, 0.1))
    root_z = z(t)

    # horizontal: eased in during the push, constant in the air (ballistic), eased out in the landing
    v_x = p.distance / (0.5 * push + flight + 0.5 * absorb)
    x = Profile(0.0, 0.0).hold(p.lead_in + p.crouch_time).to(0.5 * push * v_x, push, v_x).ballistic(flight, 0.0)
    x.to(p.distance, absorb).hold(max(duration - x.t + 0.1, 0.1))
    s_air = np.clip((t - t_takeoff) / flight, 0.0, 1.0)
    heading = p.yaw + p.turn * min_jerk(s_air)
    fwd0 = np.array([np.cos(p.yaw), np.sin(p.yaw)])
    root_xy = np.outer(x(t), fwd0)
    x_takeoff = 0.5 * push * v_x

    # feet: planted before take-off and after touch-down; in the air they ride with the pelvis, tucking
    take_pos, take_quat = planted_feet(1, np.zeros(2), p.yaw, p.width)
    x_landing = x_takeoff + v_x * flight
    land_pos, land_quat = planted_feet(1, x_landing * fwd0, p.yaw + p.turn, p.width)
    land_pos[0, :, :2] = _turned(x_landing * fwd0, take_pos[0, :, :2], x_takeoff * fwd0, p.turn)
    foot_pos = np.zeros((T, 2, 3))
    foot_quat = np.zeros((T, 2, 4))
    for i, ti in enumerate(t):
        if ti <= t_takeoff:
            foot_pos[i], foot_quat[i] = take_pos[0], take_quat[0]
        elif ti >= t_land:
            foot_pos[i], foot_quat[i] = land_pos[0], land_quat[0]
        else:
            s = (ti - t_takeoff) / flight
            # feet in the pelvis heading frame at take-off, turned with the body, lifted by the tuck
            q0 = rot.yaw_to_quat(np.array(p.yaw))
            q = rot.yaw_to_quat(np.array(heading[i]))
            for side in (0, 1):
                rel0 = rot.quat_apply(rot.quat_conj(q0), take_pos[0, side] - np.array([*(x_takeoff * fwd0), p.takeoff_height]))
                pos = np.array([*root_xy[i], root_z[i]]) + rot.quat_apply(q, rel0)
                pos[2] += p.tuck * np.sin(np.pi * s) ** 2 + drop * min_jerk(np.array(s))
                foot_pos[i, side] = pos
                foot_quat[i, side] = rot.quat_mul(q, rot.quat_mul(rot.quat_conj(q0), take_quat[0, side]))
    root_pos = np.column_stack([root_xy, root_z])
    crouch = np.clip((p.stand_height - root_z) / (p.stand_height - min(p.crouch_height, p.landing_height)), 0.0, 1.0)
    root_quat = heading_quat(heading, 0.3 * crouch)
    torso_quat = heading_quat(heading, p.torso_pitch * crouch)
    # arms: back in the counter-movement, forward-up through the flight, down again on recovery
    sp = JOINT_INDEX["left_shoulder_pitch_joint"], JOINT_INDEX["right_shoulder_pitch_joint"]
    arm = Profile(0.0, 0.0).hold(p.lead_in).to(p.arm_back, p.crouch_time).to(-p.arm_up, push + 0.3 * flight)
    arm.hold(0.4 * flight).to(-0.3, 0.3 * flight + absorb).to(0.0, p.recover_time)
    posture = np.tile(DEFAULT_JOINT_POS, (T, 1))
    for j in sp:
        posture[:, j] = DEFAULT_JOINT_POS[j] + arm(t)
    on_ground = (t <= t_takeoff - push) | (t >= t_land + absorb)
    meta = {"takeoff_s": t_takeoff, "landing_s": t_land, "takeoff_speed": v_to, "flight_s": flight}
    return MotionTargets(fps, root_pos, root_quat, foot_pos, foot_quat, torso_quat=torso_quat, posture=posture, balance=on_ground, name=name, meta=meta)
