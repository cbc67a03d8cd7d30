"""Crash-safe recording is installed by the record entry point (the LeRobot plugin that `lerobot-record` imports),
never by building the robot."""

from __future__ import annotations

import os
import subprocess
import sys

SCRIPT = """
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from omniclone.collect import OmniCloneG1, OmniCloneG1Config, durable
create = LeRobotDataset.create
OmniCloneG1(OmniCloneG1Config(camera="none", controller="hold", min_free_disk_mb=7))
assert not durable.installed() and LeRobotDataset.create == create, "building OmniCloneG1 replaced LeRobotDataset.create"
assert durable._settings["min_free_mb"] == 7.0
import lerobot_robot_omniclone
assert durable.installed() and LeRobotDataset.create != create, "importing the plugin did not install durable recording"
print("ok")
"""


def test_the_plugin_installs_durable_recording_and_the_robot_does_not():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120, env={**os.environ})
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-2000:]
