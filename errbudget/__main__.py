"""``python -m errbudget``: the command line."""

from .cli import main

main()
