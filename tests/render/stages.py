"""Small USD stages authored for the renderer's tests (real usd-core stages, saved to disk)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, UsdSkel, Vt

from pets_usd.usd.stage import StageFrame, save_stage, set_stage_metadata


def _new(path: Path, up: str = "Y", mpu: float = 1.0, start=None, end=None, fps=24.0) -> Usd.Stage:
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(stage, "/World")
    set_stage_metadata(stage, StageFrame(up, mpu), default_prim="/World", fps=fps, start=start, end=end)
    return stage


def quad_mesh(stage, path, corners, color=None, st=True) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr([Gf.Vec3f(*c) for c in corners])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(mesh.GetPointsAttr().Get()))
    if color is not None:
        mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set([Gf.Vec3f(*color)])
    if st:
        pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
        pv.Set([Gf.Vec2f(0, 0), Gf.Vec2f(1, 0), Gf.Vec2f(1, 1), Gf.Vec2f(0, 1)])
    return mesh


def add_camera(stage, path, eye, target, up=(0, 1, 0), focal=35.0) -> UsdGeom.Camera:
    cam = UsdGeom.Camera.Define(stage, path)
    cam.CreateFocalLengthAttr(focal)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.01, 1000.0))
    m = Gf.Matrix4d().SetLookAt(Gf.Vec3d(*eye), Gf.Vec3d(*target), Gf.Vec3d(*up)).GetInverse()
    cam.AddTransformOp().Set(m)
    return cam


def flat_plane_stage(path: Path, albedo: float = 0.5, dome: float = 1.0) -> Path:
    """A large plane of albedo ``albedo`` (displayColor, no material) under a white dome of radiance ``dome``,
    seen straight from above."""
    stage = _new(path)
    s = 50.0
    quad_mesh(stage, "/World/Plane", [(-s, 0, s), (s, 0, s), (s, 0, -s), (-s, 0, -s)], color=(albedo,) * 3)
    UsdLux.DomeLight.Define(stage, "/World/Dome").CreateIntensityAttr(dome)
    add_camera(stage, "/World/Cam", (0, 3, 0), (0, 0, 0), up=(0, 0, -1))
    save_stage(stage, path)
    return path


def marker_stage(path: Path) -> Path:
    """A bright red square at +X of a camera looking down -Z (camera frame = world frame), black background."""
    stage = _new(path)
    quad_mesh(stage, "/World/Marker", [(0.6, -0.3, -3), (1.2, -0.3, -3), (1.2, 0.3, -3), (0.6, 0.3, -3)], color=(0.9, 0.05, 0.05))
    rect = UsdLux.DistantLight.Define(stage, "/World/Sun")
    rect.CreateIntensityAttr(3.0)  # points down -Z: lights the marker's front face
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.CreateFocalLengthAttr(24.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    save_stage(stage, path)
    return path


def cube_on_plane_stage(path: Path, up: str = "Y", with_light: bool = False, material: bool = True) -> Path:
    """A unit cube sitting on a floor, animated to slide along X over frames 1..5 (no camera)."""
    stage = _new(path, up=up, start=1, end=5)
    upv = (0, 1, 0) if up == "Y" else (0, 0, 1)
    s = 3.0
    if up == "Y":
        corners = [(-s, 0, s), (s, 0, s), (s, 0, -s), (-s, 0, -s)]
    else:
        corners = [(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)]
    quad_mesh(stage, "/World/Floor", corners, color=(0.6, 0.6, 0.6))
    cube = UsdGeom.Cube.Define(stage, "/World/Box")
    cube.CreateSizeAttr(1.0)
    op = cube.AddTranslateOp()
    for t in range(1, 6):
        op.Set(Gf.Vec3d(*(np.array(upv) * 0.5 + np.array([0.3 * (t - 3), 0, 0]))), Usd.TimeCode(t))
    if material:
        mat = UsdShade.Material.Define(stage, "/World/Looks/Red")
        sh = UsdShade.Shader.Define(stage, "/World/Looks/Red/PreviewSurface")
        sh.CreateIdAttr("UsdPreviewSurface")
        sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.8, 0.1, 0.1))
        sh.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.6)
        mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
        UsdShade.MaterialBindingAPI.Apply(cube.GetPrim()).Bind(mat)
    if with_light:
        UsdLux.SphereLight.Define(stage, "/World/Bulb").CreateRadiusAttr(0.2)
    save_stage(stage, path)
    return path


def skinned_strip_stage(path: Path, method: str = "classicLinear", offset=None) -> Path:
    """A two-joint skinned strip (SkelRoot) that bends 90 degrees over frames 0..2, plus a floor.

    ``offset`` translates the SkelRoot (animated: it moves by ``offset`` per frame)."""
    stage = _new(path, start=0, end=2)
    quad_mesh(stage, "/World/Floor", [(-4, 0, 4), (4, 0, 4), (4, 0, -4), (-4, 0, -4)], color=(0.5, 0.5, 0.5))
    root = UsdSkel.Root.Define(stage, "/World/Strip")
    if offset is not None:
        op = root.AddTranslateOp()
        for t in range(3):
            op.Set(Gf.Vec3d(*(np.asarray(offset, float) * t)), Usd.TimeCode(t))
    skel = UsdSkel.Skeleton.Define(stage, "/World/Strip/Skel")
    joints = ["a", "a/b"]
    skel.CreateJointsAttr(joints)
    bind = [Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(0, 0.3, 0)), Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(1, 0.3, 0))]
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray(bind))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray([bind[0], Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(1, 0, 0))]))
    anim = UsdSkel.Animation.Define(stage, "/World/Strip/Skel/Anim")
    anim.CreateJointsAttr(joints)
    anim.CreateTranslationsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(0, 0.3, 0), Gf.Vec3f(1, 0, 0)]))
    anim.CreateScalesAttr().Set(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)] * 2))
    rot = anim.CreateRotationsAttr()
    for t, deg in ((0, 0.0), (1, 45.0), (2, 90.0)):
        q = Gf.Rotation(Gf.Vec3d(0, 0, 1), deg).GetQuat()
        rot.Set(Vt.QuatfArray([Gf.Quatf(1, 0, 0, 0), Gf.Quatf(q)]), Usd.TimeCode(t))
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    UsdSkel.BindingAPI.Apply(root.GetPrim())
    # Strip: 2 x 9 vertices along x in [0, 2], width 0.4 in z, at height 0.3.
    xs = np.linspace(0, 2, 9)
    pts = [Gf.Vec3f(float(x), 0.3, float(z)) for x in xs for z in (-0.2, 0.2)]
    counts, idx = [], []
    for i in range(len(xs) - 1):
        a = 2 * i
        counts.append(4)
        idx += [a, a + 1, a + 3, a + 2]
    mesh = UsdGeom.Mesh.Define(stage, "/World/Strip/Geom")
    mesh.CreatePointsAttr(pts)
    mesh.CreateFaceVertexCountsAttr(counts)
    mesh.CreateFaceVertexIndicesAttr(idx)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(mesh.GetPointsAttr().Get()))
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set([Gf.Vec3f(0.2, 0.4, 0.9)])
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    w = np.clip((xs - 0.5) / 1.0, 0, 1)
    ji, jw = [], []
    for wi in np.repeat(w, 2):
        ji += [0, 1]
        jw += [float(1 - wi), float(wi)]
    binding.CreateJointIndicesPrimvar(False, 2).Set(ji)
    binding.CreateJointWeightsPrimvar(False, 2).Set(jw)
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1))
    binding.CreateSkinningMethodAttr(method)
    save_stage(stage, path)
    return path


def _preview_material(stage, path, color=None, texture: str | None = None, roughness=1.0, ior=1.0) -> UsdShade.Material:
    mat = UsdShade.Material.Define(stage, path)
    sh = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    sh.CreateIdAttr("UsdPreviewSurface")
    sh.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(roughness)
    sh.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(ior)
    diffuse = sh.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
    if texture:
        reader = UsdShade.Shader.Define(stage, f"{path}/Reader")
        reader.CreateIdAttr("UsdPrimvarReader_float2")
        reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
        tex = UsdShade.Shader.Define(stage, f"{path}/Tex")
        tex.CreateIdAttr("UsdUVTexture")
        tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(texture))
        tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
        diffuse.ConnectToSource(tex.ConnectableAPI(), "rgb")
    else:
        diffuse.Set(Gf.Vec3f(*color))
    mat.CreateSurfaceOutput().ConnectToSource(sh.ConnectableAPI(), "surface")
    return mat


def textured_card_stage(path: Path, texture_name: str = "quadrants.png") -> Path:
    """A card at z = -3 facing the camera at the origin, st = (0,0) bottom-left .. (1,1) top-right, textured with
    a quadrant image written beside the layer: top-left red, top-right green, bottom-left blue, bottom-right white."""
    from pets_usd.render.outputs import write_png

    img = np.zeros((16, 16, 3), np.uint8)
    img[:8, :8] = (255, 0, 0)
    img[:8, 8:] = (0, 255, 0)
    img[8:, :8] = (0, 0, 255)
    img[8:, 8:] = (255, 255, 255)
    write_png(path.parent / texture_name, img)
    stage = _new(path)
    card = quad_mesh(stage, "/World/Card", [(-1, -1, -3), (1, -1, -3), (1, 1, -3), (-1, 1, -3)])
    mat = _preview_material(stage, "/World/Looks/Card", texture=f"./{texture_name}")
    UsdShade.MaterialBindingAPI.Apply(card.GetPrim()).Bind(mat)
    UsdLux.DomeLight.Define(stage, "/World/Dome")
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.CreateFocalLengthAttr(18.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    save_stage(stage, path)
    return path


def subset_card_stage(path: Path) -> Path:
    """Two quads side by side in one mesh; GeomSubsets bind the left one red and the right one green."""
    stage = _new(path)
    mesh = UsdGeom.Mesh.Define(stage, "/World/Card")
    mesh.CreatePointsAttr([Gf.Vec3f(x, y, -3) for x, y in [(-1, -0.5), (0, -0.5), (1, -0.5), (1, 0.5), (0, 0.5), (-1, 0.5)]])
    mesh.CreateFaceVertexCountsAttr([4, 4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 4, 5, 1, 2, 3, 4])
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(mesh.GetPointsAttr().Get()))
    red = _preview_material(stage, "/World/Looks/Red", color=(0.9, 0.05, 0.05))
    green = _preview_material(stage, "/World/Looks/Green", color=(0.05, 0.9, 0.05))
    binding = UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim())
    for name, idx, mat in (("left", [0], red), ("right", [1], green)):
        subset = binding.CreateMaterialBindSubset(name, Vt.IntArray(idx), UsdGeom.Tokens.face)
        UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(mat)
    binding.SetMaterialBindSubsetsFamilyType(UsdGeom.Tokens.partition)
    UsdLux.DomeLight.Define(stage, "/World/Dome")
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.CreateFocalLengthAttr(18.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    save_stage(stage, path)
    return path


def light_stage(path: Path, kind: str, facing_down: bool = True) -> Path:
    """A grey floor seen from above, lit only by one UsdLux light of ``kind`` 1 m above it."""
    stage = _new(path)
    quad_mesh(stage, "/World/Floor", [(-5, 0, 5), (5, 0, 5), (5, 0, -5), (-5, 0, -5)], color=(0.5, 0.5, 0.5))
    cls = {"rect": UsdLux.RectLight, "disk": UsdLux.DiskLight, "sphere": UsdLux.SphereLight, "distant": UsdLux.DistantLight}[kind]
    light = cls.Define(stage, "/World/Light")
    light.CreateIntensityAttr(5.0)
    xf = UsdGeom.Xformable(light.GetPrim())
    xf.AddTranslateOp().Set(Gf.Vec3d(0, 1, 0))
    # Lights emit along their -Z; -90 degrees about X turns -Z onto -Y (down), +90 onto +Y (up).
    xf.AddRotateXOp().Set(-90.0 if facing_down else 90.0)
    add_camera(stage, "/World/Cam", (0, 4, 0), (0, 0, 0), up=(0, 0, -1))
    save_stage(stage, path)
    return path


def variant_stage(path: Path) -> Path:
    """A card whose displayColor is chosen by the variant set ``look`` (red | blue), under a dome."""
    stage = _new(path)
    card = quad_mesh(stage, "/World/Card", [(-1, -1, -3), (1, -1, -3), (1, 1, -3), (-1, 1, -3)])
    vset = card.GetPrim().GetVariantSets().AddVariantSet("look")
    for name, color in (("red", (0.9, 0.05, 0.05)), ("blue", (0.05, 0.05, 0.9))):
        vset.AddVariant(name)
        vset.SetVariantSelection(name)
        with vset.GetVariantEditContext():
            card.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set([Gf.Vec3f(*color)])
    vset.SetVariantSelection("red")
    UsdLux.DomeLight.Define(stage, "/World/Dome")
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.CreateFocalLengthAttr(18.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    save_stage(stage, path)
    return path


def strip_in_closed_room_stage(path: Path) -> Path:
    """The skinned strip inside a closed 4 x 3 x 4 box room (floor, walls, ceiling) lit by a bulb."""
    skinned_strip_stage(path)
    stage = Usd.Stage.Open(str(path))
    h, s = 3.0, 2.0
    walls = {
        "Ceiling": [(-s, h, -s), (s, h, -s), (s, h, s), (-s, h, s)],
        "North": [(-s, 0, -s), (s, 0, -s), (s, h, -s), (-s, h, -s)],
        "South": [(-s, 0, s), (-s, h, s), (s, h, s), (s, 0, s)],
        "East": [(s, 0, -s), (s, 0, s), (s, h, s), (s, h, -s)],
        "West": [(-s, 0, -s), (-s, h, -s), (-s, h, s), (-s, 0, s)],
    }
    for name, corners in walls.items():
        quad_mesh(stage, f"/World/Room/{name}", corners, color=(0.8, 0.8, 0.75))
    bulb = UsdLux.SphereLight.Define(stage, "/World/Room/Bulb")
    bulb.CreateRadiusAttr(0.2)
    bulb.CreateIntensityAttr(30.0)
    bulb.AddTranslateOp().Set(Gf.Vec3d(0, 2.5, 0))
    stage.GetRootLayer().Save()
    return path


def moving_camera_stage(path: Path) -> Path:
    """The flat plane with a checker of two displayColors and a camera that pans along X over frames 0..1."""
    stage = _new(path, start=0, end=1)
    quad_mesh(stage, "/World/A", [(-2, 0, 1), (0, 0, 1), (0, 0, -1), (-2, 0, -1)], color=(0.9, 0.1, 0.1))
    quad_mesh(stage, "/World/B", [(0, 0, 1), (2, 0, 1), (2, 0, -1), (0, 0, -1)], color=(0.1, 0.1, 0.9))
    UsdLux.DomeLight.Define(stage, "/World/Dome")
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.CreateFocalLengthAttr(35.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    xf = UsdGeom.Xformable(cam.GetPrim())
    op = xf.AddTranslateOp()
    op.Set(Gf.Vec3d(-1, 2, 0), 0)
    op.Set(Gf.Vec3d(1, 2, 0), 1)
    xf.AddRotateXOp().Set(-90.0)  # look straight down
    save_stage(stage, path)
    return path


def surface_inputs_stage(path: Path, kind: str) -> Path:
    """Cards exercising UsdPreviewSurface inputs, seen by a camera at the origin looking down -Z.

    kind = "opacity": a fully transparent white card (opacity 0) in front of a red card, under a dome.
    kind = "emissive": a black card emitting red, with a zero-intensity light (so no default rig).
    kind = "normal" / "flat": a white card lit head-on by a distant light, with / without a normal
    map that tilts every normal 60 degrees.
    """
    from pets_usd.render.outputs import write_png

    stage = _new(path)
    cam = UsdGeom.Camera.Define(stage, "/World/Cam")
    cam.CreateFocalLengthAttr(18.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    front = quad_mesh(stage, "/World/Front", [(-1, -1, -3), (1, -1, -3), (1, 1, -3), (-1, 1, -3)])
    mat = _preview_material(stage, "/World/Looks/Front", color=(0.9, 0.9, 0.9))
    shader = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/Front/PreviewSurface"))
    if kind == "opacity":
        shader.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(0.0)
        quad_mesh(stage, "/World/Back", [(-3, -3, -5), (3, -3, -5), (3, 3, -5), (-3, 3, -5)], color=(0.9, 0.05, 0.05))
        UsdLux.DomeLight.Define(stage, "/World/Dome")
    elif kind == "emissive":
        shader.GetInput("diffuseColor").Set(Gf.Vec3f(0, 0, 0))
        shader.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(2.0, 0.0, 0.0))
        UsdLux.DistantLight.Define(stage, "/World/Off").CreateIntensityAttr(0.0)
    else:
        UsdLux.DistantLight.Define(stage, "/World/Sun").CreateIntensityAttr(3.0)  # shines down -Z, head-on
        if kind == "normal":
            n = np.array([np.sin(np.radians(60)), 0.0, np.cos(np.radians(60))])
            write_png(path.parent / "tilt.png", np.full((4, 4, 3), np.round((n + 1) / 2 * 255), np.uint8))
            reader = UsdShade.Shader.Define(stage, "/World/Looks/Front/Reader")
            reader.CreateIdAttr("UsdPrimvarReader_float2")
            reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
            reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
            tex = UsdShade.Shader.Define(stage, "/World/Looks/Front/NormalTex")
            tex.CreateIdAttr("UsdUVTexture")
            tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath("./tilt.png"))
            tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
            tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(2, 2, 2, 1))
            tex.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(-1, -1, -1, 0))
            tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
            tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
            shader.CreateInput("normal", Sdf.ValueTypeNames.Normal3f).ConnectToSource(tex.ConnectableAPI(), "rgb")
    UsdShade.MaterialBindingAPI.Apply(front.GetPrim()).Bind(mat)
    save_stage(stage, path)
    return path


def dome_texture_stage(path: Path, look: tuple, up_axis: str = "Y", schema: str = "DomeLight") -> Path:
    """Only a textured dome, seen by a narrow camera at the origin looking along ``look``.

    The latlong texture is red around longitude +90 degrees (+X), blue at the top rows (the pole),
    green elsewhere."""
    from pets_usd.render.outputs import write_png

    img = np.zeros((32, 64, 3), np.uint8)
    img[..., 1] = 200
    img[8:24, 12:20] = (255, 0, 0)  # u in [0.19, 0.31]: around u = 0.25 (longitude +pi/2 -> +X)
    img[:3] = (0, 0, 255)
    write_png(path.parent / "sky.png", img)
    stage = _new(path, up=up_axis)
    dome = stage.DefinePrim("/World/Dome", schema)
    dome.CreateAttribute("inputs:texture:file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath("./sky.png"))
    dome.CreateAttribute("inputs:texture:format", Sdf.ValueTypeNames.Token).Set("latlong")
    up = (0, 1, 0) if tuple(look) not in ((0, 1, 0), (0, -1, 0)) else (0, 0, -1)
    if up_axis == "Z" and tuple(look) == (0, 0, 1):
        up = (0, 1, 0)
    add_camera(stage, "/World/Cam", (0, 0, 0), look, up=up, focal=200.0)
    save_stage(stage, path)
    return path


def animated_light_stage(path: Path) -> Path:
    """The floor seen from above; a downward rect light slides from -X to +X and doubles its intensity."""
    light_stage(path, "rect")
    stage = Usd.Stage.Open(str(path))
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(1)
    light = UsdLux.RectLight(stage.GetPrimAtPath("/World/Light"))
    op = UsdGeom.Xformable(light.GetPrim()).GetOrderedXformOps()[0]
    op.Set(Gf.Vec3d(-1.5, 1, 0), 0)
    op.Set(Gf.Vec3d(1.5, 1, 0), 1)
    light.GetIntensityAttr().Set(5.0, 0)
    light.GetIntensityAttr().Set(10.0, 1)
    stage.GetRootLayer().Save()
    return path
