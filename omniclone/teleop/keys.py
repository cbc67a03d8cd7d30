"""Pre-shared keys that authenticate teleoperation packets (HMAC-SHA256)."""

from __future__ import annotations

import os
import secrets
from pathlib import Path

KEY_ENV: str = "OMNICLONE_TELEOP_KEY"  # hex key, instead of --key-file
MIN_KEY_BYTES: int = 16


def generate_key() -> str:
    """A new random 256-bit key as 64 hex digits (what a key file holds)."""
    return secrets.token_hex(32)


def parse_key(text: str | bytes, *, origin: str = "key") -> bytes:
    """Hex digits (whitespace ignored) -> key bytes, at least MIN_KEY_BYTES long."""
    if isinstance(text, bytes):
        text = text.decode("ascii", errors="replace")
    digits = "".join(text.split())
    try:
        key = bytes.fromhex(digits)
    except ValueError:
        raise ValueError(f"{origin}: expected hex digits (make one with `omniclone teleop keygen`)") from None
    if len(key) < MIN_KEY_BYTES:
        raise ValueError(f"{origin}: key has {len(key)} bytes, expected at least {MIN_KEY_BYTES} (64 hex digits recommended)")
    return key


def load_key(path: str | Path | None) -> bytes | None:
    """The key in `path`, else in $OMNICLONE_TELEOP_KEY, else None."""
    if path is not None:
        path = Path(path)
        try:
            return parse_key(path.read_text(), origin=str(path))
        except OSError as exc:
            raise ValueError(f"{path}: cannot read key file ({exc.strerror})") from None
    env = os.environ.get(KEY_ENV)
    return parse_key(env, origin=f"${KEY_ENV}") if env else None
