"""The bottom of the pipeline: maths and data types every later stage uses.

Nothing here imports USD, the model or the renderer. Conventions (stated once, used
everywhere): the canonical frame is Y-up, metres, the animal facing +Z; rotations are
axis-angle ``so3`` [..., 3] or matrices [..., 3, 3]; rigid transforms are [..., 4, 4]
with the translation in the last column.

Subpackages and modules:
    geometry: rotations, SE(3), dual quaternions, Chamfer, triangle meshes.
    species: the quad skeleton, Gaussian bones, skinning weights, the template cat.
    kinematics: forward kinematics, LBS/DQS skinning and the leg IK.
    easing: the easing curves blends share (smoothstep).
    axes: up-axis and unit conversions between a source's frame and the canonical one.
    config: the named choices (``Literal`` types) and field checks the library's configs share.
    motion: :class:`~pets_usd.core.motion.Motion` (root poses + joint rotations at an fps).
    errors: the project's exception types.
    io: atomic file writing, and rolling back a writer's partial outputs.
"""

__all__ = ["axes", "config", "easing", "errors", "geometry", "io", "kinematics", "motion", "species"]
