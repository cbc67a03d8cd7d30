"""Sub-commands of `omniclone`, one module per user job (see omniclone/cli.py)."""
