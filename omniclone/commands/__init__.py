"""Sub-commands of `omniclone`, one module per user job (see omniclone/cli.py)."""


class CommandError(Exception):
    """A user-facing failure: printed as one line, exit status 2 (`omniclone.cli.main`)."""
