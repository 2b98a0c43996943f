"""Reading a particle file (CSV: x, y, r) into a Packing, checked once at the boundary."""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..errors import RigidintError
from ..model.packing import Packing
from .files import open_regular

#: the most rows the command line reads from a particle CSV without --force (the largest
#: benchmarked specimen holds 100,000 particles)
MAX_ROWS = 250_000


def read_particles(
    path: str | Path, width: float | None, height: float, max_rows: int | None = None
) -> Packing:
    """A CSV with header x,y,r (extra columns ignored); particle ids are row order.

    A regular file of UTF-8 text (a BOM accepted); ``max_rows``: refuse more rows than that.
    """
    header, rows = read_rows(path, max_rows)
    missing = [c for c in ("x", "y", "r") if c not in header]
    if missing:
        raise RigidintError(
            f"particles.file: {path} needs a header with x,y,r; missing {', '.join(missing)}"
        )
    cols = [header.index(c) for c in ("x", "y", "r")]
    data = np.empty((len(rows), 3))
    for k, row in enumerate(rows):
        try:
            data[k] = [float(row[c]) for c in cols]
        except (ValueError, IndexError):
            raise RigidintError(
                f"particles.file: {path} line {k + 2}: x, y, r must be numbers, got {row}"
            ) from None
    if not np.all(np.isfinite(data)):
        k = int(np.flatnonzero(~np.all(np.isfinite(data), axis=1))[0])
        raise RigidintError(f"particles.file: {path} line {k + 2}: x, y, r must be finite")
    if len(data) < 2:
        raise RigidintError(f"particles.file: {path} holds fewer than 2 particles")
    x, r = data[:, :2], data[:, 2]
    if np.any(r <= 0):
        k = int(np.argmax(r <= 0))
        raise RigidintError(f"particles.file: {path} line {k + 2}: radius must be > 0, got {r[k]}")
    W = float(np.max(x[:, 0] + r)) if width is None else float(width)
    out = (x[:, 0] < 0) | (x[:, 0] > W) | (x[:, 1] < 0) | (x[:, 1] > height)
    if out.any():
        k = int(np.argmax(out))
        raise RigidintError(
            f"particles.file: {path} line {k + 2}: center ({x[k, 0]}, {x[k, 1]}) lies outside "
            f"the specimen [0, {W:.4g}] x [0, {height:.4g}]"
        )
    _, first, counts = np.unique(x, axis=0, return_index=True, return_counts=True)
    if np.any(counts > 1):  # equal centers (a k-d tree cannot split them: checked apart)
        a = int(first[np.argmax(counts > 1)])
        b = int(np.flatnonzero(np.all(x == x[a], axis=1))[1])
        raise RigidintError(
            f"particles.file: {path}: particles {a} and {b} have the same center; "
            "every gap must be positive"
        )
    tree = cKDTree(x)
    # nearest neighbours first: coincident or crowded centers are refused before the pair
    # query, whose size is then bounded by the packing density (no n^2 blow-up on bad input)
    d_nn, k_nn = tree.query(x, k=2)
    crowded = d_nn[:, 1] <= r + r[k_nn[:, 1]]
    if crowded.any():
        a = int(np.argmax(crowded))
        a, b = sorted((a, int(k_nn[a, 1])))
        raise RigidintError(
            f"particles.file: {path}: particles {a} and {b} overlap or touch; "
            "every gap must be positive"
        )
    pairs = tree.query_pairs(2 * r.max(), output_type="ndarray")
    if len(pairs):
        d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
        bad = d <= r[pairs[:, 0]] + r[pairs[:, 1]]
        if bad.any():
            a, b = sorted(pairs[np.argmax(bad)])
            raise RigidintError(
                f"particles.file: {path}: particles {a} and {b} overlap or touch; "
                "every gap must be positive"
            )
    return Packing(
        x=x.copy(),
        r=r.copy(),
        width=W,
        height=float(height),
        class_edges=np.array([2 * r.min(), 2 * r.max()]),
    )


def read_rows(path: str | Path, max_rows: int | None = None) -> tuple[list[str], list[list[str]]]:
    """(header, the non-blank rows) of a CSV file, checked: a regular file, UTF-8 text (BOM
    accepted), a CSV, at most ``max_rows`` rows (None: any number)."""
    what = "particles.file"
    fd = open_regular(path, what)
    with os.fdopen(fd, "rb") as raw:
        head = raw.read(4)
        raw.seek(0)
        if head.startswith((b"\xff\xfe", b"\xfe\xff")):
            raise RigidintError(f"{what}: {path} is UTF-16 text; save it as UTF-8")
        text = io.TextIOWrapper(raw, encoding="utf-8-sig", newline="")
        try:
            reader = csv.reader(text)
            header = [h.strip() for h in next(reader, [])]
            rows = []
            for row in reader:
                if row and any(c.strip() for c in row):
                    rows.append(row)
                    if max_rows is not None and len(rows) > max_rows:
                        raise RigidintError(
                            f"{what}: {path} holds more than {max_rows:,} rows; "
                            "--force reads it anyway"
                        )
        except UnicodeDecodeError as e:
            raise RigidintError(
                f"{what}: {path} is not UTF-8 text ({e.reason} at byte {e.start} of a block); "
                "save it as UTF-8"
            ) from None
        except OSError as e:
            raise RigidintError(f"{what}: cannot read {path}: {e.strerror or e}") from None
        except csv.Error as e:
            raise RigidintError(f"{what}: {path} is not a CSV file: {e}") from None
    if any("\x00" in c for c in header):
        raise RigidintError(f"{what}: {path} is binary, not text (it holds NUL bytes)")
    return header, rows
