"""Progress bars for long Python calls: tqdm (``tqdm.auto``, so notebooks get a widget) when
it is installed, or a callable of yours."""

from __future__ import annotations

import sys
from typing import Any, Callable, Optional, Union

Progress = Union[None, bool, Callable[[float, float], Any]]


def _interactive() -> bool:
    """A terminal on stderr, or a Jupyter kernel."""
    try:
        if sys.stderr is not None and sys.stderr.isatty():
            return True
    except (AttributeError, ValueError):
        pass
    ip = sys.modules.get("IPython")
    if ip is None:
        return False
    try:
        shell = ip.get_ipython()
    except AttributeError:
        return False
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


class Reporter:
    """Reports ``done`` of ``total`` (a time or a count) to a tqdm bar or a callable."""

    def __init__(self, progress: Progress, total: float, desc: str, unit: str) -> None:
        self._call: Optional[Callable[[float, float], Any]] = None
        self._bar = None
        self._shown = 0.0
        self._total = float(total)
        if callable(progress) and not isinstance(progress, bool):
            self._call = progress
            return
        if progress is False or (progress is None and not _interactive()):
            return
        try:
            from tqdm.auto import tqdm
        except ImportError:
            if progress is True:
                raise ImportError("progress=True needs tqdm (pip install tqdm), or pass a callable") from None
            return
        fmt = "{l_bar}{bar}| {n:.4g}/{total:.4g} [{elapsed}<{remaining}]" if unit == "t" else None
        self._bar = tqdm(total=self._total, desc=desc, unit=unit, bar_format=fmt, leave=False)

    @property
    def active(self) -> bool:
        """Whether anything is reported."""
        return self._call is not None or self._bar is not None

    def __call__(self, done: float) -> None:
        if self._call is not None:
            self._call(float(done), self._total)
        if self._bar is not None:
            step = min(float(done), self._total) - self._shown
            if step > 0:
                self._bar.update(step)
                self._shown += step

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
