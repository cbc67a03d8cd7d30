"""`OmniCloneTeleop`: LeRobot's `Teleoperator` interface on a stream of whole-body reference frames.

Each `get_action()` is the source's newest frame as an `omniclone_g1` action: joint positions,
hand targets (open when the source has none), the pelvis orientation and the head targets (the
head's default when the source has none).
"""

from __future__ import annotations

import time

from functools import cached_property
from typing import Any

from lerobot.teleoperators.teleoperator import Teleoperator

from omniclone.collect.config_omniclone_teleop import TELEOP_TYPE, OmniCloneTeleopConfig
from omniclone.collect.frame_sources import FrameSource, make_frame_source
from omniclone.collect.layout import ACTION_NAMES, frame_to_command


class TeleopNotConnectedError(RuntimeError):
    pass


class OmniCloneTeleop(Teleoperator):
    config_class = OmniCloneTeleopConfig
    name = TELEOP_TYPE

    def __init__(self, config: OmniCloneTeleopConfig) -> None:
        """Builds the frame source now — motion file loaded, UDP socket bound and first frame awaited — so
        a bad setting fails before `lerobot-record` creates the dataset (`frame_sources`)."""
        super().__init__(config)
        self.config = config
        self._prepared: FrameSource | None = make_frame_source(config)
        self.source: FrameSource | None = None
        self._last: dict[str, float] | None = None

    @cached_property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(ACTION_NAMES, float)

    @cached_property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self.source is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def connect(self, calibrate: bool = True) -> None:
        if self.source is not None:
            raise RuntimeError(f"{self} is already connected")
        source = self._prepared if self._prepared is not None else make_frame_source(self.config)
        self._prepared = None
        source.start()
        self.source = source

    def get_action(self) -> dict[str, Any]:
        if self.source is None:
            raise TeleopNotConnectedError(f"{self} is not connected; call connect() first")
        frame = self.source.latest()
        if frame is not None and frame.is_finite():
            self._last = frame_to_command(frame).to_dict()
        if self._last is None:
            raise TimeoutError(f"{self}: the {self.config.source} source has not delivered a frame yet")
        return dict(self._last)

    def wait_for_first_frame(self, timeout_s: float, poll_s: float = 0.02) -> bool:
        """Wait until the source has delivered a frame (True), at most `timeout_s` seconds (False)."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.get_action()
                return True
            except TimeoutError:
                if time.monotonic() > deadline:
                    return False
                time.sleep(poll_s)

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        pass  # the operator gets no force feedback

    def disconnect(self) -> None:
        if self.source is not None:
            self.source.stop()
            self.source = None
