"""Shared fixtures: the public maps beside the checkout (../shared/maps), skipped when absent.

* ``shared_dir``: the folder (skip when absent).
* ``shared_map``: a function ``name -> Path`` that skips the test when the file is absent.
* ``shared_map_path``: parametrises a test over every shared JSON map (52 of them);
  ``shared_route_path`` over those with a start and a goal (RotorPy's own worlds have none).
* ``QUADLAB_SHARED_MAPS`` set to a folder that does not exist fails the run at once; only
  the absence of ../shared (and of the variable) skips the shared-map cases.
* ``no_firmware``: cffirmware made to fail to import, as on a machine without it.
* ``flight_log``: a function ``name -> Path`` of a recorded flight in ../shared/flight-logs,
  skipping the test when it is absent.
* ``split_records``: (training, held-out) FlightRecords of NanoBench's official split;
  ``calibrated``: the thrust curve fitted on its training side, as a vehicle file.
* ``firmware``: the Crazyflie firmware bindings (cffirmware); skipped only where
  ../shared has no firmware folder to install them from (there, a missing or broken
  install fails the test instead of hiding behind a skip).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import settings

# no per-example deadline: the machines are shared and noisy, and an example that first
# calls a numba kernel includes its compilation (hypothesis would call that flaky)
settings.register_profile("quadlab", deadline=None)
settings.load_profile("quadlab")

_ROOT = Path(__file__).resolve().parents[1]
SHARED_MAPS = Path(os.environ.get("QUADLAB_SHARED_MAPS", _ROOT.parent / "shared" / "maps"))


def pytest_configure(config: pytest.Config) -> None:
    from quadlab.control.worker_pool import one_blas_thread

    one_blas_thread()  # each xdist worker too: two side by side on two cores (worker_pool)
    named = os.environ.get("QUADLAB_SHARED_MAPS")
    if named is not None and not Path(named).is_dir():
        raise pytest.UsageError(f"QUADLAB_SHARED_MAPS={named!r} is not a folder")


def _has_route(path: Path) -> bool:
    import json

    doc = json.loads(path.read_text(encoding="utf-8"))
    return isinstance(doc, dict) and doc.get("start") is not None and doc.get("goal") is not None


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    for name in ("shared_map_path", "shared_route_path"):
        if name in metafunc.fixturenames:
            files = sorted(SHARED_MAPS.rglob("*.json")) if SHARED_MAPS.is_dir() else []
            if name == "shared_route_path":
                files = [p for p in files if _has_route(p)]
            ids = [str(p.relative_to(SHARED_MAPS)) for p in files]
            metafunc.parametrize(name, files, ids=ids)


@pytest.fixture
def shared_dir() -> Path:
    if not SHARED_MAPS.is_dir():
        pytest.skip(f"no shared maps folder at {SHARED_MAPS}")
    return SHARED_MAPS


@pytest.fixture
def shared_map() -> Callable[[str], Path]:
    def get(name: str) -> Path:
        p = SHARED_MAPS / name
        if not p.is_file():
            pytest.skip(f"shared map {name} not present ({SHARED_MAPS})")
        return p

    return get


SHARED_FIRMWARE = _ROOT.parent / "shared" / "crazyflie-firmware"


@pytest.fixture
def firmware():
    from quadlab.control.firmware import FirmwareMissing, firmware_module

    try:
        return firmware_module()
    except FirmwareMissing as exc:
        if SHARED_FIRMWARE.is_dir():
            pytest.fail(f"{SHARED_FIRMWARE} is present but cffirmware does not import: {exc}")
        pytest.skip(f"no Crazyflie firmware bindings ({exc})")


@pytest.fixture
def no_firmware(monkeypatch):
    import importlib

    real = importlib.import_module

    def refuse(name, *args, **kwargs):
        if name == "cffirmware":
            raise ImportError("No module named 'cffirmware'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", refuse)


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels() -> None:
    """The numba kernels compiled before any test runs (once per worker; nothing when the
    cache holds them), so a command-line test's stderr never depends on whether an earlier
    test in its worker happened to compile them (the first command after installation says
    it is compiling, a line a one-line-error test would count)."""
    import io

    from quadlab.experiments.warmup import warm_up

    warm_up(io.StringIO())


FLIGHT_LOGS = _ROOT.parent / "shared" / "flight-logs"


@pytest.fixture
def flight_log() -> Callable[[str], Path]:
    """``name -> Path`` of a recorded flight in ../shared/flight-logs (NanoBench, BSD-3;
    CrazyPAD, MIT: read from there, never copied), skipping the test when it is absent."""

    def get(name: str) -> Path:
        p = FLIGHT_LOGS / name
        if not p.is_file():
            pytest.skip(f"flight log {name} not present ({FLIGHT_LOGS})")
        return p

    return get


@pytest.fixture(scope="session")
def split_records():
    """(training, held-out) FlightRecords of NanoBench's official split
    (``flightlogs.splits.split``), read once per worker; skips without the shared logs."""
    from quadlab.control.flightlogs import read_usable
    from quadlab.control.flightlogs.splits import split

    folder = FLIGHT_LOGS / "nanobench"
    if not folder.is_dir():
        pytest.skip(f"no NanoBench flights at {folder}")
    train, test = split(folder)
    return read_usable(train)[0], read_usable(test)[0]


@pytest.fixture(scope="session")
def calibrated(split_records):
    """The thrust curve fitted on the split's training flights, as a vehicle file."""
    from quadlab.control.calibration import fit_thrust, to_vehicle_file

    return to_vehicle_file(fit_thrust(split_records[0]))
