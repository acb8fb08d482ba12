"""Build hook: ship the repository's robots/ and missions/ inside the package.

The top-level folders stay the single source (the design keeps them there, beside the code,
for a reader of the checkout). Package data must live inside the package, so building copies
them into trotcli/data/ in the build tree only: nothing is committed twice, and no symlink
goes into a wheel or an sdist (both handle them badly). An editable install skips the copy:
its package is the source tree, and trotcli.shipped reads the top-level folders there.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
SHIPPED = ("robots", "missions")


class BuildWithShipped(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        for kind in SHIPPED:
            dest = Path(self.build_lib) / "trotcli" / "data" / kind
            self.mkpath(str(dest))
            for src in sorted((ROOT / kind).glob("*.yaml")):
                self.copy_file(str(src), str(dest / src.name))


setup(cmdclass={"build_py": BuildWithShipped})
