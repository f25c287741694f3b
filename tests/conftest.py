"""Shared test helpers."""

import os
import shutil
import warnings

import pytest


def require_tool(name: str, install: str) -> str:
    """Path of an external program the test needs. Missing: the test FAILS where CI
    is set (.ci/run installs it) and is skipped, loudly, elsewhere."""
    path = shutil.which(name)
    if path:
        return path
    if os.environ.get("CI"):
        pytest.fail(f"`{name}` is needed (CI is set); install it: {install}")
    message = f"SKIPPED: `{name}` not found; install it to run this test ({install})"
    warnings.warn(message, stacklevel=2)
    pytest.skip(message)
