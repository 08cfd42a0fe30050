"""FMU slave: hapticfmu.models.PassivityControl."""

from hapticfmu_slave import ModelSlave

from hapticfmu.models import PassivityControl


class HapticTdpa(ModelSlave):
    model_class = PassivityControl
