"""derive for D = 2..8 and symbolic D, at random (a0, a2) (Hypothesis): the concrete-D
derivation gives the same nu as the symbolic one at that D, and, for D <= 4 (D <= 5 under
--full), the same as the independent explicit-component derivation (``components``)."""
from functools import lru_cache

import pytest
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from chainsplit.theory import components, derive
from chainsplit.theory.kernel import a0, a2
from tests.conftest import EXAMPLES, examples

pytestmark = pytest.mark.properties
D = sp.Symbol("D", positive=True)


@lru_cache(maxsize=None)
def explicit_nu(dim: int):
    return sp.lambdify((a0, a2), components.constitutive_explicit(dim)["nu"])


@settings(max_examples=examples(60))
@given(st.integers(2, 8), st.floats(1.0, 4.0), st.floats(0.05, 0.999))
def test_nu_is_the_same_from_every_derivation(dim, x0, frac):
    x2 = frac * x0
    sym = derive("D").results["poisson"]
    den = sp.denom(sp.together(sym)).subs({D: dim, a0: x0, a2: x2})
    assume(abs(float(den)) > 1e-6)   # away from a pole of nu(a0, a2)
    ref = float(sym.subs({D: dim, a0: x0, a2: x2}))
    got = float(derive(dim).results["poisson"].subs({a0: x0, a2: x2}))
    assert got == pytest.approx(ref, rel=1e-12, abs=1e-12)
    if dim <= (5 if EXAMPLES["scale"] > 1 else 4):
        assert explicit_nu(dim)(x0, x2) == pytest.approx(ref, rel=1e-12, abs=1e-12)
