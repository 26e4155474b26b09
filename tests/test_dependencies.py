"""Every declared test dependency imports: a broken install fails the run here, by name,
instead of hiding behind skipped tests. The firmware bindings are required where
../shared/crazyflie-firmware is there to install them from (CI installs them)."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
IMPORT_NAMES = {
    "python-fcl": "fcl",
    "dask[distributed]": "distributed",
    "pytest-xdist": "xdist",
    "pyyaml": "yaml",
}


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


def _pins() -> dict[str, str]:
    """Package name (normalised) -> version of .ci/constraints.txt."""
    pins = {}
    for line in (ROOT / ".ci" / "constraints.txt").read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            pins[re.sub(r"[-_.]+", "-", name).lower()] = version
    return pins


def test_the_constraints_pin_every_declared_dependency_within_its_bounds():
    """The known-good set (.ci/constraints.txt, offered by the README for reproducible
    installs) pins every dependency pyproject.toml declares, extras included, each at a
    version its declared bounds allow: the loose bounds and the pins cannot drift apart."""
    from packaging.requirements import Requirement

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    doc = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    reqs = list(doc["project"]["dependencies"])
    for extra in doc["project"]["optional-dependencies"].values():
        reqs += extra
    pins = _pins()
    for text in reqs:
        req = Requirement(text)
        if req.marker is not None and not req.marker.evaluate():
            continue
        name = re.sub(r"[-_.]+", "-", req.name).lower()
        assert name in pins, f"{req.name} is declared but not pinned in .ci/constraints.txt"
        assert req.specifier.contains(pins[name], prereleases=True), (
            f"{req.name}=={pins[name]} in .ci/constraints.txt breaks pyproject's {req.specifier}"
        )
