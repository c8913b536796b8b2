"""Generation on any USD stage: sampling and chaining clips, scene queries, contact clean-up,
scene-level metrics.

The Python API a studio tool embeds:

    >>> from pets_usd.generate import GenerateConfig, generate   # doctest: +SKIP
"""

from pets_usd.generate.sampling import GenerateConfig, GenerateResult, generate, sample_motions, standing_start

__all__ = ["GenerateConfig", "GenerateResult", "generate", "sample_motions", "standing_start"]
