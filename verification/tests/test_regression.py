"""The CI regression check (`./suite regress`) as tests: every built solver on the coarse CI scene
against its stored baseline (regression tier, rel-L2 <= 1e-3 per receiver) and the methods'
first arrivals at A against each other (cross-method tier, 1e-2)."""
import pytest

from verification import regress
from verification.runner import METHODS


@pytest.mark.parametrize("method", METHODS)
def test_against_baseline(method):
    if method not in regress.built_methods():
        pytest.fail(f"{method}_solver is not built")
    checks = regress.run_regression([method])
    failed = [c.line() for c in checks if not c.ok]
    assert not failed, "\n".join(failed)


def test_methods_agree_on_first_arrival():
    checks = regress.cross_method_checks(
        "steel_plate_ci",
        {m: regress.run(regress.RunSpec(m, "scenes/steel_plate_ci.toml"), show_progress=False)
         for m in regress.built_methods()})
    assert len(checks) == 3
    failed = [c.line() for c in checks if not c.ok]
    assert not failed, "\n".join(failed)
