"""The elastic-joint plant: MultibodyPlant links + motor side (MotorSide)."""

from ej_drake.plant.elastic_plant import ElasticPlant, make_elastic_plant
from ej_drake.plant.motor_side import MotorSide, MotorSide_, smooth_friction

__all__ = ["ElasticPlant", "MotorSide", "MotorSide_", "make_elastic_plant", "smooth_friction"]
