"""The command line inside the extension: arguments in, the `--json` document out.

`intercept.fit`, `evaluate`, `compare` and `list` run the very command bodies of
`build/bin/intercept` (intercept::cli::run, with the GIL released), so their
numbers are the command line's by construction. Floats are passed as `repr`
(the shortest text that reads back to the same double).
"""

import json
import os

from . import _core


def number(value, name):
    """A real number as exact text (repr round-trips a float64)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    return repr(x)


def integer(value, name):
    if isinstance(value, bool) or int(value) != value:
        raise ValueError(f"{name}: expected an integer, got {value!r}")
    return str(int(value))


def names(value, name):
    """'a,b' or ['a', 'b'] -> 'a,b'."""
    if isinstance(value, str):
        return value
    try:
        items = [str(v) for v in value]
    except TypeError:
        raise ValueError(f"{name}: expected a name or a list of names, got {value!r}") from None
    if not items:
        raise ValueError(f"{name}: no names given")
    return ",".join(items)


def paths(value, name):
    """A path or a list of paths -> list of str."""
    if isinstance(value, (str, os.PathLike)):
        return [os.fspath(value)]
    try:
        items = [os.fspath(v) for v in value]
    except TypeError:
        raise ValueError(f"{name}: expected a path or a list of paths, got {value!r}") from None
    if not items:
        raise ValueError(f"{name}: no paths given")
    return items


def run(args):
    """Runs `intercept ARGS...`; the stdout text on exit 0, else ValueError (exit 2: bad
    usage or input, the message of intercept::Error) or RuntimeError (exit 1)."""
    code, out, err = _core.run_cli([str(a) for a in args])
    if code == 0:
        return out
    message = err.strip()
    if message.startswith("error: "):
        message = message[len("error: "):]
    if code == 2:
        raise ValueError(message)
    raise RuntimeError(message or f"intercept {args[0]} failed (exit {code})")


def run_json(args):
    return json.loads(run(list(args) + ["--json"]))
