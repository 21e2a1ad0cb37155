"""Load a file of studies/tools/ (the studies' diagnostic scripts) as a module (they are not a package)."""
import importlib.util
import os
import sys

SCRIPTS = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "studies", "tools"))
if SCRIPTS not in sys.path:  # the scripts import their command line from studies/tools/_args.py
    sys.path.insert(0, SCRIPTS)


def load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, os.path.join(SCRIPTS, f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
