"""A closed procedural room (floor, four walls, a ceiling, furniture, no lights) with the cat walking in it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdGeom

from pets_usd.core.motion import Motion
from pets_usd.core.species.template import default_cat
from pets_usd.synth.rooms import WALL_THICKNESS, RoomConfig, generate_room, write_scene
from pets_usd.usd.animation import write_animation
from pets_usd.usd.asset import write_cat_asset
from pets_usd.usd.shot import write_shot

#: metres the cat walks over the shot
WALK_M = 0.8


def add_ceiling(scene_path: Path, size: tuple[float, float], height: float) -> None:
    """A ceiling quad over the whole room (walls included), facing down, in the scene layer."""
    stage = Usd.Stage.Open(str(scene_path))
    x, z = size[0] / 2 + WALL_THICKNESS, size[1] / 2 + WALL_THICKNESS
    mesh = UsdGeom.Mesh.Define(stage, "/Room/Ceiling")
    pts = [Gf.Vec3f(-x, height, -z), Gf.Vec3f(x, height, -z), Gf.Vec3f(x, height, z), Gf.Vec3f(-x, height, z)]
    mesh.CreatePointsAttr(pts)
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])  # counter-clockwise seen from below: faces down
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(pts))
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set([Gf.Vec3f(0.9, 0.9, 0.88)])
    stage.GetRootLayer().Save()


def walk(start: np.ndarray, yaw: float, num_frames: int, fps: float = 24.0) -> Motion:
    """The template cat walking ``WALK_M`` straight ahead from ``start`` [3] facing ``yaw`` (+Z towards +X)."""
    cat = default_cat()
    n = num_frames
    root = np.repeat(np.eye(4)[None], n, 0)
    c, s = np.cos(yaw), np.sin(yaw)
    root[:, :3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    ahead = np.array([s, 0.0, c])
    root[:, :3, 3] = start + np.linspace(0.0, WALK_M, n)[:, None] * ahead
    so3 = np.zeros((n, cat.skeleton.num_joints, 3))
    names = list(cat.skeleton.names)
    phase = np.linspace(0, 2 * np.pi, n)
    for leg, sign in (("L_shoulder", 1), ("R_hip", 1), ("R_shoulder", -1), ("L_hip", -1)):
        so3[:, names.index(leg), 0] = 0.4 * sign * np.sin(phase)
    return Motion(fps, root, so3, ["walk"] * n)


def cat_shot_in(scene: Path, folder: Path, num_frames: int = 8) -> tuple[Path, Motion]:
    """cat.usda + anim + shot.usda in ``folder`` over the scene layer ``scene`` (any up axis and units):
    the cat walks ``WALK_M`` straight ahead from the floor start (of 64 valid ones, seed 0) with the most
    free floor ahead of it."""
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.usd.scene import read_scene_geometry
    from pets_usd.usd.stage import StageFrame

    folder.mkdir(parents=True, exist_ok=True)
    cat = default_cat()
    geometry = read_scene_geometry(scene)
    query = SceneQuery(geometry, cat.skeleton.body_length, float(cat.points[:, 1].max()))
    starts = query.candidate_starts(64, np.random.default_rng(0))
    floor = float(starts[:, 1].min()) if len(starts) else 0.0
    best, best_free = None, -1.0
    for x, y, z, _ in starts:
        if y > floor + 0.05:  # on furniture
            continue
        for yaw in np.radians([0.0, 90.0, 180.0, 270.0]):
            if not query.check_start(np.array([x, y, z]), float(yaw)).ok:
                continue
            free = query.free_distance(np.array([x, y, z]), float(yaw))
            if free > best_free:
                best, best_free = (np.array([x, y, z]), float(yaw)), free
    assert best is not None and best_free > WALK_M + 0.3, "no free floor to walk on"
    motion = walk(best[0], best[1], num_frames)
    frame = StageFrame.from_stage(Usd.Stage.Open(str(scene)))
    asset = write_cat_asset(cat, folder / "cat.usda")
    anim = write_animation(motion, folder / "anim_walk.usda", cat.skeleton, frame=frame)
    shot = write_shot(folder / "shot.usda", scene, asset, {"walk": anim}, frame, motion.fps, 0, num_frames - 1)
    return shot, motion


def closed_room_cat_shot(folder: Path, num_frames: int = 8, seed: int = 3) -> tuple[Path, Motion]:
    """room.usda (with a ceiling, no lights) + cat.usda + anim + shot.usda; the cat walks across free floor."""
    folder.mkdir(parents=True, exist_ok=True)
    room = generate_room(np.random.default_rng(seed), RoomConfig(size_range=(4.0, 4.5), furniture_range=(2, 3), l_shape=0.0))
    scene = write_scene(room, folder / "room.usda")
    add_ceiling(scene, room.size, room.wall_height)
    return cat_shot_in(scene, folder, num_frames)
