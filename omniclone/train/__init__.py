"""Training the tracker on mjlab + rsl_rl: the multi-clip tracking task, rewards, domain randomisation, runners.

Heavy imports (mjlab, warp, torch) happen in the submodules; `omniclone.train.task` registers the
tasks with mjlab (also through the `mjlab.tasks` entry point).
"""
