"""The one interface every policy back-end offers the bridge, and the observations it is given.

A `ChunkPolicy` maps an observation — the head-camera image(s), the proprioceptive state
(`omniclone_g1`'s 47-value `observation.state`) and the task text — to an action chunk: a
(steps, len(action_names)) array of whole-body commands for consecutive 50 Hz ticks, the first
for the tick the observation was taken at. Back-ends: a LeRobot checkpoint directory
(`LeRobotChunkPolicy`) and a remote GR00T policy server (`GR00TRemotePolicy`).
"""

from __future__ import annotations

import collections
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from omniclone.collect.layout import STATE_DIM


@dataclass
class PolicyObservation:
    """Observation samples at `offsets` ticks from `tick` (oldest first); arrays stacked on demand, off the loop thread."""

    tick: int
    time: float  # robot clock of `tick`
    states: list[np.ndarray]  # each (47,) float
    images: list[np.ndarray] | None  # each (H, W, 3) uint8, or None without a camera
    task: str

    def state_array(self) -> np.ndarray:
        """(T, 47) float32."""
        return np.stack(self.states).astype(np.float32)

    def image_array(self) -> np.ndarray:
        """(T, H, W, 3) uint8."""
        if self.images is None:
            raise ValueError("this robot has no head camera, but the policy needs images")
        return np.stack(self.images)


@runtime_checkable
class ChunkPolicy(Protocol):
    description: str  # what is being served, for logs
    action_names: tuple[str, ...]  # the columns of a chunk (`vla.action_space` names)
    chunk_size: int  # steps a chunk holds
    observation_offsets: tuple[int, ...]  # ticks relative to now the policy looks at, e.g. (0,) or (-1, 0)
    needs_image: bool

    def predict_chunk(self, observation: PolicyObservation) -> np.ndarray: ...

    def reset(self) -> None: ...

    def close(self) -> None: ...


class PolicyError(RuntimeError):
    """A policy could not be loaded, reached or queried (message names what and where)."""


class ObservationHistory:
    """The last few ticks' state vectors and images, so a request can take the samples a policy looks at.

    Before enough ticks exist the oldest sample is repeated (as LeRobot pads an episode's start).
    """

    def __init__(self, depth: int) -> None:
        self._items: collections.deque[tuple[int, float, np.ndarray, np.ndarray | None]] = collections.deque(maxlen=max(1, depth))

    def push(self, tick: int, time: float, state: np.ndarray, image: np.ndarray | None) -> None:
        if np.shape(state) != (STATE_DIM,):
            raise ValueError(f"observation state: expected shape ({STATE_DIM},), got {np.shape(state)}")
        self._items.append((tick, time, state, image))

    def snapshot(self, offsets: Sequence[int], task: str) -> PolicyObservation:
        if not self._items:
            raise RuntimeError("no observation recorded yet")
        newest_tick, newest_time = self._items[-1][0], self._items[-1][1]
        by_tick = {item[0]: item for item in self._items}
        oldest = self._items[0]
        picked = [by_tick.get(newest_tick + int(off), oldest) for off in offsets]
        images = None if any(item[3] is None for item in picked) else [item[3] for item in picked]
        return PolicyObservation(newest_tick, newest_time, [item[2] for item in picked], images, task)


def history_depth(offsets: Sequence[int]) -> int:
    """How many ticks an `ObservationHistory` must keep for these offsets (all <= 0)."""
    if any(int(o) > 0 for o in offsets):
        raise PolicyError(f"observation offsets must be <= 0 (past or present ticks), got {list(offsets)}")
    return 1 - min(int(o) for o in offsets)
