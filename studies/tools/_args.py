"""The command line of the diagnostic scripts: their positional arguments, or their usage.

Each script's docstring is its usage; `--help`, `-h`, a wrong number of positional arguments
(those not starting with "--") or an option the script does not take prints it and exits with
status 2; `integer` names the argument that is not a whole number; inside `bad_input_exits()` a
ConfigError of the library (it names the file, key or value) ends the script with its message.
"""
import contextlib
import sys

from mmdirector.config import ConfigError


def arguments(doc: str, least: int, most: int | None = None, flags: tuple[str, ...] = ()) -> list[str]:
    """sys.argv[1:] (flags included) when --help is absent, least <= positional count <= most and
    every "--" argument is one of flags (a flag ending in "=" takes a value: "--trace=FILE")."""
    args = sys.argv[1:]
    positional = [a for a in args if not a.startswith("--") and a != "-h"]
    unknown = [a for a in args if a.startswith("--") and a != "--help" and a not in flags
               and not any(f.endswith("=") and a.startswith(f) for f in flags)]
    if unknown:
        sys.stderr.write(f"unknown option {unknown[0]!r}\n")
    if ("--help" in args or "-h" in args or unknown or len(positional) < least
            or (most is not None and len(positional) > most)):
        sys.stderr.write(doc.rstrip() + "\n")
        raise SystemExit(2)
    return args


def integer(value: str, name: str) -> int:
    """value as an int, or exit naming the argument."""
    try:
        return int(value)
    except ValueError:
        raise SystemExit(f"{name}: expected a whole number, got {value!r}") from None


@contextlib.contextmanager
def bad_input_exits():
    """A ConfigError raised inside ends the script with its message (status 1), not a traceback."""
    try:
        yield
    except ConfigError as e:
        raise SystemExit(str(e)) from None
