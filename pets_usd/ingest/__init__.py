"""Importers: Lab4D exports, BVH mocap and mesh files -> USD layers."""

__all__ = ["bvh", "fit", "lab4d", "meshes", "rig"]
