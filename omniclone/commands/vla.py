"""`omniclone vla-serve | vla-train | vla-policy-server`: serve a VLA policy on the G1, post-train one, or serve one over GR00T's protocol."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from omniclone.commands._args import add_scene_arguments
from omniclone.commands._view import add_view_arguments, close_view, open_view
from omniclone.vla.environment import PARENT_ENV, TOKEN_ENV
from omniclone.vla.groot_wires import AUTO, WIRE_MNP, WIRE_NPY, WIRES
from omniclone.vla.open_policy import open_policy

DEFAULT_POLICY_SERVER = "127.0.0.1:5555"


def register(subparsers) -> None:
    serve = subparsers.add_parser(
        "vla-serve",
        help="run a VLA policy in closed loop on the G1: camera + state + task -> action chunk -> FK -> tracker -> robot",
        description=(
            "Serve a policy at 50 Hz with a receding horizon: every chunk of --chunk steps runs --exec steps before the "
            "next one takes over; the next chunk is requested early enough to arrive in time (inference runs in its own "
            "thread; the control loop never waits for it), boundaries are cross-faded over the overlapping steps, stale "
            "and malformed chunks are dropped (the robot holds). Joint-space actions become body-link references by "
            "forward kinematics and drive the tracker. --policy is a LeRobot checkpoint directory (ACT, diffusion, "
            "SmolVLA, pi0/pi0.5, GR00T, ... trained on an omniclone_g1 dataset) or zmq://HOST:PORT, a GR00T policy "
            "server (Isaac-GR00T's protocol). Prints a status line (chunk age, inference latency, executed steps) and "
            "writes a JSONL log."
        ),
    )
    serve.add_argument("--policy", required=True, metavar="PATH|zmq://HOST:PORT", help="LeRobot checkpoint directory (.../pretrained_model) or a GR00T policy server")
    serve.add_argument("--chunk", type=int, default=16, metavar="N", help="steps of each chunk to use (default 16)")
    serve.add_argument("--exec", dest="exec_steps", type=int, default=8, metavar="E", help="steps each chunk runs before the next takes over (default 8)")
    serve.add_argument("--blend", type=int, metavar="K", help="cross-fade length at chunk boundaries in steps (default: chunk - exec; 0: hard switch)")
    serve.add_argument("--task", default="", help="the language instruction given to the policy")
    serve.add_argument("--robot", default="sim", metavar="BACKEND", help="sim (default: the MuJoCo G1) or unitree (a G1 over DDS, or `omniclone sim-bridge`)")
    serve.add_argument("--camera", default="render", choices=("render", "synthetic", "none"), help="sim head camera (default render)")
    serve.add_argument("--interface", default="lo", help="network interface for --robot unitree (default lo)")
    add_scene_arguments(serve)
    serve.add_argument("--controller", default="default", metavar="SPEC",
                       help="low-level controller, a policy spec: default (the shipped tracker), tracker:FILE.onnx, twist2:FILE.onnx[?drift=G&speed=S], "
                       "replay, hold, module:package.module:Class (aliases: auto, joint_replay); the robot's PD follows its actuation model")
    serve.add_argument("--tracker-checkpoint", metavar="FILE", help="tracker policy file instead of the shipped one")
    serve.add_argument("--duration", type=float, metavar="S", help="stop after this many seconds (default: until Ctrl-C)")
    serve.add_argument("--inference", default="process", choices=("process", "thread"),
                       help="where a LeRobot checkpoint runs: process (default: a child policy server on loopback, so inference never "
                            "holds this process's interpreter lock) or thread (in this process: quicker to start)")
    serve.add_argument("--device", default="cpu", help="torch device for a LeRobot checkpoint (default cpu)")
    serve.add_argument("--threads", type=int, metavar="N", help="torch CPU threads for in-process inference (default: one less than the cores, at least 1)")
    serve.add_argument("--api-token", metavar="TOKEN", help=f"GR00T server API token (or ${TOKEN_ENV})")
    serve.add_argument("--timeout", type=float, default=15.0, metavar="S", help="GR00T server reply timeout (default 15, Isaac-GR00T's)")
    serve.add_argument("--groot-wire", default=AUTO, choices=(AUTO, *WIRES),
                       help=f"GR00T wire generation: {AUTO} (default: the server's first reply tells), {WIRE_NPY} (Isaac-GR00T N1.6/N1.7: "
                            f"np.save arrays) or {WIRE_MNP} (Isaac-GR00T since 2026-05: msgpack_numpy arrays)")
    serve.add_argument("--log", metavar="FILE", help="JSONL log (default outputs/vla/serve-<time>.jsonl); a .summary.json is written beside it")
    serve.add_argument("--no-log", action="store_true", help="write no log")
    serve.add_argument("--no-realtime", action="store_true", help="normal scheduling for the control thread (default: SCHED_FIFO where permitted)")
    serve.add_argument("--quiet", action="store_true", help="no live status line")
    add_view_arguments(serve)
    serve.set_defaults(handler=_serve)

    train = subparsers.add_parser(
        "vla-train",
        help="post-train a VLA policy on an omniclone_g1 dataset with lerobot-train",
        description=(
            "Train a LeRobot policy with a recipe (recipes/vla/*.yaml): checks the dataset, builds a view of it with the "
            "recipe's feature groups and normalisation floors (the dataset itself is not touched), runs lerobot-train, "
            "and names the state and action columns in every checkpoint for vla-serve. Arguments after `--` go to "
            "lerobot-train unchanged."
        ),
    )
    train.add_argument("--recipe", required=True, metavar="YAML", help="e.g. recipes/vla/act.yaml")
    train.add_argument("--dataset", required=True, metavar="DIR", help="a LeRobot dataset recorded with --robot.type=omniclone_g1")
    train.add_argument("--output", metavar="DIR", help="where the view and training go (default outputs/vla/<recipe>-<time>)")
    train.add_argument("--steps", type=int, metavar="N", help="training steps (overrides the recipe)")
    train.add_argument("--batch-size", type=int, metavar="N", help="batch size (overrides the recipe)")
    train.add_argument("--device", metavar="DEV", help="torch device (default: LeRobot's choice, cuda when present)")
    train.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a recipe entry, e.g. policy.chunk_size=50 or train.save_freq=100 (repeatable)")
    train.add_argument("--dry-run", action="store_true", help="build the view and print the training command without running it")
    train.add_argument("--trainer", default="lerobot", choices=("lerobot", "isaac-gr00t"),
                       help="lerobot (default: lerobot-train on a view of the dataset) or isaac-gr00t (the recipe's isaac_gr00t "
                            "section: export the dataset in Isaac-GR00T's layout, run its launch_finetune.py)")
    train.add_argument("--isaac-gr00t-dir", metavar="DIR", help="a clone of Isaac-GR00T with its environment, for --trainer isaac-gr00t "
                                                                "(or $ISAAC_GR00T_DIR)")
    train.add_argument("--isaac-gr00t-python", default="python", metavar="CMD",
                       help="the interpreter of that environment (default python; e.g. .venv/bin/python)")
    train.add_argument("lerobot_args", nargs=argparse.REMAINDER, help="-- then extra lerobot-train arguments")
    train.set_defaults(handler=_train)

    server = subparsers.add_parser(
        "vla-policy-server",
        help="serve a LeRobot checkpoint over Isaac-GR00T's policy-server protocol (ZMQ REQ/REP, msgpack)",
        description=(
            "Answer GR00T policy-server requests (ping, get_action, reset, get_modality_config, kill) for a LeRobot "
            "checkpoint trained on an omniclone_g1 dataset, e.g. on a GPU machine for `omniclone vla-serve --policy "
            "zmq://HOST:PORT` on the robot. Listens on loopback unless told otherwise; beyond loopback an API token is required."
        ),
    )
    server.add_argument("--policy", required=True, metavar="PATH", help="LeRobot checkpoint directory")
    server.add_argument("--listen", default=DEFAULT_POLICY_SERVER, metavar="HOST:PORT", help=f"address to bind (default {DEFAULT_POLICY_SERVER})")
    server.add_argument("--api-token", metavar="TOKEN", help=f"require this token on every request (or ${TOKEN_ENV})")
    server.add_argument("--insecure", action="store_true", help="allow a non-loopback address without an API token")
    server.add_argument("--groot-wire", default=AUTO, choices=(AUTO, *WIRES),
                        help=f"wire generation of the replies: {AUTO} (default: each client's, read from its requests), {WIRE_NPY} or {WIRE_MNP}")
    server.add_argument("--device", default="cpu", help="torch device (default cpu)")
    server.add_argument("--threads", type=int, metavar="N", help="torch CPU threads")
    server.set_defaults(handler=_policy_server)


def _serve(args: argparse.Namespace) -> int:
    import json
    import time

    from omniclone.commands import CommandError
    from omniclone.vla.executor import ExecutorConfig
    from omniclone.vla.policy import PolicyError

    try:
        executor = ExecutorConfig(chunk=args.chunk, exec_steps=args.exec_steps, blend_steps=args.blend)
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    if args.duration is not None and args.duration <= 0:
        raise CommandError(f"--duration must be positive, got {args.duration}")
    from omniclone.runtime.backend import BACKENDS, BackendConfig, BackendError, make_backend
    from omniclone.controller.spec import make_controller
    from omniclone.unitree.config import UnitreeBackendConfig
    from omniclone.vla.serve import ServeConfig, VLAServer

    if args.robot not in BACKENDS:
        raise CommandError(f"--robot {args.robot!r}: expected one of {', '.join(sorted(BACKENDS))}")
    try:
        controller_name, controller = make_controller(args.controller, args.tracker_checkpoint, where="--", file_flag="tracker-checkpoint")
    except (ValueError, RuntimeError, OSError) as exc:  # unknown name, tracker runtime or checkpoint missing
        raise CommandError(str(exc)) from None
    token = args.api_token or os.environ.get(TOKEN_ENV)
    print(f"loading policy {args.policy} ...", file=sys.stderr, flush=True)
    try:
        policy = open_policy(args.policy, device=args.device, threads=args.threads, api_token=token, timeout_s=args.timeout,
                             inference=args.inference, wire=args.groot_wire)
    except PolicyError as exc:
        raise CommandError(str(exc)) from None
    log = None if args.no_log else Path(args.log or f"outputs/vla/serve-{time.strftime('%Y%m%d-%H%M%S')}.jsonl")
    config = ServeConfig(executor=executor, task=args.task, realtime_priority=0 if args.no_realtime else 10, log_path=log)
    robot_config = BackendConfig(backend=args.robot, camera=args.camera if policy.needs_image else "none", scene=args.scene,
                                 scene_seed=args.scene_seed, unitree=UnitreeBackendConfig(interface=args.interface))
    from omniclone.embodiment.actuation import actuation_of

    backend = make_backend(robot_config, actuation_of(controller))
    view = None
    try:
        try:
            backend.connect()
        except BackendError as exc:
            raise CommandError(str(exc)) from None
        try:
            server = VLAServer(config, policy, backend, controller, controller_name=controller_name,
                               status_stream=None if args.quiet else sys.stderr)
        except (PolicyError, ValueError) as exc:
            raise CommandError(str(exc)) from None
        server.view = view = open_view(args, "omniclone_vla", config.realtime_priority)
        print(
            f"serving {policy.description}: chunk {args.chunk}, exec {args.exec_steps}, blend {executor.blend}; "
            f"{len(policy.action_names)} action columns; robot {args.robot}, controller {controller_name}"
            + (f"; task {args.task!r}" if args.task else "") + (f"; log {log}" if log else ""),
            file=sys.stderr, flush=True,
        )
        try:
            report = server.run(duration_s=args.duration)
        except PolicyError as exc:
            raise CommandError(str(exc)) from None
    finally:
        close_view(view)
        backend.disconnect()
        policy.close()
    print(json.dumps({k: report[k] for k in ("ticks", "deadline_misses", "skipped_deadlines", "chunks_received", "chunks_executed",
                                              "chunks_stale", "chunks_invalid", "inference_errors", "executed_steps",
                                              "inference_latency_ms_p50", "held_ticks", "safe_holds")}))
    return 0


def _parse_sets(items: list[str]) -> dict[str, dict]:
    import yaml

    from omniclone.commands import CommandError

    out: dict[str, dict] = {"policy": {}, "train": {}}
    for item in items:
        key, sep, value = item.partition("=")
        section, _, name = key.partition(".")
        if not sep or section not in out or not name:
            raise CommandError(f"--set {item!r}: expected policy.KEY=VALUE or train.KEY=VALUE")
        out[section][name] = yaml.safe_load(value)
    return out


def _train_isaac_gr00t(args: argparse.Namespace, recipe, overrides: dict, output: Path) -> int:
    """Export the dataset in Isaac-GR00T's layout under OUT/dataset and run (or print) its launch_finetune.py on it."""
    import shlex
    import subprocess

    from omniclone.commands import CommandError
    from omniclone.collect.groot_export import ExportError, export_groot
    from omniclone.commands.dataset import GR00T_CONFIG_FILE
    from omniclone.vla.groot_protocol import isaac_gr00t_config_source
    from omniclone.vla.train import ISAAC_GR00T_FINETUNE, RecipeError, isaac_gr00t_command

    if not recipe.isaac_gr00t:
        raise CommandError(f"{recipe.path}: --trainer isaac-gr00t needs an isaac_gr00t section in the recipe (see recipes/vla/groot.yaml)")
    repo = args.isaac_gr00t_dir or os.environ.get("ISAAC_GR00T_DIR")
    if not args.dry_run and not (repo and (Path(repo) / ISAAC_GR00T_FINETUNE).is_file()):
        raise CommandError(f"--trainer isaac-gr00t runs {ISAAC_GR00T_FINETUNE} in a clone of Isaac-GR00T with its environment (a GPU "
                           f"machine): give --isaac-gr00t-dir (or $ISAAC_GR00T_DIR){f'; {repo} has no {ISAAC_GR00T_FINETUNE}' if repo else ''}. "
                           "--dry-run exports the dataset and prints the command")
    chunk = int(recipe.serve.get("chunk", 16))
    dataset = (output / "dataset").resolve()
    train_dir = (output / "train").resolve()
    if train_dir.exists():
        raise CommandError(f"{train_dir} exists: choose another --output")
    try:
        export_groot(args.dataset, dataset, extra_files={GR00T_CONFIG_FILE: isaac_gr00t_config_source(chunk)})
        argv = isaac_gr00t_command(recipe, dataset, dataset / GR00T_CONFIG_FILE, train_dir, python=args.isaac_gr00t_python,
                                   overrides=overrides, extra=[a for a in args.lerobot_args if a != "--"])
    except (ExportError, RecipeError) as exc:
        raise CommandError(str(exc)) from None
    print(f"exported {dataset} (Isaac-GR00T's LeRobot v2.1 layout, {chunk}-step chunks)", file=sys.stderr)
    print(f"(cd {repo or 'ISAAC_GR00T_DIR'} && {shlex.join(argv)})", file=sys.stderr, flush=True)
    if args.dry_run:
        return 0
    result = subprocess.run(argv, cwd=repo)
    if result.returncode != 0:
        raise CommandError(f"{ISAAC_GR00T_FINETUNE} failed with exit status {result.returncode}")
    print(f"trained into {train_dir}; serve a checkpoint with Isaac-GR00T's gr00t/eval/run_gr00t_server.py --model-path "
          f"{train_dir}/checkpoint-N --embodiment-tag NEW_EMBODIMENT, then: omniclone vla-serve --policy zmq://GPU_HOST:5555 "
          f"--chunk {chunk} --exec {recipe.serve.get('exec', 8)}")
    return 0


def _train(args: argparse.Namespace) -> int:
    import subprocess
    import time

    from omniclone.commands import CommandError
    from omniclone.vla.train import (
        RecipeError,
        build_training_view,
        feature_names,
        hub_weights_available,
        lerobot_train_command,
        load_recipe,
        write_feature_files,
    )

    try:
        recipe = load_recipe(args.recipe)
    except RecipeError as exc:
        raise CommandError(str(exc)) from None
    sets = _parse_sets(args.set)
    recipe.policy.update(sets["policy"])
    overrides = dict(sets["train"])
    if args.steps is not None:
        overrides["steps"] = args.steps
    if args.batch_size is not None:
        overrides["batch_size"] = args.batch_size
    if args.trainer == "isaac-gr00t":  # Isaac-GR00T fetches its base model on its own machine
        isaac = {"max_steps": args.steps, "global_batch_size": args.batch_size}
        output = Path(args.output or f"outputs/vla/{recipe.name}-isaac-gr00t-{time.strftime('%Y%m%d-%H%M%S')}")
        return _train_isaac_gr00t(args, recipe, {k: v for k, v in isaac.items() if v is not None}, output)
    if recipe.hub_weights and not args.dry_run and not hub_weights_available(recipe.hub_weights):
        raise CommandError(
            f"recipe {recipe.name} fine-tunes the pretrained weights {recipe.hub_weights} from the Hugging Face Hub; they are not "
            "in the local cache and cannot be downloaded here. On a machine with Hub access run the same command (or fetch them "
            f"first with `huggingface-cli download {recipe.hub_weights}`); --dry-run shows the lerobot-train command"
        )
    dataset = Path(args.dataset).expanduser()
    output = Path(args.output or f"outputs/vla/{recipe.name}-{time.strftime('%Y%m%d-%H%M%S')}")
    train_dir = output / "train"
    if train_dir.exists():
        raise CommandError(f"{train_dir} exists: lerobot-train starts fresh runs only; choose another --output")
    try:
        view = build_training_view(dataset, output / "dataset", recipe)
    except (RecipeError, OSError, KeyError, ValueError) as exc:
        raise CommandError(str(exc)) from None
    extra = [a for a in args.lerobot_args if a != "--"]
    argv = lerobot_train_command(recipe, view.resolve(), train_dir.resolve(), repo_id=f"omniclone/{dataset.resolve().name}",
                                 device=args.device, overrides=overrides, extra=extra)
    names = feature_names(view)
    print(f"dataset view {view}: state {len(names['observation.state'])} values, action {len(names['action'])} values", file=sys.stderr)
    print(" ".join(argv), file=sys.stderr, flush=True)
    if args.dry_run:
        return 0
    result = subprocess.run(argv)
    if result.returncode != 0:
        raise CommandError(f"lerobot-train failed with exit status {result.returncode}")
    written = write_feature_files(train_dir, names)
    last = train_dir / "checkpoints" / "last" / "pretrained_model"
    serve = recipe.serve
    print(f"trained: {len(written)} checkpoint(s) named; serve with: omniclone vla-serve --policy {last} "
          f"--chunk {serve.get('chunk', 16)} --exec {serve.get('exec', 8)}")
    return 0


def _policy_server(args: argparse.Namespace) -> int:
    from omniclone.commands import CommandError
    from omniclone.teleop.address import format_endpoint, is_loopback, parse_endpoint
    from omniclone.vla.groot_server import ChunkPolicyService, GR00TPolicyServer
    from omniclone.vla.policy import PolicyError

    try:
        host, port = parse_endpoint(args.listen, what="--listen")
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    token = args.api_token or os.environ.get(TOKEN_ENV)
    if token is None and not is_loopback(host) and not args.insecure:
        raise CommandError(f"--listen {format_endpoint((host, port))} is not loopback: give --api-token (or ${TOKEN_ENV}) or pass --insecure")
    try:
        policy = open_policy(args.policy, device=args.device, threads=args.threads)
        service = ChunkPolicyService(policy)
    except (PolicyError, ValueError) as exc:
        raise CommandError(str(exc)) from None
    try:
        server = GR00TPolicyServer(service, host, port, api_token=token, wire=args.groot_wire)
    except Exception as exc:  # zmq.ZMQError: address in use, bad interface
        raise CommandError(f"cannot listen on {format_endpoint((host, port))}: {exc}") from None
    _stop_with_parent(server)
    wire = "wire auto" if args.groot_wire == AUTO else f"wire {args.groot_wire}"
    print(f"serving {policy.description} on {server.url} ({'token required' if token else 'no token'}; {wire}); Ctrl-C or the kill endpoint stops it",
          flush=True)
    try:
        server.serve()
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    print(f"{server.requests} requests, {server.errors} errors, {server.rejected} rejected")
    return 0


def _stop_with_parent(server) -> None:
    """A policy server started by vla-serve (`$OMNICLONE_POLICY_PARENT`) stops once its parent is gone, however it ended."""
    import threading
    import time

    parent = os.environ.get(PARENT_ENV)
    if not parent:
        return

    def watch() -> None:
        while os.getppid() == int(parent):
            time.sleep(0.5)
        print("the vla-serve process that started this policy server is gone: stopping", file=sys.stderr, flush=True)
        server.running = False  # serve() sees it within its 100 ms poll

    threading.Thread(target=watch, name="policy-server-parent-watch", daemon=True).start()
