"""``python -m inslab ...``: the ``inslab`` command line (:func:`inslab.cli.main`)."""
from inslab.cli import main

if __name__ == "__main__":  # pragma: no cover - the command line
    main()
