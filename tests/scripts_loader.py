"""Load a file of scripts/ as a module (the scripts are not a package)."""
import importlib.util
import os
import sys

SCRIPTS = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "scripts"))
if SCRIPTS not in sys.path:  # the scripts import their command line from scripts/_args.py
    sys.path.insert(0, SCRIPTS)


def load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, os.path.join(SCRIPTS, f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
