"""``ClipDataset``: any folder of USD shots -> training clips (the batch contract of the motion model).

A shot is any stage with a pet (a SkelRoot with a bound SkelAnimation, read with
:func:`pets_usd.usd.animation.read_animation`) and scene geometry (everything that is not
under a SkelRoot, read with :func:`pets_usd.usd.scene.read_scene_geometry`). Every variant of
the pet's ``motion`` variantSet is a clip. The procedural corpus (``pets-usd synth``) and
Lab4D imports are both read this way.

One sample (``__getitem__``) is a window of T + 1 frames, as torch tensors:

- ``p_bg`` float32 [N_bg, 3]: scene points sampled area-weighted near the start, start frame.
- ``p_limb`` float32 [N_limb, 3]: limb vertices of the rest mesh, cat frame.
- ``d_fg`` float32 [1]: distance from the body centre at frame 0 to the scene surface.
- ``g`` float32 [T+1, 4, 4]: root poses in the start frame (``g[0]`` has zero translation and yaw).
- ``dg`` float32 [T, 9]: ``inv(g[t-1]) @ g[t]`` as 6D rotation + translation.
- ``a`` float32 [T+1, J, 3]: joint axis-angle.
- ``jump`` bool [T+1]: frames labelled ``jump_up`` / ``jump_down``.
- ``labels`` int64 [T+1]: ids into :data:`pets_usd.core.motion.BEHAVIOURS` (unknown or missing -> 0, idle).
- ``goal`` float32 [3], ``goal_mask`` float32 [1], ``goal_label`` int64 [], ``goal_heading`` float32 [2]:
  where the window ends (start frame), its last label and its last heading (sin, cos of the yaw in
  the start frame): the hindsight goal the generator is later asked to reach.
- ``a_prev`` float32 [J, 3]: joint axis-angle one frame before the window (``a[0]`` when none).
- ``rest`` float32 [J, 3]: the pet's rest joint positions (its skeleton, for the paw losses).
- ``hist`` float32 [H, 4, 4] (when ``history_frames``): the H root poses before the window.

With ``body_units`` every length above is divided by the pet's body scale (see
:mod:`pets_usd.data.conditions`).

The start frame and conditions come from :func:`pets_usd.data.conditions.build_conditions`,
the same code the generator uses.

Example:
    >>> ds = ClipDataset("corpus", DataConfig(T=64), split="train")  # doctest: +SKIP
    >>> ds[0]["g"].shape  # doctest: +SKIP
    torch.Size([65, 4, 4])
"""

from __future__ import annotations

import hashlib
import logging
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pets_usd.data.cache import ArrayCache, file_key
from pets_usd.core.errors import InputError
from pets_usd.core.motion import BEHAVIOURS, JUMP_BEHAVIOURS

log = logging.getLogger(__name__)

SHOT_SUFFIXES = (".usda", ".usdc", ".usd", ".usdz")


@dataclass(frozen=True)
class DataConfig:
    """How clips are cut and sampled.

    Args:
        T: steps per clip (clips have T + 1 frames).
        n_bg: background points.
        n_limb: limb points.
        stride: frames between the starts of consecutive windows of one clip (default T // 2).
        augment: random yaw + translation of motion and scene together (never on the "val" split).
        cache_dir: folder for the on-disk cache (None: no cache).
        radius: background triangles within this horizontal distance of the start are sampled (metres).
        val_fraction: fraction of scenes held out for ``split="val"``.
        seed: seed of the split and of the samples.
        max_shift: largest augmentation translation (metres).
        body_units: lengths in units of the pet's body scale (see pets_usd.data.conditions).
        history_frames: root poses before each window given as its history (0 = none).
        near_share: share of P_bg drawn near the start (see pets_usd.data.conditions).
        start_height_noise_m: with augmentation, s.d. of a vertical offset (metres x body scale)
            of the window's start and history that eases back to the ground truth over
            ``start_height_ramp_frames`` (:func:`pets_usd.data.augment.start_height_offset`);
            0 = none.
    """

    T: int = 64
    n_bg: int = 2048
    n_limb: int = 256
    stride: int | None = None
    augment: bool = True
    cache_dir: str | os.PathLike | None = None
    radius: float = 3.0
    val_fraction: float = 0.1
    seed: int = 0
    max_shift: float = 2.0
    body_units: bool = False
    history_frames: int = 0
    near_share: float = 0.0
    start_height_noise_m: float = 0.0
    start_height_ramp_frames: int = 16


@dataclass
class _Clip:
    shot: str
    variant: str | None
    root: np.ndarray  # float64 [F, 4, 4]
    so3: np.ndarray  # float32 [F, J, 3]
    labels: np.ndarray  # int64 [F]
    scene_id: str
    asset_id: str


def find_shots(folder: str | os.PathLike) -> list[Path]:
    """USD files of a shot folder (``folder/shots`` when it exists), sorted.

    Files that turn out not to be shots (assets, animation layers, scenes) are skipped by
    the readers; a file that is not USD at all is an error.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "not a folder of USD shots")
    base = folder / "shots" if (folder / "shots").is_dir() else folder
    shots = sorted(p for p in base.rglob("*") if p.suffix in SHOT_SUFFIXES and p.is_file() and not p.name.startswith("."))
    if not shots:
        raise InputError(folder, "no USD shots found (.usda/.usdc/.usd/.usdz)")
    return shots


def _label_ids(labels) -> np.ndarray:
    index = {b: i for i, b in enumerate(BEHAVIOURS)}
    return np.array([index.get(lab, 0) for lab in labels], dtype=np.int64)


def _skel_roots(stage):
    from pxr import Usd, UsdSkel

    return [p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()) if p.IsA(UsdSkel.Root)]


def _animated_pet(stage):
    """The first SkelRoot whose Skeleton has a bound skel:animationSource, or None."""
    from pxr import Usd, UsdSkel

    for root in _skel_roots(stage):
        for p in Usd.PrimRange(root, Usd.TraverseInstanceProxies()):
            if p.IsA(UsdSkel.Skeleton) and UsdSkel.BindingAPI(p).GetAnimationSourceRel().GetTargets():
                return root
    return None


def is_shot(path: str | os.PathLike) -> bool:
    """Whether a USD file composes an animated pet (assets, animation layers and scenes alone are not shots)."""
    from pets_usd.usd.asset import open_stage

    return _animated_pet(open_stage(path)) is not None


def _asset_layer(prim) -> str:
    for spec in prim.GetPrimStack():
        if spec.typeName == "SkelRoot":
            return spec.layer.realPath or spec.layer.identifier
    return str(prim.GetPath())


def read_shot(path: str | os.PathLike):
    """Read one shot: (clips as (variant, Motion), scene SceneMesh, template CatTemplate, asset id, dependencies).

    Raises:
        InputError: no pet (SkelRoot), no animation, or no scene geometry.
    """
    from pxr import Usd

    from pets_usd.usd.animation import read_animation
    from pets_usd.usd.asset import open_stage, read_cat_asset
    from pets_usd.usd.scene import read_scene_geometry

    stage = open_stage(path)
    pet = _animated_pet(stage)
    if pet is None:
        raise InputError(path, "not a shot: no pet (SkelRoot) with a bound animation")
    pet_path = str(pet.GetPath())
    vset = pet.GetVariantSets().GetVariantSet("motion") if pet.GetVariantSets().HasVariantSet("motion") else None
    variants = list(vset.GetVariantNames()) if vset else [None]
    clips = []
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        for v in variants:
            if v is not None:
                vset.SetVariantSelection(v)
            clips.append((v, read_animation(stage, prim_path=pet_path)))
    template = read_cat_asset(stage, root_path=pet_path)
    asset_id = _asset_layer(stage.GetPrimAtPath(pet_path))
    scene = read_scene_geometry(stage, skip_skel_roots=True)
    deps = sorted({l.realPath for l in stage.GetUsedLayers() if l.realPath})
    return clips, scene, template, asset_id, deps


class ClipDataset:
    """Windows of T + 1 frames over every clip of a folder of USD shots (a torch-style map dataset).

    Args:
        folder: a corpus folder (its ``shots/``) or any folder of shots.
        config: see :class:`DataConfig`.
        split: ``"train"``, ``"val"`` (held-out scenes) or ``"all"``.
        progress: show a progress bar while reading the shots.
    """

    def __init__(self, folder: str | os.PathLike, config: DataConfig = DataConfig(), split: str = "train",
                 progress: bool = False):
        if split not in ("train", "val", "all"):
            raise ValueError(f"split must be 'train', 'val' or 'all', not {split!r}")
        if config.T < 1 or config.n_bg < 1 or config.n_limb < 1 or (config.stride is not None and config.stride < 1):
            raise ValueError("DataConfig: T, n_bg, n_limb and stride must be at least 1")
        if not 0.0 <= config.val_fraction < 1.0:
            raise ValueError("DataConfig.val_fraction must be in [0, 1)")
        self.folder = Path(folder)
        self.config = config
        self.split = split
        self.stride = config.stride or max(1, config.T // 2)
        self.cache = ArrayCache(config.cache_dir)
        self.cache_hits = 0
        self._scenes: dict[str, object] = {}
        self._templates: dict[str, object] = {}
        self._draws: dict[int, int] = {}
        clips = self._load(find_shots(self.folder), progress)
        scene_ids = sorted({c.scene_id for c in clips})
        self.val_scenes = set(_held_out(scene_ids, config.val_fraction, config.seed))
        if split == "train":
            clips = [c for c in clips if c.scene_id not in self.val_scenes]
        elif split == "val":
            clips = [c for c in clips if c.scene_id in self.val_scenes]
        self.clips = clips
        need = config.T + 1
        self.windows: list[tuple[int, int]] = []
        for ci, c in enumerate(clips):
            n = len(c.root)
            if n < need:
                warnings.warn(f"{c.shot}: {n} frames, fewer than T + 1 = {need}; skipped", stacklevel=2)
                continue
            self.windows += [(ci, s) for s in range(0, n - need + 1, self.stride)]

    # ------------------------------------------------------------------ reading
    def _load(self, shots: list[Path], progress: bool) -> list[_Clip]:
        it = shots
        if progress:
            from tqdm import tqdm

            it = tqdm(shots, desc="reading shots", unit="shot")
        out: list[_Clip] = []
        for path in it:
            out += self._load_shot(path)
        if not out:
            raise InputError(self.folder, "no USD shots found (a shot composes a pet with a bound animation)")
        return out

    def _load_shot(self, path: Path) -> list[_Clip]:
        key = file_key(path)
        hit = self.cache.get("shot", key)
        if hit is not None:
            arrays, meta = hit
            if file_key(*meta["deps"]) == meta["deps_key"] and self._have_cached_parts(meta):
                self.cache_hits += 1
                return [
                    _Clip(str(path), v, arrays[f"root{i}"], arrays[f"so3{i}"], arrays[f"labels{i}"], meta["scene_id"],
                          meta["asset_id"])
                    for i, v in enumerate(meta["variants"])
                ]
        if not is_shot(path):
            log.debug("%s: not a shot, skipped", path)
            return []
        clips, scene, template, asset_id, deps = read_shot(path)
        scene_id = hashlib.sha256(np.ascontiguousarray(scene.points, dtype=np.float64).tobytes()
                                  + np.ascontiguousarray(scene.faces, dtype=np.int64).tobytes()).hexdigest()[:24]
        asset_key = hashlib.sha256(asset_id.encode()).hexdigest()[:24]
        self._scenes.setdefault(scene_id, scene)
        self._templates.setdefault(asset_key, template)
        arrays, result = {}, []
        for i, (v, m) in enumerate(clips):
            labels = _label_ids(m.labels) if m.labels is not None else np.zeros(m.num_frames, dtype=np.int64)
            c = _Clip(str(path), v, m.root, m.so3.astype(np.float32), labels, scene_id, asset_key)
            arrays.update({f"root{i}": c.root, f"so3{i}": c.so3, f"labels{i}": c.labels})
            result.append(c)
        self.cache.put("shot", key, arrays, {"variants": [v for v, _ in clips], "scene_id": scene_id,
                                             "asset_id": asset_key, "deps": deps, "deps_key": file_key(*deps)})
        self.cache.put("scene", scene_id, {"points": scene.points, "faces": scene.faces})
        self.cache.put("asset", asset_key, _template_arrays(template), {"names": list(template.skeleton.names)})
        return result

    def _have_cached_parts(self, meta) -> bool:
        for kind, key, store, build in (("scene", meta["scene_id"], self._scenes, _scene_from),
                                        ("asset", meta["asset_id"], self._templates, _template_from)):
            if key in store:
                continue
            hit = self.cache.get(kind, key)
            if hit is None:
                return False
            store[key] = build(*hit)
        return True

    # ------------------------------------------------------------------ samples
    def __len__(self) -> int:
        return len(self.windows)

    def scene_of(self, index: int):
        """The scene (SceneMesh, world frame) of sample ``index``."""
        return self._scenes[self.clips[self.windows[index][0]].scene_id]

    def template_of(self, index: int):
        return self._templates[self.clips[self.windows[index][0]].asset_id]

    def window(self, index: int) -> tuple[_Clip, int]:
        ci, start = self.windows[index]
        return self.clips[ci], start

    def __getitem__(self, index: int) -> dict:
        if not 0 <= index < len(self.windows):
            raise IndexError(index)
        augment = self.config.augment and self.split != "val"
        if augment:
            draw = self._draws.get(index, 0)
            self._draws[index] = draw + 1
            rng = np.random.default_rng([self.config.seed, index, draw])
        else:
            rng = np.random.default_rng([self.config.seed, index])
        return self.sample(index, rng, augment)

    def sample(self, index: int, rng: np.random.Generator, augment: bool, transform: np.ndarray | None = None) -> dict:
        """Sample ``index`` with ``rng``; ``transform`` [4, 4] forces the augmentation's world transform."""
        import torch

        from pets_usd.data.augment import apply_to_world, random_yaw_translation
        from pets_usd.data.conditions import ConditionConfig, build_conditions, to_body_units
        from pets_usd.core.geometry.rotations import yaw_of
        from pets_usd.core.geometry.se3 import invert_rigid, rigid_to_9d
        from pets_usd.usd.scene import SceneMesh

        clip, s = self.window(index)
        T, H = self.config.T, self.config.history_frames
        h0 = max(0, s - H)
        root = clip.root[h0 : s + T + 1]
        scene = self._scenes[clip.scene_id]
        if transform is None and augment:
            transform = random_yaw_translation(rng, self.config.max_shift)
        if transform is not None:
            root, pts = apply_to_world(transform, root, scene.points)
            scene = SceneMesh(pts, scene.faces)
        past, root = root[: s - h0], root[s - h0 :]
        template = self._templates[clip.asset_id]
        if augment and self.config.start_height_noise_m > 0:
            from pets_usd.data.augment import start_height_offset

            offset = rng.normal(0.0, self.config.start_height_noise_m) * template.skeleton.body_scale
            past, root = start_height_offset(past, root, offset, self.config.start_height_ramp_frames)
        labels = clip.labels[s : s + T + 1]
        cfg = ConditionConfig(self.config.n_bg, self.config.n_limb, self.config.radius, self.config.body_units, H,
                              self.config.near_share)
        cond = build_conditions(scene, root[0], template, cfg, rng, past=past,
                                goal=root[-1][:3, 3], goal_label=int(labels[-1]), goal_yaw=float(yaw_of(root[-1][:3, :3])))
        g = to_body_units(invert_rigid(cond["start_frame"])[None] @ root, cond["body_scale"])
        dg = rigid_to_9d(invert_rigid(g[:-1]) @ g[1:])
        jump_ids = [BEHAVIOURS.index(b) for b in JUMP_BEHAVIOURS]
        extra = {"hist": torch.from_numpy(cond["hist"])} if H else {}
        return {
            **extra,
            "goal": torch.from_numpy(cond["goal"]),
            "goal_mask": torch.from_numpy(cond["goal_mask"]),
            "goal_heading": torch.from_numpy(cond["goal_heading"]),
            "goal_label": torch.tensor(cond["goal_label"], dtype=torch.int64),
            "a_prev": torch.from_numpy(np.ascontiguousarray(clip.so3[max(s - 1, 0)], dtype=np.float32)),
            "rest": torch.from_numpy((template.skeleton.rest_positions / cond["body_scale"]).astype(np.float32)),
            "p_bg": torch.from_numpy(np.ascontiguousarray(cond["p_bg"], dtype=np.float32)),
            "p_limb": torch.from_numpy(np.ascontiguousarray(cond["p_limb"], dtype=np.float32)),
            "d_fg": torch.from_numpy(np.ascontiguousarray(cond["d_fg"], dtype=np.float32)),
            "g": torch.from_numpy(g.astype(np.float32)),
            "dg": torch.from_numpy(dg.astype(np.float32)),
            "a": torch.from_numpy(np.ascontiguousarray(clip.so3[s : s + T + 1], dtype=np.float32)),
            "jump": torch.from_numpy(np.isin(labels, jump_ids)),
            "labels": torch.from_numpy(np.ascontiguousarray(labels, dtype=np.int64)),
        }


def _held_out(scene_ids: list[str], fraction: float, seed: int) -> list[str]:
    if len(scene_ids) < 2 or fraction <= 0:
        return []
    n = min(len(scene_ids) - 1, max(1, int(np.ceil(fraction * len(scene_ids)))))
    order = np.random.default_rng(seed).permutation(len(scene_ids))
    return [scene_ids[i] for i in order[:n]]


def _scene_from(arrays, meta=None):
    from pets_usd.usd.scene import SceneMesh

    return SceneMesh(arrays["points"], arrays["faces"])


def _template_arrays(t) -> dict[str, np.ndarray]:
    sk = t.skeleton
    return {"points": t.points, "faces": t.faces, "normals": t.normals, "uvs": t.uvs,
            "joint_indices": t.joint_indices, "joint_weights": t.joint_weights, "rest": sk.rest_positions,
            "parents": sk.parents, "limb": np.array(sk.limb_joints, dtype=np.int64),
            "paw": np.array(sk.paw_joints, dtype=np.int64)}


def _template_from(a, meta):
    from pets_usd.core.species.quad import QUAD_NAMES, QUAD_SYMMETRY, Skeleton
    from pets_usd.core.species.template import CatTemplate

    names = tuple(meta["names"])
    sym = QUAD_SYMMETRY if names == QUAD_NAMES else ()
    sk = Skeleton(names, a["parents"], a["rest"], sym, tuple(int(i) for i in a["limb"]), tuple(int(i) for i in a["paw"]))
    return CatTemplate(sk, a["points"], a["faces"], a["normals"], a["uvs"], a["joint_indices"], a["joint_weights"])
