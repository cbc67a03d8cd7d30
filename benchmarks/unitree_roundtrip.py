"""Round trip on loopback from a `LowState_` publication (the sim bridge) to the `LowCmd_` it causes.

The bridge (this process) publishes rt/lowstate at 200 Hz; a robot-side process (`LowLevelClient`)
answers every state at once with a command carrying that state's tick in `reserve[0]`; the bridge
stamps the command's arrival. Round trip = arrival - publication, both on the bridge's clock:
DDS both ways, decoding and CRC checks on both sides, the robot's encoding. Goal: p99 below one
physics step (5 ms), so a command computed from a state is applied before the next state.
(The `unitree` back-end itself sends on its 50 Hz tick, which adds the tick phase, 0-20 ms.)
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import subprocess  # noqa: E402
import sys  # noqa: E402
import textwrap  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from _report import verdict, write_section  # noqa: E402
from omniclone.unitree.bridge import SWITCH_INTERVAL_S, BridgeConfig, SimBridge  # noqa: E402

GOAL_P99_MS = 5.0
SECONDS = 10.0
DOMAIN = 201

RESPONDER = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from omniclone.embodiment.g1 import DEFAULT_JOINT_POS, KD, KP
    from omniclone.unitree.lowlevel import LOWCMD, LowLevelClient, joint_command
    client = LowLevelClient("lo", int(sys.argv[1]))
    seq, end = 0, time.perf_counter() + float(sys.argv[2])
    while time.perf_counter() < end:
        got = client.wait_state(0.5, after_seq=seq)
        if got is None:
            continue
        seq = got.seq
        cmd = joint_command(DEFAULT_JOINT_POS, KP, KD, mode_machine=int(got.record["mode_machine"]))
        cmd["reserve"][0] = got.record["tick"]
        client.send(LOWCMD.seal(cmd))
    print(client.stats(), flush=True)
    """
)


def main() -> None:
    sys.setswitchinterval(SWITCH_INTERVAL_S)  # as `omniclone sim-bridge` does
    bridge = SimBridge(BridgeConfig(domain_id=DOMAIN, gantry=True, record=True)).start()
    try:
        out = subprocess.run([sys.executable, "-c", RESPONDER, str(DOMAIN), str(SECONDS)], capture_output=True, text=True,
                             timeout=SECONDS + 60)
        if out.returncode:
            raise SystemExit(out.stderr[-2000:])
        time.sleep(0.1)
    finally:
        bridge.stop()
    log = bridge.log
    published = {int(round(t * 1000.0)): w for t, w in zip(log.time, log.wall)}
    rtt = np.array([received - published[int(rec["reserve"][0])] for received, _, rec in log.commands if int(rec["reserve"][0]) in published])
    rtt_ms = 1e3 * rtt[len(rtt) // 10 :]  # after discovery and warm-up
    p50, p99, worst = np.percentile(rtt_ms, 50), np.percentile(rtt_ms, 99), rtt_ms.max()
    states = len(log.time)
    answered = len(rtt) / max(1, states)
    print(f"LowState -> LowCmd round trip on lo: p50 {p50:.3f} ms, p99 {p99:.3f} ms, max {worst:.3f} ms "
          f"({len(rtt_ms)} round trips; {100 * answered:.1f} % of {states} states answered)")
    print("robot side:", out.stdout.strip(), "| bridge:", {k: v for k, v in bridge.stats().items() if k != "mode_changes"})
    body = "\n".join([
        "| figure | value | goal |",
        "|---|---:|---|",
        f"| round trip p50 | {p50:.3f} ms | |",
        f"| round trip p99 | {p99:.3f} ms | < {GOAL_P99_MS:.0f} ms (one physics step): {verdict(p99, GOAL_P99_MS, higher_is_better=False)} |",
        f"| round trip max | {worst:.3f} ms | |",
        f"| states answered | {100 * answered:.1f} % of {states} | |",
        "",
        "From the bridge handing a `LowState_` (200 Hz) to DDS until the `LowCmd_` it caused arrives back at the bridge, "
        "both stamped on the bridge's clock; the robot side is a separate process (`LowLevelClient`) answering each state "
        f"at once. Loopback (`lo`), {SECONDS:.0f} s, first 10 % discarded. Includes DDS both ways, both CRC checks and "
        "both encodings. The `unitree` back-end sends on its 50 Hz tick, which adds the tick phase (0-20 ms) on top.",
    ])
    write_section("unitree_roundtrip", "Unitree DDS round trip: LowState to LowCmd (issue 9)", body)


if __name__ == "__main__":
    main()
