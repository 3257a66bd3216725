"""Split laws: validation, force balance of sampled children, sampled moments vs quadrature."""
import math

import numpy as np
import pytest

from chainsplit.numerics.laws import LAWS, get_law
from chainsplit.numerics.user_laws import symmetric_law
from chainsplit.numerics.moments import moments


@pytest.mark.parametrize("name", sorted(LAWS))
@pytest.mark.parametrize("dim", [2, 3])
def test_children_balance_force(name, dim):
    law = get_law(name)
    rng = np.random.default_rng(11)
    n = 2000
    d = rng.standard_normal((n, dim))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    w, kids = law.children(rng, d, math.radians(40), dim)
    assert w.shape == (n, 2) and kids.shape == (n, 2, dim)
    assert np.all(w > 0)
    np.testing.assert_allclose(np.linalg.norm(kids, axis=2), 1, atol=1e-14)
    np.testing.assert_allclose(np.einsum("ni,nij->nj", w, kids), d, atol=1e-12)
    cos = np.einsum("nij,nj->ni", kids, d)
    assert np.all(cos >= math.cos(math.radians(40)) - 1e-12)


@pytest.mark.parametrize("name,dim", [("symmetric-uniform-angle", 2), ("symmetric-uniform-angle", 3),
                                      ("symmetric-uniform-cap", 3), ("independent-angles", 2)])
def test_sampled_moments_match_quadrature(name, dim):
    # a0 = E[sum w], a2 = E[sum w cos^2]; tolerance 5 standard errors of the sample mean
    law = get_law(name)
    rng = np.random.default_rng(5)
    n = 400_000
    d = np.tile(np.eye(dim)[-1], (n, 1))
    w, kids = law.children(rng, d, math.radians(60), dim)
    c = kids[:, :, -1]
    m = moments(law, "60deg", dim, digits=15)
    for sample, exact in ((w.sum(1), float(m.a0)), ((w * c * c).sum(1), float(m.a2))):
        se = sample.std(ddof=1) / math.sqrt(n)
        assert abs(sample.mean() - exact) < 5 * se, (sample.mean(), exact, se)


def test_split_plane_isotropic_in_2d():
    # The pool mirrors a 2-D split at random only when the law is not symmetric under
    # theta_1 <-> theta_2.  Either way the children must be mirror symmetric about the
    # incoming direction: E[sum_i w_i x_i |x_i|] = 0 (x_i the transverse component).  For
    # an asymmetric law (density ~ theta_1) the first child alone must average to 0 too,
    # which fails without the mirror (by over 100 standard errors, tried by hand).
    # Tolerance: 5 standard errors.
    from chainsplit.numerics.laws import INDEPENDENT, PlanarLaw
    from chainsplit.theory import kernel

    asym = PlanarLaw("asym", density=kernel.theta1,
                     sampler=lambda rng, n, tm: (tm * np.sqrt(1 - rng.random(n)), tm * (1 - rng.random(n))))
    assert INDEPENDENT.exchangeable and not asym.exchangeable
    n = 200_000
    d = np.tile([0.0, 1.0], (n, 1))
    for law in (INDEPENDENT, asym):
        w, kids = law.children(np.random.default_rng(4), d, math.radians(50), 2)
        x = kids[:, :, 0]
        checks = [(w * x * np.abs(x)).sum(1)]
        if law is asym:
            checks.append(w[:, 0] * x[:, 0])
        else:  # not mirrored: the first child is always on the same side
            assert np.all(x[:, 0] <= 0) or np.all(x[:, 0] >= 0)
        for sample in checks:
            se = sample.std(ddof=1) / math.sqrt(n)
            assert abs(sample.mean()) < 5 * se, (law.name, sample.mean(), se)


def test_cap_is_uniform_on_cap_in_3d():
    # P(cos theta > c) is linear in c on [cos theta_M, 1] for a uniform cap
    law = get_law("symmetric-uniform-cap")
    th, _ = law.sample_angles(np.random.default_rng(2), 200_000, math.radians(50), 3)
    c = np.cos(th)
    cm = math.cos(math.radians(50))
    for q in (0.25, 0.5, 0.75):
        level = cm + q * (1 - cm)
        frac = np.mean(c > level)
        assert abs(frac - (1 - q)) < 5 * math.sqrt(q * (1 - q) / c.size)


def test_user_law_sampling_follows_density():
    law = symmetric_law("linear", "theta")  # density proportional to theta
    th, _ = law.sample_angles(np.random.default_rng(3), 100_000, 1.0, 2)
    # E[theta] = 2/3 theta_M for density ~ theta
    assert abs(th.mean() - 2 / 3) < 5 * th.std() / math.sqrt(th.size)


def test_validation():
    law = get_law("symmetric-uniform-angle")
    with pytest.raises(ValueError, match="theta_max"):
        law.check("100deg", 2)
    with pytest.raises(ValueError, match="dim"):
        law.check("10deg", 1)
    with pytest.raises(ValueError, match="law must be one of"):
        get_law("uniform")
    with pytest.raises(ValueError, match="density"):
        symmetric_law("bad", "theta * x")


def test_divergence_per_law():
    assert get_law("symmetric-uniform-angle").diverges_at_half_pi(2)
    assert get_law("symmetric-uniform-cap").diverges_at_half_pi(3)
    assert not get_law("independent-angles").diverges_at_half_pi(2)
    assert not symmetric_law("cos", "cos(theta)").diverges_at_half_pi(2)
    assert symmetric_law("slow", "1/log(1/(pi/2 - theta))").diverges_at_half_pi(2)


@pytest.mark.parametrize("density,theta,what", [
    ("cos(2*theta)", "80deg", "negative, .*decided numerically"),   # negative past 45 deg
    ("1/theta", "45deg", "not integrable at theta = 0 .*decided symbolically"),
    ("log(theta - 1)", "45deg", "complex"),
    ("1/(theta - 1/2)", "1", "NaN or infinite"),
    ("0", "30deg", "zero everywhere .*decided symbolically"),
    ("theta - theta", "30deg", "zero everywhere"),
    ("-1", "30deg", "the constant -1 <= 0"),
    ("1/(1 - theta)", "1", "not integrable at theta = 1"),
])
def test_user_densities_that_are_not_probability_densities_are_refused(density, theta, what):
    law = symmetric_law("mine", density)
    with pytest.raises(ValueError, match=r"law 'mine': its density .* on \[0, .*\] rad: it is " + what):
        law.check(theta, 2)
    with pytest.raises(ValueError, match="law 'mine'"):
        moments(law, theta, 2)


def test_valid_user_densities_pass_the_checks():
    # integrable endpoint singularities and densities vanishing somewhere are allowed
    for density, theta in (("1/sqrt(theta)", "1"), ("theta**2", "1.5"), ("cos(theta)", "pi/2"),
                           ("cos(2*theta)", "40deg"), ("1/sqrt(pi/2 - theta)", "pi/2")):
        assert symmetric_law("ok", density).check(theta, 2)
    from chainsplit.numerics.laws import PlanarLaw
    from chainsplit.theory import kernel
    with pytest.raises(ValueError, match="negative"):
        PlanarLaw("asym", density=kernel.theta1 - 0.3).check("30deg", 2)
    assert PlanarLaw("asym", density=kernel.theta1 + kernel.theta2).check("30deg", 2)
