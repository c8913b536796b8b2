"""Write Lab4D exports (``main`` and ``ppr``/``lab4dgs`` layouts) from a known motion.

The skeleton's bone lengths differ from the default template's (legs longer, tail
shorter, neck longer), so an importer must recover the rest skeleton from
``t_articulation`` + ``joint_so3``. Forward kinematics here uses scipy, independently
of pets_usd; the per-frame meshes are skinned with the project's DQS from the
project's Gaussian-bone weights (the importer's weights come from the bone files).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

CV = np.diag([1.0, -1.0, -1.0])

# Chains whose local offsets are stretched (factor) relative to Lab4D's default quad.
STRETCH = {"legs": 1.3, "tail": 0.75, "neck": 1.2}


def rigid(rot: np.ndarray, t: np.ndarray) -> np.ndarray:
    m = np.tile(np.eye(4), rot.shape[:-2] + (1, 1))
    m[..., :3, :3] = rot
    m[..., :3, 3] = t
    return m


def fk(rest: np.ndarray, parents, so3: np.ndarray) -> np.ndarray:
    """Joint transforms [T, J, 4, 4]: global_i = global_p @ [exp(so3_i) | rest_i - rest_p]."""
    t, j = so3.shape[:2]
    rot = Rotation.from_rotvec(so3.reshape(-1, 3)).as_matrix().reshape(t, j, 3, 3)
    out = np.zeros((t, j, 4, 4))
    for i, p in enumerate(parents):
        local = rigid(rot[:, i], np.broadcast_to(rest[i] - (rest[p] if p >= 0 else 0), (t, 3)))
        out[:, i] = local if p < 0 else out[:, p] @ local
    return out


def bone_centres(joints: np.ndarray, parents) -> np.ndarray:
    """[..., J, 3]: midpoint of each joint and the mean of its children; leaves: the joint."""
    out = joints.copy()
    for i in range(len(parents)):
        kids = [c for c, p in enumerate(parents) if p == i]
        if kids:
            out[..., i, :] = 0.5 * (joints[..., i, :] + joints[..., kids, :].mean(-2))
    return out


@dataclass
class Fixture:
    folder: Path
    layout: str
    rest: np.ndarray  # [J, 3] export object units, GL axes
    so3: np.ndarray  # [T, J, 3]
    object_to_world: np.ndarray  # [T, 4, 4] export units, world axes (CV)
    field2cam_fg: np.ndarray
    field2cam_bg: np.ndarray | None
    field2world: np.ndarray | None
    scale: float  # metres per export unit (the fixture's truth)
    mesh_points: np.ndarray  # rest mesh [V, 3] object units
    frame_points: np.ndarray  # [T, V, 3] object space
    parents: tuple


def stretched_rest(parents, names) -> np.ndarray:
    from pets_usd.core.species.quad import lab4d_rest_joints

    base = lab4d_rest_joints()
    local = np.array([base[i] - (base[p] if p >= 0 else 0) for i, p in enumerate(parents)])
    for i, n in enumerate(names):
        if any(k in n for k in ("shoulder", "elbow", "wrist", "hand", "hip", "knee", "ankle", "foot")) and parents[i] >= 0 \
                and not n.endswith(("shoulder", "hip")):
            local[i] *= STRETCH["legs"]
        elif n.startswith("tail") and n != "tail1":
            local[i] *= STRETCH["tail"]
        elif n == "spine4":
            local[i] *= STRETCH["neck"]
    rest = np.zeros_like(local)
    for i, p in enumerate(parents):
        rest[i] = local[i] + (rest[p] if p >= 0 else 0)
    return rest


def write_lab4d_export(folder: Path, layout: str = "main", mesh_path: Path | None = None, num_frames: int = 6,
                       seed: int = 0, dict_frames: bool = False, with_bg: bool = True, with_bones: bool = True,
                       bone_style: str = "ellipsoids",
                       max_vertices: int = 3000) -> Fixture:
    """Write an export of ``layout`` ("main" or "ppr"; ``dict_frames`` gives lab4dgs dicts)."""
    import trimesh

    from pets_usd.core.kinematics.skinning import skin_points, skinning_transforms
    from pets_usd.core.species.bones import gaussian_bones, skinning_weights
    from pets_usd.core.species.quad import QUAD_NAMES, QUAD_PARENTS, quad_from_rest

    rng = np.random.default_rng(seed)
    parents = QUAD_PARENTS
    rest = stretched_rest(parents, QUAD_NAMES)
    # Rest mesh: the real Lab4D cat when given (its own units are kept: the skeleton is
    # fitted into its bounding box), else the template's mesh in export units.
    if mesh_path is not None:
        mesh = trimesh.load(str(mesh_path), process=False, maintain_order=True)
        # Lab4D's rest meshes are in OpenCV-style object axes (y down, head -z): work in GL here
        pts, faces = np.asarray(mesh.vertices, dtype=np.float64) @ CV.T, np.asarray(mesh.faces)
        lo, hi = pts.min(0), pts.max(0)
        sk_lo, sk_hi = rest.min(0), rest.max(0)
        k = 0.8 * (hi[2] - lo[2]) / (sk_hi[2] - sk_lo[2])
        rest = rest * k
        shift = np.array([(lo[0] + hi[0]) / 2 - rest[:, 0].mean(), lo[1] + 0.05 * (hi[1] - lo[1]) - rest[:, 1].min(),
                          (lo[2] + hi[2]) / 2 - (rest[:, 2].min() + rest[:, 2].max()) / 2])
        rest = rest + shift
    else:
        from pets_usd.core.species.template import default_cat

        cat = default_cat()
        unit = 0.45 / quad_from_rest(rest).body_length  # template metres -> export units
        pts, faces = cat.points / unit, cat.faces
        src = cat.skeleton.rest_positions / unit
        rest = rest - rest.mean(0) + src.mean(0)
    if len(pts) > max_vertices:  # keep the fixture small: a subset of faces, re-indexed
        keep_faces = faces[rng.choice(len(faces), max_vertices, replace=False)]
        used, inv = np.unique(keep_faces.ravel(), return_inverse=True)
        pts, faces = pts[used], inv.reshape(-1, 3)
    skel = quad_from_rest(rest)
    scale = 0.45 / skel.body_length * 1.1  # the truth: not the default-body-length guess
    bones = gaussian_bones(skel)
    idx, w = skinning_weights(pts, bones)

    t = np.arange(num_frames)
    so3 = np.zeros((num_frames, len(parents), 3))
    for j in range(len(parents)):
        amp = rng.uniform(0.1, 0.45, 3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        so3[:, j] = amp * np.sin(0.5 * t[:, None] + ph)
    g = fk(rest, parents, so3)
    tart = g.copy()
    tart[..., :3, 3] = bone_centres(g[..., :3, 3], parents)
    # object -> camera: upright cat (GL object -> CV camera), walking and turning
    body = skel.body_length
    yaw = 0.3 * np.sin(0.4 * t) + 0.5
    r_obj = np.stack([CV @ Rotation.from_rotvec([0, y, 0]).as_matrix() for y in yaw])
    pos_world = np.stack([0.2 * body * t, 0.3 * body + 0.02 * body * np.sin(t), 4 * body + 0.1 * body * t], 1)
    cam_rot = np.stack([Rotation.from_rotvec([0.05 * np.sin(0.3 * i), 0.1 * i / num_frames, 0.02]).as_matrix() for i in t])
    cam_pos = np.stack([0.05 * body * t, -0.3 * body * np.ones(num_frames), 0.02 * body * t], 1)
    field2world = rigid(Rotation.from_rotvec([0.1, -0.4, 0.05]).as_matrix(), np.array([0.3, -0.1, 0.2]) * body)
    obj_to_scene = rigid(r_obj, pos_world)  # scene axes are CV-like
    scene2cam = np.linalg.inv(rigid(cam_rot, cam_pos))  # camera moves in the scene
    if with_bg and layout == "ppr":
        f2c_fg = scene2cam @ obj_to_scene
        f2c_bg = scene2cam
        obj_to_world = field2world @ obj_to_scene
    elif layout == "main":  # no background: the world is the camera
        f2c_fg = scene2cam @ obj_to_scene
        f2c_bg = None
        obj_to_world = f2c_fg
    else:
        f2c_fg = obj_to_scene
        f2c_bg = None
        obj_to_world = f2c_fg
    xf = skinning_transforms(rest, np.array(parents), so3)
    posed = skin_points(pts, idx, w, xf, "dqs")  # [T, V, 3] object space
    ell = []
    sphere = trimesh.creation.icosphere(subdivisions=1)
    for j in range(len(parents)):
        v = sphere.vertices @ np.diag(bones.scales[j]) @ bones.rotations[j].T + bones.centers[j]
        ell.append((v, sphere.faces))

    folder.mkdir(parents=True, exist_ok=True)

    def frames(arr):
        if dict_frames:
            return {str(i): a.tolist() for i, a in zip(range(100, 100 + num_frames), arr)}
        return [a.tolist() for a in arr]

    ids = list(range(100, 100 + num_frames)) if dict_frames else list(range(num_frames))

    def save_obj(path: Path, v: np.ndarray, f: np.ndarray):
        path.parent.mkdir(parents=True, exist_ok=True)
        trimesh.Trimesh(v, f, process=False).export(path)

    def bone_obj(path: Path, frame: int, to_space: np.ndarray):
        if bone_style == "drawing":  # Lab4D's skeleton drawing: spheres on joints, then boxes on the links
            joints = g[frame, :, :3, 3] @ to_space[:3, :3].T + to_space[:3, 3]
            vs, fs, off = [], [], 0
            ball = trimesh.creation.uv_sphere(radius=0.02 * body, count=[4, 5])
            for p in joints:
                vs.append(np.asarray(ball.vertices) + p)
                fs.append(np.asarray(ball.faces) + off)
                off += len(ball.vertices)
            for i, p in enumerate(parents):
                if p >= 0:
                    a, b = joints[p], joints[i]
                    box = trimesh.creation.box(extents=[0.01 * body, 0.01 * body, np.linalg.norm(b - a)])
                    vs.append(np.asarray(box.vertices) * 0.5 + (a + b) / 2)
                    fs.append(np.asarray(box.faces) + off)
                    off += len(box.vertices)
            save_obj(path, np.concatenate(vs), np.concatenate(fs))
            return
        vs, fs, off = [], [], 0
        for j, (v, f) in enumerate(ell):
            m = to_space @ xf[frame, j]
            vs.append(v @ m[:3, :3].T + m[:3, 3])
            fs.append(f + off)
            off += len(v)
        save_obj(path, np.concatenate(vs), np.concatenate(fs))

    # The files hold Lab4D's OpenCV-style object space: y and z negated (C = diag(1, -1, -1)).
    C4 = np.diag([1.0, -1.0, -1.0, 1.0])
    motion = {"field2cam": frames(f2c_fg @ C4), "t_articulation": frames(C4 @ tart @ C4),
              "joint_so3": frames(so3 @ CV.T)}
    pts_file = pts @ CV.T
    posed_file = posed @ CV.T
    if layout == "main":
        cate = "cat"
        save_obj(folder / f"{cate}.obj", pts_file, faces)
        (folder / f"{cate}-motion.json").write_text(json.dumps(motion))
        for i, fid in enumerate(ids):
            cam = f2c_fg[i]
            save_obj(folder / f"{cate}-{fid:05d}.obj", posed[i] @ cam[:3, :3].T + cam[:3, 3], faces)
            if with_bones:
                bone_obj(folder / f"{cate}-{fid:05d}-bone.obj", i, cam)
    else:
        save_obj(folder / "fg-mesh.obj", pts_file, faces)
        (folder / "fg").mkdir(parents=True, exist_ok=True)
        (folder / "fg" / "motion.json").write_text(json.dumps(motion))
        for i, fid in enumerate(ids):
            save_obj(folder / "fg" / "mesh" / f"{fid:05d}.obj", posed_file[i], faces)
            if with_bones:
                bone_obj(folder / "fg" / "bone" / f"{fid:05d}.obj", i, C4)
        if with_bg:
            ground = trimesh.creation.box(extents=[20 * body, 0.01 * body, 20 * body])
            ground.apply_translation([0, 0.35 * body, 4 * body])  # y down: the floor below the cat
            save_obj(folder / "bg-mesh.obj", np.asarray(ground.vertices), np.asarray(ground.faces))
            (folder / "bg").mkdir(exist_ok=True)
            (folder / "bg" / "motion.json").write_text(json.dumps({"field2cam": frames(f2c_bg)}))
            (folder / "bg" / "field2world.json").write_text(json.dumps(field2world.tolist()))
        intr = np.tile([500.0, 510.0, 320.0, 240.0], (num_frames, 1))
        (folder / "camera.json").write_text(json.dumps({"raw_size": [480, 640], "intrinsics": intr.tolist()}))
    return Fixture(folder, layout, rest, so3, obj_to_world, f2c_fg, f2c_bg, field2world if layout == "ppr" else None,
                   scale, pts, posed, parents)
