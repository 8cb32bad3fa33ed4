"""A progress bar on stderr: tqdm when installed (the ``report`` extra), else a silent stand-in.

So training and prediction work with the ``vision`` extra alone.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any


class _Silent:
    """The part of tqdm's interface the commands use, doing nothing."""

    def __init__(self, iterable: Iterable[Any] | None = None) -> None:
        self._iterable = iterable

    def __iter__(self) -> Iterator[Any]:
        return iter(self._iterable or ())

    def update(self, n: int = 1) -> None:
        """No progress shown."""

    def set_postfix(self, **values: Any) -> None:
        """No progress shown."""

    def close(self) -> None:
        """Nothing to close."""


def progress_bar(
    iterable: Iterable[Any] | None = None, enabled: bool = True, **options: Any
) -> Any:
    """A tqdm bar writing to stderr (``options`` go to tqdm), or a silent stand-in."""
    if enabled:
        try:
            from tqdm import tqdm
        except ImportError:
            pass
        else:
            options.setdefault("file", sys.stderr)
            options.setdefault("dynamic_ncols", True)
            return tqdm(iterable, **options)
    return _Silent(iterable)
