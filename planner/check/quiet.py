"""Keep native solver chatter off the process's stdout (it would corrupt the CLI's JSON)."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def native_stdout_to_devnull() -> Iterator[None]:
    """Point the C-level file descriptor 1 at /dev/null for the duration of the block."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no fd 1 (embedded interpreters): nothing to protect
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


_HIGHS_QUIET = False


def silence_highs_banner() -> None:
    """HiGHS prints a banner to the C-level stdout when the first Highs() is made; make that
    first one with stdout pointed at /dev/null."""
    global _HIGHS_QUIET
    if _HIGHS_QUIET:
        return
    _HIGHS_QUIET = True
    try:
        import highspy
    except ImportError:  # pragma: no cover
        return
    with native_stdout_to_devnull():
        highspy.Highs()
