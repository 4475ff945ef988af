"""Helpers shared by the command modules: one-line errors and JSON output."""

from __future__ import annotations

import functools
import json
import sys
from typing import Any, Callable

import numpy as np
import typer

from piezokit._interrupt import catch_interrupts
from piezokit.errors import PiezokitError


def fail(message: str, code: int = 2) -> None:
    """Print ``error: message`` on stderr and exit with ``code`` (no traceback)."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def one_line_errors(func: Callable) -> Callable:
    """Turn piezokit errors (and missing files) raised by a command into one-line messages.

    Ctrl-C prints ``interrupted`` on stderr and exits with 130 (128 + SIGINT), also when the
    interrupt arrived where Python could only drop it (see :mod:`piezokit._interrupt`).
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            with catch_interrupts():
                return func(*args, **kwargs)
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None
        except PiezokitError as exc:
            fail(str(exc))
        except FileNotFoundError as exc:
            fail(f"file not found: {exc.filename or exc}")
        except OSError as exc:  # e.g. the disk filled up while writing the run folder
            where = f"{exc.filename}: " if exc.filename else ""
            fail(f"cannot write or read {where}{exc.strerror or exc}")

    return wrapper


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def dumps(obj: Any) -> str:
    """JSON text of ``obj`` (numpy arrays and scalars converted), indented."""
    return json.dumps(obj, indent=2, default=_jsonable, allow_nan=False)


def print_json(obj: Any) -> None:
    """Write ``obj`` as JSON on stdout."""
    sys.stdout.write(dumps(obj) + "\n")
