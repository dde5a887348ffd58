"""The one build step pyproject.toml cannot express: ship the repository's scenes/ folder (the
source of truth for the built-in scenes) inside the package as explorer/scenes/*.toml, so that
an installed `dlac` finds `--scene figure11` from any directory.  An editable install reads
scenes/ of the checkout instead (explorer/io/builtin.py)."""
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SCENES = Path(__file__).resolve().parent / "scenes"


class build_py_with_scenes(build_py):
    """build_py, then scenes/*.toml copied to <build>/explorer/scenes/ (not for editable installs)."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        target = Path(self.build_lib) / "explorer" / "scenes"
        self.mkpath(str(target))
        for src in sorted(SCENES.glob("*.toml")):
            self.copy_file(str(src), str(target / src.name), preserve_mode=False)


setup(cmdclass={"build_py": build_py_with_scenes})
