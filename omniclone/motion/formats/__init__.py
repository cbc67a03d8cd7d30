"""Motion file formats: LAFAN1-G1 CSV, mjlab/BeyondMimic npz, GMR pkl, and OmniClone's own npz."""
