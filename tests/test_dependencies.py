"""Every declared test dependency imports: a broken install fails the run here, by name,
instead of hiding behind skipped tests. The firmware bindings are required where
../shared/crazyflie-firmware is there to install them from (CI installs them)."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
IMPORT_NAMES = {"python-fcl": "fcl", "dask[distributed]": "distributed", "pytest-xdist": "xdist"}


def _declared() -> list[str]:
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    doc = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    reqs = doc["project"]["dependencies"] + doc["project"]["optional-dependencies"]["test"]
    names = []
    for r in reqs:
        if ";" in r:  # an environment marker (a dependency of some Pythons only)
            continue
        name = re.split(r"[<>=!~ ;]", r, maxsplit=1)[0].strip()
        names.append(IMPORT_NAMES.get(name, name.replace("-", "_")))
    return names


@pytest.mark.parametrize("module", _declared())
def test_declared_dependency_imports(module):
    importlib.import_module(module)


def test_firmware_bindings_import_where_shared_has_them():
    from quadlab.control.firmware import firmware_available

    if not (ROOT.parent / "shared" / "crazyflie-firmware").is_dir():
        pytest.skip("no ../shared/crazyflie-firmware: the firmware extra is optional")
    assert firmware_available(), "install the firmware extra (see README): cffirmware"
