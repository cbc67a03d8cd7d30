"""Back-end `unitree` of `omniclone_g1`: a real G1 (or `omniclone sim-bridge`) over Unitree's DDS topics.

The back-end itself lives in `omniclone.unitree.backend` (below this package, it knows nothing of
LeRobot); this module registers it and maps its start-up failures to `BackendError`. DDS is loaded
only when a robot with `--robot.backend=unitree` is built.
"""

from __future__ import annotations

from typing import Any

from omniclone.collect.backend import BackendError, register_backend


def _from_config(config: Any, actuation=None):
    from omniclone.unitree.backend import UnitreeBackendError, from_robot_config

    backend = from_robot_config(config, actuation)
    connect = backend.connect

    def connect_or_backend_error() -> None:
        try:
            connect()
        except UnitreeBackendError as exc:
            raise BackendError(f"unitree back-end on {config.unitree.interface!r}: {exc}") from exc

    backend.connect = connect_or_backend_error
    return backend


register_backend("unitree", _from_config)
