"""The ``piezokit`` command.

Each sub-command lives in its own module of this package, which exposes ``register(app)``.
Heavy imports (numba kernels, python-control) stay inside the command functions so that
``piezokit --help`` answers at once.
"""

from __future__ import annotations

import importlib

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


if __name__ == "__main__":  # pragma: no cover
    app()
