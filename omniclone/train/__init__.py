"""Training the tracker on mjlab + rsl_rl: the multi-clip tracking task, rewards, domain randomisation, runners.

`omniclone.train.task` registers the tasks with mjlab through the `mjlab.tasks` entry point; mjlab
is imported first here so that entry point runs before any of our modules is half-initialised.
"""

import mjlab  # noqa: F401
