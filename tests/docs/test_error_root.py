"""One error root, ``hapticfmu.errors.HapticFmuError``, for every error class in src/; each
leaf keeps the builtin base its callers catch."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import hapticfmu
import orchestrator
from hapticfmu.errors import HapticFmuError


def _modules() -> list[str]:
    names = []
    for package in (hapticfmu, orchestrator):
        names.append(package.__name__)
        names += [m.name for m in pkgutil.walk_packages(package.__path__, package.__name__ + ".")
                  if m.name.rpartition(".")[2] != "__main__"]
    return names


def _exception_classes() -> dict[str, type]:
    found = {}
    for name in _modules():
        module = importlib.import_module(name)
        for attr, value in vars(module).items():
            if (inspect.isclass(value) and issubclass(value, BaseException)
                    and value.__module__ == name):
                found[f"{name}.{attr}"] = value
    return found


def test_every_exception_class_in_src_derives_from_the_root():
    classes = _exception_classes()
    assert len(classes) >= 10  # the walk found them (the orchestrator's, results', models')
    assert sorted(n for n, c in classes.items() if not issubclass(c, HapticFmuError)) == []


def test_the_orchestrator_root_is_the_hapticfmu_root():
    from orchestrator import errors

    assert errors.HapticFmuError is HapticFmuError


@pytest.mark.parametrize(("path", "builtin", "exit_code"), [
    ("orchestrator.errors.ScenarioError", ValueError, 2),
    ("orchestrator.errors.BuildError", RuntimeError, 3),
    ("orchestrator.errors.FmuError", RuntimeError, 3),
    ("orchestrator.errors.DivergenceError", ArithmeticError, 4),
    ("orchestrator.run_io.run_state.StateFileError", ValueError, 2),
    ("hapticfmu.results.errors.ResultsFileError", ValueError, 2),
    ("hapticfmu.results.errors.ResultsWriteError", ValueError, 5),
    ("hapticfmu.models.state.StateError", ValueError, 2),
    ("hapticfmu.models.plant6_kernel.KernelError", RuntimeError, 3),
])
def test_each_leaf_keeps_its_builtin_base_and_exit_code(path, builtin, exit_code):
    module, _, name = path.rpartition(".")
    leaf = getattr(importlib.import_module(module), name)
    assert issubclass(leaf, HapticFmuError) and issubclass(leaf, builtin)
    assert leaf.exit_code == exit_code
    with pytest.raises(builtin):
        raise leaf("culprit")
