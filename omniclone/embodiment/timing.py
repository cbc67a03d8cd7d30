"""Rates of the whole system, one definition each (as mjlab trains the tracker)."""

POLICY_HZ: float = 50.0
PHYSICS_DT: float = 0.005
DECIMATION: int = 4
POLICY_DT: float = PHYSICS_DT * DECIMATION  # 0.02 s
REFERENCE_HZ: float = POLICY_HZ  # reference motions are resampled to the policy rate on load
CAMERA_HZ: float = 30.0  # the head RealSense D455 colour stream

assert abs(POLICY_DT * POLICY_HZ - 1.0) < 1e-12
