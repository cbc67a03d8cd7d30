"""The tracker: observation builders, policies, ONNX runtime, the 50 Hz controller interface."""

from omniclone.controller.base import Controller, HoldController, JointReplayController, TrackerAction

__all__ = ["Controller", "HoldController", "JointReplayController", "TrackerAction"]
