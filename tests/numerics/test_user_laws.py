"""User laws written as text: specs in Python, scenes and the CLI; planar laws sampled by
rejection; user samplers tested against their densities before use."""
import json
import math

import numpy as np
import pytest

from chainsplit.cli import main
from chainsplit.numerics.laws import get_law
from chainsplit.numerics.moments import moments
from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import SceneError, from_dict
from chainsplit.numerics.user_laws import SamplerError, planar_law


@pytest.mark.parametrize("spec,theta,dim", [("planar:1 + theta1*theta2", "50deg", 2),
                                            ("planar:exp(-theta1) * (1 + theta2**2)", "70deg", 2),
                                            ("symmetric:cos(theta)**2", "60deg", 3)])
def test_sampled_moments_of_user_laws_match_quadrature(spec, theta, dim):
    # the engines' splits (pool rows from the one law object) against mpmath quadrature:
    # a0 = E[w1 + w2], a2 = E[w1 c1^2 + w2 c2^2]; 5 standard errors of the sample mean
    law = get_law(spec)
    rng = np.random.default_rng(8)
    n = 400_000
    d = np.tile(np.eye(dim)[-1], (n, 1))
    w, kids = law.children(rng, d, float(law.check(theta, dim)), dim)
    c = kids[:, :, -1]
    m = moments(law, theta, dim, digits=15)
    for sample, exact in ((w.sum(1), float(m.a0)), ((w * c * c).sum(1), float(m.a2))):
        se = sample.std(ddof=1) / math.sqrt(n)
        assert abs(sample.mean() - exact) < 5 * se, (spec, sample.mean(), exact, se)


def test_rejection_sampler_follows_an_asymmetric_density():
    # density 1 + 3 theta1 on [0, 1]^2: E[theta1] = (1/2 + 1) / (1 + 3/2) = 0.6, E[theta2] = 1/2
    law = planar_law("tilted", "1 + 3*theta1")
    a, b = law.sample_angles(np.random.default_rng(2), 200_000, 1.0, 2)
    for x, exact in ((a, 0.6), (b, 0.5)):
        assert abs(x.mean() - exact) < 5 * x.std() / math.sqrt(x.size)
    assert not law.exchangeable


def test_user_samplers_are_tested_against_their_density():
    good = planar_law("ok", "theta1 + theta2",
                      sampler=lambda rng, n, t: planar_law("ref", "theta1 + theta2").sampler(rng, n, t))
    assert good.check("40deg", 2)
    wrong = planar_law("uniform-sampler", "theta1 + theta2",
                       sampler=lambda rng, n, t: (t * rng.random(n), t * rng.random(n)))
    with pytest.raises(SamplerError, match=r"law 'uniform-sampler': its sampler does not draw from its density "
                                           r"on \[0, 0.698132\]\^2 rad: <theta.*standard errors; the rule is 5"):
        wrong.check("40deg", 2)
    outside = planar_law("wide", "1", sampler=lambda rng, n, t: (2 * t * rng.random(n), t * rng.random(n)))
    with pytest.raises(SamplerError, match="outside"):
        outside.check("40deg", 2)
    shaped = planar_law("short", "1", sampler=lambda rng, n, t: (rng.random(3), rng.random(3)))
    with pytest.raises(SamplerError, match="shape"):
        shaped.check("40deg", 2)
    broken = planar_law("raises", "1", sampler=lambda rng, n, t: 1 / 0)
    with pytest.raises(SamplerError, match="sampler failed: ZeroDivisionError"):
        broken.check("40deg", 2)


@pytest.mark.parametrize("spec,word", [
    ("symmetric:cos(2*theta)", "negative"),            # at 80 deg
    ("planar:theta1 - 1", "negative"),
    ("planar:1/(theta1*theta2)", "not integrable|NaN or infinite|unbounded"),
    ("symmetric:theta*x", "symbols"),
    ("symmetric:(", "cannot be read"),
    ("symmetric:9**9**9", "more than 1000 digits"),
    ("gaussian:theta", "symmetric:<density of theta>"),
])
def test_bad_user_laws_are_refused_in_scenes_and_cli(spec, word, capsys):
    with pytest.raises(SceneError, match=word):
        from_dict({"splitting": {"law": spec, "theta_max": "80deg"}}, "bad")
    assert main(["nu", "--law", spec, "--theta-max", "80deg"]) == 2
    assert "error" in capsys.readouterr().err


def test_user_law_in_a_scene_and_on_the_command_line(tmp_path, capsys):
    spec = "planar:1 + theta1*theta2"
    s = from_dict({"geometry": {"width": 120.0, "height": 40.0}, "splitting": {"law": spec, "theta_max": "45deg"},
                   "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-4}}, "user")
    r = run(s, 4, seed=1)
    assert r.summary()["scene"]["splitting"]["law"] == spec
    assert abs(r.summary()["ledger_residual"]) < 1e-10
    assert main(["nu", "--law", spec, "--theta-max", "45deg", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["law"] == spec and abs(float(rec["nu"]) - float(get_law(spec).check("45deg") and
                                      __import__("chainsplit").numerics.nu(spec, "45deg").nu)) < 1e-14
