"""radiant: instant radiosity (Keller's "15 Years of Instant Radiosity") on Embree, from Python.

    import radiant
    scene = radiant.Scene.open("cornell-box")          # a scene.toml, a folder, or an embedded name
    image = radiant.render(scene, integrator="ir", passes=16, resolution=(128, 128))
    image.shape, image.dtype                            # (128, 128, 3) float32, linear RGB

`radiant.Scene.from_arrays` builds a scene from numpy arrays; `radiant.render` releases the GIL
while it renders, calls `progress(passes_done, seconds)` between batches of passes (a truthy
return cancels and returns the image so far) and stops at Ctrl-C with KeyboardInterrupt. Errors
are `radiant.Error`, with the library's message (file and line, or array and index).
"""

from ._radiant import (
    Camera,
    Error,
    Material,
    PointLight,
    Scene,
    SpotLight,
    __version__,
    embedded_scenes,
    render,
)

__all__ = [
    "Camera",
    "Error",
    "Material",
    "PointLight",
    "Scene",
    "SpotLight",
    "__version__",
    "embedded_scenes",
    "render",
]
