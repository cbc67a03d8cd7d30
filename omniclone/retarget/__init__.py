"""Human motion onto the G1: skeletons, subject-agnostic scaling, IK, streaming retargeting."""
