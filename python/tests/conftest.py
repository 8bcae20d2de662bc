"""Fixtures: the reference renders of the Rust library (written by capi/tests/embedding.rs)."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def target_directory() -> pathlib.Path:
    """Cargo's target folder (CARGO_TARGET_DIR or the workspace's target/)."""
    out = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    )
    return pathlib.Path(json.loads(out.stdout)["target_directory"])


@pytest.fixture(scope="session")
def references() -> pathlib.Path:
    """The folder of reference renders (RADIANT_REFERENCES, else where the Rust test writes it:
    the target folder's tmp/embedding/); written by the Rust test when missing."""
    folder = os.environ.get("RADIANT_REFERENCES")
    folder = pathlib.Path(folder) if folder else target_directory() / "tmp/embedding"
    if not (folder / "renders.txt").is_file():
        subprocess.run(
            ["cargo", "test", "--release", "-p", "radiant-capi", "--test", "embedding", "references"],
            cwd=REPO,
            check=True,
        )
    return folder


def read(folder: pathlib.Path, name: str, dtype) -> np.ndarray:
    return np.fromfile(folder / name, dtype=np.dtype(dtype).newbyteorder("<"))


@pytest.fixture(scope="session")
def renders(references):
    """renders.txt as dicts: name, scene, integrator, passes, width, height, seed, threads."""
    rows = []
    for line in (references / "renders.txt").read_text().splitlines():
        name, scene, integrator, passes, width, height, seed, threads = line.split()
        rows.append(
            dict(
                name=name,
                scene=scene,
                integrator=integrator,
                passes=int(passes),
                width=int(width),
                height=int(height),
                seed=int(seed),
                threads=int(threads),
            )
        )
    return rows
