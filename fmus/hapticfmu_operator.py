"""FMU slave: hapticfmu.models.Operator."""

from hapticfmu.models import Operator
from hapticfmu_slave import ModelSlave


class HapticOperator(ModelSlave):
    model_class = Operator
