"""FMU slave: hapticfmu.models.ZohDac."""

from hapticfmu.models import ZohDac
from hapticfmu_slave import ModelSlave


class HapticZoh(ModelSlave):
    model_class = ZohDac
