"""Vehicle: parameters and the 7-DOF truth model."""

from .params import VehicleParams, jaguar_xj
from .plant import PlantOutputs, SevenDofPlant, StateIndex

__all__ = ["VehicleParams", "jaguar_xj", "SevenDofPlant", "PlantOutputs", "StateIndex"]
