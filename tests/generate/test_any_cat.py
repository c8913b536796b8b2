"""Any cat a TD brings: the body matrix (sizes, leg lengths, the real Lab4D cat, meshes rigged in
mid-stride and stretched poses) on a procedural room and the real bedroom, and a fuzz test of
random quad skeletons through ``generate``.

Figures per cell (3 samples x 6 s, shipped checkpoint) are printed by ``test_matrix_report``
(run with ``-s``). The contact lines are measured by :func:`pets_usd.generate.evaluate_scene.measure_motion`
(stance within 3 cm, frames with a paw inside furniture), the locomotion lines by
:mod:`pets_usd.model.locomotion` (moving fraction, stride per leg height of the locomotion runs).
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from pxr import Usd, UsdSkel

from pets_usd.core.errors import PetsError
from pets_usd.core.kinematics.legs import leg_chains
from pets_usd.core.species.quad import quad_from_rest
from pets_usd.core.species.template import CatTemplate, default_cat
from pets_usd.generate.goals import WanderConfig
from pets_usd.generate.sampling import GenerateConfig, generate
from pets_usd.usd.asset import write_cat_asset

pytestmark = pytest.mark.slow  # the matrix: 9 cats x 2 rooms x (cleaned + raw) generations, a few minutes

ROOMS = ("procedural", "bedroom")
SAMPLES, SECONDS, SEED = 3, 6.0, 1
# the motions set off at once: the bodies' locomotion is compared, not the wanderer's first rest
SET_OFF = WanderConfig(rest_first=False)
# The raw ratios pool these seeds' 3 x 6 s each (18 motions per cell). At one seed the template
# cat's own moving fraction ranged 0.34-0.73 over seeds 1-6 in the bedroom (3 of 6 seed pairs
# 0.7-1.3x apart): a ratio of two 3-motion figures cannot tell cats apart. Per motion the moving
# fraction spreads about 0.17 around 0.5, so 18 motions give each cell's mean about +-0.04 and
# a ratio of two cells about +-0.11 (one sd), inside the bar's +-0.3 at 2.5 sd.
RATIO_SEEDS = (1, 2, 3, 4, 5, 6)
# issue 19's must-show thresholds
WITHIN_3CM = 0.95
INSIDE_FRAMES = 0.02
RATIO = (0.7, 1.3)
# Every cell meets every line (measured 2026-12-22, shipped checkpoint; the matrix fixture takes about
# 2.5 min on 2 idle cores). Cleaned stance within 3 cm 0.953-1.000 and no frame with a paw inside
# furniture; raw moving 0.75-1.13x and stride 0.83-1.27x the template's. What took the last cells:
# - the automatic start is the widest of 8 valid spots (GenerateConfig.widest_start): the 0.3 m cat's
#   first spot was on the 27 cm sliver of scanned floor behind the bedroom's left wall (0.711 -> 1.000);
# - the motion's lengths follow the legs (retarget.motion_scale): with 25 % shorter legs the stride
#   per leg height was 1.33-1.6x the template's;
# - the ratios pool 6 seeds (RATIO_SEEDS above): the four bedroom cells listed before (0.3 m, 0.8 m,
#   legs +25 %, legs +-25 % per leg) were within 0.7-1.3x once measured on 18 motions.


def _legs_scaled(cat: CatTemplate, factors) -> CatTemplate:
    """The template with each leg's links below the shoulder/hip scaled; the mesh follows its joints
    (each vertex moves by the skin-weighted joint displacements), the lowest paw back at its height."""
    sk = cat.skeleton
    rest = sk.rest_positions
    new = rest.copy()
    for leg, f in zip(leg_chains(sk), factors):
        for j in (leg.middle, leg.end, leg.paw):
            p = sk.parents[j]
            new[j] = new[p] + f * (rest[j] - rest[p])
    pts = cat.points + (cat.joint_weights[..., None] * (new - rest)[cat.joint_indices]).sum(1)
    paws = list(sk.paw_joints)
    dy = rest[paws, 1].min() - new[paws, 1].min()
    new[:, 1] += dy
    pts[:, 1] += dy
    return replace(cat, skeleton=quad_from_rest(new), points=pts)


def _scaled(cat: CatTemplate, body_length: float) -> CatTemplate:
    f = body_length / cat.skeleton.body_length
    return replace(cat, skeleton=cat.skeleton.scaled(f), points=cat.points * f)


def _rigged_from_pose(cat: CatTemplate, so3: np.ndarray, folder, name: str):
    """The template mesh posed with the project's skinning, saved as OBJ and rigged again."""
    import trimesh

    from pets_usd.core.kinematics.skinning import pose_points
    from pets_usd.ingest.rig import RigConfig, rig_mesh

    posed = pose_points(cat.skeleton, cat.points, cat.joint_indices, cat.joint_weights, so3)
    src = folder / f"{name}.obj"
    trimesh.Trimesh(posed, cat.faces, process=False).export(src)
    out, _ = rig_mesh(src, folder / f"{name}.usda", RigConfig(units="m"))
    return out


def _pose(pairs) -> np.ndarray:
    so3 = np.zeros((25, 3))
    for j, pitch in pairs:
        so3[j, 0] = pitch
    return so3


MID_STRIDE = _pose([(4, -0.45), (5, 0.3), (8, 0.35), (17, 0.4), (18, -0.2), (21, -0.35), (22, 0.15)])
STRETCH = _pose([(0, 0.15), (4, -0.8), (5, 0.5), (8, -0.8), (9, 0.5), (17, 0.6), (21, 0.6)])


def _rooms(folder, shared):
    from pets_usd.ingest.meshes import import_mesh
    from pets_usd.synth.rooms import generate_room, write_scene

    rooms = {"procedural": write_scene(generate_room(np.random.default_rng(11)), folder / "procedural.usda")}
    if shared is not None:
        rooms["bedroom"] = import_mesh(shared / "rooms" / "van-gogh-room.mesh.ply", folder / "bedroom.usda", up="z")
    return rooms


def _shared():
    from tests.conftest import SHARED_DATA

    return SHARED_DATA if SHARED_DATA.is_dir() else None


@pytest.fixture(scope="module")
def cats(tmp_path_factory):
    d = tmp_path_factory.mktemp("cats")
    cat = default_cat()
    out = {
        "template 0.45 m": write_cat_asset(cat, d / "template.usda"),
        "scaled 0.3 m": write_cat_asset(_scaled(cat, 0.3), d / "s030.usda"),
        "scaled 0.8 m": write_cat_asset(_scaled(cat, 0.8), d / "s080.usda"),
        "legs +25 %": write_cat_asset(_legs_scaled(cat, [1.25] * 4), d / "long.usda"),
        "legs -25 %": write_cat_asset(_legs_scaled(cat, [0.75] * 4), d / "short.usda"),
        "legs +-25 % per leg": write_cat_asset(_legs_scaled(cat, [1.25, 0.75, 0.75, 1.25]), d / "mixed.usda"),
        "rigged mid-stride": _rigged_from_pose(cat, MID_STRIDE, d, "stride"),
        "rigged stretch": _rigged_from_pose(cat, STRETCH, d, "stretch"),
    }
    shared = _shared()
    if shared is not None:  # the Lab4D cat, rigged as a TD would (see ../shared/data/lab4d-cat/README.md)
        r = subprocess.run([sys.executable, "-m", "pets_usd.cli", "rig", str(shared / "lab4d-cat" / "cat-pikachu-mesh.obj"),
                            "-o", str(d / "lab4d.usda"), "--up=-y"], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        out["Lab4D cat"] = d / "lab4d.usda"
    return out


@pytest.fixture(scope="module")
def matrix(cats, tmp_path_factory):
    """Every cat x room: generated (cleaned and raw) and measured."""
    from pets_usd.generate.evaluate_scene import measure_motion
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.generate.sampling import load_generator_model
    from pets_usd.usd.asset import read_cat_asset
    from pets_usd.usd.scene import read_scene_geometry

    d = tmp_path_factory.mktemp("matrix")
    rooms = _rooms(d, _shared())
    model = load_generator_model(None)
    cells = {}
    for room_name, room in rooms.items():
        scene = read_scene_geometry(room)
        for cat_name, asset in cats.items():
            tpl = read_cat_asset(asset)
            query = SceneQuery(scene, tpl.skeleton.body_length)
            cell = {"error": None}
            for clean, seeds in ((True, (SEED,)), (False, RATIO_SEEDS)):
                tag = "clean" if clean else "raw"
                motions = []
                try:
                    for seed in seeds:
                        res = generate(room, asset, d / f"{abs(hash((cat_name, room_name)))}_{tag}_{seed}.usda",
                                       GenerateConfig(samples=SAMPLES, seconds=SECONDS, seed=seed, contact_cleanup=clean,
                                                      wandering=SET_OFF),
                                       auto_start=True, model=model)
                        motions += res.motions.values()
                        if seed == seeds[0]:
                            cell[f"{tag}_layers"] = [res.shot, *res.animations.values()]
                except PetsError as e:
                    cell["error"] = str(e)
                    break
                cell[f"{tag}_finite"] = all(np.isfinite(m.so3).all() and np.isfinite(m.root).all() for m in motions)
                recs = [measure_motion(f"m{i}", m.root, m.so3, m.fps, tpl, query, scene, np.random.default_rng(0))
                        for i, m in enumerate(motions)]
                cell[f"{tag}_within_3cm"] = sum(r.stance_near for r in recs) / max(1, sum(r.stance_pairs for r in recs))
                cell[f"{tag}_inside"] = sum(r.inside_frames for r in recs) / sum(r.frames for r in recs)
                cell[f"{tag}_moving"] = float(np.mean([r.loco.moving_fraction for r in recs]))
                strides = [run.stride_rel for r in recs for run in r.loco.runs if np.isfinite(run.stride_rel)]  # runs with a whole stride
                cell[f"{tag}_stride"] = float(np.median(strides)) if strides else float("nan")
            cells[(cat_name, room_name)] = cell
    return cells


def _ref(matrix, room, key):
    return matrix[("template 0.45 m", room)][key]


def test_matrix_report(matrix, capsys):
    """Print the matrix (not an assertion of quality; the lines below are)."""
    rows = []
    for (cat, room), c in matrix.items():
        if c["error"]:
            rows.append(f"{cat:22s} {room:10s} ERROR {c['error']}")
            continue
        ref_m, ref_s = _ref(matrix, room, "raw_moving"), _ref(matrix, room, "raw_stride")
        rows.append(f"{cat:22s} {room:10s} within3cm {c['clean_within_3cm']:.3f} (raw {c['raw_within_3cm']:.3f})  "
                    f"inside {c['clean_inside']:.3f} (raw {c['raw_inside']:.3f})  moving {c['raw_moving']:.3f} "
                    f"(x{c['raw_moving'] / ref_m if ref_m else float('nan'):.2f})  stride {c['raw_stride']:.2f} "
                    f"(x{c['raw_stride'] / ref_s if ref_s == ref_s and ref_s else float('nan'):.2f})")
    with capsys.disabled():
        print("\n" + "\n".join(rows))
    assert rows


def test_generate_succeeds_for_every_cat_in_every_room(matrix):
    from pets_usd.usd.validate import validate_layer

    assert {room for _, room in matrix} >= {"procedural"}
    for key, cell in matrix.items():
        assert cell["error"] is None, (key, cell["error"])
        assert cell["clean_finite"] and cell["raw_finite"], key
        for path in cell["clean_layers"][:2]:  # the shot and one animation layer per cell
            assert validate_layer(path) == [], (key, path)


def _cells(matrix):
    return [(k, c) for k, c in matrix.items() if c["error"] is None]


def test_paws_on_surfaces_after_the_cleanup(matrix):
    """Stance paws within 3 cm >= 95 % and a paw inside furniture in <= 2 % of frames, every cell."""
    bad = {f"{cat} / {room}": (round(c["clean_within_3cm"], 3), round(c["clean_inside"], 3))
           for (cat, room), c in _cells(matrix)
           if not (c["clean_within_3cm"] >= WITHIN_3CM and c["clean_inside"] <= INSIDE_FRAMES)}
    assert not bad, bad


def _ratios(matrix):
    """(cell, moving ratio, stride ratio) against the template in the same room; rooms where the template
    does not move (moving fraction 0: no ratio to take) are left out."""
    out = []
    for (cat, room), c in _cells(matrix):
        ref_m, ref_s = _ref(matrix, room, "raw_moving"), _ref(matrix, room, "raw_stride")
        if not ref_m > 0 or not ref_s == ref_s:
            continue
        out.append((f"{cat} / {room}", c["raw_moving"] / ref_m, c["raw_stride"] / ref_s))
    return out


def test_raw_motion_moves_like_the_template_cat(matrix):
    """Moving fraction and stride (per leg height) of the raw motion within 0.7-1.3x of the template's (issue 19),
    pooled over RATIO_SEEDS, in every room."""
    ratios = _ratios(matrix)
    assert {k for k, _, _ in ratios} == {f"{cat} / {room}" for (cat, room), c in _cells(matrix)}, "the template should move in every room"
    bad = {k: (round(m, 2), round(s, 2)) for k, m, s in ratios
           if not (RATIO[0] <= m <= RATIO[1] and RATIO[0] <= s <= RATIO[1])}  # a nan stride (no run) fails too
    assert not bad, bad


def _quad(x0, x1, z0, z1, y=0.0):
    return np.array([[x0, y, z0], [x1, y, z0], [x1, y, z1], [x0, y, z1]]), np.array([[0, 2, 1], [0, 3, 2]])  # normal +Y


def test_start_check_needs_support_under_every_paw_and_room_beside_the_body():
    """A start needs the floor under each paw where the pet stands (the template's rest wrists and ankles, 5-6 cm
    beside the body line, scaled to the body), not only along the line: the +25 % legs cat started with a
    hind paw over a hole in the bedroom floor (52 of the 66 stance paw-frames off the floor in one sample were
    that paw's), and a
    bigger cat needs more room beside it than the template's 8 cm."""
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.usd.scene import SceneMesh

    strip = SceneMesh(*_quad(-0.03, 0.03, -1.0, 1.0))  # the body line is supported, no paw is
    wide = SceneMesh(*_quad(-1.0, 1.0, -1.0, 1.0))
    for scale in (0.3, 0.45, 0.8):
        assert not SceneQuery(strip, scale).check_start(np.zeros(3), 0.0).ok
        assert SceneQuery(wide, scale).check_start(np.zeros(3), 0.0).ok
    # a wall 11 cm beside the body line (a box from x = 0.11 to 0.5): room for the template, not for a 0.8 m cat
    pts, faces = _quad(-1.0, 1.0, -1.0, 1.0)
    wall_pts = np.array([[x, y, z] for x in (0.11, 0.5) for y in (0.0, 0.6) for z in (-1.0, 1.0)])
    wall_faces = np.array([[0, 1, 3], [0, 3, 2], [0, 4, 5], [0, 5, 1], [0, 2, 6], [0, 6, 4]]) + 4  # its face at x = 0.11 meets the side ray
    walled = SceneMesh(np.concatenate([pts, wall_pts]), np.concatenate([faces, wall_faces]))
    assert SceneQuery(walled, 0.45).check_start(np.zeros(3), 0.0).ok
    check = SceneQuery(walled, 0.8).check_start(np.zeros(3), 0.0)
    assert not check.ok and "too close" in check.problem, check


# ---- fuzz: random valid quad skeletons ---------------------------------------------------------

def _random_cat(seed: int) -> CatTemplate:
    """The template with leg bone lengths 0.5-1.5x and a random rest pose: leg joints pitched within
    +-0.5 rad, spread +-0.15 rad, spine and tail +-0.15 rad; the mesh posed with it, standing on y = 0."""
    from pets_usd.core.kinematics.skinning import joint_world_positions, pose_points

    rng = np.random.default_rng(seed)
    cat = _legs_scaled(default_cat(), rng.uniform(0.5, 1.5, 4))
    sk = cat.skeleton
    so3 = np.zeros((25, 3))
    legs = leg_chains(sk)
    for leg in legs:
        for j in (leg.upper, leg.middle, leg.end):
            so3[j] = [rng.uniform(-0.5, 0.5), 0.0, rng.uniform(-0.15, 0.15)]
    for j in (0, 1, 2, 3, 12, 13, 14, 15, 16):
        so3[j] = rng.uniform(-0.15, 0.15, 3)
    rest = joint_world_positions(sk, so3)
    pts = pose_points(sk, cat.points, cat.joint_indices, cat.joint_weights, so3)
    dy = -pts[:, 1].min()
    rest[:, 1] += dy
    pts[:, 1] += dy
    return replace(cat, skeleton=quad_from_rest(rest), points=pts)


def _layer_finite(path) -> bool:
    stage = Usd.Stage.Open(str(path))
    for prim in stage.Traverse():
        if prim.IsA(UsdSkel.Animation):
            anim = UsdSkel.Animation(prim)
            for attr in (anim.GetRotationsAttr(), anim.GetTranslationsAttr(), anim.GetScalesAttr()):
                for t in attr.GetTimeSamples():
                    if not np.isfinite(np.asarray(attr.Get(t), dtype=np.float64)).all():
                        return False
        for attr in prim.GetAttributes():
            if attr.GetName().startswith("xformOp:"):
                for t in attr.GetTimeSamples():
                    if not np.isfinite(np.asarray(attr.Get(t), dtype=np.float64)).all():
                        return False
    return True


@pytest.fixture(scope="module")
def fuzz_room(tmp_path_factory):
    from tests.generate.test_sampling import make_room

    return make_room(tmp_path_factory.mktemp("fuzzroom") / "room.usda")


@pytest.mark.parametrize("seed", range(8))
def test_fuzz_library_succeeds_or_fails_in_one_line(seed, fuzz_room, tmp_path):
    asset = write_cat_asset(_random_cat(seed), tmp_path / "cat.usda")
    try:
        res = generate(fuzz_room, asset, tmp_path / "shot.usda", GenerateConfig(samples=1, seconds=2.0, seed=seed),
                       start="0,0,0,90")
    except PetsError as e:
        msg = str(e)
        assert "\n" not in msg and str(asset) in msg, msg
        return
    for m in res.motions.values():
        assert np.isfinite(m.so3).all() and np.isfinite(m.root).all()
    for path in res.animations.values():
        assert _layer_finite(path), path


@pytest.mark.parametrize("seed", [100, 101])
def test_fuzz_cli_succeeds_or_fails_in_one_line(seed, fuzz_room, tmp_path):
    asset = write_cat_asset(_random_cat(seed), tmp_path / "cat.usda")
    out = tmp_path / "shot.usda"
    r = subprocess.run([sys.executable, "-m", "pets_usd.cli", "generate", "--scene", str(fuzz_room), "--pet", str(asset),
                        "--start", "0,0,0,90", "--samples", "1", "--seconds", "2", "--seed", str(seed), "-o", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    if r.returncode == 0:
        for path in tmp_path.glob("anim_*.usda"):
            assert _layer_finite(path), path
    else:
        errors = [line for line in r.stderr.splitlines() if line.strip() and "%" not in line]
        # 2: a bad argument or a limit, 3: a bad input file (cli.main's exit codes); never 4, a bug
        assert r.returncode in (2, 3) and len(errors) == 1, r.stderr


def test_cli_refuses_a_pet_that_cannot_step_in_one_line(fuzz_room, tmp_path):
    """Legs shorter than the paw clearance: exit 3 (bad input), one line naming the asset and the leg, nothing written."""
    from pets_usd.generate.pet_check import paw_clearance

    cat = default_cat()
    total = np.linalg.norm(np.diff(cat.skeleton.rest_positions[[21, 22, 23]], axis=0), axis=1).sum()
    f = np.ones(4)
    f[3] = 0.8 * paw_clearance(cat.skeleton) / total
    asset = write_cat_asset(_legs_scaled(cat, f), tmp_path / "stubby.usda")
    out = tmp_path / "out" / "shot.usda"
    out.parent.mkdir()
    r = subprocess.run([sys.executable, "-m", "pets_usd.cli", "generate", "--scene", str(fuzz_room), "--pet", str(asset),
                        "--start", "0,0,0,90", "-o", str(out)], capture_output=True, text=True, timeout=600)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 3 and len(lines) == 1, r.stderr
    assert "stubby.usda" in lines[0] and "R_hip" in lines[0] and "cannot step" in lines[0], lines[0]
    assert not any(out.parent.iterdir())
