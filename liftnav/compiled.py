"""numba, set up once for LiftNav's parallel kernels (the splat rasterizer, the simulator's
textures): the GNU OpenMP threading layer that torch uses too; left at its default, numba first
probes the system's TBB, finds it too old on Debian 12 and warns in every process."""

import numba

numba.config.THREADING_LAYER = "omp"

__all__ = ["numba"]
