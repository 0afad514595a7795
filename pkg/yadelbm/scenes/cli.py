"""Parameters of a scene script: `--help`, key=value arguments when run alone, and YADE's
readParamsFromTable under yade-batch.

    P = cli.params(dict(case=1, scale="quick", out="out/x"), doc=__doc__, prog="suffusion")
    P.case, P.scale, ...

A bad parameter stops the script: cli.fail(prog, message) prints "prog: message" on stderr and
exits with status 2.
"""
import ast
import sys
import time


def log(msg):
    """A progress line with the time of day, flushed."""
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def fail(prog, msg):
    print(f"{prog}: {msg}", file=sys.stderr)
    sys.exit(2)


def params(defaults, doc="", prog="scene", argv=None):
    """The parameters (yade.params.table): the defaults, replaced by key=value arguments (values
    read as Python literals, otherwise as strings) and, under yade-batch, by the table's line.
    `--help` prints doc and exits 0; an unknown key exits 2 naming the allowed ones."""
    argv = sys.argv[1:] if argv is None else argv
    if "--help" in argv or "-h" in argv:
        print(doc)
        sys.exit(0)
    values = dict(defaults)
    for arg in argv:
        key, sep, value = arg.partition("=")
        if not sep or key not in values:
            fail(prog, f"argument {arg!r}: expected key=value with key in {sorted(values)}")
        try:
            values[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            values[key] = value
    from yade.utils import readParamsFromTable
    readParamsFromTable(noTableOk=True, **values)
    from yade.params import table
    return table


def check(prog, name, value, ok, what):
    """fail() with "name = value: what" unless ok(value) (a TypeError or ValueError counts as not ok)."""
    try:
        good = bool(ok(value))
    except (TypeError, ValueError):
        good = False
    if not good:
        fail(prog, f"{name} = {value!r} is not allowed: {what}")
    return value
