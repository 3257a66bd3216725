"""Independent references for the moments: closed forms and other integrals.

Evaluated here at high precision, with nothing from numerics/ (only mpmath).
"""
import mpmath as mp


def _dps(th, dps):
    """Working digits that beat the cancellation at both ends (th given to 400 digits)."""
    if th < 1:
        return dps + 2 * int(-mp.log10(th)) + 30
    return 450  # 1 - sin th ~ (pi/2 - th)^2: with th to 400 digits, delta = 1e-100 keeps 60+


def uniform_angle(th, dps):
    """Symmetric split, theta uniform: a0 = atanh(sin th)/th, a2 = sin th / th.

    alpha, beta as differences computed at enough extra digits to beat cancellation.
    """
    with mp.workdps(_dps(th, dps)):
        th = mp.mpf(th)
        if th == mp.pi / 2:
            return mp.inf, 1 - 2 / mp.pi
        return mp.atanh(mp.sin(th)) / th - 1, 1 - mp.sin(th) / th


def uniform_cap_3d(th, dps):
    """Symmetric split, n uniform on the cap, D = 3: a0 = -ln cos/(1 - cos), a2 = (1 + cos)/2."""
    with mp.workdps(_dps(th, dps)):
        th = mp.mpf(th)
        c = mp.cos(th)
        return -mp.log(c) / (1 - c) - 1, (1 - c) / 2


def independent_alpha(th, dps):
    """alpha of the independent-angles law by the 1-D reduction in s = (t1+t2)/2.

    With d = (t1-t2)/2 the integrand is cos d / cos s - 1 and the d-integral is done in
    closed form over |d| <= m(s) = min(s, th - s): alpha = (4/th^2) int_0^th
    [sin m / cos s - m] ds.
    """
    with mp.workdps(dps + 20):
        th = mp.mpf(th)
        f = lambda s: mp.sin(min(s, th - s)) / mp.cos(s) - min(s, th - s)  # noqa: E731
        return 4 * mp.quad(f, [0, th / 2, th]) / th ** 2


def independent_beta(th, dps):
    """beta of the independent-angles law by 2-D tanh-sinh in the original angles."""
    with mp.workdps(dps + 15):
        th = mp.mpf(th)

        def g(t1, t2):
            s = mp.sin(t1 + t2)
            return (mp.sin(t2) * mp.cos(t1) * (1 - mp.cos(t1)) + mp.sin(t1) * mp.cos(t2) * (1 - mp.cos(t2))) / s
        return mp.quad(g, [0, th], [0, th]) / th ** 2


def nu(dim, alpha, beta):
    """The notes' cancellation-free form (docs/physics.md §2), typed here independently."""
    with mp.workdps(80):
        if mp.isinf(alpha):
            return mp.mpf(3) / (dim - 1)
        return (3 * alpha + (dim + 2) * beta) / ((dim - 1) * (alpha + (dim + 2) * beta))
