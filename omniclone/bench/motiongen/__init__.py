"""Procedural G1 reference motions for the OmniBench suite, realised with IK and checked for kinematic validity."""
