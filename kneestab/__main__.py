import sys

from kneestab.cli import main

sys.exit(main())
