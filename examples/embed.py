"""Embedding radiant from Python: render the embedded Cornell box with a progress callback, and a
scene built from numpy arrays. With the module installed (README.md, "Python"):

    target/venv/bin/python examples/embed.py [out.npy]

Ctrl-C stops a render with KeyboardInterrupt; the optional argument saves the Cornell box image.
"""

import sys

import numpy as np
import radiant

scene = radiant.Scene.open("cornell-box")  # a scene.toml, a folder holding one, or an embedded name
image = radiant.render(scene, integrator="ir", passes=8, resolution=(64, 64),
                       progress=lambda passes, seconds: print(f"{passes} passes after {seconds:.2f} s"))
print(image.shape, image.dtype, image.mean(axis=(0, 1)))  # (64, 64, 3) float32, linear RGB

# A floor under an emissive quad, from arrays: positions (N, 3), indices (T, 3), material ids (T,).
positions = np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1],
                      [-.3, 1, -.3], [.3, 1, -.3], [.3, 1, .3], [-.3, 1, .3]])
floor = radiant.Scene.from_arrays(positions, [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]], [0, 0, 1, 1],
                                  [radiant.Material(kd=(.7, .7, .7)), radiant.Material(kd=(0, 0, 0), ke=(5, 5, 5))],
                                  radiant.Camera(eye=(0, 2, 3), target=(0, 0, 0)))
print("floor:", radiant.render(floor, "path", passes=8, resolution=(64, 48)).mean())

if len(sys.argv) > 1:
    np.save(sys.argv[1], image)
