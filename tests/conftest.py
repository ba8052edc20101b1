"""Shared fixtures: the real samples in ../shared/realdata and a small simulated cohort."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
REALDATA = REPO.parent / "shared" / "realdata"
GARMIN_MP4 = REALDATA / "garmin-overlay-video/spec/fixtures/files/example_video.mp4"
NEXTBASE_JPG = REALDATA / "nextbase-overlay/sample-frame.jpg"
DRIVER_FRAMES = REALDATA / "driver-headturn-fsanet-frames/demo/img"


def need_real(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"real sample {path} absent (../shared/realdata not beside the repo)")
    return path


def need_models() -> None:
    """Skip unless `drivelake models fetch` has filled the model cache."""
    from drivelake.processors.model_cache import centerface_onnx_path, whenet_onnx_path

    for path in (whenet_onnx_path(), centerface_onnx_path()):
        if not path.is_file():
            pytest.skip(f"{path} absent: run `drivelake models fetch` first")


@pytest.fixture(scope="session")
def cohort(tmp_path_factory) -> Path:
    """2 participants x 1 drive, 6 s at 640x360: two overlay styles (24 h km/h, 12 h mph)."""
    from drivelake.sim.cohort import simulate

    out = tmp_path_factory.mktemp("cohort")
    simulate(out, participants=2, drives=1, seed=7, size=(640, 360), duration_s=6.0)
    return out


@pytest.fixture(scope="session")
def ingested(cohort, tmp_path_factory) -> Path:
    """The cohort ingested once into a lake (read-only for tests: copy before changing)."""
    from drivelake.ingest.pipeline import ingest
    from drivelake.warehouse import Lake

    lake = Lake(tmp_path_factory.mktemp("lake"))
    report = ingest(cohort, lake, progress=False, echo=lambda _l: None)
    assert len(report.ingested) == 2, report
    return lake.root


def simulated_visit(tmp_path_factory, name: str):
    """(src, lake): one simulated 14 s drive (640x360) with one visit, ingested with its marks,
    stop lines and motion run (the explorer's and the review tools' tests)."""
    from drivelake.ingest.marks import import_marks
    from drivelake.ingest.pipeline import ingest
    from drivelake.processors.engine import run
    from drivelake.sim.cohort import simulate
    from drivelake.warehouse import Lake

    src = tmp_path_factory.mktemp(f"{name}_src")
    simulate(src, participants=1, drives=1, seed=11, size=(640, 360), duration_s=14.0)
    lake = Lake(tmp_path_factory.mktemp(f"{name}_lake"))
    ingest(src, lake, progress=False, echo=lambda _l: None)
    with lake.writer():
        import_marks(src / "marks.csv", lake)
    run(lake, only=["stoplines", "motion"], progress=False, echo=lambda _l: None)
    return src, lake


@pytest.fixture
def cohort_copy(cohort, tmp_path) -> Path:
    dst = tmp_path / "src"
    shutil.copytree(cohort, dst)
    return dst
