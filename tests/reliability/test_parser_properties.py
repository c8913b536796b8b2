"""Property-based tests of the BVH parser and the Lab4D reader: any input either parses to
consistent arrays or fails with one InputError naming the file, never another exception."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pets_usd.core.errors import InputError
from pets_usd.ingest.bvh import parse_bvh
from pets_usd.ingest.lab4d import read_export

ORDERS = ["Xrotation Yrotation Zrotation", "Zrotation Xrotation Yrotation", "Yrotation Zrotation Xrotation"]


def bvh_text(depths: list[int], frames: int, orders: list[int], values: list[float]) -> str:
    """A well-formed BVH: a chain-and-branch hierarchy from ``depths``, ``frames`` frames of ``values``."""
    lines = ["HIERARCHY", "ROOT Hips", "{", "  OFFSET 0 0 0", "  CHANNELS 6 Xposition Yposition Zposition " + ORDERS[orders[0] % 3]]
    channels = 6
    open_blocks = 1
    for i, d in enumerate(depths):
        d = min(d, open_blocks)
        while open_blocks > d:
            lines.append("}")
            open_blocks -= 1
        lines += [f"JOINT J{i}", "{", f"  OFFSET {i * 0.1:.3f} 1 0", f"  CHANNELS 3 {ORDERS[orders[(i + 1) % len(orders)] % 3]}"]
        channels += 3
        open_blocks += 1
    lines += ["End Site", "{", "  OFFSET 0 1 0", "}"]
    lines += ["}"] * open_blocks
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    for f in range(frames):
        row = [values[(f * channels + c) % len(values)] for c in range(channels)]
        lines.append(" ".join(f"{v:.4f}" for v in row))
    return "\n".join(lines) + "\n"


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(1, 4), min_size=1, max_size=8), st.integers(1, 6), st.lists(st.integers(0, 2), min_size=1, max_size=9),
       st.lists(st.floats(-180, 180, allow_nan=False), min_size=1, max_size=20))
def test_well_formed_bvh_parses_consistently(depths, frames, orders, values):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "a.bvh"
        path.write_text(bvh_text(depths, frames, orders, values))
        clip = parse_bvh(path)
    j = len(depths) + 1
    assert len(clip.names) == j and clip.parents[0] == -1 and all(p < i for i, p in enumerate(clip.parents))
    assert clip.motion.shape == (frames, 6 + 3 * len(depths)) and np.isfinite(clip.motion).all()
    assert clip.offsets.shape == (j, 3)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 4), st.integers(1, 4), st.integers(0, 10_000), st.sampled_from(["cut", "nan", "extra", "flip"]))
def test_damaged_bvh_is_an_input_error_or_parses(depth, frames, where, damage):
    text = bvh_text([depth] * 3, frames, [0, 1, 2], [1.0, 2.0, 3.0])
    cut = where % max(len(text), 1)
    if damage == "cut":
        text = text[:cut]
    elif damage == "nan":
        text = text.replace("2.0000", "nan", 1)
    elif damage == "extra":
        text = text[:cut] + " 7 " + text[cut:]
    else:
        text = text[:cut] + text[cut:].replace("{", "}", 1)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bad.bvh"
        path.write_text(text)
        try:
            clip = parse_bvh(path)
        except InputError as exc:
            assert "bad.bvh" in str(exc)
            return
    assert np.isfinite(clip.motion).all()


@settings(max_examples=25, deadline=None)
@given(st.sampled_from(["field2cam", "t_articulation", "joint_so3"]), st.sampled_from(["drop", "nan", "shape", "scale"]),
       st.integers(0, 5))
def test_damaged_lab4d_motion_is_an_input_error(key, damage, frame):
    from tests.ingest.lab4d_fixtures import write_lab4d_export

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "export"
        write_lab4d_export(folder, layout="main", num_frames=6)
        motion_file = next(folder.rglob("*motion.json"))
        data = json.loads(motion_file.read_text())
        entries = data[key]
        items = entries if isinstance(entries, list) else list(entries.values())
        i = frame % len(items)
        if damage == "drop":
            if isinstance(entries, list):
                entries.pop(i)
            else:
                entries.pop(list(entries)[i])
        elif damage == "nan":
            arr = np.array(items[i], dtype=float)
            arr.flat[0] = np.nan
            items[i][:] = arr.tolist()  # json writes NaN
        elif damage == "shape":
            items[i] = np.array(items[i]).ravel()[:-1].tolist()
            if isinstance(entries, list):
                entries[i] = items[i]
            else:
                entries[list(entries)[i]] = items[i]
        else:
            arr = np.array(items[i], dtype=float) * 2.0  # non-rigid matrices (or doubled angles: still valid)
            if isinstance(entries, list):
                entries[i] = arr.tolist()
            else:
                entries[list(entries)[i]] = arr.tolist()
        motion_file.write_text(json.dumps(data))
        try:
            read_export(folder)
        except InputError as exc:
            assert str(folder) in str(exc) or motion_file.name in str(exc)
            return
        assert key == "joint_so3" and damage == "scale", f"{key}/{damage} was accepted"
