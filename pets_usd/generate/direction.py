"""Directions: the beats a director gives the pet, from a file (JSON or YAML), flags or Python.

A direction is a list of beats, played in order::

    [{"goal_prim": "/World/sofa", "behavior": "jump_up"},
     {"wait": 2},
     {"goal": [1, 0, 2], "behavior": "lie"}]

- ``goal``: a point ``[X, Y, Z]`` in the scene stage's units and axes;
- ``goal_prim``: a prim of the scene stage whose top surface is the goal (``/World/sofa``; an
  instance of a PointInstancer as ``/World/chairs[3]``);
- ``behavior`` (or ``behaviour``): what the pet does there — a label of
  :data:`pets_usd.core.motion.BEHAVIOURS` (``walk``/``trot`` set the gait on the way;
  ``sit``/``lie``/``groom``/``idle`` happen on arrival; ``jump_up``/``jump_down`` say the goal is
  reached by a jump); a beat with only a behaviour does it where the pet is;
- ``wait``: seconds to stay (after arriving when given with a goal).

Example:
    >>> d = Direction.from_data([{"goal": [1, 0, 2], "behavior": "lie"}, {"wait": 2}])
    >>> d.beats[0].describe(), d.beats[1].describe()
    ('goal 1,0,2', 'wait 2 s')
    >>> Direction.from_data(d.to_data()) == d
    True
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from pets_usd.core.errors import InputError
from pets_usd.core.motion import BEHAVIOURS

__all__ = ["Beat", "Direction", "direction_from_shot_goals"]

_KEYS = ("goal", "goal_prim", "behavior", "behaviour", "wait")


@dataclass(frozen=True)
class Beat:
    """One beat of a direction (see the module docstring).

    Attributes:
        goal: point in stage units, or None.
        goal_prim: prim path (``PATH`` or ``PATH[INDEX]`` for a PointInstancer instance), or None.
        behavior: behaviour label, or None (the model's choice).
        wait: seconds to stay.
    """

    goal: tuple[float, float, float] | None = None
    goal_prim: str | None = None
    behavior: str | None = None
    wait: float = 0.0

    @property
    def has_target(self) -> bool:
        return self.goal is not None or self.goal_prim is not None

    def describe(self) -> str:
        """A few words naming the beat, for messages: ``goal 1,0,2``, ``goal prim /World/sofa``, ``wait 2 s``."""
        if self.goal is not None:
            return "goal " + ",".join(f"{v:g}" for v in self.goal)
        if self.goal_prim is not None:
            return f"goal prim {self.goal_prim}"
        if self.behavior is not None:
            return f"behaviour {self.behavior}"
        return f"wait {self.wait:g} s"

    def to_data(self) -> dict:
        out: dict = {}
        if self.goal is not None:
            out["goal"] = [float(v) for v in self.goal]
        if self.goal_prim is not None:
            out["goal_prim"] = self.goal_prim
        if self.behavior is not None:
            out["behavior"] = self.behavior
        if self.wait:
            out["wait"] = float(self.wait)
        return out


@dataclass(frozen=True)
class Direction:
    """The beats of a shot, in order.

    Attributes:
        beats: the beats.
        source: where they came from (a file, ``--goal`` flags, a shot's ``/Shot/Goals``), for messages.
    """

    beats: tuple[Beat, ...] = ()
    source: str = field(default="", compare=False)

    @staticmethod
    def from_data(data, source: str = "direction") -> "Direction":
        """Beats from parsed JSON/YAML: a list of beat mappings (or ``{"beats": [...]}``).

        Raises:
            InputError: naming ``source`` and the beat at fault, in one line.
        """
        if isinstance(data, dict) and "beats" in data:
            data = data["beats"]
        if not isinstance(data, list) or not data:
            raise InputError(source, "a direction is a non-empty list of beats")
        return Direction(tuple(_beat(item, i + 1, source) for i, item in enumerate(data)), source)

    @staticmethod
    def from_file(path: str | os.PathLike) -> "Direction":
        """Read a direction file: ``.json``, or ``.yaml``/``.yml``.

        Raises:
            InputError: the file is missing, not JSON/YAML, or a beat is bad (one line naming the beat).
        """
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as e:
            raise InputError(path, f"cannot read the direction file ({e.strerror or e})") from None
        if path.suffix.lower() in (".yaml", ".yml"):
            import yaml

            try:
                data = yaml.safe_load(text)
            except yaml.YAMLError as e:
                mark = getattr(e, "problem_mark", None)
                where = f" at line {mark.line + 1}" if mark is not None else ""
                raise InputError(path, f"not valid YAML{where}") from None
        else:
            try:
                data = json.loads(text)
            except json.JSONDecodeError as e:
                raise InputError(path, f"not valid JSON (line {e.lineno}: {e.msg})") from None
        return Direction.from_data(data, str(path))

    @staticmethod
    def from_goals(waypoints: list[tuple[str, str]] = (), behavior: str | None = None, source: str = "") -> "Direction":
        """Beats from ``("goal", "X,Y,Z")`` / ``("goal_prim", PATH)`` waypoints in order; ``behavior`` on the last."""
        beats = []
        for i, (kind, text) in enumerate(waypoints):
            if kind == "goal":
                try:
                    vals = tuple(float(v) for v in str(text).split(","))
                except ValueError:
                    vals = ()
                if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
                    raise InputError(source, f"goal {text!r}: expected X,Y,Z numbers in stage units")
                beats.append({"goal": list(vals)})
            else:
                beats.append({"goal_prim": text})
        if behavior is not None:
            if beats:
                beats[-1]["behavior"] = behavior
            else:
                beats.append({"behavior": behavior})
        return Direction.from_data(beats, source) if beats else Direction((), source)

    def to_data(self) -> list[dict]:
        return [b.to_data() for b in self.beats]

    def write(self, path: str | os.PathLike, force: bool = False) -> Path:
        """Write the beats as JSON (``.json``) or YAML (``.yaml``/``.yml``), atomically."""
        from pets_usd.core.io import atomic_path

        path = Path(path)
        with atomic_path(path, force) as tmp:
            if path.suffix.lower() in (".yaml", ".yml"):
                import yaml

                tmp.write_text(yaml.safe_dump(self.to_data(), sort_keys=False))
            else:
                tmp.write_text(json.dumps(self.to_data(), indent=2) + "\n")
        return path


def _beat(item, index: int, source: str) -> Beat:
    where = f"beat {index}"
    if not isinstance(item, dict):
        raise InputError(source, f"{where}: expected a mapping such as {{\"goal\": [1, 0, 2]}}, got {item!r}")
    unknown = sorted(set(item) - set(_KEYS))
    if unknown:
        raise InputError(source, f"{where}: unknown key {unknown[0]!r} (expected goal, goal_prim, behavior, wait)")
    if "goal" in item and "goal_prim" in item:
        raise InputError(source, f"{where}: give goal or goal_prim, not both")
    goal = None
    if "goal" in item:
        g = item["goal"]
        if isinstance(g, str):
            g = g.split(",")
        try:
            goal = tuple(float(v) for v in g)
        except (TypeError, ValueError):
            goal = ()
        if len(goal) != 3 or not all(math.isfinite(v) for v in goal):
            raise InputError(source, f"{where}: goal {item['goal']!r} is not three numbers X, Y, Z")
    prim = item.get("goal_prim")
    if prim is not None and (not isinstance(prim, str) or not prim.startswith("/")):
        raise InputError(source, f"{where}: goal_prim {prim!r} is not an absolute prim path")
    behavior = item.get("behavior", item.get("behaviour"))
    if behavior is not None and behavior not in BEHAVIOURS:
        raise InputError(source, f"{where}: behaviour {behavior!r} is not one of {', '.join(BEHAVIOURS)}")
    wait = item.get("wait", 0.0)
    try:
        wait = float(wait)
    except (TypeError, ValueError):
        wait = -1.0
    if not (math.isfinite(wait) and wait >= 0):
        raise InputError(source, f"{where}: wait {item.get('wait')!r} is not a number of seconds >= 0")
    if goal is None and prim is None and behavior is None and wait == 0:
        raise InputError(source, f"{where}: empty beat (give goal, goal_prim, behavior or wait)")
    return Beat(goal, prim, behavior, wait)


def direction_from_shot_goals(goals: list, source: str) -> Direction:
    """A direction from the ``/Shot/Goals`` prims of a shot (:func:`pets_usd.usd.shot.read_shot_goals`).

    Every goal prim becomes a point goal at its (possibly moved) position; beats authored in
    place (waits, behaviours where the pet is) stay in place.
    """
    beats = []
    for g in goals:
        beats.append(Beat(None if g.in_place else tuple(float(v) for v in g.position), None,
                          g.behavior or None, float(g.wait)))
    return Direction(tuple(beats), source)
