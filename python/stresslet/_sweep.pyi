from typing import Any, List, Optional

import numpy as np

class SweepResult(dict[str, np.ndarray]):
    axes: List[str]
    kind: str
    @property
    def frame(self) -> Any: ...

def sweep(spec: Any, executor: Optional[Any] = ...) -> SweepResult: ...
