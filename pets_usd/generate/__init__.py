"""Generation on any USD stage: sampling and chaining clips, scene queries, contact clean-up,
scene-level metrics.

The Python API a studio tool embeds:

    >>> from pets_usd.generate import GenerateConfig, generate   # doctest: +SKIP

Directing the pet (goals, goal prims, behaviours, waits; wandering when none are given):

    >>> from pets_usd.generate import Direction   # doctest: +SKIP
    >>> d = Direction.from_data([{"goal_prim": "/World/sofa", "behavior": "jump_up"}, {"wait": 2}])  # doctest: +SKIP
    >>> generate("room.usda", "cat.usda", "shot.usda", direction=d, start="0,0,0")   # doctest: +SKIP
"""

from pets_usd.generate.direction import Beat, Direction
from pets_usd.generate.sampling import GenerateConfig, GenerateResult, generate, sample_motions, standing_start

__all__ = ["Beat", "Direction", "GenerateConfig", "GenerateResult", "generate", "sample_motions", "standing_start"]
