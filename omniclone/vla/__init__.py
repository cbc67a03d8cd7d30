"""The VLA bridge: policy back-ends, the receding-horizon chunk executor, FK from joint-space actions
to tracker references, the closed loop of `omniclone vla-serve`, and post-training recipes."""
