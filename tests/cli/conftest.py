"""In-process command-line runs install a SIGTERM handler (newton_skate.cli.run_main): restore pytest's."""

from __future__ import annotations

import signal

import pytest


@pytest.fixture(autouse=True)
def restore_sigterm_handler():
    """Put back the SIGTERM handler a test's in-process ``run_main`` replaced."""
    handler = signal.getsignal(signal.SIGTERM)
    yield
    signal.signal(signal.SIGTERM, handler)
