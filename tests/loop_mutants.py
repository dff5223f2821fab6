"""Mutation testing of a compiled loop stage module with its own unit tests (issue 33,
docs/mutation_testing.md). Not a test module: a script, run by hand.

mutmut does not mutate decorated functions, and every function of ``orbitland_viz/loop``
is a numba stage (``@stage``/``@helper``); with numba on, each mutant would also cost a
compile. This script makes mutmut's own mutants (its operators and its configuration in
``pyproject.toml``, strings off) of one loop module, read with its decorators as comments,
and runs each against the given tests with ``NUMBA_DISABLE_JIT=1`` (the stages as the
plain Python they are written in), in a process forked from one that has imported the
package and the tests once. A mutant is killed when the tests fail or take longer than
``--timeout`` s.

    nice -n 19 .venv/bin/python tests/loop_mutants.py orbitland_viz/loop/supervisor.py \\
        tests/test_loop_stages.py::test_the_lock_needs_the_dwell_and_lets_go_only_past_the_unlock_factor

It prints one line per surviving mutant (the line and the change) and the counts;
``--list`` prints every mutant without running it. The driver's ``@nb.njit(...)`` and
build's ``@functools.lru_cache(...)`` are read as comments too (``build.py`` is plain
Python: the same harness runs it). In the child, every name another module of the package
bound at import to a function, class or record of the mutated module points at the
mutant's (``rebind``): ``simulate``'s ``closed_loop`` is the mutated driver.
"""

from __future__ import annotations

import os

os.environ["NUMBA_DISABLE_JIT"] = "1"   # before numba is imported anywhere

import argparse
import importlib
import re
import signal
import sys
import time
import types
from pathlib import Path

import libcst as cst
from mutmut.mutation.file_mutation import create_mutations, deep_replace

#: the decorators read as comments while mutating (mutmut skips decorated functions): the
#: stages', the driver's own ``nb.njit(...)`` and build's ``functools.lru_cache(...)``
DECORATOR = re.compile(
    r"^(\s*)@(stage|helper|nb\.njit\([^()]*\)|functools\.lru_cache\([^()]*\))\s*$",
    re.MULTILINE)
MARK = "# @@mutant-decorator "


def mutants(path: Path) -> list[tuple[int, str, str, str]]:
    """(line, original, mutated, the whole mutated module source) of each mutant."""
    code = DECORATOR.sub(lambda m: f"{m.group(1)}{MARK}{m.group(2)}", path.read_text())
    module, found, _, _ = create_mutations(str(path), code)
    empty = cst.Module([])
    out = []
    for m in found:
        line = 0 if m.source_span is None else m.source_span.start_line
        src = deep_replace(module, m.original_node, m.mutated_node).code
        src = re.sub(rf"^(\s*){re.escape(MARK)}(.+)$", r"\1@\2", src, flags=re.MULTILINE)
        out.append((line, empty.code_for_node(m.original_node).strip(),
                    empty.code_for_node(m.mutated_node).strip(), src))
    return out


def forget_test_modules(tests: list[str]) -> None:
    """Drop the test modules (and their helpers beside them) that the clean run imported,
    so that the child imports them again after the mutant is in place: a test that binds a
    stage by name (``from orbitland_viz.loop.transverse_state import transverse_state``)
    would otherwise keep calling the unmutated function."""
    dirs = {str(Path("tests").resolve())}
    dirs |= {str(Path(t.split("::")[0]).resolve().parent) for t in tests}
    for name, m in list(sys.modules.items()):
        f = getattr(m, "__file__", None) or ""
        if f and str(Path(f).resolve().parent) in dirs:
            del sys.modules[name]


def _bindable(obj) -> bool:
    """A function, a class or a record (NamedTuple instance): objects that another module
    may hold by name. Numbers are left alone (small ints are shared by every module)."""
    return isinstance(obj, (types.FunctionType, type)) or (
        isinstance(obj, tuple) and hasattr(obj, "_fields"))


def rebind(before: dict, after: dict) -> None:
    """Point every name that another module of the package bound at import
    (``from .loop.driver import closed_loop``, ``from .observer import NO_OBSERVER``) at the
    mutant's object, so that the tests reach the mutant through those modules too."""
    swaps = {id(old): after[name] for name, old in before.items()
             if _bindable(old) and name in after and after[name] is not old}
    if not swaps:
        return
    for name, m in list(sys.modules.items()):
        if not name.startswith("orbitland_viz") or m is None:
            continue
        for attr, val in list(vars(m).items()):
            if id(val) in swaps and _bindable(val):
                setattr(m, attr, swaps[id(val)])


def run_one(module_name: str, path: Path, src: str, tests: list[str], timeout: float) -> str:
    """"killed", "timeout" or "survived"."""
    pid = os.fork()
    if pid == 0:                      # the child: the mutant in place of the module
        import pytest

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        mod = importlib.import_module(module_name)
        before = dict(mod.__dict__)
        exec(compile(src, str(path), "exec"), mod.__dict__)
        rebind(before, mod.__dict__)
        forget_test_modules(tests)
        rc = pytest.main([*tests, "-x", "-q", "-p", "no:cacheprovider"])
        os._exit(int(rc))
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return "survived" if os.waitstatus_to_exitcode(status) == 0 else "killed"
        time.sleep(0.05)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    return "timeout"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("module", type=Path, help="e.g. orbitland_viz/loop/supervisor.py")
    ap.add_argument("tests", nargs="+", help="pytest node ids")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--only", type=int, nargs="*", default=None,
                    help="re-run these mutants only (their numbers as printed)")
    ap.add_argument("--list", action="store_true",
                    help="print every mutant (number, line, change) and run nothing")
    args = ap.parse_args()
    if args.list:
        for k, (line, old, new, _) in enumerate(mutants(args.module), 1):
            print(f"{k}: line {line}: {old!r} -> {new!r}")
        return 0
    sys.path.insert(0, str(Path("tests").resolve()))
    module_name = ".".join(args.module.with_suffix("").parts)
    importlib.import_module(module_name)
    import pytest

    # the clean run, which also imports the test modules and their dependencies
    if pytest.main([*args.tests, "-x", "-q", "-p", "no:cacheprovider"]) != 0:
        print("the tests fail without a mutant")
        return 1
    found = mutants(args.module)
    t0 = time.monotonic()
    counts = {"killed": 0, "timeout": 0, "survived": 0}
    chosen = [(k, m) for k, m in enumerate(found, 1) if args.only is None or k in args.only]
    for k, (line, old, new, src) in chosen:
        result = run_one(module_name, args.module, src, args.tests, args.timeout)
        counts[result] += 1
        if result == "survived":
            print(f"survived {k}: line {line}: {old!r} -> {new!r}", flush=True)
        done = sum(counts.values())
        if done % 25 == 0:
            print(f"progress: {done} of {len(chosen)} checked, {counts}", flush=True)
    n = len(chosen)
    killed = counts["killed"] + counts["timeout"]
    print(f"{args.module}: {n} mutants, {killed} killed ({counts['timeout']} by timeout), "
          f"{counts['survived']} survived: {100 * killed / max(n, 1):.1f} % "
          f"in {time.monotonic() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
