"""FMU slave: hapticfmu.models.VirtualCoupling."""

from hapticfmu_slave import ModelSlave

from hapticfmu.models import VirtualCoupling


class HapticCoupling(ModelSlave):
    model_class = VirtualCoupling
