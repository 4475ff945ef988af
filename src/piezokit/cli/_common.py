"""Helpers shared by the command modules: one-line errors and JSON output."""

from __future__ import annotations

import functools
import json
import os
import sys
import tomllib
from typing import Any, Callable

import numpy as np
import typer
from typer.exceptions import TyperException

from piezokit._interrupt import catch_interrupts
from piezokit.errors import PiezokitError


#: Set this environment variable to ``1`` to see the traceback of an internal error.
DEBUG_ENV = "PIEZOKIT_DEBUG"


def fail(message: str, code: int = 2) -> None:
    """Print ``error: message`` on stderr (on one line) and exit with ``code`` (no traceback)."""
    line = " ".join(str(message).split())
    typer.echo(f"error: {line}", err=True)
    raise typer.Exit(code)


def _os_message(exc: OSError) -> str:
    name = exc.filename
    what = exc.strerror or str(exc)
    if isinstance(exc, FileNotFoundError):
        return f"file not found: {name or exc}"
    if isinstance(exc, IsADirectoryError):
        return f"{name!s}: is a folder, expected a file" if name else f"a folder was given where a file is expected ({exc})"
    if isinstance(exc, NotADirectoryError):
        return f"{name!s}: a part of the path is a file, not a folder" if name else what
    if isinstance(exc, PermissionError):
        return f"{name!s}: permission denied" if name else f"permission denied ({exc})"
    return f"cannot write or read {name!s}: {what}" if name else f"cannot write or read: {what}"


def one_line_errors(func: Callable) -> Callable:
    """Turn every exception raised by a command into one ``error:`` line on stderr.

    Bad input and environment failures exit with code 2: piezokit errors, missing or
    unreadable files and folders (``OSError``, as raised by ``open``, h5py or nptdms),
    text that is not UTF-8, and TOML/JSON syntax errors. Any other exception is an internal
    error (a bug): it prints ``error: internal error (TypeName: msg); rerun with
    PIEZOKIT_DEBUG=1 for the traceback`` and exits with code 1; with ``PIEZOKIT_DEBUG=1`` in
    the environment it propagates with its traceback. ``typer.Exit``/``Abort`` and click's
    usage errors pass through (they exit 2 themselves), as does ``SystemExit``.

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
        except (typer.Exit, typer.Abort, TyperException):
            raise
        except PiezokitError as exc:
            fail(str(exc))
        except OSError as exc:  # missing/unreadable files, a disk that filled up while writing
            fail(_os_message(exc))
        except UnicodeDecodeError as exc:
            fail(f"not UTF-8 text (byte at offset {exc.start}); save the file as UTF-8")
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
            fail(f"not valid {'TOML' if isinstance(exc, tomllib.TOMLDecodeError) else 'JSON'} ({exc})")
        except Exception as exc:  # an internal error: one line, unless debugging
            if os.environ.get(DEBUG_ENV) == "1":
                raise
            text = " ".join(str(exc).split())
            text = text if len(text) <= 300 else text[:300] + "..."
            fail(f"internal error ({type(exc).__name__}: {text}); rerun with {DEBUG_ENV}=1 for the traceback",
                 code=1)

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
