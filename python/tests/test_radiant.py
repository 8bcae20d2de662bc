"""The Python module against the Rust library (bitwise), and its behaviour at the edges: progress,
cancellation, Ctrl-C, the GIL, errors, the type stubs, the README example."""

import ast
import inspect
import os
import pathlib
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import radiant
from conftest import REPO, read

KINDS = ["standard", "mirror", "dielectric"]


def memory_scene(folder: pathlib.Path) -> radiant.Scene:
    """The in-memory scene from the arrays the Rust test wrote: its meshes concatenated."""
    m = folder / "memory"
    positions, indices, normals, ids = [], [], [], []
    k = 0
    while (m / f"mesh{k}.positions.f32").exists():
        p = read(m, f"mesh{k}.positions.f32", np.float32).reshape(-1, 3)
        base = sum(len(x) for x in positions)
        positions.append(p)
        indices.append(read(m, f"mesh{k}.indices.u32", np.uint32).reshape(-1, 3) + base)
        normals.append(read(m, f"mesh{k}.normals.f32", np.float32).reshape(-1, 3))
        ids.append(read(m, f"mesh{k}.material_ids.u32", np.uint32))
        k += 1
    materials = [
        radiant.Material(
            kind=KINDS[int(r[0])], kd=tuple(r[1:4]), ks=tuple(r[4:7]), ns=r[7], ke=tuple(r[8:11]), ni=r[11]
        )
        for r in read(m, "materials.f32", np.float32).reshape(-1, 12)
    ]
    lights = [radiant.PointLight(tuple(r[0:3]), tuple(r[3:6])) for r in read(m, "point_lights.f32", np.float32).reshape(-1, 6)]
    lights += [
        radiant.SpotLight(tuple(r[0:3]), tuple(r[3:6]), tuple(r[6:9]), r[9], r[10])
        for r in read(m, "spot_lights.f32", np.float32).reshape(-1, 11)
    ]
    c = read(m, "camera.f32", np.float32)
    return radiant.Scene.from_arrays(
        np.concatenate(positions),
        np.concatenate(indices),
        np.concatenate(ids),
        materials,
        radiant.Camera(tuple(c[0:3]), tuple(c[3:6]), tuple(c[6:9]), c[9]),
        normals=np.concatenate(normals),
        lights=lights,
    )


@pytest.fixture(scope="module")
def scenes(references):
    return {"cornell-box": radiant.Scene.open("cornell-box"), "memory": memory_scene(references)}


def rendered(scene, r, **extra):
    return radiant.render(
        scene,
        integrator=r["integrator"],
        passes=r["passes"],
        resolution=(r["width"], r["height"]),
        seed=r["seed"],
        threads=r["threads"],
        **extra,
    )


def reference(folder, r):
    return read(folder, r["name"] + ".f32", np.float32).reshape(r["height"], r["width"], 3)


def test_renders_are_bitwise_the_rust_librarys(references, renders, scenes):
    assert {r["scene"] for r in renders} == {"cornell-box", "memory"}
    for r in renders:
        image = rendered(scenes[r["scene"]], r)
        assert image.shape == (r["height"], r["width"], 3) and image.dtype == np.float32
        expected = reference(references, r)
        differ = np.count_nonzero(image.view(np.uint32) != expected.view(np.uint32))
        assert differ == 0, f"{r['name']}: {differ} floats differ from the Rust library's"


def test_progress_reports_and_a_true_return_cancels_with_the_image_so_far(references, renders, scenes):
    one = next(r for r in renders if r["name"] == "cornell-ir-1")
    calls = []

    def progress(passes, seconds):
        calls.append((passes, seconds))
        return True

    image = rendered(scenes["cornell-box"], dict(one, passes=1000), progress=progress)
    assert len(calls) == 1 and calls[0][0] == 1 and calls[0][1] >= 0.0
    assert np.array_equal(image.view(np.uint32), reference(references, one).view(np.uint32))

    passes = []
    radiant.render(scenes["memory"], "path", passes=5, resolution=(8, 8), progress=lambda p, s: passes.append(p))
    assert passes[-1] == 5 and passes == sorted(passes)


def test_an_exception_in_progress_stops_the_render_and_is_raised(scenes):
    def progress(passes, seconds):
        raise ValueError("from the callback")

    with pytest.raises(ValueError, match="from the callback"):
        radiant.render(scenes["cornell-box"], passes=1000, resolution=(16, 16), progress=progress)


def test_ctrl_c_cancels_with_keyboard_interrupt(scenes):
    # The signal arrives while the render runs without the GIL; the observer polls
    # PyErr_CheckSignals between batches. `seconds` bounds the test should that fail. Python's
    # own SIGINT handler is installed for the test: a shell starts background jobs with SIGINT
    # ignored, and Python then leaves it ignored.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            radiant.render(scenes["cornell-box"], passes=10**6, seconds=120, resolution=(32, 32))
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    # The scene is intact afterwards.
    assert radiant.render(scenes["cornell-box"], passes=1, resolution=(4, 4)).shape == (4, 4, 3)


def test_the_gil_is_released_while_rendering(scenes):
    # A render of one second (its time budget); another thread runs Python meanwhile. Were the
    # GIL held, that thread would be blocked for the whole second.
    ticks = 0
    done = threading.Event()

    def tick():
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.01)

    t = threading.Thread(target=tick)
    t.start()
    before = ticks
    radiant.render(scenes["cornell-box"], seconds=1.0, resolution=(32, 32))
    during = ticks - before
    done.set()
    t.join()
    assert during >= 5, f"the other thread ran {during} times during a one-second render"


def test_errors_are_radiant_errors_with_the_librarys_message(scenes):
    with pytest.raises(radiant.Error, match="no embedded scene of that name"):
        radiant.Scene.open("no-such-scene")
    with pytest.raises(radiant.Error, match=r"missing/scene.toml: cannot read"):
        radiant.Scene.open(pathlib.Path("missing/scene.toml"))
    quad = np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], dtype=np.float64)
    camera = radiant.Camera((0, 3, 3), (0, 0, 0))
    light = [radiant.PointLight((0, 1, 0), (1, 1, 1))]
    mat = [radiant.Material()]
    with pytest.raises(radiant.Error, match=r"mesh 0: indices\[5\] = 9 \(triangle 1\)"):
        radiant.Scene.from_arrays(quad, [[0, 2, 1], [0, 3, 9]], [0, 0], mat, camera, lights=light)
    with pytest.raises(radiant.Error, match=r"indices\[1\] = -2"):
        radiant.Scene.from_arrays(quad, [0, -2, 1], [0], mat, camera, lights=light)
    with pytest.raises(radiant.Error, match=r"material_ids\[1\] = 4: expected a material id below 1"):
        radiant.Scene.from_arrays(quad, [[0, 2, 1], [0, 3, 2]], [0, 4], mat, camera, lights=light)
    with pytest.raises(radiant.Error, match=r"positions\[4\] \(vertex 1, y\) = NaN"):
        bad = quad.copy()
        bad[1, 1] = np.nan
        radiant.Scene.from_arrays(bad, [[0, 2, 1]], [0], mat, camera, lights=light)
    with pytest.raises(radiant.Error, match="kind \"plastic\""):
        radiant.Scene.from_arrays(quad, [[0, 2, 1]], [0], [radiant.Material(kind="plastic")], camera, lights=light)
    with pytest.raises(radiant.Error, match="camera"):
        radiant.Scene.from_arrays(quad, [[0, 2, 1]], [0], mat, radiant.Camera((0, 0, 0), (0, 0, 0)), lights=light)
    with pytest.raises(radiant.Error, match="no emitter"):
        radiant.Scene.from_arrays(quad, [[0, 2, 1]], [0], mat, camera)
    with pytest.raises(TypeError, match=r"lights\[0\]"):
        radiant.Scene.from_arrays(quad, [[0, 2, 1]], [0], mat, camera, lights=[42])
    with pytest.raises(radiant.Error, match="expected one of ir, ir-clamped, ir-unbounded, path"):
        radiant.render(scenes["cornell-box"], integrator="photon")
    with pytest.raises(radiant.Error, match="resolution"):
        radiant.render(scenes["cornell-box"], passes=1, resolution=(0, 4))
    with pytest.raises(radiant.Error, match="seconds"):
        radiant.render(scenes["cornell-box"], seconds=-1)
    # A scene from float64 lists of a quad renders.
    s = radiant.Scene.from_arrays(quad, [[0, 2, 1], [0, 3, 2]], [0, 0], mat, camera, lights=light, resolution=(8, 6))
    assert s.resolution == (8, 6) and s.triangles == 2
    image = radiant.render(s, "path", passes=2)
    assert image.shape == (6, 8, 3) and image.min() >= 0 and image.max() > 0


def stub_signatures():
    """{name: parameter list or None} of _radiant.pyi: functions, methods (Class.name; a class's
    __init__ as Class) and attributes (None). Keyword-only parameters are marked with a "*"."""
    tree = ast.parse((pathlib.Path(radiant.__file__).parent / "_radiant.pyi").read_text())

    def params(f):
        a = f.args
        names = [x.arg for x in a.posonlyargs + a.args if x.arg != "self"]
        return names + (["*"] if a.kwonlyargs else []) + [x.arg for x in a.kwonlyargs]

    out = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            out[node.name] = params(node)
        elif isinstance(node, ast.ClassDef):
            out[node.name] = None
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    prop = any(isinstance(d, ast.Name) and d.id == "property" for d in item.decorator_list)
                    key = node.name if item.name == "__init__" else f"{node.name}.{item.name}"
                    out[key] = None if prop else params(item)
                elif isinstance(item, ast.AnnAssign):
                    out[f"{node.name}.{item.target.id}"] = None
        elif isinstance(node, ast.AnnAssign):
            out[node.target.id] = None
    return out


def signature(obj):
    names = []
    for p in inspect.signature(obj).parameters.values():
        if p.kind == p.KEYWORD_ONLY and "*" not in names:
            names.append("*")
        names.append(p.name)
    return names


def test_type_stubs_name_what_the_module_defines():
    from radiant import _radiant

    stubs = stub_signatures()
    public = {n for n in dir(_radiant) if not n.startswith("_")} | {"__version__"}
    assert public == {n.split(".")[0] for n in stubs} - {"Vec3"}
    examples = {
        "Material": _radiant.Material(),
        "Camera": _radiant.Camera((0, 0, 1), (0, 0, 0)),
        "PointLight": _radiant.PointLight((0, 0, 0), (1, 1, 1)),
        "SpotLight": _radiant.SpotLight((0, 1, 0), (0, 0, 0), (1, 1, 1), 30),
        "Scene": _radiant.Scene.open("cornell-box"),
    }
    for name, params in stubs.items():
        if name == "Vec3":
            continue
        owner, _, member = name.partition(".")
        obj = getattr(_radiant, owner)
        if member:
            instance = examples[owner]
            assert hasattr(instance, member), f"{name} is in the stubs, not in the module"
            obj = getattr(obj, member)
        if params is not None:
            assert signature(obj) == params, f"{name}: the module has {signature(obj)}, the stubs {params}"


def code_block(readme: str, heading: str, language: str) -> str:
    section = readme.split(heading, 1)[1]
    return re.search(rf"```{language}\n(.*?)```", section, re.S).group(1)


def test_the_readme_example_is_examples_embed_py_and_runs(tmp_path):
    readme = (REPO / "README.md").read_text()
    example = (REPO / "examples/embed.py").read_text()
    snippet = code_block(readme, "## Python", "python")
    assert snippet in example, "the README's Python example is not a part of examples/embed.py"
    out = subprocess.run(
        [sys.executable, str(REPO / "examples/embed.py"), str(tmp_path / "embed.npy")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    image = np.load(tmp_path / "embed.npy")
    assert image.shape == (64, 64, 3) and image.mean() > 0
    assert "passes" in out.stdout
