"""Importers: Lab4D exports, BVH mocap and mesh files -> USD layers."""
