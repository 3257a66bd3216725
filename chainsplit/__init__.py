"""The chainsplit command line (no physics lives here)."""
__version__ = "0.3.0"
