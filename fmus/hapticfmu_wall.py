"""FMU slave: hapticfmu.models.VirtualWall."""

from hapticfmu.models import VirtualWall
from hapticfmu_slave import ModelSlave


class HapticWall(ModelSlave):
    model_class = VirtualWall
