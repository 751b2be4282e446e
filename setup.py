"""The wheel carries brachia's data: the files of ``robots/``, ``courses/`` and ``policies/``
that brachia_cli/resources.py's ``PACKAGE_DATA`` names are copied to
``brachia_cli/_data/`` when the package is built, so an installed brachia finds them
without a checkout. An editable install reads the checkout's folders instead (nothing is
copied). Everything else is declared in pyproject.toml.
"""

from __future__ import annotations

import runpy
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent


class BuildWithData(build_py):
    """build_py, plus the data folders copied under the package."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        # resources.py imports nothing of brachia's: read it without importing the package
        shipped = runpy.run_path(str(ROOT / "brachia_cli" / "resources.py"))["PACKAGE_DATA"]
        target = Path(self.build_lib) / "brachia_cli" / "_data"
        for folder, patterns in shipped.items():
            for pattern in patterns:
                for src in sorted((ROOT / folder).glob(pattern)):
                    if src.is_file():
                        dst = target / folder / src.relative_to(ROOT / folder)
                        self.mkpath(str(dst.parent))
                        self.copy_file(str(src), str(dst))


setup(cmdclass={"build_py": BuildWithData})
