from typing import Any, Callable, List, Optional, Union

import numpy as np

class SweepResult(dict[str, np.ndarray]):
    axes: List[str]
    kind: str
    @property
    def frame(self) -> Any: ...

def sweep(
    spec: Any,
    executor: Optional[Any] = ...,
    batch: Optional[int] = ...,
    progress: Union[None, bool, Callable[[float, float], Any]] = ...,
    out: Optional[Any] = ...,
    resume: bool = ...,
    threads: int = ...,
) -> SweepResult: ...
