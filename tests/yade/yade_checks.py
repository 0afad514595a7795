"""The run-and-report loop of the test scripts that run inside YADE (yade -n -x test_*.py):
each test function runs in turn, a crash counts as a failure with its traceback, and the
script exits 0 only when no check failed. Imported with the script's folder put on sys.path
(inside `yade -x`, __file__ names yade itself, sys.argv[0] the script)."""
import sys
import traceback


def run_all(tests, failures, what):
    """Runs each of `tests` (callables; `failures`, the list the checks append the names of
    failed checks to), prints a summary naming `what` and exits."""
    for test in tests:
        name = getattr(test, "__name__", "case")
        print(f"{name}:", flush=True)
        try:
            test()
        except Exception as e:  # a crash is a failure, reported with its traceback
            traceback.print_exc()
            failures.append(f"{name}: {e}")
    if failures:
        print("FAILED:", ", ".join(failures))
        sys.exit(1)
    print(f"all {what} passed")
    sys.exit(0)
