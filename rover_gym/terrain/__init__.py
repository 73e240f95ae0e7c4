"""Terrain under the rover beyond the paper's planes: height fields
(:mod:`rover_gym.terrain.heightfield`) and terrain generated from a seed
(:mod:`rover_gym.terrain.generate`)."""

from .generate import (
    TerrainPool,
    TerrainProfile,
    crater_profile,
    generate_terrain,
    roughness_covariance,
    terrain_pool,
)  # fmt: skip
from .heightfield import HeightField, surface

__all__ = [
    "HeightField", "surface", "TerrainProfile", "TerrainPool", "generate_terrain",
    "terrain_pool", "crater_profile", "roughness_covariance",
]  # fmt: skip
