"""A species template in memory: skeleton, rest mesh and skinning weights."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pets_usd.core.species.bones import gaussian_bones, skinning_weights
from pets_usd.core.species.quad import CAT_BODY_LENGTH, Skeleton, quad_skeleton
from pets_usd.core.species.template_mesh import TriMesh, build_cat_mesh


@dataclass(frozen=True)
class CatTemplate:
    """An articulated template (the paper's H_fg with its skeleton and weights).

    Attributes:
        skeleton: joints and rest pose (canonical frame).
        points: float64 [V, 3] rest vertices.
        faces: int32 [F, 3] triangles.
        normals: float32 [V, 3].
        uvs: float32 [V, 2].
        joint_indices: int32 [V, k], dominant influence first.
        joint_weights: float32 [V, k], rows sum to 1.
    """

    skeleton: Skeleton
    points: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    joint_indices: np.ndarray
    joint_weights: np.ndarray

    @property
    def num_vertices(self) -> int:
        return len(self.points)

    def dominant_joint(self) -> np.ndarray:
        """Joint index [V] with the largest weight on each vertex."""
        return self.joint_indices[np.arange(len(self.points)), np.argmax(self.joint_weights, axis=1)]

    def limb_vertex_ids(self) -> np.ndarray:
        """Vertices [N] dominated by a limb (lower leg or paw) joint: the paper's P_limb."""
        return np.flatnonzero(np.isin(self.dominant_joint(), self.skeleton.limb_joints))

    def paw_vertex_ids(self) -> np.ndarray:
        """Vertices [N] dominated by a paw joint."""
        return np.flatnonzero(np.isin(self.dominant_joint(), self.skeleton.paw_joints))

    @property
    def mesh(self) -> TriMesh:
        return TriMesh(self.points, self.faces, self.normals, self.uvs)


def template_from_mesh(skeleton: Skeleton, mesh: TriMesh, top_k: int = 4, temperature: float = 1.0) -> CatTemplate:
    """Bind a mesh to a skeleton with Gaussian-bone skinning weights."""
    idx, w = skinning_weights(mesh.points, gaussian_bones(skeleton), temperature=temperature, top_k=top_k)
    return CatTemplate(skeleton, mesh.points, mesh.faces, mesh.normals, mesh.uvs, idx, w)


@lru_cache(maxsize=2)
def default_cat(body_length: float = CAT_BODY_LENGTH) -> CatTemplate:
    """The default cat: quad skeleton, SDF mesh (about 19k vertices), Gaussian-bone weights.

    Deterministic; cached per process (building takes a few seconds).

    Raises:
        ConfigError: ``body_length`` outside :data:`~pets_usd.core.species.quad.BODY_LENGTH_RANGE`.
    """
    from pets_usd.core.config import check_range
    from pets_usd.core.species.quad import BODY_LENGTH_RANGE

    check_range("body_length", body_length, *BODY_LENGTH_RANGE, "metres")
    skeleton = quad_skeleton(body_length)
    return template_from_mesh(skeleton, build_cat_mesh(skeleton))
