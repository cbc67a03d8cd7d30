"""The real robot path: Unitree's low-level DDS interface (unitree_hg LowCmd_/LowState_ with CRC), a
simulation bridge standing in for the G1 (`omniclone sim-bridge`), and the `unitree` robot back-end.

Layout: `idl` (wire schema) -> `wire` (numpy records, CDR, CRC) -> `transport` (DDS on one interface)
-> `lowlevel` (commands, states, client) -> `bridge` (G1Sim behind the topics) and `backend`
(the robot side: start-up, tracking, damping on faults).
"""
