"""The runtime layer: what every 50 Hz robot path shares (teleop serve, omniclone_g1, vla-serve).

Robot back-ends (`backend`, `sim_backend`, `unitree_backend`), the target limits (`safety`), the
fixed-rate clock and real-time settings (`rate`, `clock`), camera frames on the robot clock
(`camera`). It builds on `sim`, `controller`, `embodiment`, `unitree` and imports nothing from
`teleop`, `collect` or `vla`.
"""
