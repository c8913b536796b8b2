"""The rest skeleton of a Lab4D export, recovered from its motion, and its bone files.

``t_articulation`` gives each bone's posed rotation (which must equal the chain of
``exp(joint_so3)``) and its centre (the midpoint of the joint and the mean of its children;
a leaf's centre is its joint); the rest offsets follow by linear least squares over all
frames (:func:`recover_rest_joints`). The bone files draw either one Gaussian ellipsoid per
joint (:func:`read_bone_ellipsoids`, each fitted exactly) or Lab4D's skeleton drawing of
spheres and links (:func:`read_skeleton_drawing`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pets_usd.core.errors import InputError

def bone_centre_matrix(parents: np.ndarray) -> np.ndarray:
    """[J, J] matrix taking joint positions to Lab4D bone centres.

    A bone's centre is the midpoint of its joint and the mean of the joint's children;
    a leaf's centre is its joint.
    """
    j = len(parents)
    m = np.zeros((j, j))
    for i in range(j):
        kids = [c for c in range(j) if parents[c] == i]
        if kids:
            m[i, i] = 0.5
            m[i, kids] += 0.5 / len(kids)
        else:
            m[i, i] = 1.0
    return m


def articulation_rotations(so3: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Global rotations [T, J, 3, 3] of the chain of ``exp(joint_so3)`` (independent of rest)."""
    from pets_usd.core.kinematics.skinning import forward_kinematics

    return forward_kinematics(np.zeros((len(parents), 3)), parents, so3)[..., :3, :3]


def recover_rest_joints(t_articulation: np.ndarray, joint_so3: np.ndarray, parents: np.ndarray,
                        source: str = "<export>", rotation_tol_deg: float = 0.5) -> tuple[np.ndarray, float]:
    """Rest joint positions [J, 3] (object units) from posed bone transforms and joint rotations.

    Joint ``i`` sits at ``p_i(t) = p_parent(t) + R_parent(t) l_i`` (roots: ``p_i = l_i``) with
    unknown rest offsets ``l``; the bone centres ``c(t) = M p(t)`` are linear in ``l``, so
    ``l`` is the least-squares solution over all frames.

    Returns:
        (rest positions [J, 3], RMS residual of the bone centres in object units).

    Raises:
        InputError: the bone rotations disagree with ``joint_so3``.
    """
    t, j = joint_so3.shape[:2]
    rot = articulation_rotations(joint_so3, parents)  # [T, J, 3, 3]
    diff = np.einsum("tjab,tjac->tjbc", rot, t_articulation[..., :3, :3])
    angle = np.degrees(np.arccos(np.clip((np.trace(diff, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))
    if angle.max() > rotation_tol_deg:
        f, b = np.unravel_index(int(angle.argmax()), angle.shape)
        raise InputError(source, f"t_articulation rotation of bone {b} at frame {f} is {angle.max():.2f} degrees "
                                 "from the chain of joint_so3 (inconsistent export)")
    # p(t) = A(t) l, A block [J*3, J*3]
    a = np.zeros((t, j, 3, j, 3))
    for i in range(j):
        p = parents[i]
        if p >= 0:
            a[:, i] = a[:, p]
            a[:, i, :, i, :] = rot[:, p]
        else:
            a[:, i, :, i, :] = np.eye(3)
    m = bone_centre_matrix(parents)
    c_mat = np.einsum("ik,tkalb->tialb", m, a).reshape(t * j * 3, j * 3)
    rhs = t_articulation[..., :3, 3].reshape(t * j * 3)
    sol, *_ = np.linalg.lstsq(c_mat, rhs, rcond=None)
    resid = float(np.sqrt(np.mean((c_mat @ sol - rhs) ** 2)))
    local = sol.reshape(j, 3)
    rest = np.zeros((j, 3))
    for i in range(j):
        rest[i] = local[i] + (rest[parents[i]] if parents[i] >= 0 else 0)
    return rest, resid


def _components(vertices: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """Vertex index arrays of the connected components, ordered by their first vertex."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(vertices)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    comps: dict[int, list[int]] = {}
    for v, lab in enumerate(labels):
        comps.setdefault(int(lab), []).append(v)
    return sorted((np.array(c) for c in comps.values()), key=lambda c: int(c[0]))


def fit_ellipsoid(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre [3], rotation [3, 3] (columns = axes) and radii [3] of points on an ellipsoid.

    Solves the quadric ``x^T Q x + b^T x = 1`` by least squares; exact for any
    tessellated sphere under an affine map.
    """
    mu = points.mean(0)
    scale = max(float(np.abs(points - mu).max()), 1e-12)
    x = (points - mu) / scale
    d = np.stack([x[:, 0] ** 2, x[:, 1] ** 2, x[:, 2] ** 2, 2 * x[:, 0] * x[:, 1], 2 * x[:, 0] * x[:, 2],
                  2 * x[:, 1] * x[:, 2], x[:, 0], x[:, 1], x[:, 2]], 1)
    coef, *_ = np.linalg.lstsq(d, np.ones(len(x)), rcond=None)
    q = np.array([[coef[0], coef[3], coef[4]], [coef[3], coef[1], coef[5]], [coef[4], coef[5], coef[2]]])
    b = coef[6:]
    centre = -0.5 * np.linalg.solve(q, b)
    k = 1 + centre @ q @ centre
    evals, evecs = np.linalg.eigh(q / k)
    if (evals <= 0).any():
        raise ValueError("points do not lie on an ellipsoid")
    radii = 1 / np.sqrt(evals) * scale
    if np.linalg.det(evecs) < 0:
        evecs[:, 2] *= -1
    return centre * scale + mu, evecs, radii


def read_bone_ellipsoids(path: Path, num_joints: int):
    """Ellipsoids (centres [J, 3], rotations [J, 3, 3], radii [J, 3]) of a bone file, or None.

    None when the file is Lab4D's skeleton drawing (spheres on joints, boxes on links) or
    otherwise does not hold exactly one ellipsoid per joint.
    """
    from pets_usd.ingest.meshes import load_mesh_file

    meshes = load_mesh_file(path)
    pts = np.concatenate([m.points for m in meshes])
    faces = np.concatenate([m.faces + sum(len(mm.points) for mm in meshes[:i]) for i, m in enumerate(meshes)])
    comps = _components(pts, faces)
    if len(comps) != num_joints:
        return None
    out = []
    for c in comps:
        try:
            out.append(fit_ellipsoid(pts[c]))
        except (ValueError, np.linalg.LinAlgError):
            return None
        centre, rot, radii = out[-1]
        resid = np.abs(np.einsum("na,ab,nb->n", pts[c] - centre, rot @ np.diag(1 / radii**2) @ rot.T, pts[c] - centre) - 1)
        if resid.max() > 1e-2:
            return None
    return (np.stack([o[0] for o in out]), np.stack([o[1] for o in out]), np.stack([o[2] for o in out]))


def read_skeleton_drawing(path: Path, num_joints: int) -> np.ndarray | None:
    """Joint centres [J, 3] of Lab4D's skeleton drawing (J spheres, then boxes on the links), or None."""
    from pets_usd.ingest.meshes import load_mesh_file

    meshes = load_mesh_file(path)
    pts = np.concatenate([m.points for m in meshes])
    faces = np.concatenate([m.faces + sum(len(mm.points) for mm in meshes[:i]) for i, m in enumerate(meshes)])
    comps = _components(pts, faces)
    if len(comps) <= num_joints:
        return None
    spheres = comps[:num_joints]
    sizes = {len(c) for c in spheres}
    if len(sizes) != 1:
        return None
    centres = np.stack([pts[c].mean(0) for c in spheres])
    radii = np.array([np.linalg.norm(pts[c] - m, axis=1).std() for c, m in zip(spheres, centres)])
    if (radii > 1e-3 * np.ptp(pts, axis=0).max() + 1e-9).any():  # not spheres
        return None
    return centres


__all__ = ["articulation_rotations", "bone_centre_matrix", "fit_ellipsoid", "read_bone_ellipsoids",
           "read_skeleton_drawing", "recover_rest_joints"]
