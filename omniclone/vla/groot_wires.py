"""Names of the GR00T policy-server wire generations (no imports: the CLI builds its parsers with them).

What each generation puts on the wire is in `groot_protocol`.
"""

WIRE_NPY: str = "n1.6"  # Isaac-GR00T N1.6 / N1.7: np.save arrays, __ModalityConfig_class__
WIRE_MNP: str = "mnp"  # Isaac-GR00T since commit 3df8b38 (2026-05-07): msgpack_numpy arrays, __ModalityConfig__
WIRES: tuple[str, ...] = (WIRE_NPY, WIRE_MNP)
AUTO: str = "auto"  # detect the peer's generation (the `--groot-wire` default)
