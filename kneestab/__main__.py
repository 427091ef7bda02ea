"""``python -m kneestab``: the command line (``kneestab --help``)."""
import sys

from kneestab.cli import main

sys.exit(main())
