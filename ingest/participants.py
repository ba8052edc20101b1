"""Who the participants are: SRC/participants.csv or participants.toml -> the `participants` table.

The file is optional. Each participant has an id (as its folder is named), an optional group
label that a study compares (`vfl`, `control`), the side of any visual-field loss, and any other
columns (age, diagnosis), kept as one JSON object.

CSV: a header with `participant_id` (or `participant`, `id`), optional `group` (or
`group_label`) and `field_loss_side` (or `field_loss`), then one row per participant.
TOML: one table per participant, at the top level or under `[participants]`:

    [participants.P01]
    group = "vfl"
    field_loss_side = "left"
    age = 71
"""

from __future__ import annotations

import csv
import json
import tomllib
from pathlib import Path
from typing import Final

import pyarrow as pa

from drivelake.ingest.cells import text_or_none
from drivelake.ingest.discover import PARTICIPANT_RE
from drivelake.warehouse import Lake

FILE_NAMES: Final = ("participants.csv", "participants.toml")
FIELD_LOSS_SIDES: Final = ("left", "right", "both", "none")
_ID_NAMES: Final = ("participant_id", "participant", "id")
_GROUP_NAMES: Final = ("group", "group_label")
_SIDE_NAMES: Final = ("field_loss_side", "field_loss")


class ParticipantsError(ValueError):
    """A participants file that cannot be used; the message names the file and the place."""


def _pick(record: dict[str, object], names: tuple[str, ...]) -> tuple[str | None, object]:
    for name in names:
        if name in record:
            return name, record[name]
    return None, None


def _value(text: object) -> object:
    """A CSV cell as a number where it reads as one, else the text."""
    if not isinstance(text, str):
        return text
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text.strip() or None


def _row(path: Path, where: str, record: dict[str, object]) -> dict[str, object]:
    id_key, pid = _pick(record, _ID_NAMES)
    pid = text_or_none(pid)
    if pid is None:
        raise ParticipantsError(f"{path}: {where}: no participant id "
                                f"(a column or key named {' or '.join(_ID_NAMES)})")
    if not PARTICIPANT_RE.match(pid):
        raise ParticipantsError(f"{path}: {where}: participant id {pid!r} is not a folder name "
                                "(letters, digits, '_' and '-')")
    group_key, group = _pick(record, _GROUP_NAMES)
    side_key, side = _pick(record, _SIDE_NAMES)
    side = text_or_none(side)
    if side is not None and side.lower() not in FIELD_LOSS_SIDES:
        raise ParticipantsError(f"{path}: {where}: field_loss_side {side!r} is not one of "
                                f"{', '.join(FIELD_LOSS_SIDES)}")
    extra = {k: _value(v) for k, v in record.items() if k not in (id_key, group_key, side_key)}
    return {"participant_id": pid, "group_label": text_or_none(group),
            "field_loss_side": side.lower() if side else None,
            "attributes_json": json.dumps(extra, sort_keys=True, default=str),
            "source_file": str(path.resolve())}


def _records_csv(path: Path) -> list[tuple[str, dict[str, object]]]:
    with open(path, newline="", encoding="utf-8-sig") as fh:
        reader = csv.DictReader(fh)
        if not reader.fieldnames:
            raise ParticipantsError(f"{path}: empty (needs a header with participant_id)")
        names = [f.strip().lower() for f in reader.fieldnames]
        if len(set(names)) != len(names):
            raise ParticipantsError(f"{path}: a column name appears twice in {reader.fieldnames}")
        out = []
        for n, row in enumerate(reader, start=2):
            if None in row:
                raise ParticipantsError(f"{path}: line {n}: more cells than the header has")
            out.append((f"line {n}", {k.strip().lower(): v for k, v in row.items()}))
        return out


def _records_toml(path: Path) -> list[tuple[str, dict[str, object]]]:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ParticipantsError(f"{path}: not valid TOML ({exc})") from None
    data = data.get("participants", data)
    out = []
    for pid, fields in data.items():
        if not isinstance(fields, dict):
            raise ParticipantsError(f"{path}: [{pid}] must be a table of the participant's "
                                    f"fields, got {fields!r}")
        out.append((f"[{pid}]", {"participant_id": pid, **{k.lower(): v
                                                           for k, v in fields.items()}}))
    return out


def read_participants(path: str | Path) -> list[dict[str, object]]:
    """The file's participants, validated; ParticipantsError names the file and the place."""
    path = Path(path)
    try:
        reader = _records_toml if path.suffix.lower() == ".toml" else _records_csv
        records = reader(path)
    except OSError as exc:
        raise ParticipantsError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ParticipantsError(f"{path}: not UTF-8 text") from None
    if not records:
        raise ParticipantsError(f"{path}: no participants")
    rows, seen = [], set()
    for where, record in records:
        row = _row(path, where, record)
        if row["participant_id"] in seen:
            raise ParticipantsError(f"{path}: {where}: participant {row['participant_id']!r} "
                                    "appears twice")
        seen.add(row["participant_id"])
        rows.append(row)
    return rows


def participants_file(src: Path) -> Path | None:
    """SRC's participants file; ParticipantsError where there are two."""
    found = [src / name for name in FILE_NAMES if (src / name).is_file()]
    if len(found) > 1:
        raise ParticipantsError(f"{src}: both {found[0].name} and {found[1].name}; keep one")
    return found[0] if found else None


def import_participants(path: Path, lake: Lake, known: set[str]) -> list[str]:
    """Validate `path` and write it as the participants table (replacing the last one); returns
    notes on ids without drives. The caller holds the lake's lock."""
    rows = read_participants(path)

    def by_id(table: list[dict[str, object]]) -> list[dict[str, object]]:
        return sorted(table, key=lambda r: str(r["participant_id"]))

    if by_id(lake.read("participants").to_pylist()) != by_id(rows):  # unchanged: not rewritten
        lake.write_batch("participants", pa.Table.from_pylist(rows), "participants")
    unknown = sorted({str(r["participant_id"]) for r in rows} - known)
    return [f"{path}: no drives for participant(s) {', '.join(unknown)}"] if unknown else []
