import os

# tests import the installed package (`pip install .` or `pip install -e .`): no sys.path here
os.environ.setdefault("MPLBACKEND", "Agg")
