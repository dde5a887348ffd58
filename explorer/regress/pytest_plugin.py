"""pytest plugin (entry point `pytest11`): render regression tests in a user's test suite.

    pytest --dlac-golden tests/golden scenes/          every scene file collected is a test
    pytest --dlac-golden tests/golden --dlac-update    write the goldens instead

With --dlac-golden DIR, each scene file (*.toml holding [[problem]], [defaults], [sweep] or
[[curve]]) among the paths pytest collects becomes one test item that checks all the scene's
render variants and its numbers, as `dlac regress` does.  Tests of their own use the
`dlac_golden` fixture:

    def test_my_scene(dlac_golden):
        dlac_golden.check_scene("scenes/bridge.toml")            # variants of its [render] table
    def test_my_figure(dlac_golden):
        dlac_golden.check_image("bridge-closeup", pixels, numbers=None)   # any (H, W, 3) render

The golden folder of the fixture is the `dlac_golden_dir` fixture: --dlac-golden, else
the ini option dlac_golden; a conftest.py may override the fixture.  Failures leave the new
render and a diff image under --dlac-output (default ./dlac-regress) and say where.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

SCENE_MARKERS = {"problem", "defaults", "sweep", "curve"}
_CTX = pytest.StashKey[list]()


def pytest_addoption(parser):
    from .defaults import RTOL, THRESHOLD, TOLERANCE
    g = parser.getgroup("dlac", "dLAC render regression (explorer.regress)")
    g.addoption("--dlac-golden", metavar="DIR", default=None,
                help="golden folder; scene files collected become regression tests")
    g.addoption("--dlac-update", action="store_true", default=False, help="write the goldens instead of comparing")
    g.addoption("--dlac-tolerance", type=float, default=TOLERANCE, metavar="SHARE",
                help=f"share of differing pixels allowed (default {TOLERANCE})")
    g.addoption("--dlac-threshold", type=int, default=THRESHOLD, metavar="LEVEL",
                help=f"a pixel differs when a channel differs by more than LEVEL (default {THRESHOLD})")
    g.addoption("--dlac-rtol", type=float, default=RTOL, metavar="R",
                help=f"relative change of a golden number that fails (default {RTOL:g})")
    g.addoption("--dlac-output", metavar="DIR", default=None,
                help="where failing renders and diffs go (default ./dlac-regress)")
    g.addoption("--dlac-backend", metavar="NAME", default="numpy", help="kernel backend of the solves (default numpy)")
    parser.addini("dlac_golden", "golden folder of the dlac_golden fixture (relative to the rootdir)", default="")


def pytest_configure(config):
    config.stash[_CTX] = []


def pytest_unconfigure(config):
    for ctx in config.stash.get(_CTX, []):
        ctx.release()


def _context(config):
    """One EGL context for the session's regression checks, made on first use."""
    held = config.stash[_CTX]
    if not held:
        from ..figure import create_context
        held.append(create_context())
    return held[0]


def _settings(config, golden):
    from .check import Settings
    out = config.getoption("dlac_output") or Path(config.invocation_params.dir) / "dlac-regress"
    return Settings(golden=Path(golden), out=Path(out), tolerance=config.getoption("dlac_tolerance"),
                    threshold=config.getoption("dlac_threshold"), rtol=config.getoption("dlac_rtol"),
                    backend=config.getoption("dlac_backend"), update_hint="pytest --dlac-update")


def _need_fonts():
    from ..figure import text
    if not text.has_dejavu():
        pytest.skip("golden images use DejaVu Sans: apt-get install fonts-dejavu-core")


def _outcome(result):
    """Fail the test with the scene's line unless it passed (or was written)."""
    if result.failed:
        pytest.fail(result.message, pytrace=False)
    return result


class GoldenChecker:
    """What the dlac_golden fixture gives a test: checks against one golden folder."""

    def __init__(self, config, golden: Path):
        self.config, self.golden = config, Path(golden)
        self.settings = _settings(config, golden)
        self.update = config.getoption("dlac_update")

    def check_scene(self, path, *, variants=None, ctx=None):
        """Render the scene's variants (default: its [render] table) and check them and its
        numbers; --dlac-update writes them.  Returns the SceneResult; fails the test on a
        regression or a missing golden."""
        from ..io.scene import load_scene
        from .check import check_scene, update_scene
        _need_fonts()
        scene = load_scene(path)
        if variants is not None:
            from dataclasses import replace
            scene = replace(scene, render=tuple(variants))
        ctx = ctx or _context(self.config)
        fn = update_scene if self.update else check_scene
        return _outcome(fn(path, self.settings, ctx, scene))

    def check_image(self, name: str, pixels, numbers: dict | None = None):
        """Check any render (H, W, 3 uint8) against GOLDEN/<name>.png, and numbers (a JSON-able
        dict, as explorer.regress.scene_numbers makes) against GOLDEN/<name>.json."""
        from ..io.atomic import write_bytes_atomic
        from ..figure import encode_png
        from .check import FAIL, MISSING, SceneResult, _json_bytes, check_image, check_numbers, describe
        _need_fonts()
        if self.update:
            self.golden.mkdir(parents=True, exist_ok=True)
            write_bytes_atomic(self.golden / f"{name}.png", encode_png(pixels))
            if numbers is not None:
                write_bytes_atomic(self.golden / f"{name}.json", _json_bytes(numbers))
            return None
        res = SceneResult(name, name, "pass", [check_image(name, pixels, self.settings)])
        if numbers is not None:
            res.numbers, res.numbers_missing, res.numbers_golden = check_numbers(name, numbers, self.settings)
        if res.numbers_missing or res.variants[0].status == MISSING:
            res.status = MISSING
        elif res.numbers or res.variants[0].status == FAIL:
            res.status = FAIL
        res.message = describe(res, self.settings)
        return _outcome(res)


@pytest.fixture(scope="session")
def dlac_golden_dir(pytestconfig) -> Path:
    """The golden folder: --dlac-golden, else the ini option dlac_golden (override in a conftest)."""
    if pytestconfig.getoption("dlac_golden"):
        return Path(pytestconfig.getoption("dlac_golden"))
    ini = pytestconfig.getini("dlac_golden")
    if not ini:
        pytest.skip("no golden folder: pass --dlac-golden DIR (or set the ini option dlac_golden)")
    return pytestconfig.rootpath / ini


@pytest.fixture
def dlac_golden(pytestconfig, dlac_golden_dir) -> GoldenChecker:
    return GoldenChecker(pytestconfig, dlac_golden_dir)


# ---------------------------------------------------------------------------------------------
# scene files as test items
# ---------------------------------------------------------------------------------------------

def _is_scene(path: Path) -> bool:
    from ..io.scene import TOP_KEYS
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    return bool(SCENE_MARKERS & set(doc)) and set(doc) <= TOP_KEYS


def pytest_collect_file(file_path: Path, parent):
    if file_path.suffix == ".toml" and parent.config.getoption("dlac_golden") and _is_scene(file_path):
        return SceneFile.from_parent(parent, path=file_path)
    return None


class SceneFile(pytest.File):
    def collect(self):
        yield SceneItem.from_parent(self, name=self.path.stem)


class SceneItem(pytest.Item):
    def runtest(self):
        checker = GoldenChecker(self.config, Path(self.config.getoption("dlac_golden")))
        checker.check_scene(self.path)

    def reportinfo(self):
        return self.path, None, f"dlac regress {self.path.name}"
