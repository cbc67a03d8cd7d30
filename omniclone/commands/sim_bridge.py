"""`omniclone sim-bridge`: the simulated G1 behind Unitree's DDS topics, a stand-in for the real robot."""

from __future__ import annotations

import argparse
import json
import time


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sim-bridge",
        help="simulate the G1 behind Unitree's low-level DDS topics (rt/lowstate, rt/lowcmd) for sim2sim tests",
        description="Run the G1 in MuJoCo at physics rate (200 Hz), publishing unitree_hg LowState_ on rt/lowstate and "
        "applying LowCmd_ from rt/lowcmd (per-motor q, dq, kp, kd, tau; CRC checked), as the real robot does. "
        "Connect a controller to it with `--robot.backend=unitree --robot.unitree.interface=lo`. Stop with Ctrl-C.",
    )
    parser.add_argument("--interface", default="lo", help="network interface DDS binds to (default lo: this machine only)")
    parser.add_argument("--domain-id", type=int, default=0, help="DDS domain id (default 0, as the robot)")
    parser.add_argument("--start-pose", choices=("default", "zero"), default="default",
                        help="initial joints: default (knees bent standing pose) or zero (straight legs)")
    parser.add_argument("--gantry", action="store_true",
                        help="hold the pelvis with a spring-damper harness (for controllers that do not balance)")
    parser.add_argument("--command-timeout", type=float, default=0.1,
                        help="seconds without a LowCmd after which the motors go to damping (default 0.1)")
    parser.add_argument("--mode-machine", type=int, default=5, help="robot model id reported in LowState_ (default 5, G1 29-DoF)")
    parser.add_argument("--duration", type=float, help="stop after this many seconds (default: run until Ctrl-C)")
    parser.add_argument("--stats", help="write the bridge's counters as JSON to this file at exit")
    parser.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from omniclone.commands import CommandError
    import sys

    from omniclone.unitree.bridge import SWITCH_INTERVAL_S, BridgeConfig, SimBridge
    from omniclone.unitree.transport import TransportError

    sys.setswitchinterval(SWITCH_INTERVAL_S)
    try:
        config = BridgeConfig(interface=args.interface, domain_id=args.domain_id, start_pose=args.start_pose,
                              command_timeout_s=args.command_timeout, mode_machine=args.mode_machine, gantry=args.gantry)
        bridge = SimBridge(config).start()
    except (ValueError, TransportError) as exc:
        raise CommandError(str(exc)) from exc
    print(f"sim-bridge: G1 on {args.interface} (DDS domain {args.domain_id}), publishing rt/lowstate at 200 Hz; Ctrl-C stops",
          flush=True)
    try:
        end = time.monotonic() + args.duration if args.duration else float("inf")
        while time.monotonic() < end:
            time.sleep(min(0.1, max(0.0, end - time.monotonic())))
    except KeyboardInterrupt:
        pass
    finally:
        bridge.stop()
        stats = bridge.stats()
        print("sim-bridge: " + json.dumps(stats), flush=True)
        if args.stats:
            with open(args.stats, "w") as f:
                json.dump(stats, f, indent=2)
    return 0
