"""Errors OmniBench raises at its boundaries (policy specs, suite folders); each names what was expected."""


class PolicySpecError(ValueError):
    """A policy spec that cannot be turned into a runnable policy (unknown kind, missing file, wrong graph)."""


class SuiteError(ValueError):
    """A suite folder or manifest that cannot be read as an OmniBench suite."""
