"""Write quadruped BVH files with known motion for the importer tests.

The motion and its forward kinematics are computed here with scipy, independently of
pets_usd, so the tests compare the importer against an outside reference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

# name, parent, offset (Y-up, facing +Z, metres)
QUAD_BVH = [
    ("Hips", None, (0.0, 0.20, -0.10)),
    ("Spine", "Hips", (0.0, 0.01, 0.07)),
    ("Spine1", "Spine", (0.0, 0.005, 0.07)),
    ("Neck", "Spine1", (0.0, 0.01, 0.06)),
    ("Head", "Neck", (0.0, 0.07, 0.05)),
    ("LeftShoulder", "Spine1", (0.03, -0.01, 0.05)),
    ("LeftArm", "LeftShoulder", (0.01, -0.02, 0.0)),
    ("LeftForeArm", "LeftArm", (0.0, -0.08, -0.01)),
    ("LeftHand", "LeftForeArm", (0.0, -0.08, 0.0)),
    ("RightShoulder", "Spine1", (-0.03, -0.01, 0.05)),
    ("RightArm", "RightShoulder", (-0.01, -0.02, 0.0)),
    ("RightForeArm", "RightArm", (0.0, -0.08, -0.01)),
    ("RightHand", "RightForeArm", (0.0, -0.08, 0.0)),
    ("LeftUpLeg", "Hips", (0.035, -0.02, -0.01)),
    ("LeftLeg", "LeftUpLeg", (0.0, -0.08, 0.03)),
    ("LeftFoot", "LeftLeg", (0.0, -0.08, -0.03)),
    ("RightUpLeg", "Hips", (-0.035, -0.02, -0.01)),
    ("RightLeg", "RightUpLeg", (0.0, -0.08, 0.03)),
    ("RightFoot", "RightLeg", (0.0, -0.08, -0.03)),
    ("Tail", "Hips", (0.0, 0.01, -0.04)),
    ("Tail1", "Tail", (0.0, 0.0, -0.06)),
    ("Tail2", "Tail1", (0.0, 0.0, -0.06)),
]
END_SITES = {"Head": (0.0, 0.0, 0.04), "LeftHand": (0.0, -0.02, 0.03), "RightHand": (0.0, -0.02, 0.03),
             "LeftFoot": (0.0, -0.02, 0.03), "RightFoot": (0.0, -0.02, 0.03), "Tail2": (0.0, 0.0, -0.05)}
ROT_ORDERS = ["ZXY", "XYZ", "YZX", "ZYX", "YXZ", "XZY"]
# Y-up -> Z-up (+90 degrees about X)
Y_TO_Z = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])


def walk_rotations(num_frames: int, fps: float = 30.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations [T, J, 3, 3] and root positions [T, 3] of a walk (Y-up, metres)."""
    rng = np.random.default_rng(seed)
    t = np.arange(num_frames) / fps
    phase = 2 * np.pi * 1.5 * t
    names = [n for n, _, _ in QUAD_BVH]
    aa = np.zeros((num_frames, len(names), 3))
    legs = {"LeftArm": 0.0, "RightArm": np.pi, "LeftUpLeg": np.pi, "RightUpLeg": 0.0}
    for leg, off in legs.items():
        i = names.index(leg)
        aa[:, i, 0] = 0.5 * np.sin(phase + off)
        lower = names.index(leg.replace("Arm", "ForeArm").replace("UpLeg", "Leg"))
        aa[:, lower, 0] = 0.35 * np.sin(phase + off + 1.0) - (0.2 if "Up" in leg else -0.2)
        aa[:, lower + 1, 0] = 0.25 * np.sin(phase + off + 2.0)
    for i, n in enumerate(names):
        if n.startswith("Tail"):
            aa[:, i, 1] = 0.3 * np.sin(phase * 0.5 + i)
            aa[:, i, 0] = 0.1
        if n in ("Spine", "Spine1", "Neck"):
            aa[:, i, 1] = 0.08 * np.sin(phase)
            aa[:, i, 2] = 0.04 * np.cos(phase)
    aa[:, 0, 1] = 0.4 * np.sin(0.5 * t)  # hips heading wobble
    aa += rng.normal(0, 0.02, aa.shape)
    rot = Rotation.from_rotvec(aa.reshape(-1, 3)).as_matrix().reshape(num_frames, len(names), 3, 3)
    yaw = aa[:, 0, 1]
    root = np.stack([0.4 * np.cumsum(np.sin(yaw)) / fps, 0.20 + 0.01 * np.sin(2 * phase), 0.4 * np.cumsum(np.cos(yaw)) / fps], -1)
    return rot, root


def reference_fk(rot: np.ndarray, root: np.ndarray, offsets: np.ndarray, parents: list[int],
                 pos_extra: np.ndarray) -> np.ndarray:
    """World joint positions [T, J, 3]; local = T(offset + pos_extra) R, root translation = root."""
    t, j = rot.shape[:2]
    world_r = np.zeros_like(rot)
    world_p = np.zeros((t, j, 3))
    for i, p in enumerate(parents):
        trans = offsets[i] + pos_extra[:, i]
        if p < 0:
            world_r[:, i] = rot[:, i]
            world_p[:, i] = root + offsets[i] * 0
        else:
            world_r[:, i] = world_r[:, p] @ rot[:, i]
            world_p[:, i] = world_p[:, p] + (world_r[:, p] @ trans[..., None])[..., 0]
    return world_p


def write_quad_bvh(path: Path, num_frames: int = 40, up: str = "y", units: str = "cm", seed: int = 0,
                   extra_position_joint: str | None = "Neck") -> dict:
    """Write a quadruped BVH with varied channel orders; return the reference data.

    Returns a dict with ``names``, ``parents``, ``world`` (reference FK positions [T, J, 3] in
    the file's units and axes), ``feet`` (End Site of LeftFoot etc. [T, 4, 3]), ``fps``.
    """
    rng = np.random.default_rng(seed)
    scale = 100.0 if units == "cm" else 1.0
    axes = Y_TO_Z if up == "z" else np.eye(3)
    names = [n for n, _, _ in QUAD_BVH]
    parents = [names.index(p) if p else -1 for _, p, _ in QUAD_BVH]
    offsets = np.array([axes @ np.array(o) for _, _, o in QUAD_BVH]) * scale
    offsets[0] = 0.0  # the root's position is all in its channels
    rot, root = walk_rotations(num_frames, seed=seed)
    rot = axes @ rot @ axes.T
    root = (axes @ root.T).T * scale
    pos_extra = np.zeros((num_frames, len(names), 3))
    orders = {n: ROT_ORDERS[(i + seed) % len(ROT_ORDERS)] for i, n in enumerate(names)}
    pos_joints = {extra_position_joint} if extra_position_joint else set()
    if extra_position_joint:
        k = names.index(extra_position_joint)
        pos_extra[:, k] = rng.normal(0, 0.003, (num_frames, 3)) * scale
    world = reference_fk(rot, root, offsets, parents, pos_extra)
    # End sites
    world_r = np.zeros_like(rot)
    for i, p in enumerate(parents):
        world_r[:, i] = rot[:, i] if p < 0 else world_r[:, p] @ rot[:, i]
    feet = []
    for n in ("LeftHand", "RightHand", "LeftFoot", "RightFoot"):
        i = names.index(n)
        feet.append(world[:, i] + world_r[:, i] @ (axes @ np.array(END_SITES[n]) * scale))
    feet = np.stack(feet, 1)

    lines = ["HIERARCHY"]
    columns: list[np.ndarray] = []

    def emit(i: int, depth: int) -> None:
        ind = "  " * depth
        kw = "ROOT" if parents[i] < 0 else "JOINT"
        lines.append(f"{ind}{kw} {names[i]}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}  OFFSET {offsets[i][0]:.6f} {offsets[i][1]:.6f} {offsets[i][2]:.6f}")
        order = orders[names[i]]
        euler = Rotation.from_matrix(rot[:, i]).as_euler(order, degrees=True)  # intrinsic: R = R_a R_b R_c
        chans, cols = [], []
        if parents[i] < 0:
            for a, k in zip("XYZ", range(3)):
                chans.append(f"{a}position")
                cols.append(root[:, k])
        elif names[i] in pos_joints:  # position channels interleaved after the first rotation
            chans.append(f"{order[0]}rotation")
            cols.append(euler[:, 0])
            for a, k in zip("ZXY", (2, 0, 1)):
                chans.append(f"{a}position")
                cols.append(pos_extra[:, i, k])
            for a, k in zip(order[1:], (1, 2)):
                chans.append(f"{a}rotation")
                cols.append(euler[:, k])
            lines.append(f"{ind}  CHANNELS {len(chans)} {' '.join(chans)}")
            columns.extend(cols)
            chans = None
        if chans is not None:
            for a, k in zip(order, range(3)):
                chans.append(f"{a}rotation")
                cols.append(euler[:, k])
            lines.append(f"{ind}  CHANNELS {len(chans)} {' '.join(chans)}")
            columns.extend(cols)
        for c, p in enumerate(parents):
            if p == i:
                emit(c, depth + 1)
        if names[i] in END_SITES:
            e = axes @ np.array(END_SITES[names[i]]) * scale
            lines.append(f"{ind}  End Site")
            lines.append(f"{ind}  {{")
            lines.append(f"{ind}    OFFSET {e[0]:.6f} {e[1]:.6f} {e[2]:.6f}")
            lines.append(f"{ind}  }}")
        lines.append(f"{ind}}}")

    emit(0, 0)
    data = np.stack(columns, 1)
    lines += ["MOTION", f"Frames: {num_frames}", "Frame Time: 0.0333333"]
    lines += [" ".join(f"{v:.9f}" for v in row) for row in data]
    path.write_text("\n".join(lines) + "\n")
    return {"names": names, "parents": parents, "world": world, "feet": feet, "fps": 1 / 0.0333333,
            "hips_rotation": world_r[:, 0],
            "units": units, "up": up}
