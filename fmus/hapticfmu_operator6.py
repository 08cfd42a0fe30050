"""FMU slave: hapticfmu.models.Operator6."""

from hapticfmu.models.axes import Operator6
from hapticfmu_slave import ModelSlave


class HapticOperator6(ModelSlave):
    model_class = Operator6
