"""FMU slave: hapticfmu.models.Plant6DOF."""

from hapticfmu.models.plant6 import Plant6DOF
from hapticfmu_slave import ModelSlave


class HapticPlant6(ModelSlave):
    model_class = Plant6DOF
