"""Scene-level evaluation: hand-worked contact, penetration, inside-furniture and seam figures on
hand-made scenes; the command end to end on a procedural room with the shipped checkpoint."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pets_usd.core.species.template import default_cat
from pets_usd.generate.evaluate_scene import SCENE_SUMMARY, measure_motion, reference_records, summarise_records
from pets_usd.generate.sampling import standing_start
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.usd.scene import SceneMesh

CAT = default_cat()


def box(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """A closed axis-aligned box, outward-facing triangles."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pts = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = []
    for a, b, c, d in quads:
        faces += [[a, b, c], [a, c, d]]
    faces = np.array(faces)
    centre = pts.mean(0)
    for f in faces:  # orient outward
        n = np.cross(pts[f[1]] - pts[f[0]], pts[f[2]] - pts[f[0]])
        if n @ (pts[f].mean(0) - centre) < 0:
            f[[1, 2]] = f[[2, 1]]
    return pts, faces


def floor_scene(*boxes) -> SceneMesh:
    pts = np.array([[-3.0, 0, -3], [3, 0, -3], [3, 0, 3], [-3, 0, 3]])
    faces = np.array([[0, 2, 1], [0, 3, 2]])  # normal +Y
    for lo, hi in boxes:
        bp, bf = box(lo, hi)
        faces = np.concatenate([faces, bf + len(pts)])
        pts = np.concatenate([pts, bp])
    return SceneMesh(pts, faces)


def standing(frames: int = 40, lift: float = 0.0):
    root, so3 = standing_start(CAT.skeleton, np.eye(4))
    root = np.repeat(root[None], frames, 0)
    root[:, 1, 3] += lift
    return root, np.repeat(so3[None], frames, 0)


def measure(scene, root, so3, **kw):
    return measure_motion("t", root, so3, 30.0, CAT, SceneQuery(scene, CAT.skeleton.body_length), scene,
                          np.random.default_rng(0), **kw)


def test_standing_on_the_floor_is_in_contact_and_not_inside():
    rec = measure(floor_scene(), *standing())
    # standing_start solves the legs so every sole is on y = 0: all 4 x 40 paw-frames are stance, within 3 cm
    assert rec.stance_pairs == 160 and rec.stance_near == 160
    assert rec.inside_frames == 0 and rec.penetration_cm == pytest.approx(0, abs=1e-6)
    assert rec.paw_floating_cm == pytest.approx(0, abs=1e-6)
    assert rec.loco.moving_fraction == 0.0


@pytest.mark.parametrize("lift, near", [(0.02, 160), (0.04, 0)])
def test_stance_within_3cm_counts_soles_by_their_height(lift, near):
    rec = measure(floor_scene(), *standing(lift=lift))
    assert rec.stance_near == near
    assert rec.paw_floating_cm == pytest.approx(100 * lift, abs=1e-6)


def test_sunk_paws_are_inside_and_penetrate_by_the_sink():
    rec = measure(floor_scene(), *standing(lift=-0.05))
    # every paw joint (1.2-2.5 cm above its sole) is 2.5-3.8 cm under the floor: every frame has a paw inside
    assert rec.inside_frames == rec.frames
    assert rec.penetration_cm == pytest.approx(5.0, abs=1e-6) and rec.stance_near == 0


def test_penetration_is_that_of_the_lowest_paw():
    """A 2 cm slab under the fore paws only: the fore soles are 2 cm inside it, the hind ones on the floor."""
    slab = floor_scene(((-0.3, 0.0, 0.03), (0.3, 0.02, 0.5)))  # fore paws at z = 0.13, hind at z = -0.15
    rec = measure(slab, *standing())
    assert rec.penetration_cm == pytest.approx(2.0, abs=1e-6) and rec.paw_floating_cm == pytest.approx(0.0, abs=1e-6)
    assert rec.stance_near == 160  # 2 cm off the surface is within 3 cm


def test_a_shelf_just_above_the_paws_is_not_their_floor():
    """A shelf 15-20 cm over the floor above the cat (within the 30 cm the clean-up searches above a paw):
    its underside faces down, so the paws still stand on the floor, not 15 cm inside the shelf."""
    shelf = floor_scene(((-0.4, 0.15, -0.4), (0.4, 0.2, 0.4)))
    rec = measure(shelf, *standing())
    assert rec.penetration_cm == pytest.approx(0.0, abs=1e-6) and rec.stance_near == 160 and rec.inside_frames == 0


def test_paws_inside_a_box_are_inside_furniture():
    inside = floor_scene(((-0.4, 0.0, -0.4), (0.4, 0.5, 0.4)))  # a 50 cm block where the cat stands
    beside = floor_scene(((1.0, 0.0, 1.0), (1.5, 0.5, 1.5)))
    assert measure(inside, *standing()).inside_frames == 40
    assert measure(beside, *standing()).inside_frames == 0


def open_box(lo, hi, flip: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A box without its bottom (a bed frame or a cabinet modelled open underneath); ``flip``: inward winding."""
    pts, faces = box(lo, hi)
    faces = faces[~np.isclose(pts[faces][..., 1], lo[1]).all(1)]
    return pts, faces[:, ::-1] if flip else faces


def scene_with(*meshes) -> SceneMesh:
    scene = floor_scene()
    pts, faces = scene.points, scene.faces
    for bp, bf in meshes:
        faces = np.concatenate([faces, bf + len(pts)])
        pts = np.concatenate([pts, bp])
    return SceneMesh(pts, faces)


def test_a_paw_on_the_floor_under_an_open_bed_is_not_inside_it():
    """A bed frame 30-75 cm up with no underside over the whole cat: an upward ray from a paw meets the
    mattress from behind, as inside a closed box, but the paws stand on the floor in the open space under
    it (the template cat in the real bedroom backs under its bed: 168 of its 724 stance paw-frames in one
    sample were counted 70-75 cm deep in the bed)."""
    bed = scene_with(open_box((-0.5, 0.3, -0.5), (0.5, 0.75, 0.5)))
    rec = measure(bed, *standing())
    assert rec.inside_frames == 0 and rec.stance_near == 160 and rec.penetration_cm == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("flip", [False, True])
def test_paws_inside_a_bottomless_cabinet_are_inside(flip):
    """A cabinet down to the floor with no bottom face (either winding: the scene's outward normals decide)
    around the cat: its walls enclose the paws, so they are inside it, sunk 50 cm under its top."""
    cabinet = scene_with(open_box((-0.4, 0.0, -0.4), (0.4, 0.5, 0.4), flip=flip))
    rec = measure(cabinet, *standing())
    assert rec.inside_frames == 40 and rec.stance_near == 0


def test_a_raised_rest_paw_is_measured_from_its_flat_sole():
    """The template with its legs 25 % longer stands its hind paw joints 4.4 cm up in the rest pose (the
    mesh follows the joints); standing on the floor its soles touch it (legs.paw_sole_heights, as the
    clean-up plants them), not 3.2 cm under it, as the rest height of the paw joint would say."""
    from tests.generate.test_any_cat import _legs_scaled
    from pets_usd.core.kinematics.legs import raised_paws, leg_chains

    cat = _legs_scaled(CAT, [1.25] * 4)
    assert raised_paws(cat.skeleton, leg_chains(cat.skeleton)).tolist() == [False, False, True, True]
    root, so3 = standing_start(cat.skeleton, np.eye(4))
    root, so3 = np.repeat(root[None], 40, 0), np.repeat(so3[None], 40, 0)
    rec = measure_motion("t", root, so3, 30.0, cat, SceneQuery(floor_scene(), cat.skeleton.body_length), floor_scene(),
                         np.random.default_rng(0))
    assert rec.stance_pairs == 160 and rec.stance_near == 160 and rec.inside_frames == 0


def test_seams_are_measured_against_the_changes_inside_clips():
    fps, n = 30.0, 194  # seams at frames 64, 128 and 192 (a change at frame t needs frame t + 1)
    root, so3 = standing(n)
    t = np.arange(n - 1) / fps
    # speed 0.5 + 0.1 sin(2 pi t): frame-to-frame changes up to 0.1 x 2 pi / 30 = 0.021 m/s inside clips;
    # it drops by 0.3 m/s more at the first seam; at the others (t = 4.27 s and 6.4 s) it changes as inside clips
    v = 0.5 + 0.1 * np.sin(2 * np.pi * t) - 0.3 * (np.arange(n - 1) >= 64)
    root[1:, 2, 3] += np.cumsum(v) / fps
    rec = measure(floor_scene(), root, so3, seam_period=64)
    assert rec.seam_changes[0] == pytest.approx(abs(v[64] - v[63]), abs=1e-9)  # = |0.1 (sin - sin) - 0.3|
    assert len(rec.seam_changes) == 3 and (rec.seam_changes[1:] < np.percentile(rec.inside_changes, 95)).all()
    assert rec.inside_changes.max() <= 0.1 * 2 * np.pi / fps + 1e-9
    s = summarise_records([rec], n_boot=20)
    assert s["seam_within_p95"]["value"] == pytest.approx(2 / 3)  # the first seam is not within, the others are
    assert s["seam_to_p95"]["value"] < 1.0  # the median seam (one of the two smooth ones) is within


def test_seams_given_as_frames_are_measured_where_the_segments_join():
    """A generated shot's segments vary in length (a played jump, a lie's get-up): its seams are the
    frames the generator reports, not every chain stride. A drop in speed at frame 85 is one seam
    there; measured every 64 frames it is missed and counted inside a clip."""
    fps, n = 30.0, 194
    root, so3 = standing(n)
    v = 0.5 - 0.3 * (np.arange(n - 1) >= 85)
    root[1:, 2, 3] += np.cumsum(v) / fps
    joined = measure(floor_scene(), root, so3, seams=np.array([48, 85, 133]))
    assert joined.seam_changes.tolist() == pytest.approx([0.0, 0.3, 0.0], abs=1e-9)
    assert joined.inside_changes.max() == pytest.approx(0.0, abs=1e-9)
    strided = measure(floor_scene(), root, so3, seam_period=64)
    assert strided.seam_changes.max() == pytest.approx(0.0, abs=1e-9)
    assert strided.inside_changes.max() == pytest.approx(0.3, abs=1e-9)


def test_summary_names_every_statistic():
    rec = measure(floor_scene(), *standing())
    s = summarise_records([rec, rec], n_boot=20)
    assert set(s) == set(SCENE_SUMMARY)
    assert s["stance_within_3cm"] == {"value": 1.0, "ci": [1.0, 1.0]}


@pytest.fixture(scope="module")
def room_and_corpus(tmp_path_factory):
    from pets_usd.synth.clip import ClipConfig
    from pets_usd.synth.corpus import CorpusConfig, build_corpus

    d = tmp_path_factory.mktemp("eval_scene")
    build_corpus(d / "corpus", CorpusConfig(scenes=2, clips_per_scene=1, seed=5, clip=ClipConfig(seconds=(3.0, 4.0))), workers=1)
    return d, sorted((d / "corpus" / "scenes").glob("*.usda"))[0], d / "corpus"


def test_reference_records_are_the_corpus_clips(room_and_corpus):
    _, _, corpus = room_and_corpus
    recs = reference_records(corpus, "all", 64, 30.0)
    assert len(recs) == 2
    for r in recs:
        # a clip of F frames has (F - 1) // 64 whole one-clip windows, each with net <= path
        assert len(r.windows) == (r.frames - 1) // 64 and (r.windows[:, 1] <= r.windows[:, 0] + 1e-9).all()
        assert r.seam_changes.size == 0


def test_eval_scene_command_end_to_end(room_and_corpus):
    from pets_usd.cli.main import main

    d, room, corpus = room_and_corpus
    out = d / "eval.json"
    rc = main(["eval-scene", str(room), "--samples", "2", "--seconds", "2.2", "--seed", "1", "--reference", str(corpus),
               "--reference-split", "all", "--bootstrap", "50", "--json", str(out)])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert set(doc) == {"info", "raw", "cleaned", "reference"}
    for key in ("raw", "cleaned"):
        assert len(doc[key]["clips"]) == 2
        # 2.2 s = 66 frames at 30 fps: two chained 64-step clips, one seam each
        assert all(len(c["seam_changes"]) == 1 for c in doc[key]["clips"])
        assert doc[key]["apd"]["apd_joints_cm"] > 0  # two samples from one start differ
        assert doc["reference"]["wasserstein"][key]["path_m"] >= 0
    before = out.read_bytes()
    assert main(["eval-scene", str(room), "--samples", "1", "--seconds", "1", "--json", str(out)]) == 3  # exists, no --force
    assert out.read_bytes() == before
    assert main(["eval-scene", str(room), "--samples", "0", "--json", str(d / "x.json")]) == 2
    assert main(["eval-scene", str(room), "--starts", "0", "--json", str(d / "x.json")]) == 2
    assert not (d / "x.json").exists()


def test_root_pops_are_counted_and_a_jump_arc_is_not():
    """A standing cat whose root goes up 0.2 m for two frames (the clean-up's pop under a low table top,
    room 27): two pop frames; the same cat on a 0.4 s jump arc of 0.2 m (a parabola, 12 frames): none."""
    root, so3 = standing(40)
    popped = root.copy()
    popped[20:22, 1, 3] += 0.2
    arc = root.copy()
    t = np.arange(13) / 12.0
    arc[14:27, 1, 3] += 0.8 * t * (1 - t)  # 0.2 m at the top
    counts = [measure(floor_scene(), r, so3).pop_frames for r in (root, popped, arc)]
    assert counts == [0, 2, 0]
    s = summarise_records([measure(floor_scene(), popped, so3)], n_boot=20)
    assert s["root_pop_frames"]["value"] == pytest.approx(2 / 40)
