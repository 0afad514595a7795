"""Parameters of a scene script: `--help`, key=value arguments when run alone, and YADE's
readParamsFromTable under yade-batch.

    P = cli.params(dict(case=1, scale="quick", out="out/x"), doc=__doc__, prog="suffusion")
    P.case, P.scale, ...

A bad parameter stops the script: cli.fail(prog, message) prints "prog: message" on stderr and
exits with status 2. cli.check and cli.number refuse a boolean, NaN or an infinite value where a
number is expected (Python's comparisons let them pass: True >= 0, inf >= 0).
"""
import ast
import math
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


def _finite_number(value):
    """A number that is not a boolean (True == 1 in Python), NaN or infinite."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return isinstance(value, int) or math.isfinite(value)


def check(prog, name, value, ok, what, allow_bool=False):
    """fail() with "name = value is not allowed: what" unless ok(value) (a TypeError or ValueError
    counts as not ok). A boolean (unless allow_bool), NaN or an infinite number is never ok: each
    passes for a number in Python's comparisons (True >= 0, inf >= 0)."""
    try:
        good = (allow_bool or not isinstance(value, bool)) and \
            not (isinstance(value, float) and not math.isfinite(value)) and bool(ok(value))
    except (TypeError, ValueError, OverflowError):
        good = False
    if not good:
        fail(prog, f"{name} = {value!r} is not allowed: {what}")
    return value


def number(prog, name, value, lo, hi, what, integer=False):
    """value when it is a finite number (not a boolean) in [lo, hi], an integer when integer;
    otherwise fail() naming the parameter, the value and the range."""
    span = f"an integer in [{lo}, {hi}]" if integer else f"a number in [{lo:g}, {hi:g}]"
    return check(prog, name, value,
                 lambda v: _finite_number(v) and (isinstance(v, int) or not integer) and lo <= v <= hi,
                 f"{what}: {span}")
