"""`python -m mmdirector COMMAND key=value ...`: the same as the `mmdirector` command."""
import sys

from mmdirector.cli import main

sys.exit(main())
