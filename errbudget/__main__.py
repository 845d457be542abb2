"""``python -m errbudget``: the command line (:func:`errbudget.cli.main`)."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:   # Ctrl-C while the command line is still being imported: one line, exit 130
    sys.stderr.write("errbudget: interrupted\n")
    sys.exit(130)

if __name__ == "__main__":
    main()
