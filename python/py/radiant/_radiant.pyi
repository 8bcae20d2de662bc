# Type stubs of the Rust extension (python/src/lib.rs); tests/test_radiant.py checks that they
# name exactly what the module defines, with the same parameters.
import os
from collections.abc import Callable, Sequence
from typing import Any, final

import numpy as np
import numpy.typing as npt

__version__: str

Vec3 = tuple[float, float, float]

class Error(Exception):
    """A radiant error: the library's message names the file and line, or the array and index."""

@final
class Material:
    """A surface material: kind "standard" (kd + Phong ks/ns), "mirror" (ks) or "dielectric" (ni);
    ke > 0 makes the triangles using it area lights."""

    kd: Vec3
    ks: Vec3
    ns: float
    ke: Vec3
    ni: float
    kind: str
    name: str
    def __init__(
        self,
        kd: Vec3 = (0.8, 0.8, 0.8),
        ks: Vec3 = (0.0, 0.0, 0.0),
        ns: float = 1.0,
        ke: Vec3 = (0.0, 0.0, 0.0),
        ni: float = 1.5,
        kind: str = "standard",
        name: str = "",
    ) -> None: ...

@final
class Camera:
    """A pinhole camera; fov_y is the vertical field of view in degrees."""

    eye: Vec3
    target: Vec3
    up: Vec3
    fov_y: float
    def __init__(
        self, eye: Vec3, target: Vec3, up: Vec3 = (0.0, 1.0, 0.0), fov_y: float = 45.0
    ) -> None: ...

@final
class PointLight:
    """An isotropic point light; intensity in W/sr per channel."""

    position: Vec3
    intensity: Vec3
    def __init__(self, position: Vec3, intensity: Vec3) -> None: ...

@final
class SpotLight:
    """A spot light: full intensity within falloff_start degrees of the axis, none beyond cone_angle."""

    position: Vec3
    target: Vec3
    intensity: Vec3
    cone_angle: float
    falloff_start: float
    def __init__(
        self,
        position: Vec3,
        target: Vec3,
        intensity: Vec3,
        cone_angle: float,
        falloff_start: float | None = None,
    ) -> None: ...

@final
class Scene:
    """A scene ready to render."""

    @staticmethod
    def open(path_or_name: str | os.PathLike[str]) -> Scene:
        """A scene.toml, a folder holding one, or an embedded scene ("cornell-box")."""
    @staticmethod
    def from_arrays(
        positions: npt.ArrayLike,
        indices: npt.ArrayLike,
        material_ids: npt.ArrayLike,
        materials: Sequence[Material],
        camera: Camera,
        *,
        normals: npt.ArrayLike | None = None,
        uvs: npt.ArrayLike | None = None,
        lights: Sequence[PointLight | SpotLight] = (),
        resolution: tuple[int, int] = (256, 256),
        name: str = "memory",
    ) -> Scene:
        """One triangle mesh: positions (N, 3), indices (T, 3), material_ids (T,), optional
        normals (N, 3) and uvs (N, 2; checked, unused: no textures yet)."""
    @property
    def name(self) -> str: ...
    @property
    def resolution(self) -> tuple[int, int]: ...
    @property
    def triangles(self) -> int: ...

def render(
    scene: Scene,
    integrator: str = "ir",
    passes: int | None = None,
    seconds: float | None = None,
    resolution: tuple[int, int] | None = None,
    progress: Callable[[int, float], Any] | None = None,
    *,
    sampler: str = "sobol",
    seed: int = 0,
    threads: int | None = None,
) -> npt.NDArray[np.float32]:
    """The mean image, shape (height, width, 3), float32, linear RGB. integrator: "ir",
    "ir-clamped", "ir-unbounded" or "path"; passes and seconds bound the render (neither: the
    scene's default, 64 passes); progress(passes_done, seconds) returning true cancels."""

def embedded_scenes() -> list[str]:
    """The names of the scenes built into radiant."""
