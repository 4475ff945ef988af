"""``python -m piezokit``: the same command line as the ``piezokit`` script."""

from piezokit.cli.main import main

if __name__ == "__main__":  # pragma: no cover - exercised through subprocess in tests/cli
    main()
