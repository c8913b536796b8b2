"""The generator's plumbing on real stages, with a small untrained model (the shipped
checkpoint's quality is tested in tests/generate/test_quality.py)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom, UsdSkel

from pets_usd.generate.sampling import GenerateConfig, generate
from pets_usd.model.checkpoint import save_model
from pets_usd.core.species.template import default_cat
from pets_usd.usd.asset import write_cat_asset
from pets_usd.usd.validate import validate_layer
from tests.foundation_helpers import usd_skinned_world_points
from tests.generate.helpers import small_model


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("gen")
    write_cat_asset(default_cat(), d / "cat.usda")
    save_model(small_model(), d / "ckpt")
    return d


def make_room(path, up="Y", mpu=1.0):
    s = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(s, up)
    UsdGeom.SetStageMetersPerUnit(s, mpu)
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/Room").GetPrim())
    k = 1 / mpu

    def box(name, centre, size):
        c = UsdGeom.Cube.Define(s, f"/Room/{name}")
        c.CreateSizeAttr(1.0)
        if up == "Z":
            centre, size = (centre[0], -centre[2], centre[1]), (size[0], size[2], size[1])
        c.AddTranslateOp().Set(Gf.Vec3d(*[v * k for v in centre]))
        c.AddScaleOp().Set(Gf.Vec3f(*[v * k for v in size]))

    box("Floor", (0, -0.05, 0), (5, 0.1, 5))
    box("Table", (1.2, 0.35, 0), (0.8, 0.7, 0.8))
    s.Save()
    return path


def cli(*args):
    return subprocess.run([sys.executable, "-m", "pets_usd.cli", *map(str, args)], capture_output=True, text=True, timeout=300)


def test_generate_on_y_up_metre_room_validates_and_skins_every_frame(workdir, tmp_path):
    room = make_room(tmp_path / "room.usda")
    cfg = GenerateConfig(samples=2, seconds=1.5, seed=3, checkpoint=str(workdir / "ckpt"), use_cache=False)
    result = generate(room, workdir / "cat.usda", tmp_path / "shot.usda", cfg, start="0,0,0,90")
    assert sorted(result.animations) == ["sample_0", "sample_1"]
    for path in [result.shot, *result.animations.values()]:
        assert validate_layer(path) == [], path
    stage = Usd.Stage.Open(str(result.shot))
    assert stage.GetStartTimeCode() == 0 and stage.GetEndTimeCode() == 45
    vset = stage.GetPrimAtPath("/Shot/Cat").GetVariantSets().GetVariantSet("motion")
    assert vset.GetVariantNames() == ["sample_0", "sample_1"]
    for name in ("sample_0", "sample_1"):
        vset.SetVariantSelection(name)
        for t in range(46):
            pts = usd_skinned_world_points(stage, "/Shot/Cat", t)
            assert np.isfinite(pts).all()
    prov = stage.GetPrimAtPath("/Shot/Cat/Motion")
    assert prov.GetAttribute("pets:provenance:seed").Get() == 3
    assert prov.GetAttribute("pets:provenance:modelId").Get().startswith("sha256:")


def test_same_seed_same_bytes(workdir, tmp_path):
    room = make_room(tmp_path / "room.usda")
    cfg = GenerateConfig(samples=1, seconds=1.0, seed=5, checkpoint=str(workdir / "ckpt"))
    a = generate(room, workdir / "cat.usda", tmp_path / "a" / "shot.usda", cfg, start="0,0,0")
    b = generate(room, workdir / "cat.usda", tmp_path / "b" / "shot.usda", cfg, start="0,0,0")
    assert a.animations["sample_0"].read_bytes() == b.animations["sample_0"].read_bytes()
    c = generate(room, workdir / "cat.usda", tmp_path / "c" / "shot.usda", GenerateConfig(
        samples=1, seconds=1.0, seed=6, checkpoint=str(workdir / "ckpt")), start="0,0,0")
    assert c.animations["sample_0"].read_bytes() != a.animations["sample_0"].read_bytes()


def test_z_up_centimetre_stage_cat_is_45cm_and_on_the_floor(workdir, tmp_path):
    room = make_room(tmp_path / "room_zcm.usda", up="Z", mpu=0.01)
    cfg = GenerateConfig(samples=1, seconds=1.0, seed=1, checkpoint=str(workdir / "ckpt"))
    result = generate(room, workdir / "cat.usda", tmp_path / "shot.usda", cfg, start="-50,20,0,45")
    stage = Usd.Stage.Open(str(result.shot))
    assert UsdGeom.GetStageUpAxis(stage) == "Z" and UsdGeom.GetStageMetersPerUnit(stage) == 0.01
    pts = usd_skinned_world_points(stage, "/Shot/Cat", 0)
    # frame 0 is the rest pose at the start: paws on the floor (z = 0), head up, 45 cm nose to tail base
    assert abs(pts[:, 2].min()) < 0.5 and 30 < pts[:, 2].max() < 45
    skel = default_cat().skeleton
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetPrimAtPath("/Shot/Cat"))
    cache.Populate(root, Usd.TraverseInstanceProxies())
    q = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/Shot/Cat/Skel")))
    world = np.array(UsdGeom.Xformable(root.GetPrim()).ComputeLocalToWorldTransform(0)).T
    joints = np.array([np.array(m).T[:3, 3] for m in q.ComputeJointSkelTransforms(0)]) @ world[:3, :3].T + world[:3, 3]
    head_to_tail = np.linalg.norm(joints[3] - joints[12])
    canonical = np.linalg.norm(skel.rest_positions[3] - skel.rest_positions[12])
    assert head_to_tail == pytest.approx(100 * canonical, rel=1e-4)
    assert 40 < 100 * skel.body_length < 50


@pytest.mark.parametrize("case", ["no_geometry", "inside", "mid_air", "not_quad", "bad_checkpoint", "garbage_scene"])
def test_bad_input_one_line_exit_3_nothing_written(workdir, tmp_path, case):
    room = make_room(tmp_path / "room.usda")
    pet = workdir / "cat.usda"
    ckpt = workdir / "ckpt"
    start = "0,0,0"
    if case == "no_geometry":
        s = Usd.Stage.CreateNew(str(tmp_path / "empty.usda"))
        s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/E").GetPrim())
        s.Save()
        room = tmp_path / "empty.usda"
    elif case == "inside":
        start = "1.2,0.3,0"
    elif case == "mid_air":
        start = "0,1.0,0"
    elif case == "not_quad":
        figure = tmp_path / "figure.usda"
        s = Usd.Stage.CreateNew(str(figure))
        r = UsdSkel.Root.Define(s, "/Fig")
        s.SetDefaultPrim(r.GetPrim())
        sk = UsdSkel.Skeleton.Define(s, "/Fig/Skel")
        sk.CreateJointsAttr(["a", "a/b"])
        sk.CreateBindTransformsAttr([Gf.Matrix4d(1), Gf.Matrix4d(1)])
        sk.CreateRestTransformsAttr([Gf.Matrix4d(1), Gf.Matrix4d(1)])
        m = UsdGeom.Mesh.Define(s, "/Fig/Mesh")
        m.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
        m.CreateFaceVertexCountsAttr([3])
        m.CreateFaceVertexIndicesAttr([0, 1, 2])
        b = UsdSkel.BindingAPI.Apply(m.GetPrim())
        b.CreateSkeletonRel().SetTargets([sk.GetPath()])
        b.CreateJointIndicesPrimvar(False, 1).Set([0, 0, 1])
        b.CreateJointWeightsPrimvar(False, 1).Set([1.0, 1.0, 1.0])
        s.Save()
        pet = figure
    elif case == "bad_checkpoint":
        (tmp_path / "bad.safetensors").write_bytes(b"\x80\x04not a checkpoint")
        (tmp_path / "bad.json").write_text("{}")
        ckpt = tmp_path / "bad"
    elif case == "garbage_scene":
        room = tmp_path / "garbage.usdc"
        room.write_bytes(b"PXR-USDC garbage" * 10)
    out = tmp_path / "out" / "shot.usda"
    r = cli("generate", "--scene", room, "--pet", pet, "--start", start, "--checkpoint", ckpt, "-o", out, "--quiet")
    assert r.returncode == 3, r.stderr  # bad input: exit 3 (EXIT_INPUT)
    lines = [line for line in r.stderr.splitlines() if not line.startswith("pets-usd: warning")]
    assert len(lines) == 1 and lines[0].startswith("pets-usd generate: error: "), r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_mid_air_error_names_nearest_valid_spot(workdir, tmp_path):
    room = make_room(tmp_path / "room.usda")
    r = cli("generate", "--scene", room, "--pet", workdir / "cat.usda", "--start", "0,1.0,0",
            "--checkpoint", workdir / "ckpt", "-o", tmp_path / "shot.usda", "--quiet")
    assert "mid-air" in r.stderr and "nearest valid spot" in r.stderr


def test_auto_start_picks_a_supported_spot(workdir, tmp_path):
    room = make_room(tmp_path / "room.usda")
    cfg = GenerateConfig(samples=1, seconds=0.5, seed=2, checkpoint=str(workdir / "ckpt"))
    result = generate(room, workdir / "cat.usda", tmp_path / "shot.usda", cfg, auto_start=True)
    y = result.start[1, 3]
    assert abs(y) < 1e-6 or abs(y - 0.7) < 1e-6  # the floor or the table top


def test_of_the_latent_draws_the_clip_clear_of_furniture_is_chained():
    """With the scene checked, the draw whose kept paws are inside furniture in the fewest frames is kept:
    of a walk through a box and the same walk beside it, the one beside it; ties keep the first."""
    import functools

    from pets_usd.generate.sampling import _fewest_paws_inside, _kept_clip, standing_start
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.usd.scene import SceneMesh

    def box(lo, hi):
        v = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
        quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
        return SceneMesh(v, np.array([t for q in quads for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]))

    cat = default_cat()
    scene = SceneMesh.concat([box((-3, -0.1, -3), (3, 0, 3)), box((-0.5, 0, 0.5), (0.5, 0.4, 1.0))])
    query = SceneQuery(scene, cat.skeleton.body_length)
    pose, a0 = standing_start(cat.skeleton, np.eye(4))
    frames = 30
    walk = np.repeat(pose[None], frames, 0)
    walk[:, 2, 3] = np.linspace(0.0, 1.5, frames)  # along +Z, through the box at z 0.5-1.0
    beside = walk.copy()
    beside[:, 0, 3] += 1.2  # x 1.2: clear of the box
    arts = np.repeat(a0[None, None], 2, 0).repeat(frames, 1)
    kept = functools.partial(_kept_clip, cat.skeleton, None, query, 30.0)
    sk = cat.skeleton
    assert _fewest_paws_inside([walk, beside], arts, sk, sk, query, kept)[0] == 1
    assert _fewest_paws_inside([beside, walk], arts, sk, sk, query, kept)[0] == 0
    assert _fewest_paws_inside([beside, beside], arts, sk, sk, query, kept)[0] == 0


def test_of_the_latent_draws_one_that_walks_off_its_surface_is_kept_last_unless_it_jumps_down():
    """On a shelf 1.2 m up, a walk off its edge (which the clean-up turns into a fall) ranks after a walk
    that stays on it, even one with more frames of a paw inside furniture (a bar on the shelf); a clip
    planned to jump down may drop. Until session 16 a cat started on a 2.5 m cabinet walked off it, and
    its paws were inside furniture on the floor for the rest of the shot (246 frames)."""
    import functools

    from pets_usd.generate.evaluate_scene import paws_inside
    from pets_usd.generate.sampling import FALL_DROP, _fewest_paws_inside, _kept_clip, standing_start
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.model.locomotion import paw_positions
    from pets_usd.usd.scene import SceneMesh

    def box(lo, hi):
        v = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
        quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
        return SceneMesh(v, np.array([t for q in quads for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]))

    cat = default_cat()
    sk = cat.skeleton
    scene = SceneMesh.concat([box((-3, -0.1, -3), (3, 0, 3)), box((-0.5, 1.1, -0.5), (0.5, 1.2, 1.0)),
                              box((-0.3, 1.2, 0.36), (0.3, 1.5, 0.6))])  # the shelf, a block on it
    query = SceneQuery(scene, sk.body_length)
    start = np.eye(4)
    start[1, 3] = 1.2
    pose, a0 = standing_start(sk, start)
    frames = 40
    # along +Z at 0.1 m/s, slow enough for planted paws (the clean-up grounds those)
    off = np.repeat(pose[None], frames, 0)
    off[:, 2, 3] = np.linspace(0.9, 1.03, frames)  # over the shelf's edge at z = 1
    stays = off.copy()
    # its forepaws into the block, and its body so far in that moving it out (clear_body's 0.3 m) leaves
    # paws inside
    stays[:, 2, 3] = np.linspace(0.3, 0.43, frames)
    arts = np.repeat(a0[None, None], 2, 0).repeat(frames, 1)
    kept = functools.partial(_kept_clip, sk, None, query, 30.0)
    (fell, fell_art, _), (stayed, stayed_art, _) = kept(off, arts[0]), kept(stays, arts[1])
    assert fell[0, 1, 3] - fell[-1, 1, 3] > FALL_DROP  # the set-up: the clean-up drops one,
    inside = [paws_inside(query, paw_positions(w, a, sk)).any(1).sum() for w, a in ((fell, fell_art), (stayed, stayed_art))]
    assert inside[0] < inside[1]  # and the other has more frames of a paw inside furniture
    assert _fewest_paws_inside([off, stays], arts, sk, sk, query, kept, may_drop=False)[0] == 1
    assert _fewest_paws_inside([off, stays], arts, sk, sk, query, kept, may_drop=True)[0] == 0


def test_seam_easing_off_changes_only_what_follows_the_first_seam(workdir, tmp_path):
    """GenerateConfig.seam_easing=False gives each chained clip its own first steps: the motion is
    the eased one up to the first seam, and differs after it (the default, eased, is unchanged)."""
    from pets_usd.generate.sampling import chain_stride
    from pets_usd.model.checkpoint import load_model

    room = make_room(tmp_path / "room.usda")
    common = dict(samples=1, seconds=2.0, seed=2, checkpoint=str(workdir / "ckpt"), contact_cleanup=False)
    eased = generate(room, workdir / "cat.usda", tmp_path / "a" / "shot.usda", GenerateConfig(**common), start="0,0,0")
    again = generate(room, workdir / "cat.usda", tmp_path / "b" / "shot.usda",
                     GenerateConfig(**common, seam_easing=True), start="0,0,0")
    own = generate(room, workdir / "cat.usda", tmp_path / "c" / "shot.usda",
                   GenerateConfig(**common, seam_easing=False), start="0,0,0")
    assert eased.animations["sample_0"].read_bytes() == again.animations["sample_0"].read_bytes()
    seam = chain_stride(load_model(workdir / "ckpt").cfg)  # model frames = scene frames here (30 fps)
    a, b = eased.motions["sample_0"].root, own.motions["sample_0"].root
    assert np.array_equal(a[: seam + 1], b[: seam + 1])
    assert np.abs(a[seam + 1 :, :3, 3] - b[seam + 1 :, :3, 3]).max() > 1e-6
