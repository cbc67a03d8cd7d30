"""Worker processes for suite building and benchmark runs."""

from __future__ import annotations

import multiprocessing


def worker_context():
    """Fresh worker interpreters ("spawn"): forking a parent that holds ONNX Runtime or MuJoCo threads can deadlock."""
    return multiprocessing.get_context("spawn")
