"""The elastic-joint plant: MultibodyPlant links + motor side (MotorSide)."""

from ej_drake.plant.elastic_plant import ElasticPlant, make_elastic_plant
from ej_drake.plant.motor_side import MotorSide_, smooth_friction
from ej_drake.scalars import float_classes

__all__ = ["ElasticPlant", "MotorSide", "MotorSide_", "make_elastic_plant", "smooth_friction"]


# The float class, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(globals(), MotorSide=MotorSide_)
