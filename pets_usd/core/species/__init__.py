"""Species articulated templates (paper Sec. 3.1): skeleton, Gaussian bones, mesh, weights."""

from pets_usd.core.species.quad import Skeleton, quad_skeleton

__all__ = ["Skeleton", "bones", "quad", "quad_skeleton", "template", "template_mesh"]
