"""Environment variables of the VLA commands (no imports: the CLI reads these while it builds its parsers)."""

TOKEN_ENV: str = "OMNICLONE_GR00T_TOKEN"  # GR00T policy-server API token, instead of --api-token
PARENT_ENV: str = "OMNICLONE_POLICY_PARENT"  # set for vla-serve's policy process: stop when that process id is gone
