"""chainsplit: the hydrodynamic limit of force-chain splitting in granular materials.

Subpackages
-----------
chainsplit.theory
    SymPy derivation of the moment hierarchy, the closure and the Poisson ratio.
chainsplit.numerics
    Split laws, quadrature of their moments, nu(theta_M), and the Monte Carlo engines
    (``chainsplit.numerics.mc``).
chainsplit.paper_checks
    Every figure and numeric claim of the paper, checked.
chainsplit.cli
    The ``chainsplit`` command line.

Data flows one way: theory -> numerics -> paper_checks; the command line calls all three.
"""
from pathlib import Path as _Path

__version__ = "0.6.0"
__all__ = ["__version__"]

# The repository keeps the subpackages as top-level folders (theory/, numerics/,
# paper_checks/) beside this one, and an installed copy has them inside it.  In a source
# checkout (where ``python -m pytest`` puts the checkout first on sys.path) the names
# chainsplit.theory, ... must still resolve, to the checkout's own files.
_here = _Path(__file__).resolve().parent
if not (_here / "theory").is_dir() and (_here.parent / "theory" / "__init__.py").is_file():
    __path__.append(str(_here.parent))  # noqa: F821 - a package's __path__
del _Path, _here
