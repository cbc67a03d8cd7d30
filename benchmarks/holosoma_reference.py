"""holosoma's dance in plain MuJoCo, built independently of OmniClone's simulation and adapter.

The check `../shared/data/README.md` describes, done literally: mjlab's raw G1 MJCF, the policy's
own kp/kd from the ONNX metadata, armature as mjlab's actuator configs set it, explicit PD at 200 Hz
(dt 0.005, decimation 4), a start at root z 0.76 in mjlab's knees-bent pose, the 154-value
observation of the README written out here from MuJoCo's arrays (not from `RobotState`). Beside it,
the same dance through OmniClone's pipeline (`G1Sim` + `HolosomaController`), over the same jittered
starts, so the two completion rates can be compared — and knobs that turn the plain harness into
our pipeline one term at a time (collisions, integrator, solver, actuator model, sensor staleness,
reference timing, a standing phase before the dance).

    python benchmarks/holosoma_reference.py                       # the README check + our pipeline, 11 starts
    python benchmarks/holosoma_reference.py --variants readme euler_mjlab_solver --starts 5
    python benchmarks/holosoma_reference.py --list                # the variants

Start 0 is the clean start; start s > 0 adds U(-jitter, +jitter) rad (seeded by s) to every joint,
as the adapter test does. A fall is the torso below 0.45 m.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from dataclasses import asdict, dataclass, field, replace  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import shared_data, write_section  # noqa: E402

POLICY = "baselines/fastsac_g1_29dof_dancing.onnx"
DT = 0.005
DECIMATION = 4
START_Z = 0.76
FALL_TORSO_Z = 0.45
DANCE_STEPS = 6773  # frames 0..6773 of the embedded motion: 6773 control steps
DEFAULT_JITTER = 0.005
TORSO = "torso_link"


# --- the variants --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Variant:
    """One way to run the dance. The defaults are the README's check taken literally in plain MuJoCo."""

    name: str
    pipeline: str = "plain"  # plain | omniclone (G1Sim + HolosomaController)
    collisions: str = "raw"  # a COLLISIONS preset: raw (the MJCF's own classes: condim 3, friction 1), mjlab (FULL_COLLISION), ...
    integrator: str = "euler"  # MuJoCo's default | implicitfast (mjlab's)
    solver: str = "default"  # MuJoCo's defaults (100/50 iterations) | mjlab (10/20, tolerance 1e-8, ccd 50)
    actuator: str = "explicit"  # explicit PD into qfrc_applied | position (MuJoCo <position> actuators, as G1Sim)
    clip_torque: bool = True  # clip to mjlab's effort limits (holosoma's training clips too)
    stale: bool = False  # read gyro and torso from the arrays mj_step left (one physics step old)
    ref_lag: int = 0  # observe the reference of time_step k - ref_lag (holosoma_inference feeds the previous call's)
    settle_s: float = 0.0  # run the policy at time_step 0 this long before the dance (holosoma's sim2sim procedure)
    head: bool = False  # omniclone pipeline: G1Sim's 2-DoF head on top of the torso
    scene: str = "mjlab"  # omniclone pipeline: G1Sim's default (mjlab's) scene | holosoma (holosoma_model())
    foot_friction: float | None = None  # overrides the preset's foot friction
    floor_friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    notes: str = ""
    extra: dict = field(default_factory=dict)


VARIANTS: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant("readme", notes="README taken literally: raw MJCF, Euler, MuJoCo's solver defaults, explicit clipped PD"),
        Variant("readme_unclipped", clip_torque=False, notes="PD torques not clipped"),
        Variant("readme_stale", stale=True, notes="gyro/torso read straight after mj_step (5 ms old)"),
        Variant("readme_lag1", ref_lag=1, notes="reference of the previous time step (holosoma_inference)"),
        Variant("readme_settle2s", settle_s=2.0, notes="2 s standing at time_step 0 before the dance"),
        Variant("mjlab_collisions", collisions="mjlab", notes="mjlab's FULL_COLLISION on the raw MJCF"),
        Variant("implicitfast", integrator="implicitfast", notes="implicitfast with explicit PD: nothing to treat implicitly, bit-identical to readme"),
        Variant("mjlab_solver", solver="mjlab", notes="mjlab's 10/20 iterations: Newton converges first, bit-identical to readme"),
        Variant("position_actuators", actuator="position", notes="<position> actuators under Euler: explicit PD, bit-identical to readme"),
        Variant(
            "mjlab_scene",
            collisions="mjlab",
            integrator="implicitfast",
            solver="mjlab",
            actuator="position",
            notes="every mjlab setting in plain MuJoCo: should equal our pipeline",
        ),
        Variant("mjlab_scene_raw_collisions", integrator="implicitfast", solver="mjlab", actuator="position", notes="mjlab_scene with the raw MJCF's contacts (friction 1.0, condim 3): implicit PD only"),
        Variant("mjlab_scene_euler", collisions="mjlab", solver="mjlab", actuator="position", notes="mjlab_scene with Euler: explicit PD, foot friction 0.6"),
        Variant("mjlab_scene_default_solver", collisions="mjlab", integrator="implicitfast", actuator="position", notes="mjlab_scene with MuJoCo's solver defaults: bit-identical to mjlab_scene"),
        Variant("mjlab_scene_explicit_pd", collisions="mjlab", integrator="implicitfast", solver="mjlab", notes="mjlab_scene with explicit PD in qfrc_applied: bit-identical to mjlab_scene_euler"),
        Variant("mjlab_scene_foot_friction_1", collisions="mjlab_foot_friction_1", integrator="implicitfast", solver="mjlab", actuator="position", notes="mjlab_scene with foot friction 1.0"),
        Variant("mjlab_scene_feet_only", collisions="feet_only", integrator="implicitfast", solver="mjlab", actuator="position", notes="mjlab_scene, only the feet collide"),
        Variant("raw_foot_friction_06", collisions="raw_foot_friction_06", notes="README with mjlab's foot friction 0.6 (priority 1)"),
        Variant("raw_body_condim_1", collisions="raw_body_condim_1", notes="README with mjlab's condim 1 off the feet"),
        Variant("mjlab_scene_euler_friction_1", collisions="mjlab", foot_friction=1.0, solver="mjlab", actuator="position", notes="mjlab_scene with Euler (explicit PD) and foot friction 1.0"),
        Variant("mjlab_scene_euler_friction_08", collisions="mjlab", foot_friction=0.8, solver="mjlab", actuator="position", notes="mjlab_scene with Euler and foot friction 0.8 (holosoma's sim2sim MJCF)"),
        Variant("mjlab_scene_friction_08", collisions="mjlab", foot_friction=0.8, integrator="implicitfast", solver="mjlab", actuator="position", notes="mjlab_scene with foot friction 0.8"),
        Variant("omniclone_mjlab_scene", pipeline="omniclone", notes="G1Sim(with_head=False), mjlab's scene, + HolosomaController"),
        Variant("omniclone_mjlab_scene_head", pipeline="omniclone", head=True, notes="as omniclone_mjlab_scene with G1Sim's default 2-DoF head"),
        Variant("omniclone", pipeline="omniclone", scene="holosoma", notes="G1Sim(model=holosoma_model()) + HolosomaController: the adapter's pipeline"),
    )
}


# --- the policy, read straight from the graph ----------------------------------------------------


class Policy:
    """The ONNX graph: kp/kd and joint names from its metadata, the reference from its own outputs."""

    def __init__(self, path: Path) -> None:
        import onnxruntime as ort

        options = ort.SessionOptions()
        options.intra_op_num_threads = 1
        options.inter_op_num_threads = 1
        self.session = ort.InferenceSession(str(path), sess_options=options, providers=["CPUExecutionProvider"])
        meta = {k: json.loads(v) for k, v in self.session.get_modelmeta().custom_metadata_map.items()}
        self.joint_names: list[str] = meta["dof_names"]
        self.kp = np.asarray(meta["kp"], dtype=np.float64)
        self.kd = np.asarray(meta["kd"], dtype=np.float64)
        self.outputs = [o.name for o in self.session.get_outputs()]
        self._ref_cache: dict[int, dict[str, np.ndarray]] = {}

    def run(self, obs: np.ndarray, step: int) -> dict[str, np.ndarray]:
        feeds = {"obs": obs.astype(np.float32)[None], "time_step": np.array([[float(step)]], dtype=np.float32)}
        return {name: value[0].astype(np.float64) for name, value in zip(self.outputs, self.session.run(None, feeds))}

    def reference(self, step: int) -> dict[str, np.ndarray]:
        step = max(step, 0)
        if step not in self._ref_cache:
            self._ref_cache[step] = self.run(np.zeros(154), step)
        return self._ref_cache[step]


# --- quaternions (w x y z), written out here so the harness shares no math with the package -------


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def qconj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def yaw_of(q: np.ndarray) -> float:
    w, x, y, z = q
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def remove_yaw(q: np.ndarray, yaw: float) -> np.ndarray:
    return qmul(np.array([np.cos(-yaw / 2), 0.0, 0.0, np.sin(-yaw / 2)]), q)


def qmat(q: np.ndarray) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, q / np.linalg.norm(q))
    return m.reshape(3, 3)


# --- the plain-MuJoCo scene ----------------------------------------------------------------------


def mjlab_facts(joint_names: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Armature, effort limit and knees-bent default pose per joint, from mjlab's own G1 config."""
    from mjlab.asset_zoo.robots.unitree_g1 import g1_constants as g1

    armature = np.full(len(joint_names), np.nan)
    effort = np.full(len(joint_names), np.nan)
    for cfg in g1.G1_ARTICULATION.actuators:
        for i, name in enumerate(joint_names):
            if any(re.fullmatch(expr, name) for expr in cfg.target_names_expr):
                armature[i], effort[i] = cfg.armature, cfg.effort_limit
    default = np.zeros(len(joint_names))
    for i, name in enumerate(joint_names):
        for expr, value in g1.KNEES_BENT_KEYFRAME.joint_pos.items():
            if re.fullmatch(expr, name):
                default[i] = value
    assert not np.isnan(armature).any() and not np.isnan(effort).any(), "a joint without an mjlab actuator config"
    assert g1.KNEES_BENT_KEYFRAME.pos[2] == START_Z
    return armature, effort, default


# Collision presets: (body condim, foot priority, foot friction, feet only); None keeps the MJCF's own value.
COLLISIONS = {
    "raw": (None, None, None, False),
    "mjlab": (1, 1, 0.6, False),  # mjlab's FULL_COLLISION
    "mjlab_foot_friction_1": (1, 1, 1.0, False),
    "raw_foot_friction_06": (None, 1, 0.6, False),
    "raw_body_condim_1": (1, None, None, False),
    "feet_only": (None, 1, 0.6, True),  # mjlab's FEET_ONLY_COLLISION
}


def _apply_collisions(spec: mujoco.MjSpec, preset: str, foot_friction_override: float | None) -> None:
    body_condim, foot_priority, foot_friction, feet_only = COLLISIONS[preset]
    if foot_friction_override is not None:
        foot_priority, foot_friction = 1, foot_friction_override
    for geom in spec.geoms:
        name = geom.name or ""
        if not re.fullmatch(r".*_collision", name):
            continue
        foot = re.fullmatch(r"^(left|right)_foot[1-7]_collision$", name) is not None
        if foot:
            geom.condim = 3
            if foot_priority is not None:
                geom.priority = foot_priority
            if foot_friction is not None:
                geom.friction[0] = foot_friction
        else:
            if body_condim is not None:
                geom.condim = body_condim
            if feet_only:
                geom.contype, geom.conaffinity = 0, 0


def plain_model(variant: Variant, joint_names: list[str], kp: np.ndarray, kd: np.ndarray) -> mujoco.MjModel:
    from mjlab.asset_zoo.robots.unitree_g1 import g1_constants as g1

    spec = mujoco.MjSpec.from_file(str(g1.G1_XML))
    spec.option.timestep = DT
    if variant.integrator == "implicitfast":
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if variant.solver == "mjlab":
        spec.option.iterations, spec.option.ls_iterations = 10, 20
        spec.option.tolerance, spec.option.ls_tolerance, spec.option.ccd_iterations = 1e-8, 0.01, 50
    _apply_collisions(spec, variant.collisions, variant.foot_friction)
    floor = spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.01])
    floor.friction = np.array(variant.floor_friction)
    armature, effort, _ = mjlab_facts(joint_names)
    for i, name in enumerate(joint_names):
        spec.joint(name).armature = float(armature[i])
        if variant.actuator == "position":
            act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.gaintype, act.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_AFFINE
            act.gainprm[0], act.biasprm[1], act.biasprm[2] = kp[i], -kp[i], -kd[i]
            act.forcelimited = variant.clip_torque
            act.forcerange = np.array([-effort[i], effort[i]])
    return spec.compile()


class PlainRun:
    """The dance in plain MuJoCo: state straight from qpos/qvel/xquat, PD computed here (or by actuators)."""

    def __init__(self, variant: Variant, policy: Policy) -> None:
        self.v = variant
        self.policy = policy
        names = policy.joint_names
        self.model = plain_model(variant, names, policy.kp, policy.kd)
        self.data = mujoco.MjData(self.model)
        self.armature, self.effort, self.default = mjlab_facts(names)
        m = self.model
        self.qadr = np.array([m.joint(n).qposadr[0] for n in names])
        self.vadr = np.array([m.joint(n).dofadr[0] for n in names])
        self.torso = m.body(TORSO).id
        self.gyro = slice(int(m.sensor("imu_ang_vel").adr[0]), int(m.sensor("imu_ang_vel").adr[0]) + 3)

    def reset(self, jitter: np.ndarray) -> None:
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[:3] = [0.0, 0.0, START_Z]
        d.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
        d.qpos[self.qadr] = self.default + jitter
        mujoco.mj_forward(self.model, d)
        self.last_action = np.zeros(29)
        self.target = d.qpos[self.qadr].copy()

    def torso_quat(self) -> np.ndarray:
        return self.data.xquat[self.torso].copy()

    def observe_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """gyro (pelvis body frame), torso quaternion, q, qdot."""
        d = self.data
        if not self.v.stale:
            mujoco.mj_kinematics(self.model, d)
            mujoco.mj_comPos(self.model, d)
            mujoco.mj_sensorPos(self.model, d)
            mujoco.mj_comVel(self.model, d)
            mujoco.mj_sensorVel(self.model, d)
        return d.sensordata[self.gyro].copy(), self.torso_quat(), d.qpos[self.qadr].copy(), d.qvel[self.vadr].copy()

    def step(self, target: np.ndarray) -> None:
        m, d = self.model, self.data
        if self.v.actuator == "position":
            d.ctrl[:] = target
            mujoco.mj_step(m, d, nstep=DECIMATION)
            return
        for _ in range(DECIMATION):
            tau = self.policy.kp * (target - d.qpos[self.qadr]) - self.policy.kd * d.qvel[self.vadr]
            if self.v.clip_torque:
                tau = np.clip(tau, -self.effort, self.effort)
            d.qfrc_applied[self.vadr] = tau
            mujoco.mj_step(m, d)

    def torso_z(self) -> float:
        if not self.v.stale:  # a stale run reads what mj_step left, here too (so its observation stays stale)
            mujoco.mj_kinematics(self.model, self.data)
        return float(self.data.xpos[self.torso, 2])


def observation(last_action, gyro, q, qd, default, ref, ref_quat, torso_quat, yaw_robot0, yaw_ref0) -> np.ndarray:
    """The README's 154 values, in its order."""
    q_robot = remove_yaw(torso_quat, yaw_robot0)
    q_ref = remove_yaw(ref_quat, yaw_ref0)
    R = qmat(qmul(qconj(q_robot), q_ref))
    ori = np.array([R[0, 0], R[0, 1], R[1, 0], R[1, 1], R[2, 0], R[2, 1]])
    return np.concatenate([last_action, gyro, q - default, qd, ref["joint_pos"], ref["joint_vel"], ori])


def ref_quat_wxyz(ref: dict[str, np.ndarray]) -> np.ndarray:
    x, y, z, w = ref["ref_quat_xyzw"]
    return np.array([w, x, y, z])


def dance_plain(variant: Variant, policy: Policy, jitter: np.ndarray, steps: int) -> tuple[float | None, float]:
    run = PlainRun(variant, policy)
    run.reset(jitter)
    _, torso0, _, _ = run.observe_arrays()
    yaw_robot0 = yaw_of(torso0)
    yaw_ref0 = yaw_of(ref_quat_wxyz(policy.reference(0)))
    settle = int(round(variant.settle_s / (DT * DECIMATION)))
    errors = []
    for k in range(-settle, steps):
        t = max(k, 0)
        ref = policy.reference(t - variant.ref_lag)
        gyro, torso, q, qd = run.observe_arrays()
        obs = observation(run.last_action, gyro, q, qd, run.default, ref, ref_quat_wxyz(ref), torso, yaw_robot0, yaw_ref0)
        action = policy.run(obs, t)["actions"]
        run.last_action = action
        run.step(run.default + action)
        if k >= 0 and t + 1 < DANCE_STEPS - 100:
            errors.append(float(np.abs(run.data.qpos[run.qadr] - policy.reference(t + 1)["joint_pos"]).mean()))
        if run.torso_z() < FALL_TORSO_Z:
            return (k + 1) * DT * DECIMATION, float(np.mean(errors)) if errors else float("nan")
    return None, float(np.mean(errors))


def dance_omniclone(variant: Variant, policy_path: Path, jitter: np.ndarray, steps: int) -> tuple[float | None, float]:
    from omniclone.bench.adapters.holosoma import HolosomaController, holosoma_model
    from omniclone.embodiment import ANCHOR_INDEX
    from omniclone.sim import G1Sim, G1SimConfig

    controller = HolosomaController(policy_path)
    model = holosoma_model(with_head=variant.head) if variant.scene == "holosoma" else None
    sim = G1Sim(G1SimConfig(with_head=variant.head), model=model)
    sim.reset()
    sim.data.qpos[sim._joint_qpos] += jitter
    mujoco.mj_forward(sim.model, sim.data)
    state = sim.state()
    controller.reset(state)
    errors = []
    for k in range(steps):
        sim.step(controller.act(state).joint_targets)
        state = sim.state()
        if k + 1 < DANCE_STEPS - 100:
            errors.append(float(np.abs(state.joint_pos - controller.reference(k + 1).joint_pos).mean()))
        if state.body_pos[ANCHOR_INDEX, 2] < FALL_TORSO_Z:
            return (k + 1) * DT * DECIMATION, float(np.mean(errors))
    return None, float(np.mean(errors))


def start_jitter(start: int, amplitude: float) -> np.ndarray:
    if start == 0:
        return np.zeros(29)
    return np.random.default_rng(start).uniform(-amplitude, amplitude, 29)


def one_episode(args: tuple[Variant, str, int, float, int]) -> dict:
    variant, policy_path, start, amplitude, steps = args
    jitter = start_jitter(start, amplitude)
    t0 = time.perf_counter()
    if variant.pipeline == "omniclone":
        fall, err = dance_omniclone(variant, Path(policy_path), jitter, steps)
    else:
        fall, err = dance_plain(variant, Policy(Path(policy_path)), jitter, steps)
    return {"variant": variant.name, "start": start, "fall_s": fall, "joint_err": err, "wall_s": time.perf_counter() - t0}


# --- main ----------------------------------------------------------------------------------------


def summarise(results: list[dict]) -> str:
    """One row per (variant, horizon, jitter): how many starts got through, the clean start, the falls."""
    groups: dict[tuple, list[dict]] = {}
    for r in results:
        groups.setdefault((r["variant"], r["seconds"], r["jitter"]), []).append(r)
    lines = [
        "| variant | horizon (s) | jitter (rad) | no fall | clean start | falls (s) | joint error (rad) | what |",
        "|---|---:|---:|---:|---|---|---:|---|",
    ]
    order = list(VARIANTS)
    for (name, seconds, jitter), rows in sorted(groups.items(), key=lambda kv: (kv[0][1], kv[0][2], order.index(kv[0][0]) if kv[0][0] in order else 99)):
        rows = sorted(rows, key=lambda r: r["start"])
        done = sum(r["fall_s"] is None for r in rows)
        clean = next((r for r in rows if r["start"] == 0), None)
        clean_s = "-" if clean is None else ("no fall" if clean["fall_s"] is None else f"falls {clean['fall_s']:.2f} s")
        fall_times = sorted(r["fall_s"] for r in rows if r["fall_s"] is not None)
        falls = ", ".join(f"{t:.1f}" for t in fall_times) if len(fall_times) <= 8 else f"{len(fall_times)} between {fall_times[0]:.1f} and {fall_times[-1]:.1f}"
        err = np.mean([r["joint_err"] for r in rows if r["fall_s"] is None] or [np.nan])
        notes = VARIANTS[name].notes if name in VARIANTS else ""
        lines.append(f"| {name} | {seconds:.0f} | {jitter:g} | {done}/{len(rows)} ({100 * done / len(rows):.0f} %) | {clean_s} | {falls or 'none'} | {err:.4f} | {notes} |")
    return "\n".join(lines)


def read_results(paths: list[Path]) -> list[dict]:
    """Results from JSON-lines files; a later line for the same (variant, start, horizon, jitter) wins."""
    out: dict[tuple, dict] = {}
    for path in paths:
        for line in path.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                out[(r["variant"], r["start"], r["seconds"], r["jitter"])] = r
    return list(out.values())


DOC_INTRO = """holosoma's FastSAC dance tracker (`../shared/data/baselines/fastsac_g1_29dof_dancing.onnx`), trained
in Isaac Sim, run in plain MuJoCo as the shared-data README describes (`readme`: mjlab's raw G1 MJCF,
the graph's kp/kd, mjlab's armature, explicit PD at 200 Hz, MuJoCo's default integrator, solver and
contacts) and through OmniClone's pipeline (`omniclone*`: `G1Sim` + `HolosomaController`). Start 0 is
clean; start s adds U(+-jitter) rad, seeded by s, to every joint. "No fall" counts starts whose torso
stayed above 0.45 m up to the horizon (135 s = the whole dance; 31 s = through the aerial spin near
29.3 s, the dance's marginal moment). Outcomes there are chaotic — a 1e-7 rad difference flips a
start — so only rates over many starts compare. `mjlab_scene*` are the plain harness with mjlab's
settings switched on: foot friction 0.6 and condim 1 off the feet (FULL_COLLISION), implicitfast
with `<position>` actuators (implicit kd), 10/20 solver iterations; `mjlab_scene` is G1Sim's model
exactly."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--variants", nargs="+", default=["readme", "mjlab_scene", "omniclone_mjlab_scene", "omniclone"], help="variant names (see --list)")
    parser.add_argument("--starts", type=int, default=11, help="start 0 (clean) and starts 1..N-1 (jittered)")
    parser.add_argument("--first-start", type=int, default=0)
    parser.add_argument("--jitter", type=float, default=DEFAULT_JITTER, help="joint jitter half-width (rad)")
    parser.add_argument("--seconds", type=float, default=DANCE_STEPS * DT * DECIMATION, help="dance length to run")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, help="append raw results to this JSON-lines file")
    parser.add_argument("--summarise", type=Path, nargs="+", metavar="JSONL", help="only tabulate saved results (no runs)")
    parser.add_argument("--write-doc", action=argparse.BooleanOptionalAction, default=True, help="write the table into docs/benchmarks.md (default: yes)")
    parser.add_argument("--list", action="store_true")
    args = parser.parse_args()
    if args.list:
        for v in VARIANTS.values():
            print(f"{v.name:20s} {v.notes}")
        return
    if args.summarise:
        results = read_results(args.summarise)
    else:
        results = run_all(args)
    table = summarise(results)
    print(table)
    if args.write_doc:
        write_section("holosoma_reference", "holosoma dance: plain-MuJoCo reference vs OmniClone's pipeline", f"{DOC_INTRO}\n\n{table}")


def run_all(args: argparse.Namespace) -> list[dict]:
    data = shared_data()
    if data is None or not (data / POLICY).is_file():
        raise SystemExit(f"needs {POLICY} under ../shared/data (set OMNICLONE_SHARED_DATA)")
    unknown = [n for n in args.variants if n not in VARIANTS]
    if unknown:
        raise SystemExit(f"unknown variants {unknown}; see --list")
    steps = min(DANCE_STEPS, int(round(args.seconds / (DT * DECIMATION))))
    seconds = steps * DT * DECIMATION
    jobs = [(VARIANTS[n], str(data / POLICY), s, args.jitter, steps) for n in args.variants for s in range(args.first_start, args.first_start + args.starts)]
    results = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for r in pool.map(one_episode, jobs):
            r.update(seconds=seconds, jitter=args.jitter)
            fall = "no fall" if r["fall_s"] is None else f"falls at {r['fall_s']:.2f} s"
            print(f"{r['variant']:28s} start {r['start']:3d}: {fall:18s} joint error {r['joint_err']:.4f} rad ({r['wall_s']:.0f} s)", flush=True)
            results.append(r)
            if args.json:
                with args.json.open("a") as f:
                    f.write(json.dumps(r) + "\n")
    return results


if __name__ == "__main__":
    main()
