"""LiftNav: semantic navigation on a TSDF map (the shared package every service imports)."""

__version__ = "0.1.0"
