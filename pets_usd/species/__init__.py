"""Species articulated templates (paper Sec. 3.1): skeleton, Gaussian bones, mesh, weights."""

from pets_usd.species.quad import Skeleton, quad_skeleton  # noqa: F401
