"""Fixtures: the reference renders of the Rust library (written by capi/tests/embedding.rs)."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def references() -> pathlib.Path:
    """The folder of reference renders; written by the Rust test when missing."""
    folder = pathlib.Path(os.environ.get("RADIANT_REFERENCES", REPO / "target/tmp/embedding"))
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
