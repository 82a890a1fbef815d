"""The CI regression check (`./suite regress`) as tests: every built solver on the coarse CI scene
against its stored baseline (regression tier, rel-L2 <= 1e-3 per receiver); EFIT against FEM on the
smooth-source block (cross-method tier, 1e-2) and the MPS's convergence towards FEM there."""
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


def test_cross_method_on_the_smooth_block():
    checks = regress.cross_method_checks()
    failed = [c.line() for c in checks if not c.ok]
    print("\n".join(c.line() for c in checks))
    assert len(checks) == 4
    assert not failed, "\n".join(failed)
