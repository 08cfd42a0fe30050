"""FMU slave: hapticfmu.models.Controller."""

from hapticfmu.models import Controller
from hapticfmu_slave import ModelSlave


class HapticController(ModelSlave):
    model_class = Controller
