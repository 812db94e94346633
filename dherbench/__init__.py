"""dherbench: a reproducibility suite for Dynamic Hindsight Experience Replay.

Importing the package registers the four tasks with Gymnasium
(``dherbench/DyReaching-v0`` and friends).
"""

from . import environments  # noqa: F401  (registers the tasks)

__version__ = "0.1.0"
