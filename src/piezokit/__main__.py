"""``python -m piezokit``: the same command line as the ``piezokit`` script."""

from piezokit.cli.main import app

if __name__ == "__main__":  # pragma: no cover - exercised through subprocess in tests/cli
    app(prog_name="piezokit")
