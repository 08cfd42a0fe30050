"""FMU slave: hapticfmu.models.PassivityControl6."""

from hapticfmu_slave import ModelSlave

from hapticfmu.models import PassivityControl6


class HapticTdpa6(ModelSlave):
    model_class = PassivityControl6
