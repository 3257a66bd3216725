"""The whole derivation as one object: ordered steps, each a SymPy result with prose.

``derive()`` (symbolic D) and ``derive(2)``, ``derive(3)`` run the modules of this
package in order and collect their results; the work is cached per dimension.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import sympy as sp

from . import elastic_layer, elasticity, flamant, hierarchy, kernel, merging, merging_hydro, scale_free, sphere
from .indices import D


@dataclass(frozen=True)
class Step:
    """One displayed result of the derivation.

    Attributes
    ----------
    key : str       machine name
    title : str     one sentence of prose (Markdown; math between $ signs, in LaTeX)
    lhs, rhs : sympy expressions, displayed as ``lhs = rhs``
    note : str      where the paper is ambiguous or wrong, with the evidence ('' if not)
    collect : tuple of sympy expressions
        terms to group the display by (the value is unchanged), e.g. (sigma_ab, delta_ab p)
    as_printed : bool
        display ``rhs`` as it was written (the paper's formula), not rearranged
    """

    key: str
    title: str
    lhs: sp.Expr
    rhs: sp.Expr
    note: str = ""
    collect: tuple = ()
    as_printed: bool = False


@dataclass(frozen=True)
class Derivation:
    """All steps and the headline results, for one dimension (an int or the symbol D)."""

    dim: sp.Expr
    steps: tuple[Step, ...]
    results: dict = field(default_factory=dict)

    def step(self, key: str) -> Step:
        for s in self.steps:
            if s.key == key:
                return s
        raise KeyError(key)


def parse_dim(dim) -> sp.Expr:
    """Validate a dimension: an integer >= 2, or the symbol D (``None``/``'D'``).

    Raises
    ------
    ValueError
        Naming the parameter, the value and the allowed range.
    """
    if dim is None or (isinstance(dim, str) and dim.strip() == "D") or dim is D:
        return D
    try:
        if isinstance(dim, float) and not dim.is_integer():
            raise ValueError
        val = int(str(dim).strip()) if not isinstance(dim, (int, float)) else int(dim)
    except (TypeError, ValueError):
        raise ValueError(f"dim must be an integer >= 2 or the symbol 'D', got {dim!r}") from None
    if val < 2:
        raise ValueError(f"dim must be an integer >= 2 or the symbol 'D', got {val}")
    return sp.Integer(val)


A2_NOTE = (r"The paper writes $a_2 = \langle\cos^2\theta\rangle$. Its own definition "
           r"$a_2 = \int dn\, \Psi\, (n\cdot n')$ with the force-weighted kernel gives, for the symmetric "
           r"split with $f_i = f/(2\cos\theta)$, $\sum_i w_i \cos^2\theta = \cos\theta$: "
           r"$a_2 = \langle\cos\theta\rangle$ over the law of $\theta$. Only this reading gives the "
           r"weak-scattering limit $\nu \to (D+5)/((D+3)(D-1))$: with $\langle\cos^2\theta\rangle$ one "
           r"would have $1 - a_2 \approx 2 (a_0 - 1)$ as $\theta_M \to 0$ and the limit "
           r"$(2D+7)/((2D+5)(D-1))$ instead.")
BOUND_NOTE = (r"The paper says $\nu \ge 1/(D-1)$ 'violates the thermodynamical bound "
              r"$\nu \le 1/(D-1)$'. The bound of classical isotropic elasticity (positive bulk "
              r"and shear moduli) is $-1 \le \nu \le 1/(D-1)$, i.e. 1/2 in 3-D and 1 in 2-D; the "
              r"chain model gives $1/(D-1) \le \nu \le 3/(D-1)$, with equality to the classical "
              r"bound only when $\alpha = a_0 - 1 = 0$. It is the derived $\Lambda/M < -2/D$ (a "
              r"negative effective bulk modulus for positive shear modulus) that violates it.")
GAMMA_NOTE = (r"The paper writes $\Gamma$ with $(1 - \delta)$ factors and says repeated indices "
              r"are not summed there; this is the same tensor as $K_1$ times the sum over "
              r"pairings (checked component by component for $D = 2, 3, 4$ in the tests).")
SIGN_NOTE = (r"$\Lambda/M$ and the prefactor of the constitutive law are negative ($B - 1 < 0$): "
             r"$J$ plays the displacement up to a negative factor, since stresses here are "
             r"compressive-positive. Only the ratio $\Lambda/M$ is meaningful.")


def _sub(e, dim):
    return sp.simplify(e.subs(D, dim)) if dim != D else e


def derive(dim=None) -> Derivation:
    """Run the derivation for ``dim`` (int >= 2) or symbolic D (``None``/'D').

    The symbolic-D derivation takes a few seconds and is cached; a concrete dimension
    substitutes into it (also cached).
    """
    return _derive(parse_dim(dim))


#: the headline results, each derived on demand (``result``) from the modules that derive it
RESULTS = {
    "dim": lambda: D,
    "K1": lambda: sphere.gamma_tensor()["K1"], "K2": lambda: sphere.gamma_tensor()["K2"],
    "A": lambda: kernel.scattering_tensor()["A"], "B": lambda: kernel.scattering_tensor()["B"],
    "pressure": elasticity.pressure, "Lambda": lambda: elasticity.lame()["Lambda"],
    "M": lambda: elasticity.lame()["M"], "lame_ratio": lambda: elasticity.lame()["ratio"],
    "poisson": elasticity.poisson, "poisson_alpha_beta": elasticity.poisson_alpha_beta,
    "poisson_bounds": lambda: [elasticity.bounds()["lower"], elasticity.bounds()["upper"]],
    "bounds_proven": lambda: elasticity.bounds()["proven_nonnegative"],
    "weak_limit": lambda: elasticity.limits()["weak"], "strong_limit": lambda: elasticity.limits()["strong"],
    "merging_fixed_point": merging.fixed_point, "merging_fractions": lambda: list(merging.fractions()),
    "merging_bounded_efficiency": merging.bounded_efficiency,
}


def result(key: str, dim=None):
    """One headline result of the derivation (a key of :data:`RESULTS`) for ``dim`` (int >= 2)
    or symbolic D, derived alone: what numerical code needs (``poisson_alpha_beta``, the
    limits), without the steps only the document shows.

    Equal to ``derive(dim).results[key]``, which is built from it.  Cached.

    Raises
    ------
    KeyError
        For a key that is not a headline result (the message lists them).
    """
    if key not in RESULTS:
        raise KeyError(f"key must be one of {', '.join(RESULTS)}; got {key!r}")
    val = _result(key, parse_dim(dim))
    return list(val) if isinstance(val, list) else val   # the cached list stays unchanged


def results(dim=None) -> dict:
    """Every headline result for ``dim``, as ``derive(dim).results`` has them (a new dict)."""
    return {key: result(key, dim) for key in RESULTS}


@lru_cache(maxsize=None)
def _result(key: str, dim: sp.Expr):
    if dim == D:
        return RESULTS[key]()
    if key == "dim":
        return dim
    val = _result(key, D)
    if isinstance(val, list):
        return [_sub(v, dim) for v in val]
    return _sub(val, dim) if isinstance(val, sp.Basic) else val


@lru_cache(maxsize=None)
def _derive(dim: sp.Expr) -> Derivation:
    if dim != D:
        return _concrete(dim)
    st = []
    for kk in (1, 2, 3):
        st.append(Step(f"sphere_{2*kk}", rf"Rank-{2*kk} sphere moment: isotropy makes "
                       rf"$\langle n_{{a_1}} \cdots n_{{a_{{{2*kk}}}}} \rangle$ a sum over the pairings of the "
                       rf"indices into Kronecker deltas with one coefficient $c_{kk}$, fixed by the normalization "
                       rf"$\langle (n\cdot n)^{kk} \rangle = 1$.",
                       sp.Symbol(f"c_{kk}"), sphere.moment_coefficient(kk)))
    g = sphere.gamma_tensor()
    st.append(Step("K1", r"The fourth moment $\Gamma_{abcd} = \langle n_a n_b n_c n_d\rangle = K_1 (\delta_{ab}"
                   r"\delta_{cd} + \delta_{ac}\delta_{bd} + \delta_{ad}\delta_{bc})$; $K_1$ is its component "
                   r"$\Gamma_{1122}$.", sp.Symbol("K_1"), g["K1"], GAMMA_NOTE))
    st.append(Step("K2", r"Its diagonal component $K_2 = \Gamma_{1111}$ (three pairings contribute).",
                   sp.Symbol("K_2"), g["K2"]))
    sym, ind = kernel.symmetric_split(), kernel.independent_split()
    for s in (sym, ind):
        who = "Symmetric split (both children at $\\pm\\theta$)" if s is sym else \
            "Independent split (children at $\\theta_1$, $-\\theta_2$, drawn independently)"
        st.append(Step(f"balance_{s.name}", f"{who}: the child forces $w_i = f_i/f$ solved from force balance "
                       r"$f\, n' = \sum_i f_i\, n_i$.", sp.Tuple(*sp.symbols("w1 w2")),
                       sp.Tuple(*s.weights)))
        st.append(Step(f"a1_{s.name}", f"{who}: $a_1 = \\sum_i w_i\\, (n_i\\cdot n')$, equal to 1 by force "
                       "balance.", kernel.a1, sp.simplify(s.moment_integrand(1))))
    st.append(Step("a2_symmetric", r"Symmetric split: the integrand of $a_2$ is $\sum_i w_i \cos^2\theta$.",
                   kernel.a2, sp.simplify(sym.moment_integrand(2)), A2_NOTE))
    st.append(Step("alpha_integrand", r"Independent split: $\alpha = a_0 - 1 = E[\sum_i w_i (1 - \cos\theta_i)]$ "
                   r"(this uses $a_1 = 1$), written without cancellation for small angles.",
                   kernel.alpha, ind.alpha_integrand()))
    st.append(Step("beta_integrand", r"Independent split: $\beta = 1 - a_2 = E[\sum_i w_i \cos\theta_i "
                   r"(1 - \cos\theta_i)]$, also without cancellation.", kernel.beta, ind.beta_integrand()))
    sc = kernel.scattering_tensor()
    st.append(Step("A", r"The scattering tensor $\int dn\, n_a n_b\, \Psi/(n\cdot n') = A\,\delta_{ab} + "
                   r"B\, n'_a n'_b$ (any isotropic split law): its trace gives $D A + B = a_0$, its contraction "
                   r"with $n' n'$ gives $A + B = a_2$, so", sp.Symbol("A"), sc["A"]))
    st.append(Step("B", r"and the coefficient of $n'_a n'_b$ is", sp.Symbol("B"), sc["B"]))
    eqs = [hierarchy.moment_equation(kk) for kk in (0, 1, 2)]
    titles = [r"Zeroth moment of the Schwarzschild-Milne equation (exact): the growth of the force "
              r"density $p$ at each split.",
              r"First moment (exact), for a general $a_1$:",
              r"Second moment with the closure $a F = p + D\, n\cdot J$ ($c_1 = D$ solved from "
              r"$\langle n F\rangle$), grouped by $\sigma_{ab}$ and $\delta_{ab}\, p$."]
    coll = [(), (sp.Symbol("J_a"), sp.Symbol("F0_a")), (sp.Symbol("sigma_ab"), sp.Symbol("delta_ab") * sp.Symbol("p"))]
    for kk, (eq, ttl) in enumerate(zip(eqs, titles)):
        st.append(Step(f"moment_{kk}", ttl, eq.lhs, eq.rhs, collect=coll[kk]))
        if kk == 1:   # the cancellation the paper relies on, shown rather than said
            dsig = sp.Symbol("divsigma_a")
            eqb = sp.solve(sp.Eq(eq.lhs, eq.rhs).subs(kernel.a1, 1), dsig)[0]
            st.append(Step("equilibrium", r"With $a_1 = 1$ (force balance at every split, both laws above) "
                           r"the $J_a$ terms cancel, leaving equilibrium with the body force $F_0$:",
                           dsig, eqb))
    e3 = hierarchy.moment_equation(2, harmonics=3)
    st.append(Step("footnote", r"Adding the next harmonic $c_2\, Q_{jk} n_j n_k$ ($c_2 = (D+2)/2$ solved from "
                   r"$\langle n n F\rangle = \sigma/(a D)$) leaves the closed equation unchanged: the "
                   r"difference of the two is",
                   sp.Symbol("Delta"), sp.simplify((e3.lhs - e3.rhs) - (eqs[2].lhs - eqs[2].rhs)),
                   "Confirms the paper's footnote. The rank-3 harmonic does change it "
                   r"(adds terms in $\nabla\cdot T$)."))
    st.append(Step("pressure", r"The force density $p$ from the zeroth moment.", sp.Symbol("p"),
                   elasticity.pressure()))
    st.append(Step("constitutive", r"$\sigma_{ab}$ from the closed second moment with $p$ eliminated: an "
                   r"isotropic elastic law in the gradients of $J$, which plays the displacement.",
                   sp.Symbol("sigma_ab"), elasticity.constitutive(),
                   collect=(sp.Symbol("delta_ab") * sp.Symbol("divJ"), sp.Symbol("gradJ_ab"),
                            sp.Symbol("gradJ_ba"))))
    lm = elasticity.lame()
    st.append(Step("lame_Lambda", r"Identification with $\sigma_{ab} = \Lambda\, \delta_{ab}\, \nabla\cdot J + "
                   r"M (\partial_a J_b + \partial_b J_a)$: the coefficient $\Lambda$,",
                   sp.Symbol("Lambda"), lm["Lambda"], SIGN_NOTE))
    st.append(Step("lame_M", r"and the coefficient $M$ (the two gradient terms share it, as isotropy requires).",
                   sp.Symbol("M"), lm["M"]))
    st.append(Step("lame_ratio", r"$\Lambda/M$, the only meaningful combination ($J$ is defined up to a "
                   r"factor).", sp.Symbol("Lambda") / sp.Symbol("M"), lm["ratio"]))
    st.append(Step("poisson", r"The Poisson ratio from a uniaxial stress state in $D$ dimensions, "
                   r"$\nu = \Lambda/((D-1)\Lambda + 2 M)$.", sp.Symbol("nu"), elasticity.poisson()))
    st.append(Step("poisson_paper", r"The paper's printed formula for $\nu$, typed in only to be compared:",
                   sp.Symbol("nu_paper"), elasticity.paper_poisson(), as_printed=True))
    st.append(Step("poisson_paper_difference", r"The derived $\nu$ minus the paper's printed formula "
                   r"(simplified):", sp.Symbol("Delta_nu"),
                   sp.simplify(elasticity.poisson() - elasticity.paper_poisson())))
    st.append(Step("poisson_alpha_beta", r"The same $\nu$ in $\alpha = a_0 - 1$, $\beta = 1 - a_2$: no $0/0$ at "
                   r"weak scattering, where both vanish.", sp.Symbol("nu"), elasticity.poisson_alpha_beta()))
    b = elasticity.bounds()
    st.append(Step("lower_bound", r"$\nu - 1/(D-1)$: nonnegative for $\alpha, \beta \ge 0$.",
                   sp.Symbol("nu") - 1 / (D - 1), b["nu_minus_lower"], BOUND_NOTE))
    st.append(Step("upper_bound", r"$3/(D-1) - \nu$: nonnegative for $\alpha, \beta \ge 0$.",
                   3 / (D - 1) - sp.Symbol("nu"), b["upper_minus_nu"]))
    lim = elasticity.limits()
    st.append(Step("weak_limit", r"Weak scattering: $\alpha, \beta \to 0$ with $\alpha/\beta \to 1$ ($\nu$ is "
                   r"homogeneous of degree 0 in $\alpha, \beta$).", sp.Symbol("nu_weak"), lim["weak"]))
    st.append(Step("strong_limit", r"Strong scattering: $a_0 \to \infty$.", sp.Symbol("nu_strong"),
                   lim["strong"]))
    st.extend(_merging_steps())
    st.extend(_merging_hydro_steps())
    st.extend(_flamant_steps())
    st.extend(_elastic_layer_steps())
    st.extend(_scale_free_steps())
    return Derivation(D, tuple(st), results(D))


MERGING_NOTE = ("The paper gives no theory of its merging network; these steps are this package's mean-field "
                "theory (docs/physics.md §9), held against the frozen model in the paper check "
                "merging_theory.")


def _merging_steps() -> list[Step]:
    """The mean-field theory of the frozen network with merging (``merging.py``)."""
    g = merging
    mu = g.mu
    return [
        Step("merge_outputs", r"Merging, mean field: the number $m$ of chains reaching a defect is Poisson with mean "
             r"$\mu = \sigma \Lambda$ (cross-section $\sigma$, chain length per volume $\Lambda$); a defect "
             r"emits none ($m = 0$), two ($m = 1$, a split) or one ($m \ge 2$, a merge), on average",
             sp.Function("g")(mu), g.outputs(), MERGING_NOTE),
        Step("merge_balance", r"Chains created minus chains ended per defect ($E[m] = \mu$ end there):",
             sp.Function("g")(mu) - mu, g.balance()),
        Step("merge_fixed_point", r"Its nonzero root: the steady population, whatever the split law, the density "
             r"and the dimension.", sp.Symbol("mu_star"), g.fixed_point()),
        Step("merge_stability", r"The balance's slope there is negative: a perturbed population returns to "
             r"$\mu^*$ (at $\mu = 0$ it is $+1$: the linear theory's growth).",
             sp.Symbol("g_prime_star"), g.stability()),
        Step("merge_fractions", r"Free, splitting and merging defects at $\mu^*$:",
             sp.Tuple(*sp.symbols("P_free P_split P_merge")), g.fractions()),
        Step("merge_incoming", r"Chains meeting at a merging defect, on average ($E[m \mid m \ge 2]$ at $\mu^*$):",
             sp.Symbol("m_merge"), g.mean_incoming()),
        Step("merge_density", r"The steady chain length per unit volume, $\Lambda^* = \mu^*/\sigma$:",
             sp.Symbol("Lambda_star"), g.chain_density()),
        Step("merge_relaxation", r"A laterally uniform population approaches $\mu^*$ as $e^{-z/\ell}$, "
             r"$c_z = \langle |n_z| \rangle$ of the chains:", sp.Symbol("ell"), g.relaxation_length()),
        Step("merge_growth", r"The zeroth moment with merging, $\nabla\cdot J = \gamma\, p/\lambda$: a chain "
             r"alone at a defect splits (gain $a_0 - 1$), else it merges and keeps the share $\eta$ of its force "
             r"(the force-weighted $|\sum f_i| / \sum |f_i|$). Merging conserves the force vector, so the first "
             r"moment (equilibrium) is unchanged; the second moment needs the pair distribution of merging forces "
             r"and does not close in $p$, $J$, $\sigma$ alone.", sp.Symbol("gamma"), g.growth()),
        Step("merge_efficiency", r"A bounded force density ($\gamma = 0$ at $\mu^*$) requires the merging "
             r"efficiency", sp.Symbol("eta_star"), g.bounded_efficiency()),
        Step("merge_uniform", r"That bounded state is uniform ($\nabla\cdot J = 0$ at constant $p$). Without "
             r"gradients the linear theory's closed second moment makes the stress isotropic, "
             r"$\sigma_{xx} = \sigma_{zz}$; the mean field's uniform deep state has $\sigma_{xx}/\sigma_{zz} = "
             r"0.155 \pm 0.004$ at $\theta_M = 30^\circ$ (measured on its deterministic solution, "
             r"docs/physics.md §9), so merging's own term in the second moment is anisotropic.",
             sp.Symbol("sigma_ab") / sp.Symbol("p"), g.uniform_stress()),
    ]


def _merging_hydro_steps() -> list[Step]:
    """The large-scale limit of the mean field with merging (``merging_hydro.py``)."""
    h = merging_hydro
    sig, _ = h.family_stress(2)
    fa = h.friction_angle()
    return [
        Step("hydro_family", r"The large-scale limit. The equation is invariant under rotations (isotropic split "
             r"law, merges along the vector sum) and, without cutoff, under a common scaling of the forces; so the "
             r"uniform state turned by $\phi$ and scaled by $p$ is again a uniform state, with stress "
             r"$p\,[K\,\delta_{ab} + (1 - K)\,e_a e_b]$ ($K = \sigma_{xx}/\sigma_{zz}$ of the state with a "
             r"vertical axis $e$). The force vector is conserved, so its flux is the only slow field; at scales "
             r"long against $\lambda$ the stress is that of the local uniform state (the closure's first order). "
             r"In two dimensions:", sp.Symbol("sigma_ab"), sig),
        Step("hydro_linear", r"To first order about the vertical state ($p \to p + \delta p$, small $\phi$): "
             r"$\sigma_{xx} = K \sigma_{zz}$ and $\sigma_{xz} = p (1 - K) \phi$.", sp.Symbol("sigma_ab"),
             h.linear_stress(2)),
        Step("hydro_dispersion", r"Force balance $\partial_b \sigma_{ab} = 0$ for a disturbance "
             r"$e^{i k x + s z}$: the roots $s$ (the same pair in every dimension $D$, with $s = 0$ for each "
             r"further transverse direction when $D \ge 3$). Imaginary: the limit is hyperbolic, disturbances "
             r"travel along $dx/dz = \pm\sqrt{K}$.", sp.Symbol("s"), sp.Tuple(*h.dispersion(2))),
        Step("hydro_wave", r"Equivalently, $\sigma_{xz}$ eliminated from the two balances: a wave equation for "
             r"$\sigma_{zz}$ with $z$ as time (the form of the oriented-stress-linearity models).",
             sp.Symbol("W"), h.wave_equation()),
        Step("hydro_mohr_coulomb", r"A fixed ratio $K$ of the principal stresses is the Mohr-Coulomb condition with "
             r"friction angle $\sin\varphi = (1 - K)/(1 + K)$, whose characteristics make $\pi/4 - "
             r"\varphi/2$ with the major axis: their squared slope $c^2 = \tan^2(\pi/4 - \varphi/2)$, from "
             r"$\tan(\varphi/2)$, is",
             sp.Symbol("c", positive=True) ** 2, fa["slope_squared"]),
        Step("hydro_no_point_solution", r"About a point, the local uniform state whose axis makes the angle $\psi$ "
             r"with the radius has the hoop stress below, at least $K p$. A scale-free response to a point load on a "
             r"surface free of traction has $\sigma_{\theta\theta} = 0$ at every angle (steps scale_free_*), so "
             r"with $K > 0$ the Euler limit has no point-load solution on an empty layer: that response keeps the "
             r"length $\lambda$ at every depth.", sp.Symbol("sigma_thetatheta") / sp.Symbol("p"),
             h.hoop_stress()[0]),
        Step("hydro_overload", r"The next order broadens each mode: $s = \pm i c k - D_h k^2$ ($c$ and $D_h$ "
             r"measured on the linearized kinetic operator, numerics.transport.merging_modes; the first order says "
             r"$c = \sqrt{K}$). A unit point overload on a loaded layer then spreads as two Gaussians at $x = \pm "
             r"c z$ of variance $2 D_h z$:", sp.Function("G")(h.x, h.z), h.overload_profile()),
        Step("hydro_crossover", r"One peak at $x = 0$ above the depth where its curvature there changes sign, two "
             r"below it:", sp.Symbol("z_star"), h.crossover_depth()),
        Step("hydro_delay", r"That overload is in local equilibrium from the start. One that is not (a single "
             r"chain: $\sigma_{xx} = 0$ where the state has $K \sigma_{zz}$) relaxes a lateral-stress deficit "
             r"$\Delta = c^2 \sigma_{zz} - \sigma_{xx}$ over a few $\lambda$. Force balance is exact, "
             r"$\partial_z^2 \sigma_{zz} = \partial_x^2 \sigma_{xx}$, so each mode obeys $\hat\sigma'' + c^2 k^2 "
             r"\hat\sigma = k^2 \hat\Delta$ from $\hat\sigma(0) = 1$, $\hat\sigma'(0) = 0$. Beyond the "
             r"relaxation, to first order in $k$ of each coefficient ($I_1 = \int_0^\infty \Delta\,dz$, "
             r"$M_1 = \int_0^\infty z \Delta\,dz$):", sp.Symbol("sigma_hat"), h.relaxation_delay()["far"]),
        Step("hydro_delay_match", r"Matched to $e^{-k^2 V_0/2} \cos(c k (z - z_0))$: the peaks lag $\pm c z$ by "
             r"$z_0$ and start with variance $V_0$ $(z_0, V_0)$:", sp.Tuple(h.z0, h.V0),
             sp.Tuple(h.relaxation_delay()["z0"], h.relaxation_delay()["V0"])),
        Step("hydro_delay_crossover", r"The centre of $\tfrac12[N(x; c(z - z_0), 2 D_h z + V_0) + N(x; -c(z - z_0), "
             r"2 D_h z + V_0)]$ turns from a maximum into a minimum at (measured against the linearized equation's "
             r"whole response, numerics.transport.merging_overload):", sp.Symbol("z_split"),
             h.delayed_crossover_depth()),
    ]


def _flamant_steps() -> list[Step]:
    """The elastic half-plane under a point load (``flamant.py``): the paper's G_e, derived."""
    fl = flamant
    s, pol, chk = fl.stress(), fl.polar(), fl.checks()
    return [
        Step("flamant_airy", r"The elastic reference (two dimensions): a point force $P$ on an isotropic "
             r"half-plane. An Airy function $\phi$ gives $\sigma_{xx} = \partial_z^2\phi$, "
             r"$\sigma_{zz} = \partial_x^2\phi$, $\sigma_{xz} = -\partial_x\partial_z\phi$ (compression "
             r"positive, $z$ down), in equilibrium for any $\phi$; compatibility, for every $\nu$, is "
             r"$\nabla^4\phi = 0$. The candidate ($\theta$ from the downward vertical):",
             sp.Symbol("phi"), fl.airy()),
        Step("flamant_checks", r"It is biharmonic, leaves the surface free of traction away from the load, carries "
             r"$P$ through every depth, and its stress has zero determinant (each expression below vanishes):",
             sp.Tuple(*sp.symbols("biharmonic surface_zz surface_xz force_minus_P det_sigma")),
             sp.Tuple(*chk.values())),
        Step("flamant_stress", r"Its stress $(\sigma_{xx}, \sigma_{zz}, \sigma_{xz})$:",
             sp.Tuple(*sp.symbols("sigma_xx sigma_zz sigma_xz")), sp.Tuple(*s.values())),
        Step("flamant_polar", r"About the load point it is radial for every $\nu$, "
             r"$(\sigma_{rr}, \sigma_{\theta\theta}, \sigma_{r\theta})$: a chain network, whose stress "
             r"$\sum f\, n n$ is positive semi-definite, has it only where its chains line up with the radius "
             r"(paper check radial_stress).",
             sp.Tuple(*sp.symbols("sigma_rr sigma_thetatheta sigma_rtheta")), sp.Tuple(*pol.values())),
        Step("flamant_profile", r"The vertical stress at depth $h$ per unit force: the paper's $G_e$.",
             sp.Function("G_e")(fl.x, fl.h), fl.bottom_profile()),
    ]


def _elastic_layer_steps() -> list[Step]:
    """An elastic layer on a rigid base (``elastic_layer.py``): the one point response that shows nu."""
    el = elastic_layer
    g, _ = el.general_mode()
    chk = el.checks()
    return [
        Step("layer_mode", r"A half-plane's stress is the same for every $\nu$, so it cannot show one; a layer of "
             r"thickness $h$ on a rigid base can. Under a surface pressure $\cos kx$ its Airy function is "
             r"$\phi = \cos(kx)\, g(z)$, and $\nabla^4\phi = 0$ is an ordinary equation for $g$, solved:",
             sp.Function("g")(el.z), g),
        Step("layer_transfer_bonded", r"Displacements from the planar Hooke law ($e_{xx} = (\sigma_{xx} - \nu "
             r"\sigma_{zz})/E$, $e_{xz} = (1+\nu)\sigma_{xz}/E$); the surface loaded without shear, the base "
             r"bonded ($u_x = u_z = 0$ at $z = h$). The base pressure per unit surface pressure, $q = kh$:",
             sp.Function("T_bonded")(el.q, el.nu), el.transfer("bonded")),
        Step("layer_transfer_smooth", r"The same on a smooth base ($u_z = 0$, no shear at $z = h$): free of $\nu$, "
             r"as Michell's theorem says of a body loaded by tractions alone (mirrored about the base, it is one):",
             sp.Function("T_smooth")(el.q), el.transfer("smooth")),
        Step("layer_checks", r"Checks (each vanishes): the displacements compatible for every mode, $T(0) = 1$ on "
             r"both bases (the load reaches the base), and $\partial T_{smooth}/\partial\nu$. The measured "
             r"profiles are far from any such layer and close to $G_e$: the bottom of the network is a depth of a "
             r"half-plane, not a rigid base (paper check fig5_width; docs/physics.md §11).",
             sp.Tuple(*sp.symbols("compatibility T0_bonded T0_smooth dTsmooth_dnu")), sp.Tuple(*chk.values())),
    ]


def _scale_free_steps() -> list[Step]:
    """Why the elastic field is radial (``scale_free.py``): any scale-free point response is."""
    sf = scale_free
    names = sp.Tuple(*(sp.Symbol(n) for n in sf.NAMES[1:]))
    g, rad = sf.general(), sf.radial()
    return [
        Step("scale_free_equilibrium", r"Radial stress is not special to elasticity. With no length of its own, a "
             r"medium's point response can only be $\sigma = (P/r)\, s(\theta)$. Equilibrium "
             r"$\nabla\cdot\sigma = 0$, taken to polar coordinates by the chain rule, times $r^2$ along "
             r"$(e_r, e_\theta)$; $s_{rr}$ drops out:",
             sp.Tuple(*(sp.Symbol(rf"r^{{2}} e_{{{e}}}\cdot\nabla\cdot\sigma") for e in ("r", r"\theta"))),
             sp.Tuple(*sf.equilibrium())),
        Step("scale_free_general", r"Its general solution:", names, sp.Tuple(g["s_rtheta"], g["s_thetatheta"])),
        Step("scale_free_radial", r"A surface free of traction away from the load ($\theta = \pm\pi/2$, normal "
             r"$\pm e_\theta$) sets both constants to zero: every scale-free response of a half-plane is "
             r"radial, elastic of any anisotropy and any $\nu$, or hyperbolic. $\sigma_{\theta\theta}/\sigma_{rr}"
             r" \to 0$ at depth is necessary for such a large-scale limit (paper check radial_stress).",
             names, sp.Tuple(rad["s_rtheta"], rad["s_thetatheta"])),
        Step("scale_free_profile", r"The same from the vertical stress alone. In 2-D equilibrium fixes "
             r"$\sigma_{xz} = -\int \partial_z \sigma_{zz}\, dx$ and $\sigma_{xx} = -\int \partial_z "
             r"\sigma_{xz}\, dx$ (from far away, where nothing is carried); for a profile of fixed shape, "
             r"$\sigma_{zz} = g(x/z)/z$, the integrals (in $u = x/z$) give a field whose "
             r"$(\sigma_{xz}, \sigma_{xx}, \sigma_{\theta\theta}, \sigma_{r\theta})$ are below: radial. A hoop "
             r"stress at depth therefore means the profile's shape, not only its width, still changes with depth.",
             sp.Tuple(*sp.symbols("sigma_xz sigma_xx sigma_thetatheta sigma_rtheta")),
             sp.Tuple(*(sf.self_similar()[k] for k in ("sigma_xz", "sigma_xx", "sigma_thetatheta", "sigma_rtheta")))),
        Step("scale_free_drift", r"How far from radial a profile that changes shape is. With "
             r"$\sigma_{zz} = g(u, s)/z$, $u = x/z$, $s = \ln z$, the same two integrals (at fixed $x$, "
             r"$\partial_z = (\partial_s - u\,\partial_u)/z$) leave only the drift $\partial_s g$ of the shape "
             r"with depth and its own change, integrated from the far left: the hoop stress is linear in them "
             r"and vanishes with them.",
             sp.Symbol(r"z (1 + u^{2})\, \sigma_{\theta\theta}"), sf.drifting()["hoop"]),
    ]


def _concrete(dim: sp.Integer) -> Derivation:
    """Substitute D = dim into every step of the symbolic derivation."""
    base = _derive(D)
    steps = tuple(Step(s.key, s.title, _sub(s.lhs, dim), _sub(s.rhs, dim), s.note, s.collect,
                       s.as_printed) for s in base.steps)
    return Derivation(dim, steps, results(dim))
