"""FMU slave: hapticfmu.models.Hand."""

from hapticfmu_slave import ModelSlave

from hapticfmu.models import Hand


class HapticHand(ModelSlave):
    model_class = Hand
