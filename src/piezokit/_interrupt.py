"""Ctrl-C that is never lost: SIGINT is recorded before Python raises KeyboardInterrupt.

Python raises KeyboardInterrupt in whatever code runs when the signal is handled. Inside a
finalizer (``__del__``, a weak-reference callback, a Cython ``__dealloc__``) the exception is
printed as "Exception ignored" and dropped, and a run would go on to finish and exit 0 as if
nothing had happened. :func:`catch_interrupts` keeps a record that survives this;
:func:`interrupted` reads it, and a command checks it before publishing its results.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from typing import Iterator

_STATE = {"interrupted": False}


def interrupted() -> bool:
    """True once SIGINT was received inside :func:`catch_interrupts`.

    Returns
    -------
    bool
    """
    return _STATE["interrupted"]


def _on_sigint(signum, frame):
    _STATE["interrupted"] = True
    raise KeyboardInterrupt


@contextlib.contextmanager
def catch_interrupts() -> Iterator[None]:
    """Context: record every SIGINT (Ctrl-C), then raise KeyboardInterrupt as Python does.

    On leaving the context normally after a recorded interrupt (one that a finalizer swallowed),
    KeyboardInterrupt is raised there. A SIGINT that the parent process ignores (background jobs
    of a non-interactive shell start with SIGINT ignored) stays ignored, as for any program;
    outside the main thread nothing is installed.

    Yields
    ------
    None
    """
    _STATE["interrupted"] = False
    previous = signal.getsignal(signal.SIGINT)
    install = (previous is signal.default_int_handler
               and threading.current_thread() is threading.main_thread())
    hook = sys.unraisablehook
    if install:
        signal.signal(signal.SIGINT, _on_sigint)

        def quiet(unraisable):  # the dropped KeyboardInterrupt is recorded: no traceback for it
            if not isinstance(unraisable.exc_value, KeyboardInterrupt):
                hook(unraisable)

        sys.unraisablehook = quiet
    try:
        yield
        if interrupted():
            raise KeyboardInterrupt
    finally:
        if install:
            signal.signal(signal.SIGINT, previous)
            sys.unraisablehook = hook


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Context: a SIGINT received inside is held and acted on when the context is left.

    For the few steps that must not be cut in half (the renames that publish a folder). The
    Python-level handler is swapped, so this works whichever thread the OS delivers the signal
    to (numba and rich run threads of their own; ``pthread_sigmask`` would not cover them).

    Yields
    ------
    None
    """
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or not callable(previous):
        yield
        return
    received = []

    def hold(signum, frame):
        received.append(signum)
        if previous is _on_sigint:
            _STATE["interrupted"] = True

    signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received:
            previous(signal.SIGINT, None)
