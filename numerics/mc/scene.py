"""The Scene: what to simulate and what to tally, validated once, completely, when built.

A scene is a TOML file with sections ``geometry``, ``source``, ``medium``,
``splitting``, ``effects``, ``tallies`` (and the same thing as a Python object).  Unknown
keys and impossible values are errors naming the key, the value and the allowed range,
before anything runs.  Engines receive a valid scene and simulate only the effects it
asks for.
"""
from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields
from importlib import resources
from pathlib import Path

from ..angles import parse_angle
from ..laws import get_law

#: Random sequential addition of discs saturates at coverage 0.547 (2-D); a denser
#: frozen medium cannot be placed that way.
RSA_COVERAGE_2D = 0.547
#: ... and spheres at volume fraction 0.384 (3-D)
RSA_VOLUME_3D = 0.384
#: the frozen settle's processing orders (``effects.order``; numerics/mc/frozen.py)
ORDERS = ("depth-rank-fifo", "fifo", "depth", "rank")
SHIPPED = ("fig3", "fig4", "fig5", "annealed", "annealed3d", "confined", "confined3d", "confined-frozen",
           "confined-mean-field", "frozen3d")


class SceneError(ValueError):
    """A scene value is unknown or impossible."""


@dataclass
class Geometry:
    dim: int = 2
    width: float = 500.0          # full width 2w
    height: float = 400.0         # h
    sides: str = "absorbing"      # 'absorbing' (the paper: all four walls absorb) or 'periodic'


@dataclass
class Source:
    kind: str = "two-chains"      # 'two-chains' at +-theta0, 'vertical', 'uniform'
    theta0: str = "30deg"
    force: float = 1.0
    spacing: float = 4.0          # uniform load on a frozen medium: chains this far apart


@dataclass
class Medium:
    kind: str = "frozen"          # 'frozen' defects, 'annealed' free paths, or 'mean-field' (merging, meanfield.py)
    defect_density: float = 0.028
    defect_radius: float = 1.0
    mean_free_path: float | None = None   # annealed; default 1/(2 a rho) (2-D), 1/(pi a^2 rho) (3-D)
    discs: str = "straddle"       # frozen: centres anywhere in the box ('straddle') or discs wholly 'inside'
    # mean-field: the field grid [nx, nz] ([0, 0]: cells about lambda wide), the
    # measurements per row of it and the samples each one runs; the share of a row's
    # last mu kept at each re-measurement (meanfield.py)
    mf_cells: list = field(default_factory=lambda: [0, 0])
    mf_iterations: int = 3
    mf_samples: int = 64
    mf_damping: float = 0.0


@dataclass
class Splitting:
    law: str = "independent-angles"
    theta_max: str = "30deg"


@dataclass
class Effects:
    merging: bool = True          # the paper's Y process (frozen medium only)
    small_forces: str = "cutoff"  # 'cutoff', 'roulette' or 'none'
    cutoff: float = 1e-4          # f_c (cutoff), or the roulette threshold
    roulette_survival: float = 0.25   # survival probability at the threshold (roulette)
    branching: str = "full"       # annealed: 'full' (keep every child) or 'sample'
    max_events: int = 2_000_000   # work cap per sample (collisions or defect updates)
    retries: int = 2              # frozen: reorders tried when a sample does not settle
    order: str = "depth-rank-fifo"   # frozen: processing order of the settle, one of ORDERS
    cycles: str = "retry"         # frozen: a settle found in an exact cycle is 'retry'd or 'resolve'd
    start_in_disc: str = "hit"    # frozen: a source chain starting inside a disc 'hit's it or 'ignore's it
    lock_after: int = 0           # frozen: updates after which a defect's type is locked (0: never)


@dataclass
class Tallies:
    bottom: bool = True
    bottom_bins: int = 100
    bottom_samples: bool = False  # keep every sample's bottom profile (for resampling errors)
    walls: bool = True
    ledger: bool = True
    fields: bool = False
    field_cells: list = field(default_factory=lambda: [20, 20])   # [nx, nz]
    network: bool = False         # keep the network of the first sample (segments, forces)
    order_check: bool = False     # frozen: rerun each sample in another order and compare
    merging_stats: bool = False   # frozen: chain density, forces, Y/Psi counts, angles against depth


@dataclass
class Kernel:
    """What scatters the force flux.  ``law`` (default): the split law of [splitting].
    ``isotropic``: a generic kernel K = c / ``|S^(D-1)|`` with multiplication ``c``, for the
    deterministic solver's textbook benchmarks (it does not balance forces, so no Monte
    Carlo engine simulates it)."""

    kind: str = "law"
    c: float = 1.0


SECTIONS = {"geometry": Geometry, "source": Source, "medium": Medium, "splitting": Splitting, "kernel": Kernel,
            "effects": Effects, "tallies": Tallies}


@dataclass
class Scene:
    name: str = "scene"
    geometry: Geometry = field(default_factory=Geometry)
    source: Source = field(default_factory=Source)
    medium: Medium = field(default_factory=Medium)
    splitting: Splitting = field(default_factory=Splitting)
    kernel: Kernel = field(default_factory=Kernel)
    effects: Effects = field(default_factory=Effects)
    tallies: Tallies = field(default_factory=Tallies)

    def __post_init__(self):
        validate(self)

    # derived quantities -------------------------------------------------------
    @property
    def law(self):
        return get_law(self.splitting.law)

    @property
    def theta_max(self) -> float:
        return float(parse_angle(self.splitting.theta_max))

    @property
    def theta0(self) -> float:
        return float(parse_angle(self.source.theta0, "source.theta0"))

    @property
    def mean_free_path(self) -> float:
        m = self.medium
        if m.mean_free_path is not None:
            return float(m.mean_free_path)
        if self.geometry.dim == 2:
            return 1.0 / (2 * m.defect_radius * m.defect_density)
        return 1.0 / (math.pi * m.defect_radius ** 2 * m.defect_density)

    def to_dict(self) -> dict:
        return asdict(self)


def _fail(key: str, value, allowed: str):
    raise SceneError(f"{key} = {value!r} is not allowed: {allowed}")


def _positive(key, v, allow_zero=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        _fail(key, v, "a finite number " + (">= 0" if allow_zero else "> 0"))


#: keys that take an angle: a string such as '30deg' or a number of radians
_ANGLE_KEYS = {("splitting", "theta_max"), ("source", "theta0")}
_KINDS = {"bool": ((bool,), "true or false"), "int": ((int,), "an integer"),
          "float": ((int, float), "a number"), "str": ((str,), "a string"),
          "list": ((list, tuple), "a list"), "float | None": ((int, float, type(None)), "a number")}


def _check_types(s: Scene) -> None:
    """Every key has the type its field declares (TOML and --set give any type; a string
    where a number goes, or a number where true/false goes, is refused by name)."""
    for sec in SECTIONS:
        obj = getattr(s, sec)
        for f in fields(obj):
            v = getattr(obj, f.name)
            if (sec, f.name) in _ANGLE_KEYS:
                if isinstance(v, bool) or not isinstance(v, (str, int, float)):
                    _fail(f"{sec}.{f.name}", v, "an angle: a string such as '30deg' or a number of radians")
                continue
            types, what = _KINDS[str(f.type)]
            ok = isinstance(v, types) and (bool in types or not isinstance(v, bool))
            if ok and isinstance(v, float) and not math.isfinite(v):
                ok, what = False, "a finite number"
            if not ok:
                _fail(f"{sec}.{f.name}", v, what)


def validate(s: Scene) -> None:
    """Check every value of the scene; raises SceneError at the first problem."""
    _check_types(s)
    g, src, m, sp_, e, t = s.geometry, s.source, s.medium, s.splitting, s.effects, s.tallies
    if g.dim not in (2, 3) or isinstance(g.dim, bool):
        _fail("geometry.dim", g.dim, "2 or 3")
    _positive("geometry.width", g.width)
    _positive("geometry.height", g.height)
    if g.sides not in ("absorbing", "periodic"):
        _fail("geometry.sides", g.sides, "'absorbing' or 'periodic'")
    if src.kind not in ("two-chains", "vertical", "uniform"):
        _fail("source.kind", src.kind, "'two-chains', 'vertical' or 'uniform'")
    try:
        parse_angle(src.theta0, "source.theta0", 0, math.pi / 2 - 1e-9)
    except ValueError as err:
        raise SceneError(str(err)) from None
    _positive("source.force", src.force)
    _positive("source.spacing", src.spacing)
    if src.kind == "uniform" and src.spacing > g.width:
        _fail("source.spacing", src.spacing, f"at most the width {g.width}")
    if m.kind not in ("frozen", "annealed", "mean-field"):
        _fail("medium.kind", m.kind, "'frozen', 'annealed' or 'mean-field'")
    _positive("medium.defect_density", m.defect_density)
    _positive("medium.defect_radius", m.defect_radius)
    if m.mean_free_path is not None:
        _positive("medium.mean_free_path", m.mean_free_path)
        if m.kind != "annealed":
            _fail("medium.mean_free_path", m.mean_free_path,
                  "only for an annealed medium (a frozen medium's follows from its defects)")
    if m.kind == "frozen" and g.dim == 3:
        phi = m.defect_density * 4 * math.pi * m.defect_radius ** 3 / 3
        if phi > RSA_VOLUME_3D:
            _fail("medium.defect_density", m.defect_density,
                  f"volume fraction rho 4 pi a^3 / 3 = {phi:.3f} exceeds {RSA_VOLUME_3D}, the random sequential "
                  f"packing limit of spheres (rho <= {RSA_VOLUME_3D / (4 * math.pi * m.defect_radius ** 3 / 3):.4g})")
    elif m.kind == "frozen":
        cov = m.defect_density * math.pi * m.defect_radius ** 2
        if cov > RSA_COVERAGE_2D:
            _fail("medium.defect_density", m.defect_density,
                  f"coverage rho pi a^2 = {cov:.3f} exceeds {RSA_COVERAGE_2D}, the random "
                  f"sequential packing limit of discs (rho <= {RSA_COVERAGE_2D / (math.pi * m.defect_radius ** 2):.4g})")
    try:
        law = get_law(sp_.law)
        law.check(sp_.theta_max, g.dim)
    except ValueError as err:
        raise SceneError(f"splitting: {err}") from None
    if s.kernel.kind not in ("law", "isotropic"):
        _fail("kernel.kind", s.kernel.kind, "'law' or 'isotropic'")
    _positive("kernel.c", s.kernel.c)
    _check_mean_field(s)
    if s.kernel.kind == "isotropic" and m.kind != "annealed":
        _fail("kernel.kind", "isotropic", "'law' for a frozen medium (its defects split with the law)")
    if e.merging and m.kind == "annealed":
        _fail("effects.merging", True, "false for an annealed medium (merging needs frozen defect positions)")
    if e.small_forces not in ("cutoff", "roulette", "none"):
        _fail("effects.small_forces", e.small_forces, "'cutoff', 'roulette' or 'none'")
    _positive("effects.cutoff", e.cutoff, allow_zero=e.small_forces == "none")
    if not 0 < e.roulette_survival <= 1:
        _fail("effects.roulette_survival", e.roulette_survival, "in (0, 1]")
    if e.branching not in ("full", "sample"):
        _fail("effects.branching", e.branching, "'full' or 'sample'")
    if e.small_forces == "roulette" and m.kind == "frozen":
        _fail("effects.small_forces", "roulette", "'cutoff' or 'none' for a frozen medium (its network is "
              "rebuilt after every merge, and a rebuilt branch cannot replay its roulette draws)")
    if e.branching == "sample" and m.kind == "frozen":
        _fail("effects.branching", "sample", "'full' for a frozen medium (its network keeps every child)")
    if not isinstance(e.max_events, int) or not 100 <= e.max_events <= 20_000_000:
        # a frozen sample keeps every chain it ever made, about 250 bytes per update
        _fail("effects.max_events", e.max_events, "an integer in [100, 20000000] (memory grows with it)")
    if m.discs not in ("straddle", "inside"):
        _fail("medium.discs", m.discs, "'straddle' (centres anywhere in the box) or 'inside' (whole discs in it)")
    if e.start_in_disc not in ("hit", "ignore"):
        _fail("effects.start_in_disc", e.start_in_disc, "'hit' or 'ignore'")
    if e.order not in ORDERS:
        _fail("effects.order", e.order, "'depth-rank-fifo' (shallowest defect first, then by rank, then first "
              "in, first out), 'fifo' (first in, first out), 'depth' (shallowest first) or 'rank' (by rank)")
    if e.cycles not in ("retry", "resolve"):
        _fail("effects.cycles", e.cycles, "'retry' (reorder it as a sample that does not settle) or 'resolve' "
              "(end in the cycle's state with the fewest queued defects)")
    if not isinstance(e.lock_after, int) or isinstance(e.lock_after, bool) or not 0 <= e.lock_after <= 100_000:
        _fail("effects.lock_after", e.lock_after, "an integer in [0, 100000] (0: no locks, the paper's procedure)")
    if e.lock_after and not e.merging and m.kind == "frozen":
        _fail("effects.lock_after", e.lock_after, "0 without merging (a network without merging always settles)")
    if e.lock_after and e.cycles == "resolve":
        _fail("effects.lock_after", e.lock_after, "0 with effects.cycles = 'resolve' (locks replace the cycle search)")
    if not isinstance(e.retries, int) or e.retries < 0:
        _fail("effects.retries", e.retries, "an integer >= 0")
    if not isinstance(t.bottom_bins, int) or not 1 <= t.bottom_bins <= 100_000:
        _fail("tallies.bottom_bins", t.bottom_bins, "an integer in [1, 100000]")
    if (not isinstance(t.field_cells, (list, tuple)) or len(t.field_cells) != 2
            or not all(isinstance(c, int) and 1 <= c <= 2000 for c in t.field_cells)):
        _fail("tallies.field_cells", t.field_cells, "[nx, nz], integers in [1, 2000]")
    if m.kind != "frozen":   # keys that only a frozen network reads: refused, not ignored
        for key, value, default in (("effects.order", e.order, "depth-rank-fifo"), ("effects.start_in_disc", e.start_in_disc, "hit"),
                                    ("effects.cycles", e.cycles, "retry"), ("effects.lock_after", e.lock_after, 0),
                                    ("medium.discs", m.discs, "straddle")):
            if value != default:
                _fail(key, value, f"only for a frozen medium (this one is {m.kind}: leave it at {default!r})")
    if t.order_check and m.kind != "frozen":
        _fail("tallies.order_check", True, "only for a frozen medium")
    if t.merging_stats and m.kind == "annealed":
        _fail("tallies.merging_stats", True, "only for a frozen or mean-field medium (the annealed one does not merge)")
    if t.network and m.kind != "frozen":
        _fail("tallies.network", True, "only for a frozen medium (the others have no network to keep)")


def _check_mean_field(s: Scene) -> None:
    """The mean-field medium's own keys, and what it cannot simulate."""
    m, e = s.medium, s.effects
    cells_ok = (isinstance(m.mf_cells, (list, tuple)) and len(m.mf_cells) == 2
                and all(isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= 2000 for c in m.mf_cells))
    if not cells_ok:
        _fail("medium.mf_cells", m.mf_cells, "[nx, nz], integers in [0, 2000] (0: about one mean free path a cell)")
    if not isinstance(m.mf_iterations, int) or not 1 <= m.mf_iterations <= 20:
        _fail("medium.mf_iterations", m.mf_iterations, "an integer in [1, 20] (measurements per row of the field)")
    if not isinstance(m.mf_samples, int) or not 2 <= m.mf_samples <= 100_000:
        _fail("medium.mf_samples", m.mf_samples, "an integer in [2, 100000]")
    if isinstance(m.mf_damping, bool) or not isinstance(m.mf_damping, (int, float)) or not 0 <= m.mf_damping <= 0.9:
        _fail("medium.mf_damping", m.mf_damping, "a number in [0, 0.9] (the share of a row's last mu kept)")
    if m.kind != "mean-field":
        defaults = Medium()
        for name in ("mf_cells", "mf_iterations", "mf_samples", "mf_damping"):
            value, default = getattr(m, name), getattr(defaults, name)
            if isinstance(value, tuple):   # a cell list may come as a tuple
                value = list(value)
            if value != default:
                _fail(f"medium.{name}", value,
                      f"only for a mean-field medium (this one is {m.kind}: leave it at {default!r})")
        return
    if s.geometry.dim == 3:
        # the 3-D field is one column of cells in depth: a laterally uniform layer only
        if s.geometry.sides != "periodic" or s.source.kind != "uniform":
            _fail("geometry.dim", 3, "2 for a mean-field medium unless the layer is laterally uniform (in 3-D: "
                  f"geometry.sides = 'periodic' and source.kind = 'uniform'; this one has {s.geometry.sides!r} "
                  f"and {s.source.kind!r})")
        if m.mf_cells[0] not in (0, 1):
            _fail("medium.mf_cells", list(m.mf_cells), "[0 or 1, nz] in 3-D (the laterally uniform layer's field "
                  "is one column)")
    if e.small_forces == "roulette":
        _fail("effects.small_forces", "roulette", "'cutoff' or 'none' for a mean-field medium (merging needs "
              "the chains' true forces)")
    if e.branching != "full":
        _fail("effects.branching", e.branching, "'full' for a mean-field medium (it counts the chains)")


def from_dict(data: dict, name: str = "scene") -> Scene:
    """Build a Scene from nested dicts (as read from TOML); unknown keys are errors."""
    data = copy.deepcopy(data)
    name = data.pop("name", name)
    parts = {}
    for sec, val in data.items():
        if sec not in SECTIONS:
            raise SceneError(f"unknown scene section [{sec}]; allowed: {', '.join(SECTIONS)}")
        if not isinstance(val, dict):
            raise SceneError(f"[{sec}] must be a table, got {val!r}")
        known = {f.name for f in fields(SECTIONS[sec])}
        for k in val:
            if k not in known:
                raise SceneError(f"unknown key {sec}.{k}; allowed: {', '.join(sorted(known))}")
        parts[sec] = SECTIONS[sec](**val)
    return Scene(name=name, **parts)


def load(scene: str | Path, overrides: list[str] | None = None) -> Scene:
    """A scene from a TOML path or a shipped name, with ``SECTION.KEY=VALUE`` overrides."""
    p = Path(scene)
    if p.suffix != ".toml" and not p.exists():
        if scene not in SHIPPED:
            raise SceneError(f"scene {scene!r} is neither a file nor a shipped scene ({', '.join(SHIPPED)})")
        text = resources.files("chainsplit.numerics.mc").joinpath(f"scenes/{scene}.toml").read_text()
        name = str(scene)
    else:
        if not p.exists():
            raise SceneError(f"scene file {p} does not exist")
        text, name = p.read_text(), p.stem
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"scene {name}: {err}") from None
    for ov in overrides or []:
        apply_override(data, ov)
    return from_dict(data, name)


def apply_override(data: dict, text: str) -> None:
    """``SECTION.KEY=VALUE``; VALUE is read as a TOML value (strings may be bare)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise SceneError(f"--set takes SECTION.KEY=VALUE, got {text!r}")
    lhs, rhs = text.split("=", 1)
    sec, key = lhs.strip().split(".", 1)
    try:
        val = tomllib.loads(f"v = {rhs.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        val = rhs.strip()  # a bare word such as 30deg or frozen
    data.setdefault(sec, {})[key] = val
