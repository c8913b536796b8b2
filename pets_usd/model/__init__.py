"""The motion model (paper Sec. 3.2): Trajectory VAE + Articulation VAE.

Example:
    >>> from pets_usd.model import MotionModel, ModelConfig
    >>> m = MotionModel(ModelConfig())  # doctest: +SKIP
"""

from pets_usd.model.checkpoint import load_default_model, load_model, save_model
from pets_usd.model.config import ModelConfig
from pets_usd.model.motion_model import MotionModel, compose_steps, relative_steps

__all__ = ["ModelConfig", "MotionModel", "compose_steps", "relative_steps", "load_model", "save_model", "load_default_model"]
