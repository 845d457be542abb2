"""``python -m errbudget``: the command line (:func:`errbudget.cli.main`)."""

from .cli import main

if __name__ == "__main__":
    main()
