"""Shared pieces of the test drivers that start YADE themselves (test_suffusion, test_checkpoint):
the repository root, the build's Python folder (argv[1] or build/python), a PASS/FAIL printer that
collects failures, and the environment of the YADE processes."""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PYDIR = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else os.path.join(ROOT, "build", "python")
failures = []


def check(name, ok, detail):
    print(f"  {name:62s} {detail}  {'PASS' if ok else 'FAIL'}", flush=True)
    if not ok:
        failures.append(name)


def env(threads="2"):
    """os.environ with the build's Python folder first on PYTHONPATH and OMP_NUM_THREADS set."""
    e = dict(os.environ)
    e["PYTHONPATH"] = PYDIR + (os.pathsep + e["PYTHONPATH"] if e.get("PYTHONPATH") else "")
    e["OMP_NUM_THREADS"] = threads
    return e


def finish(what):
    if failures:
        print("FAILED:", ", ".join(failures))
        sys.exit(1)
    print(f"all {what} checks passed")
