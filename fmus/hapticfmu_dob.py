"""FMU slave: hapticfmu.models.DisturbanceObserver."""

from hapticfmu.models import DisturbanceObserver
from hapticfmu_slave import ModelSlave


class HapticDob(ModelSlave):
    model_class = DisturbanceObserver
