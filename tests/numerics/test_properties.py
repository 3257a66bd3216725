"""Inputs nobody picked: property-based tests with Hypothesis.

* angles: any float, integer or short text is either a valid angle in [0, pi/2] or a
  ValueError naming the parameter; never another exception, never a hang (5 s alarm);
* scenes: one key of a valid scene set to a value of the wrong type or out of range is
  refused with a SceneError naming that key; random valid small scenes run and their
  force ledger closes (per sample with full branching, on average within 5 standard
  errors with branch sampling);
* user laws (positive polynomials and exponentials of theta on random theta_M, D = 2, 3;
  planar polynomials): a0 >= 1, a1 = 1, nu within [1/(D-1), 3/(D-1)], the sampled moments
  within 4 standard errors of the quadrature; nu increasing in theta_M for the built-in
  families.

Example counts are stated per test (10 times more under --full, see conftest).
"""
import math
import signal
from contextlib import contextmanager

import mpmath as mp
import numpy as np
import pytest
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from chainsplit.numerics.angles import parse_angle
from chainsplit.numerics.child_kernel import ChildKernel
from chainsplit.numerics.fastpath import nu_curve
from chainsplit.numerics.laws import LAWS, get_law
from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import SceneError, from_dict
from chainsplit.numerics.moments import moments
from chainsplit.numerics.poisson import nu
from chainsplit.numerics.user_laws import planar_law, symmetric_law
from tests.conftest import examples

pytestmark = pytest.mark.properties


@contextmanager
def alarm(seconds: float):
    """Fail (instead of hanging) if the block takes longer than ``seconds``."""
    def fire(*_):
        raise TimeoutError(f"no answer within {seconds} s")
    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


# angles ------------------------------------------------------------------------------
ANGLE_TEXT = st.text(alphabet="0123456789.eE+-*/() pidegrasx°^", max_size=24)
ANGLES = st.one_of(st.floats(), st.integers(-10 ** 30, 10 ** 30), ANGLE_TEXT, st.text(max_size=12),
                   st.sampled_from(["9**9**9", "1e-99999999", "pi/2", "90deg", "pi/2 - 1e-300", "((1))"]))


@settings(max_examples=examples(400))
@given(ANGLES)
def test_any_angle_is_valid_or_refused_by_name(value):
    with alarm(5.0):
        try:
            ang = parse_angle(value, "theta_max")
        except ValueError as e:
            assert "theta_max" in str(e)
            return
        x = float(ang)
    assert 0.0 <= x <= math.pi / 2 and math.isfinite(x)
    assert not bool(ang.expr < 0) and not bool(ang.expr > sp.pi / 2)   # exactly, not in floats


# scenes ------------------------------------------------------------------------------
def _deg(lo, hi):
    return st.integers(lo, hi).map(lambda d: f"{d}deg")


@st.composite
def valid_scenes(draw):
    kind = draw(st.sampled_from(["frozen", "annealed"]))
    dim = 2 if kind == "frozen" else draw(st.sampled_from([2, 3]))
    width = draw(st.floats(20.0, 150.0))
    src = draw(st.sampled_from(["two-chains", "vertical", "uniform"]))
    small = draw(st.sampled_from(["cutoff", "none"] + (["roulette"] if kind == "annealed" else [])))
    scene = {
        "geometry": {"dim": dim, "width": width, "height": draw(st.floats(5.0, 30.0)),
                     "sides": "absorbing" if kind == "frozen" else draw(st.sampled_from(["absorbing", "periodic"]))},
        "source": {"kind": src, "theta0": draw(_deg(0, 80)), "force": draw(st.floats(0.1, 10.0)),
                   "spacing": draw(st.floats(2.0, width / 2))},
        "medium": {"kind": kind, "defect_density": draw(st.floats(0.01, 0.05)),
                   "defect_radius": draw(st.floats(0.5, 1.5))},
        "splitting": {"law": draw(st.sampled_from(sorted(LAWS))), "theta_max": draw(_deg(1, 70))},
        "effects": {"merging": kind == "frozen" and draw(st.booleans()), "small_forces": small,
                    "cutoff": draw(st.floats(1e-4, 1e-2)), "max_events": 200_000,
                    "branching": "full" if kind == "frozen" else draw(st.sampled_from(["full", "sample"]))},
        "tallies": {"fields": draw(st.booleans()), "field_cells": [draw(st.integers(1, 8)), draw(st.integers(1, 8))],
                    "bottom_bins": draw(st.integers(1, 50))},
    }
    if dim == 3 and scene["splitting"]["law"] == "independent-angles":
        scene["splitting"]["law"] = "symmetric-uniform-cap"
    return scene


# per key: values that are wrong for it whatever the rest of the scene
NUMBER_BAD = ["abc", True, [1.0], float("nan"), float("inf")]
POSITIVE_BAD = NUMBER_BAD + [-1.0, 0.0]
BAD = {
    ("geometry", "dim"): [1, 4, 2.5, "2", True],
    ("geometry", "width"): POSITIVE_BAD, ("geometry", "height"): POSITIVE_BAD,
    ("geometry", "sides"): ["open", 3],
    ("source", "kind"): ["point", None], ("source", "theta0"): ["100deg", -0.5, "abc", True, [1]],
    ("source", "force"): POSITIVE_BAD, ("source", "spacing"): POSITIVE_BAD,
    ("medium", "kind"): ["liquid", 1], ("medium", "defect_density"): POSITIVE_BAD,
    ("medium", "defect_radius"): POSITIVE_BAD,
    ("splitting", "law"): ["nope", 3, "symmetric:theta*x"],
    ("splitting", "theta_max"): ["100deg", -0.1, "abc", True, "1/0"],
    ("effects", "merging"): ["yes", 1], ("effects", "small_forces"): ["drop", 0],
    ("effects", "cutoff"): ["abc", True, -1.0, float("nan")],
    ("effects", "roulette_survival"): ["abc", 0.0, 1.5, -1.0],
    ("effects", "branching"): ["some", 2], ("effects", "max_events"): [10, 1.5, "many", 10 ** 9],
    ("effects", "retries"): [-1, 0.5, "x"],
    ("tallies", "bottom"): ["yes", 1], ("tallies", "bottom_bins"): [0, 2.5, "10", 10 ** 6],
    ("tallies", "fields"): [2, "no"], ("tallies", "field_cells"): [[0, 5], "x", [1], [3, 5000]],
    ("kernel", "kind"): ["anisotropic", 1], ("kernel", "c"): POSITIVE_BAD,
}


@settings(max_examples=examples(150))
@given(valid_scenes(), st.sampled_from(sorted(BAD)), st.data())
def test_a_bad_key_is_refused_by_name(scene, key, data):
    sec, k = key
    value = data.draw(st.sampled_from(BAD[key]))
    scene.setdefault(sec, {})[k] = value
    with alarm(20.0), pytest.raises(SceneError) as e:
        from_dict(scene, "random")
    assert f"{sec}.{k}" in str(e.value) or (k == "law" and "law" in str(e.value)) \
        or (k == "theta_max" and "theta_max" in str(e.value)), (key, value, str(e.value))


@settings(max_examples=examples(40))
@given(valid_scenes(), st.sampled_from(["geometry", "source", "effects", "bogus"]), st.text("abcxyz_", min_size=1,
                                                                                            max_size=8))
def test_an_unknown_key_or_section_is_refused_by_name(scene, sec, key):
    assume(key not in {"sides", "force"})
    scene.setdefault(sec, {})[key] = 1
    with pytest.raises(SceneError, match=f"unknown (key {sec}.{key}|scene section \\[{sec}\\])"):
        from_dict(scene, "random")


@settings(max_examples=examples(10))
@given(valid_scenes(), st.integers(0, 2 ** 32))
def test_valid_small_scenes_run_and_close_their_ledger(scene, seed):
    s = from_dict(scene, "random")
    n = 2 if s.medium.kind == "frozen" else 200
    sm = run(s, n, seed=seed).summary()
    if sm.get("capped_samples"):
        return   # a capped sample's ledger is open by construction (its flux was not followed)
    if s.effects.branching == "full":
        assert sm["ledger_residual"] < 1e-9, sm["ledger_residual"]
    else:   # exact on average only: every component within 5 standard errors
        m, e = np.array(sm["ledger_residual_mean_vec"]), np.array(sm["ledger_residual_mean_vec_error"])
        assert np.all(np.abs(m) <= 5 * e + 1e-12), (m, e)


# user laws ---------------------------------------------------------------------------
COEF = st.floats(0.0, 3.0)


@st.composite
def symmetric_densities(draw):
    c = [draw(st.floats(0.05, 3.0))] + [draw(COEF) for _ in range(3)]
    poly = " + ".join(f"{ck!r}*theta**{k}" for k, ck in enumerate(c))
    return draw(st.sampled_from([poly, f"exp({draw(st.floats(-3, 3))!r}*theta)",
                                 f"({poly})*exp({draw(st.floats(-3, 3))!r}*theta)"]))


def _check_law(law, theta, dim, rng):
    m = moments(law, theta, dim, digits=10)
    r = nu(law, theta, dim, digits=10)
    assert m.a0 >= 1 - 1e-10
    assert 1 / (dim - 1) - 1e-9 <= r.nu <= 3 / (dim - 1) + 1e-9, r.nu
    # a1 = int K (n.n') = 1: the kernel's own quadrature, not the moments'
    k = ChildKernel(law, law.check(theta, dim), dim)
    th = float(law.check(theta, dim))
    a1 = mp.quad(lambda g: k.polar_mp(g) * mp.cos(g), [0, th])
    assert abs(a1 - 1) < 1e-8, a1
    # sampled moments within 4 standard errors of the quadrature
    n = 60_000
    d = np.tile(np.eye(dim)[-1], (n, 1))
    w, kids = law.children(rng, d, th, dim)
    c = kids[:, :, -1]
    np.testing.assert_allclose((w * c).sum(1), 1.0, atol=1e-11)   # force balance, per split
    for sample, exact in ((w.sum(1), float(m.a0)), ((w * c * c).sum(1), float(m.a2))):
        se = sample.std(ddof=1) / math.sqrt(n)
        assert abs(sample.mean() - exact) <= 4 * se + 1e-12, (law.name, theta, sample.mean(), exact, se)


@settings(max_examples=examples(5))
@given(symmetric_densities(), st.integers(5, 85), st.sampled_from([2, 3]), st.integers(0, 2 ** 32))
def test_random_symmetric_laws(density, deg, dim, seed):
    _check_law(symmetric_law("random", density), f"{deg}deg", dim, np.random.default_rng(seed))


@settings(max_examples=examples(3))
@given(st.lists(COEF, min_size=3, max_size=3), st.integers(10, 80), st.integers(0, 2 ** 32))
def test_random_planar_laws(c, deg, seed):
    density = f"1 + {c[0]!r}*theta1 + {c[1]!r}*theta2**2 + {c[2]!r}*theta1*theta2"
    _check_law(planar_law("random", density), f"{deg}deg", 2, np.random.default_rng(seed))


FAMILIES = [(name, dim) for name in sorted(LAWS) for dim in (2, 3)
            if LAWS[name].max_dim is None or dim <= LAWS[name].max_dim]


@settings(max_examples=examples(30))
@given(st.sampled_from(FAMILIES), st.floats(0.01, 1.4), st.floats(1e-3, 0.17))
def test_nu_increases_with_theta_max_for_the_built_in_families(family, lo, gap):
    name, dim = family
    law = get_law(name)
    hi = lo + gap   # below pi/2
    v = nu_curve(law, np.array([lo, hi]), dim)
    assert v[1] > v[0], (name, dim, lo, hi, v)
