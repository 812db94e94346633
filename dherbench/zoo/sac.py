"""``--conf-file dherbench.zoo.sac``: DHER with SAC on the Fetch tasks (``dherbench.zoo``).

The Dy-Pushing entry holds the settings of the learners grid's SAC cells (``sweeps/learners.toml``; SB3's SAC
defaults where the companion code has none: entropy coefficient ``auto``, target entropy -dim(A)), all but the
observation normaliser, which the zoo cannot express (``dherbench.zoo``'s docstring); ``tests/test_zoo.py`` holds
the two against each other.
"""

from . import Entries

hyperparams = Entries(__name__)
