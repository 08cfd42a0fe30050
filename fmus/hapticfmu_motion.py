"""FMU slave: hapticfmu.models.PrescribedMotion."""

from hapticfmu.models import PrescribedMotion
from hapticfmu_slave import ModelSlave


class HapticMotion(ModelSlave):
    model_class = PrescribedMotion
