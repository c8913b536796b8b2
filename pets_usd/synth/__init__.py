"""The procedural training corpus: cats moving through furnished rooms, written as USD.

``pets-usd synth -o CORPUS --scenes N --clips-per-scene M --seed S --workers W`` writes::

    CORPUS/
      corpus.json                     manifest: format, config (seed, sizes), per room its furniture kinds,
                                      per clip its shot path, frame count and frames per behaviour label
      cat.usda                        the template asset (pets_usd.usd.asset.write_cat_asset), /Cat SkelRoot
      cats/cat_XXXX.usda              room XXXX's cat: the template scaled to a body length drawn per room
                                      (CorpusConfig.body_length, 0.35-0.55 m); that room's shots reference it
      scenes/room_XXXX.usda           one room: /Room (defaultPrim, kind assembly, Y-up, metres) with
                                      Floor (0.5 m grid; an L for L-shaped rooms), Walls/Wall0..3 (+ Notch) and
                                      Furniture/<kind>_NN/Geom triangle meshes at any yaw (UsdGeom.Mesh,
                                      displayColor; real assets keep their own mesh); customData petsSurfaces
                                      on /Room lists the support surfaces (name -> [height, x0, z0, x1, z1],
                                      plus [yaw, px, pz] for a turned one), petsRoomOutline the floor outline
      anims/room_XXXX_clip_YY.usda    animation layer over /Cat (pets_usd.usd.animation.write_animation):
                                      root xformOps, SkelAnimation, per-frame ``pets:behavior`` labels
                                      (PetsBehaviorAPI), provenance (modelId "procedural", seed, scene)
      shots/room_XXXX_clip_YY.usda    /Shot referencing the room (/Shot/Scene) and the cat (/Shot/Cat) with the
                                      clip as the one variant of its "motion" variantSet (pets_usd.usd.shot)

Clips last 6 to 10 s at 30 fps. Room ``i`` is drawn from ``default_rng([seed, i])``, clip ``j``
of it from ``default_rng([seed, i, j])``: the same seed gives byte-identical files whatever
the number of workers. Every layer passes pxr.UsdValidation with no errors.

Modules: :mod:`furniture` (pieces from oriented boxes and cylinders, their surfaces),
:mod:`assets` (real furniture meshes with box proxies), :mod:`rooms` (layouts, L-shapes, scene
layers), :mod:`surfaces` (what fits where), :mod:`gait` (stance/swing foot placement; walk,
trot, gallop, stalk), :mod:`behaviours` (idle, walk, trot, gallop, stalk, turn, sit, lie, groom, jumps),
:mod:`planner` (behaviour choice by affordance, A* paths, jump search), :mod:`checks`
(skinned-mesh contact and penetration), :mod:`clip` (one checked clip), :mod:`corpus`
(the folder, in parallel), :mod:`report` (statistics and plot).
"""

__all__ = ["assets", "behaviours", "checks", "clip", "corpus", "furniture", "gait", "planner", "report", "rooms",
           "surfaces"]
