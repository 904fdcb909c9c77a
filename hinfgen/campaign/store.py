"""A campaign directory: what was asked, each finished batch, and what is left to run.

```
DIR/campaign.json        robot, reduction, precision, dt, runs, batch size, the controller's spec hash
DIR/perturbation.yaml    the perturbation file as given (a resumed campaign reads this copy)
DIR/batches/NNNNNN.json  the rows of batch NNNNNN (runs NNNNNN*batch ...), each written atomically
```

A batch file is written (temporary file, one rename) the moment its batch finishes, so a campaign
stopped by Ctrl-C or a kill leaves every finished batch and no partial one; :func:`pending` lists
the batches without a file, which ``--resume`` runs and nothing else. Batch k holds runs
``[k·B, min((k+1)·B, N))`` for the batch size B fixed when the campaign started.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..util.errors import HinfgenError
from ..util.outdir import check_destination, write_file

MARKER = "campaign.json"
WRITER = "hinfgen campaign"


def batch_indices(runs: int, batch: int) -> dict[int, list[int]]:
    """Batch number -> its run indices."""
    return {b: list(range(b * batch, min((b + 1) * batch, runs))) for b in range((runs + batch - 1) // batch)}


def start(out: Path, record: dict, perturbation_text: str) -> None:
    """Create (or take over, when hinfgen campaign wrote it) ``out`` for a new campaign."""
    check_destination(out, MARKER, WRITER)
    if (out / "batches").is_dir():
        for old in (out / "batches").glob("*.json"):
            old.unlink()
    write_file(out / "perturbation.yaml", perturbation_text)
    write_file(out / MARKER, json.dumps(record, indent=2) + "\n")


def load(out: Path) -> tuple[dict, str]:
    """``(record, perturbation text)`` of the campaign in ``out`` (for --resume)."""
    if not (out / MARKER).is_file():
        raise HinfgenError(f"--resume {out}: no {MARKER} there; it is not a campaign directory")
    try:
        record = json.loads((out / MARKER).read_text())
        text = (out / "perturbation.yaml").read_text()
    except (OSError, ValueError) as err:
        raise HinfgenError(f"--resume {out}: cannot read the campaign ({err})") from None
    return record, text


def save_batch(out: Path, number: int, rows: list[dict]) -> None:
    write_file(out / "batches" / f"{number:06d}.json", json.dumps(rows) + "\n")


def finished(out: Path) -> dict[int, list[dict]]:
    """Batch number -> rows of every batch on disk."""
    done = {}
    for path in sorted((out / "batches").glob("*.json")) if (out / "batches").is_dir() else []:
        try:
            done[int(path.stem)] = json.loads(path.read_text())
        except (OSError, ValueError):
            continue  # not a batch file of ours (an atomic write never leaves a partial one)
    return done


def pending(out: Path, runs: int, batch: int) -> dict[int, list[int]]:
    """The batches with no file yet."""
    done = finished(out)
    return {b: ks for b, ks in batch_indices(runs, batch).items() if b not in done}
