"""Only for colcon (docs/ros.md, "Building with colcon"): pip and the Makefile build pnpy from
pyproject.toml through setuptools' PEP 517 backend, which runs this file too, harmlessly.

colcon's ament_python build needs a setup.py, and it reads the package's metadata by printing
it and parsing it back with ``ast.literal_eval``; setuptools turns pyproject's
``requires-python`` into a ``SpecifierSet`` object, which does not parse. Keeping it as text
changes nothing else.
"""

from typing import Any

from setuptools import setup
from setuptools.dist import Distribution


class _ColconReadable(Distribution):
    """A distribution whose ``python_requires`` stays text after pyproject.toml is read."""

    def parse_config_files(self, *args: Any, **kwargs: Any) -> None:
        super().parse_config_files(*args, **kwargs)
        for holder in (self, self.metadata):
            value = getattr(holder, "python_requires", None)
            if value is not None:
                holder.python_requires = str(value)


setup(distclass=_ColconReadable)
