"""The simulator is an examiner: it imports no estimator code and tells the estimator only
what a user would know about the vehicle."""

from __future__ import annotations

import ast
import datetime as dt
import tomllib
from pathlib import Path

import numpy as np
import pytest

import drivelake.sim
from drivelake.sim.drive import DriveSpec, profile_toml
from drivelake.sim.overlay import OverlayStyle
from drivelake.sim.presets import PRESETS
from drivelake.sim.vehicle import HEIGHT_ERROR_M, HFOV_ERROR_DEG, draw_vehicle
from drivelake.sim.world import Route

# the estimator's packages under the drivelake namespace (`drivelake` alone: the command line)
ESTIMATORS = ("warehouse", "sql", "ingest", "processors", "evaluation", "explorer", "cli",
              "demo", "status")


def _is_estimator(module: str) -> bool:
    parts = module.split(".")
    return parts[0] == "drivelake" and (len(parts) == 1 or parts[1] in ESTIMATORS)


def _imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_the_simulator_imports_no_estimator_module():
    folder = Path(drivelake.sim.__file__).parent
    files = sorted(folder.rglob("*.py"))
    assert len(files) > 10
    for path in files:
        bad = {m for m in _imported_modules(path) if _is_estimator(m)}
        assert not bad, f"{path.name} imports {sorted(bad)}"


def _spec(seed: int, preset: str) -> DriveSpec:
    vehicle = draw_vehicle(np.random.default_rng([seed, 11]), PRESETS[preset])
    return DriveSpec("P01", "drive_01", dt.datetime(2026, 5, 4, 8), "Europe/London", 10.0, 30.0,
                     (960, 540), OverlayStyle(), Route(51.5, -0.1, 0.0), seed,
                     preset=PRESETS[preset], vehicle=vehicle)


@pytest.mark.parametrize("preset", ["default", "hard"])
def test_the_profile_holds_nominal_values_not_the_true_calibration(preset):
    height_err, hfov_err, roi_err = [], [], []
    for seed in range(40):
        spec = _spec(seed, preset)
        profile = tomllib.loads(profile_toml(spec))
        camera, truth = profile["scene"]["camera"], spec.vehicle
        assert set(camera) == {"height_m", "hfov_deg", "bumper_ahead_m"}  # no horizon row
        assert "speed_lag_s" not in profile["scene"]["overlay"]  # left at the tool's default
        height_err.append(camera["height_m"] - truth.height_m)
        hfov_err.append(camera["hfov_deg"] - truth.hfov_deg)
        hood_row = truth.scene_camera(spec.scene_size).hood_row_px
        roi_err.append(profile["scene"]["stopline"]["box_px"][3] - hood_row)
    assert all(abs(e) <= HEIGHT_ERROR_M + 0.05 for e in height_err)  # + the rounding to 0.1 m
    assert all(abs(e) <= HFOV_ERROR_DEG + 0.5 for e in hfov_err)
    assert sum(abs(e) > 0.01 for e in height_err) >= 30
    assert sum(abs(e) > 0.5 for e in hfov_err) >= 30
    assert sum(e != 0 for e in roi_err) >= 30 and max(abs(e) for e in roi_err) <= 8
    vehicles = {(_spec(s, preset).vehicle.hfov_deg, _spec(s, preset).vehicle.speed_lag_s)
                for s in range(5)}
    assert len(vehicles) == 5  # every vehicle is its own
