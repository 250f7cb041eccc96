"""The native misuse cases under valgrind (tests/test_misuse.py runs them plain): no invalid
read or write, in the FMI 2.0 and 3.0 builds of every native FMU (the twins and the controller)."""
import shutil

from conftest import REPO
from test_misuse import CASES, NATIVE, extracted, host, real_input, run_case  # noqa: F401 (fixtures)

SUPPRESSIONS = REPO / "tests" / "valgrind.supp"


def test_the_native_cases_run_clean_under_valgrind(host, extracted):
    """Every misuse case on every native FMU, FMI 2.0 and 3.0: no invalid read or write."""
    assert shutil.which("valgrind"), "valgrind is needed (apt-get install valgrind; .ci/run installs it)"
    wrapper = ("valgrind", "--error-exitcode=99", f"--suppressions={SUPPRESSIONS}", "-q")
    for model in NATIVE:
        for version in (2, 3):
            for case in (*CASES, "call_after_error", "reset"):
                needs = CASES[case][1] if case in CASES else None
                if needs is not None and needs(model) is None:
                    continue
                names = [needs(model)] if needs else []
                proc, _, _ = run_case(host, extracted, model, version, case, names, wrapper,
                                      [real_input(model)] if case == "reset" and real_input(model) else [])
                assert proc.returncode == 0, (model, version, case, proc.stderr[-3000:])
