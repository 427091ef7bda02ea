"""``python -m kneestab.demo [FOLDER]``: write the demo subject's files (default: the shipped
folder, ``kneestab/demo/data/``)."""
import sys
from pathlib import Path

from kneestab.demo import data_dir
from kneestab.demo.subject import make_subject

target = Path(sys.argv[1]) if len(sys.argv) > 1 else data_dir()
for path in make_subject(target).values():
    print(path)
