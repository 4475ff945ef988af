"""The ``piezokit`` command.

Each sub-command lives in its own module of this package, which exposes ``register(app)``.
Heavy imports (numba kernels, python-control) stay inside the command functions so that
``piezokit --help`` answers at once.
"""

from __future__ import annotations

import importlib
import sys

import typer

app = typer.Typer(
    name="piezokit",
    help="Model, identify, control and simulate piezoelectric nanopositioners.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# One module per group of commands; each defines register(app).
COMMAND_MODULES = (
    "piezokit.cli.run",
    "piezokit.cli.fit",
    "piezokit.cli.validate",
    "piezokit.cli.design",
    "piezokit.cli.reproduce",
    "piezokit.cli.export",
    "piezokit.cli.sweep",
)

for _name in COMMAND_MODULES:
    importlib.import_module(_name).register(app)


def main() -> None:
    """The ``piezokit`` command: :data:`app`, and exit code 130 after Ctrl-C whatever CPython does.

    ``one_line_errors`` turns Ctrl-C into ``interrupted`` and exit code 130. CPython may still
    end the process by re-sending itself SIGINT at shutdown (exit status −2 to a parent): it
    does so whenever a KeyboardInterrupt passed through one of its ``PyRun_*`` entry points on
    the way, even one that was caught afterwards (``_Py_UnhandledKeyboardInterrupt``; seen
    once in ``tests/cli/test_interrupt.py``). After an interrupt the run folder is already
    cleaned up, so the process flushes its streams and exits with 130 at once.
    """
    try:
        app(prog_name="piezokit")
    except SystemExit as exc:
        if exc.code == 130:
            _exit_interrupted()
        raise
    except KeyboardInterrupt:  # pragma: no cover - one_line_errors catches it first
        _exit_interrupted()


def _exit_interrupted() -> None:
    import os

    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # pragma: no cover - a closed pipe
            pass
    os._exit(130)


if __name__ == "__main__":  # pragma: no cover
    main()
